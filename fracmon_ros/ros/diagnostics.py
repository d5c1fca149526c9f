"""``/diagnostics`` reporting the way ``diagnostic_updater`` does it (not on PyPI).

A :class:`DiagnosticsReporter` owns a 1 Hz wall-clock timer that calls the node's status
functions and publishes one ``diagnostic_msgs/DiagnosticArray`` with a ``DiagnosticStatus`` each
(level OK / WARN / ERROR / STALE, name ``"<namespace>/<node>: <what>"``, hardware_id, message,
key-values).  :meth:`publish_now` publishes at once (e.g. when an alert is raised).  The timer
and a node's worker thread may both call it: one call runs at a time, so the status functions
(whose state, e.g. what was already warned about once, changes as they report) never run
concurrently.

In a process that hosts many nodes (a formation host), :func:`share_diagnostics` makes the nodes
created afterwards report through the host's reporter: their statuses keep their names and
hardware ids, and every second the host publishes all of them in one array, as
``diagnostic_aggregator`` or a driver with many devices does.  A node alone publishes one array
of its few statuses a second; 150 nodes doing so cost their host ~0.7 ms of GIL each (the DDS
write to every reader holds it: 11 % of a host of 50 formations at 1× real time), and every
reader (recorder, monitors) 150 messages a second.  :meth:`DiagnosticsReporter.publish_now` of
a hosted node still publishes its own statuses at once.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.node import Node

from .topics import DIAGNOSTICS_QOS, DIAGNOSTICS_TOPIC

__all__ = ["OK", "WARN", "ERROR", "STALE", "Status", "DiagnosticsReporter", "share_diagnostics",
           "status_name"]

OK, WARN, ERROR, STALE = 0, 1, 2, 3
"""``DiagnosticStatus`` levels as ints (the message constants are bytes)."""


@dataclass
class Status:
    level: int
    message: str
    values: dict[str, object] = field(default_factory=dict)


DELIVERY_WAIT = 0.2
"""Seconds a closing node waits for its last statuses to be acknowledged (well inside the
bounded close of :mod:`fracmon_ros.ros.lifetime`)."""


def status_name(node: Node, what: str) -> str:
    """``"/coverage/identifier: fractional order"``: the node's full name and a topic."""
    ns = node.get_namespace().rstrip("/")
    return f"{ns}/{node.get_name()}: {what}"


def _text(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


class DiagnosticsReporter:
    """Publishes the statuses returned by the registered functions, every ``period`` s; in a
    process where :func:`share_diagnostics` named a reporter of the same context, through that
    one (no timer or publisher of its own)."""

    def __init__(self, node: Node, hardware_id: str = "", period: float = 1.0) -> None:
        self.node = node
        self.hardware_id = hardware_id
        self._tasks: list[tuple[str, Callable[[], Status]]] = []
        self._members: list[DiagnosticsReporter] = []
        """Reporters whose statuses this one publishes with its own (:func:`share_diagnostics`)."""
        outlet = _SHARED if _SHARED is not None and _SHARED.node.context is node.context else None
        self._lock = threading.Lock() if outlet is None else outlet._lock
        """One report at a time, from collecting to publishing (the timer and a worker thread
        both call :meth:`publish_now`; a host's members share its lock): the status functions
        never run concurrently, and no report overtakes a newer one."""
        if outlet is None:
            self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                              DIAGNOSTICS_QOS)
            self._timer = node.create_timer(period, self.publish_now)
        else:
            self._pub = outlet._pub
            outlet._members.append(self)

    def add(self, what: str, task: Callable[[], Status], name: str | None = None) -> None:
        """Publish ``task()`` as ``"<this node's name>: <what>"``, or as ``name`` if given
        (a formation host reports its hosted nodes' failures under their names)."""
        self._tasks.append((name or status_name(self.node, what), task))

    def retain(self, nodes: Sequence[Node]) -> None:
        """Publish from now on only the members of these ``nodes`` (a host drops those of a
        node that failed to start, and all of them when it closes its nodes)."""
        keep = {id(n) for n in nodes}
        self._members = [m for m in self._members if id(m.node) in keep]

    @property
    def members(self) -> int:
        """Reporters publishing through this one."""
        return len(self._members)

    def wait_delivered(self, timeout: float = DELIVERY_WAIT) -> bool:
        """Wait at most ``timeout`` seconds until every reader has acknowledged the statuses
        published so far (a no-op once the node's context is shut down); whether they all
        were.  A node about to exit calls it before it is destroyed: its last status (the
        ERROR saying why it stops) would otherwise go with its DDS participant, since deleting
        a reliable writer does not wait for its readers."""
        if not self.node.context.ok():
            return False
        return bool(self._pub.wait_for_all_acked(Duration(seconds=timeout)))

    def publish_now(self) -> None:
        """Publish every status now, its members' too (a no-op once the node's context is shut
        down); waits for a report in progress on another thread."""
        with self._lock:
            if not self.node.context.ok():
                return
            statuses = self._collect()
            for member in self._members:
                statuses += member._collect()
            msg = DiagnosticArray(status=statuses)
            msg.header.stamp = self.node.get_clock().now().to_msg()
            try:
                self._pub.publish(msg)
            except Exception:
                if self.node.context.ok():
                    raise  # shutdown raced the publish otherwise: nothing to report

    def _collect(self) -> list[DiagnosticStatus]:
        out = []
        for name, task in self._tasks:
            try:
                st = task()
            except Exception as exc:  # a broken status function must not kill the node
                st = Status(ERROR, f"status function failed: {exc}")
            out.append(DiagnosticStatus(
                level=bytes([st.level]), name=name, message=st.message,
                hardware_id=self.hardware_id,
                values=[KeyValue(key=k, value=_text(v)) for k, v in st.values.items()]))
        return out


_SHARED: DiagnosticsReporter | None = None


def share_diagnostics(reporter: DiagnosticsReporter | None) -> None:
    """The reporters created from now on in ``reporter``'s context publish through it (module
    docstring); None: each its own again."""
    global _SHARED
    _SHARED = reporter
