"""The executor every fracmon node process spins: one choice, made in one place.

``FRACMON_EXECUTOR`` (environment) selects it: ``single`` (default) — rclpy's
``SingleThreadedExecutor``, which rebuilds its wait set from Python at every ``spin_once``;
``events`` — ``rclpy.experimental.EventsExecutor``, whose C++ event queue wakes only when a
message, timer or service request is due (an idle node costs about half as much, and a timer
costs one C++ callback, not a Python rebuild of the wait set).

Why ``single`` is the default although ``events`` is cheaper: the Kilted wheels'
EventsExecutor cannot deliver a message's ``MessageInfo`` — a subscription whose callback takes
``(msg, info)`` ends ``spin_once`` with ``SystemError: null argument to internal routine``
(``test/ros/test_executors.py`` checks this, so the default is revisited when rclpy fixes it) —
and the identifier, the recorder and sensor_bridge need it: the publisher's GID is how they
follow one source per topic (:mod:`fracmon_ros.ros.sources`).  Side by side measurements are in
BENCHMARKS.md ("Executors").  A host process that runs many nodes (the formation host) uses the same
:func:`make_executor` and adds its nodes to it.
"""

from __future__ import annotations

import os

from rclpy.executors import Executor, SingleThreadedExecutor

__all__ = ["DEFAULT", "EXECUTOR_ENV", "EXECUTORS", "executor_kind", "make_executor"]

EXECUTOR_ENV = "FRACMON_EXECUTOR"
EXECUTORS = ("events", "single")
DEFAULT = "single"
"""The executor of every node process unless ``$FRACMON_EXECUTOR`` says otherwise (see above)."""


def executor_kind(kind: str | None = None) -> str:
    """``kind``, or ``$FRACMON_EXECUTOR``, or :data:`DEFAULT`; ValueError naming the variable."""
    value = (kind if kind is not None else os.environ.get(EXECUTOR_ENV, DEFAULT)).strip()
    if value not in EXECUTORS:
        raise ValueError(f"{EXECUTOR_ENV}={value!r}: choose one of {', '.join(EXECUTORS)}")
    return value


def make_executor(kind: str | None = None, context=None) -> Executor:
    """A new executor of ``kind`` (see :func:`executor_kind`) on ``context`` (default: the
    global one)."""
    if executor_kind(kind) == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)
