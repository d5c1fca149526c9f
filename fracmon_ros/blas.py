"""Single-threaded BLAS for every entry point: imported first, before anything loads numpy.

Importing this module sets ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS``
to 1 unless the caller set them.  OpenBLAS reads them once, when numpy loads it, so the import
must come before the first ``import numpy`` of the process: the ``fracmon`` command
(:mod:`fracmon_ros.cli`), every node (:mod:`fracmon_ros.nodes`) and every benchmark script do
so.  Why: the machine's cores are shared by several processes (nodes, fits), where BLAS threads
only contend (on a busy machine a fit takes longer with the default threads than with one),
and multi-threaded BLAS changes the rounding order of the fit from run to
run, while a recorded bag should replay to bit-identical estimates.
"""

import os

__all__ = ["THREAD_VARIABLES", "blas_threads"]

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

for _var in THREAD_VARIABLES:
    os.environ.setdefault(_var, "1")


def blas_threads() -> dict[str, str]:
    """The thread settings in force (for benchmark tables)."""
    return {var: os.environ.get(var, "") for var in THREAD_VARIABLES}
