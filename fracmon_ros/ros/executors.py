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
import time

from rclpy.exceptions import InvalidHandle
from rclpy.executors import (
    ConditionReachedException,
    Executor,
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
)
from rclpy.utilities import timeout_sec_to_nsec

from .wait_set import KeptWaitSet, key_of, supported

__all__ = ["DEFAULT", "DRAIN", "ENTITY_PACE", "EXECUTOR_ENV", "EXECUTORS", "MAX_AUTO_PACE",
           "PacedExecutor", "auto_pace", "entity_count", "events_refusal", "executor_kind",
           "make_executor"]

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


ENTITY_PACE = 1.3e-4
"""Seconds of pace per entity for :func:`auto_pace`: ten times the CPU a wait cost per entity
with rclpy's rebuild (13 µs, ``benchmarks/bench_host_wait.py``: 13.5 ms per wait of a host of
25 formations, 775 entities), so that waits take at most ~10 % of a core; the kept wait set
(:class:`PacedExecutor`) costs less, and the pace was left as it was."""

DRAIN = 64
"""Messages a :class:`PacedExecutor` takes from one ready subscription in one round (the
recorder's callbacks take as many: ``DRAIN_BATCH``): a bound, so that one flooded topic does not
hold the others."""

MAX_AUTO_PACE = 0.2
"""The longest pace :func:`auto_pace` chooses (s): what a callback may wait beyond its due time."""


def entity_count(nodes) -> int:  # noqa: ANN001 - rclpy nodes
    """What the wait set of an executor spinning ``nodes`` holds: their subscriptions, timers,
    services, clients, guard conditions and waitables."""
    return sum(len(list(group)) for node in nodes for group in (
        node.subscriptions, node.timers, node.services, node.clients, node.guards,
        node.waitables))


def auto_pace(entities: int) -> float:
    """The :class:`PacedExecutor` interval for a wait set of ``entities``:
    ``min(ENTITY_PACE · entities, MAX_AUTO_PACE)`` — a wait costs CPU in proportion to the
    entities, so a larger host waits less often (25 formations: 0.1 s, 50: 0.2 s; one node
    process's few dozen: a few ms)."""
    return min(ENTITY_PACE * max(entities, 0), MAX_AUTO_PACE)


def events_refusal(nodes, instead: str) -> str | None:  # noqa: ANN001 - rclpy nodes
    """Why the EventsExecutor cannot spin ``nodes`` (see the module text): the line naming the
    first node with a subscription whose callback takes ``(msg, info)``, ending with ``instead``
    (what to do); None when there is none."""
    from rclpy.subscription import Subscription

    needing = [node.get_fully_qualified_name() for node in nodes
               if any(sub._callback_type is Subscription.CallbackType.WithMessageInfo
                      for sub in node.subscriptions)]
    if not needing:
        return None
    more = f" (and {len(needing) - 1} more)" if len(needing) > 1 else ""
    return (f"executor events: rclpy's EventsExecutor cannot deliver a message's MessageInfo, "
            f"which {needing[0]}{more} needs; {instead}")


def make_executor(kind: str | None = None, context=None, pace: float = 0.0) -> Executor:
    """A new executor of ``kind`` (see :func:`executor_kind`) on ``context`` (default: the
    global one); ``single`` with ``pace`` > 0 is a :class:`PacedExecutor` of that interval."""
    if executor_kind(kind) == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if pace > 0:
        return PacedExecutor(pace, context=context)
    return SingleThreadedExecutor(context=context)


