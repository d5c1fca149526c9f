"""Run a node module (``python _stop_phases.py MODULE ARGS…``) with the phases of its stop
marked on stderr: ``STOP <wall time> <phase>``.

Phases: ``signal`` (the Python handler ran: the spin loop will end), ``destroy>`` /
``destroy<`` (``Node.destroy_node``: with the last node, the DDS participant), ``shutdown<``
(``rclpy.try_shutdown`` returned), ``finalise`` (the interpreter's exit began: atexit; after it,
garbage collection and module teardown) and ``os._exit``. Only wraps functions the node calls
anyway (same code otherwise), so it runs the old code of ``bench_stop.py --baseline`` too.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import atexit
import os
import runpy
import sys
import time

import rclpy
import rclpy.node

import fracmon_ros.ros.runtime as runtime


def mark(phase: str) -> None:
    os.write(2, f"STOP {time.time():.6f} {phase}\n".encode())


def _wrap(owner, name: str, before: str | None, after: str | None) -> None:
    original = getattr(owner, name)

    def wrapped(*args, **kwargs):
        if before:
            mark(before)
        try:
            return original(*args, **kwargs)
        finally:
            if after:
                mark(after)

    setattr(owner, name, wrapped)


_wrap(runtime.StopSignals, "_handle", "signal", None)  # bound at StopSignals(): wrap first
_wrap(rclpy.node.Node, "destroy_node", "destroy>", "destroy<")
_wrap(rclpy, "try_shutdown", None, "shutdown<")
_wrap(os, "_exit", "os._exit", None)
atexit.register(mark, "finalise")

if __name__ == "__main__":
    module = sys.argv[1]
    sys.argv = [module, *sys.argv[2:]]
    runpy.run_module(f"fracmon_ros.nodes.{module}", run_name="__main__", alter_sys=True)
