"""Helpers shared by the benchmark scripts: best-of timing and result files."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"


def best_time(func: Callable[[], Any], repeats: int = 3, min_seconds: float = 0.0,
              clock: Callable[[], float] = time.perf_counter) -> float:
    """Best time (s) of ``repeats`` calls by ``clock`` (wall time; ``time.process_time`` for this
    process's CPU time, steadier on a busy machine); a call is repeated inside a timing until it
    has taken at least ``min_seconds`` so that microsecond-scale calls are measured reliably."""
    best = float("inf")
    for _ in range(repeats):
        count = 0
        start = clock()
        while True:
            func()
            count += 1
            elapsed = clock() - start
            if elapsed >= min_seconds:
                break
        best = min(best, elapsed / count)
    return best


def best_of_runs(fn: Callable[[], Any], repeats: int, single_run_seconds: float
                 ) -> tuple[float, int, Any]:
    """``(best wall time, calls, first output)`` of up to ``repeats`` calls; a first call slower
    than ``single_run_seconds`` is not repeated (for runs of seconds to minutes)."""
    t0 = time.perf_counter()
    out = fn()
    best = time.perf_counter() - t0
    runs = 1
    while runs < repeats and best < single_run_seconds:
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
        runs += 1
    return best, runs, out


def module_at(commit: str, path: str, name: str):
    """The module ``path`` (repository-relative) as of ``commit``, imported from ``git show``
    output as ``name`` — a baseline to run side by side with today's code."""
    import importlib.util
    import subprocess
    import sys
    import tempfile

    repo = Path(__file__).resolve().parents[1]
    source = subprocess.run(["git", "-C", str(repo), "show", f"{commit}:{path}"], check=True,
                            capture_output=True, text=True).stdout
    file = Path(tempfile.mkdtemp()) / f"{name}.py"
    file.write_text(source)
    spec = importlib.util.spec_from_file_location(name, file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it executes
    spec.loader.exec_module(module)
    return module


def code_at(commit: str, into: Path) -> Path:
    """``fracmon_ros/`` of ``commit`` unpacked by ``git archive`` under ``into`` (returned): put
    it first on a child's ``PYTHONPATH``, with the child's working directory outside the
    repository, and the child runs that commit's code (see :func:`check_code`)."""
    import subprocess

    repo = Path(__file__).resolve().parents[1]
    archive = subprocess.run(["git", "-C", str(repo), "archive", commit, "fracmon_ros"],
                             check=True, capture_output=True).stdout
    into.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def check_code(tree: Path, env: dict[str, str], cwd: Path) -> None:
    """Children started with ``env`` in ``cwd`` import ``fracmon_ros`` from ``tree``."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", "import fracmon_ros; print(fracmon_ros.__file__)"],
                         env=env, cwd=cwd, capture_output=True, text=True, check=True).stdout
    if not Path(out.strip()).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"children import fracmon_ros from {out.strip()}, not from {tree}")

def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    return {"python": platform.python_version(), "machine": platform.machine(),
            "cpus": os.cpu_count(), "load_average": os.getloadavg()[0]}


def write_results(name: str, payload: dict[str, Any]) -> Path:
    """Write ``benchmarks/results/NAME.json``."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps({"machine": machine(), **payload}, indent=2))
    return path