class PacedExecutor(SingleThreadedExecutor):
    """A ``SingleThreadedExecutor`` that starts a new wait at most every ``interval`` seconds.

    Each wait costs a rebuild of the wait set in Python, in proportion to the node's entities
    (rclpy 9: every subscription, and every event handler, with a list search per handler):
    about 1 ms for a recorder of 500 topics, and one wait per arrival when 500 messages a second
    arrive at different moments — most of its CPU.  Waiting first for ``interval`` (minus the
    time the last round took) lets the arrivals of that time be taken in one round; a busy
    executor does not wait at all.  Messages wait in their readers' queues meanwhile (the
    middleware's reception time is what a recorder logs), so this adds at most ``interval`` of
    latency to each callback, timers included; :meth:`hurry` (a callback that left work
    queued) makes the next wait start at once.  ``interval`` 0: rclpy's executor.

    A ready subscription is drained, up to :data:`DRAIN` messages a round, not taken once:
    rclpy's executor takes one message per subscription per wait, so a paced topic could carry at
    most one message per ``interval`` and its queue grew (a hosted simulator of 25 blocks a second
    ran at 0.45× real time in a host of 25 formations, paced at 0.089 s).  A subscription that
    still had messages after :data:`DRAIN` hurries the next round.

    The wait set is kept between rounds (:class:`~fracmon_ros.ros.wait_set.KeptWaitSet`) while
    the nodes' entities stay the same, instead of rclpy's rebuild at every wait; rclpy's own
    rounds serve what it does not cover (nodes with guard conditions, coroutine callbacks still
    in progress, an explicit node list).
    """

    def __init__(self, interval: float, *, context=None) -> None:
        super().__init__(context=context)
        self.interval = interval
        """Seconds between the starts of two waits (may be changed while spinning)."""
        self._round = 0.0
        self._hurry = False
        self._kept: KeptWaitSet | None = None
        self._takes = {"timer": self._take_timer, "subscription": self._take_subscription,
                       "client": self._take_client, "service": self._take_service,
                       "waitable": self._take_waitable}

    def hurry(self) -> None:
        """Start the next wait without pausing."""
        self._hurry = True

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        done = super().shutdown(timeout_sec)
        self._kept = None  # its rcl wait set goes with the executor, not after the context
        return done

    def _wait_for_ready_callbacks(self, timeout_sec=None, nodes=None,  # noqa: ANN001, ANN202
                                  condition=lambda: False):  # noqa: ANN001
        delay = self._round + self.interval - time.monotonic()
        hurry, self._hurry = self._hurry, False
        if delay > 0 and not hurry:
            time.sleep(delay)
        self._round = time.monotonic()
        with self._tasks_lock:  # rclpy keeps each handler's task until its next wait
            self._tasks = [t for t in self._tasks if not t[0].done()]
            pending = bool(self._tasks)
        if nodes is not None or pending:
            yield from super()._wait_for_ready_callbacks(timeout_sec, nodes, condition)
        else:
            yield from self._kept_rounds(timeout_sec, condition)

    def _kept_wait_set(self) -> KeptWaitSet | None:
        """The kept wait set of the executor's nodes now (built again if they changed); None
        when rclpy's rounds must serve them (:func:`~fracmon_ros.ros.wait_set.supported`)."""
        key = key_of(self.get_nodes())
        if self._kept is None or self._kept.key != key:
            self._kept = None
            if supported(key):
                self._kept = KeptWaitSet(key, [self._guard, self._sigint_gc], self._context)
        return self._kept

    def _kept_rounds(self, timeout_sec, condition):  # noqa: ANN001, ANN202
        """rclpy's ``_wait_for_ready_callbacks`` on the kept wait set: wait until something is
        ready to run (or ``timeout_sec``: TimeoutException), then yield a handler for each ready
        waitable, timer, subscription, client and service in rclpy's order."""
        timeout_nsec = timeout_sec_to_nsec(timeout_sec)
        deadline = time.monotonic_ns() + timeout_nsec if timeout_nsec > 0 else None
        yielded = False
        while not yielded and not self._is_shutdown and not condition():
            kept = self._kept_wait_set()
            left = timeout_nsec if deadline is None else max(0, deadline - time.monotonic_ns())
            ready = None
            if kept is not None:
                try:
                    ready = kept.wait(left)
                except InvalidHandle:  # an entity destroyed but still listed: rclpy skips it
                    self._kept = None
            if ready is None:
                yield from super()._wait_for_ready_callbacks(
                    timeout_sec if deadline is None else left / 1e9, None, condition)
                return
            if self._is_shutdown:
                raise ShutdownException()
            if not self._context.ok():
                raise ExternalShutdownException()
            for kind, entity, node in ready:
                # a timer may be ready in the wait set but cancelled since (as rclpy checks)
                if kind == "timer" and not entity.handle.is_timer_ready():
                    continue
                group = entity.callback_group
                if group is not None and group.can_execute(entity):
                    yielded = True
                    yield self._make_handler(entity, node, self._takes[kind]), entity, node
            if timeout_nsec == 0 or (deadline is not None and time.monotonic_ns() >= deadline):
                raise TimeoutException()
        if self._is_shutdown:
            raise ShutdownException()
        if condition():
            raise ConditionReachedException()

    def _take_subscription(self, sub):  # noqa: ANN001, ANN202 - rclpy's internal signature
        first = super()._take_subscription(sub)
        if first is None:
            return None
        take_one = super()._take_subscription

        async def _execute() -> None:
            await first()
            for _ in range(DRAIN - 1):
                more = take_one(sub)
                if more is None:
                    return
                await more()
            self.hurry()  # more may be queued: the next round at once

        return _execute
