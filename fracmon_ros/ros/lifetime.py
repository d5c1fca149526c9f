"""A node process's life: when it started, a bounded close, and no life beyond the process that
started it.

* :func:`process_started` — the ``time.monotonic()`` of the process's start, as the kernel
  has it: the common clock of the nodes of one process (a formation host's sweeps count their
  ``start_delay`` from it, so their spacing does not depend on how long each node took to be
  created).

* :func:`bounded_close` — once a node has been told to stop, closing it (draining, closing a bag,
  destroying the node, shutting rclpy down) may take at most :data:`CLOSE_TIMEOUT` seconds (the
  recorder :data:`RECORDER_CLOSE_TIMEOUT`). After that the process writes one line to stderr and
  exits with :data:`CLOSE_TIMEOUT_STATUS`. While it closes, SIGINT is ignored (launch sends one, a
  Ctrl-C in the terminal a second one to the process group) and SIGTERM, SIGHUP and SIGALRM take
  their default action, carried out by the kernel: a closing process that is stuck in a C call still
  ends on SIGTERM (status -15), and ``alarm()`` ends it one second after the budget if even the
  watchdog thread cannot run.
* :func:`die_with_parent` — a process started by ``fracmon demo`` (or any
  :class:`~fracmon_ros.commands.demos.processes.NodeProcess`) asks the kernel to send it SIGTERM
  when its parent dies (``prctl(PR_SET_PDEATHSIG)``, Linux), so a demo killed with SIGKILL leaves no
  orphan: each node then stops as on a Ctrl-C (the recorder closes its bag).
* :func:`close_then_exit` — the end of every node process: the bounded close, then
  :func:`exit_now`. Once the node is closed (the bag finished, the node destroyed, which with the
  last node deletes the DDS participant, and rclpy shut down) nothing the process still owns needs
  the interpreter's finalisation, and that costs most of a stop on a loaded machine: garbage
  collection and module teardown of rclpy, numpy and scipy took 2-3 s at load 15-20 on 2 cores,
  against 0.1-0.2 s for everything before it (BENCHMARKS.md, "Stopping").
"""

from __future__ import annotations

import ctypes
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import NoReturn

__all__ = ["CLOSE_TIMEOUT", "CLOSE_TIMEOUT_ENV", "CLOSE_TIMEOUT_STATUS", "PARENT_ENV",
           "RECORDER_CLOSE_TIMEOUT",
           "bounded_close", "close_then_exit", "close_timeout", "die_with_parent", "exit_now",
           "process_started"]

CLOSE_TIMEOUT = 3.0
"""Seconds a node may take to close after it noticed a stop signal (it notices within 0.1 s on
an idle machine). Closing takes well under a second when nothing hangs (a running fit or block is
cancelled, not awaited); the budget is the bound for when something does, chosen so that with
the SIGALRM backstop (one second later) a node still ends inside the 5 s ``ros2 launch`` waits
before it escalates to SIGTERM. The environment variable ``FRACMON_CLOSE_TIMEOUT`` (seconds)
overrides it."""

RECORDER_CLOSE_TIMEOUT = 4.0
"""The recorder's budget: it drains its subscriptions and writes the bag's last chunk and summary
first (a bag left unclosed needs ``fracmon bag recover``), still inside launch's 5 s."""

CLOSE_TIMEOUT_ENV = "FRACMON_CLOSE_TIMEOUT"

CLOSE_TIMEOUT_STATUS = 3
"""Exit status of a process whose close did not finish within :data:`CLOSE_TIMEOUT`."""

PARENT_ENV = "FRACMON_PARENT_PID"
"""Environment variable naming the process id of the parent a child must not outlive."""

_PR_SET_PDEATHSIG = 1


def exit_now(status: int) -> NoReturn:
    """Flush stdout and stderr (Python's and the C library's, where rcutils may log) and end the
    process at once (``os._exit``): no interpreter finalisation, which would wait for, or race
    with, abandoned daemon threads, and takes seconds on a loaded machine."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
    os._exit(status)


def close_then_exit(label: str, close: Callable[[], int],
                    timeout: float | None = None) -> NoReturn:
    """Run ``close`` (the node's closing; it returns the exit status) under
    :func:`bounded_close` and end the process with its status by :func:`exit_now`.

    An exception out of ``close`` propagates (Python prints it and exits 1, finalising as usual):
    a bug in closing stays visible.
    """
    with bounded_close(label, timeout):
        status = close()
    exit_now(status)


def close_timeout(default: float = CLOSE_TIMEOUT) -> float:
    """``default``, or the positive number of seconds ``FRACMON_CLOSE_TIMEOUT`` gives."""
    try:
        value = float(os.environ.get(CLOSE_TIMEOUT_ENV, ""))
    except ValueError:
        return default
    return value if math.isfinite(value) and value > 0 else default


@contextmanager
def bounded_close(label: str, timeout: float | None = None) -> Iterator[None]:
    """Run the ``with`` body (the closing) under the budget ``timeout`` (None:
    :func:`close_timeout`); see the module text.

    ``label`` names the process in the one line written when the budget runs out
    (``recorder: error: closing took longer than 3 s; exiting with status 3``).
    """
    for sig, action in ((signal.SIGINT, signal.SIG_IGN), (signal.SIGTERM, signal.SIG_DFL),
                        (signal.SIGHUP, signal.SIG_DFL), (signal.SIGALRM, signal.SIG_DFL)):
        signal.signal(sig, action)
    if timeout is None:
        timeout = close_timeout()
    done = threading.Event()

    def watchdog() -> None:
        if not done.wait(timeout):
            os.write(2, (f"{label}: error: closing took longer than {timeout:g} s; exiting "
                         f"with status {CLOSE_TIMEOUT_STATUS}\n").encode())
            os._exit(CLOSE_TIMEOUT_STATUS)

    thread = threading.Thread(target=watchdog, name="close-watchdog", daemon=True)
    thread.start()
    signal.alarm(math.ceil(timeout) + 1)
    try:
        yield
    finally:
        done.set()
        signal.alarm(0)


def die_with_parent() -> None:
    """If :data:`PARENT_ENV` names a process id, have the kernel send this process SIGTERM
    when its parent dies; if the parent is already gone (it died before this call), SIGTERM
    now. A no-op without the variable, or where ``prctl`` is not available."""
    wanted = os.environ.get(PARENT_ENV, "")
    if not wanted.isdigit():
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
            return
    except (OSError, AttributeError):
        return
    if os.getppid() != int(wanted):
        os.kill(os.getpid(), signal.SIGTERM)


_IMPORTED = time.monotonic()


def process_started() -> float:
    """The ``time.monotonic()`` at which this process started: now less its age, the start
    time in ``/proc/self/stat`` (clock ticks since boot, field 22, proc(5)) against
    ``CLOCK_BOOTTIME`` (the same clock; a suspend since the start would count in the age).
    Where ``/proc`` is not there: when this module was first imported."""
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            fields = f.read().rpartition(")")[2].split()  # the command name may hold spaces
        started = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22 of the whole line
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - started
    except (OSError, ValueError, IndexError, AttributeError):
        return _IMPORTED
    return time.monotonic() - max(0.0, age)
