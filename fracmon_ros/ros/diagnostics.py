"""``/diagnostics`` reporting the way ``diagnostic_updater`` does it (not on PyPI).

A :class:`DiagnosticsReporter` owns a 1 Hz wall-clock timer that calls the node's status
functions and publishes one ``diagnostic_msgs/DiagnosticArray`` with a ``DiagnosticStatus`` each
(level OK / WARN / ERROR / STALE, name ``"<namespace>/<node>: <what>"``, hardware_id, message,
key-values).  :meth:`publish_now` publishes at once (e.g. when an alert is raised).  The timer
and a node's worker thread may both call it: one call runs at a time, so the status functions
(whose state, e.g. what was already warned about once, changes as they report) never run
concurrently.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.node import Node

from .topics import DIAGNOSTICS_QOS, DIAGNOSTICS_TOPIC

__all__ = ["OK", "WARN", "ERROR", "STALE", "Status", "DiagnosticsReporter", "status_name"]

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
    """Publishes the statuses returned by the registered functions, every ``period`` s."""

    def __init__(self, node: Node, hardware_id: str = "", period: float = 1.0) -> None:
        self.node = node
        self.hardware_id = hardware_id
        self._tasks: list[tuple[str, Callable[[], Status]]] = []
        self._lock = threading.Lock()
        """One report at a time (the timer and a worker thread both call :meth:`publish_now`)."""
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self._timer = node.create_timer(period, self.publish_now)

    def add(self, what: str, task: Callable[[], Status], name: str | None = None) -> None:
        """Publish ``task()`` as ``"<this node's name>: <what>"``, or as ``name`` if given
        (a formation host reports its hosted nodes' failures under their names)."""
        self._tasks.append((name or status_name(self.node, what), task))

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
        """Publish every status now (a no-op once the node's context is shut down); waits for a
        report in progress on another thread."""
        with self._lock:
            self._publish()

    def _publish(self) -> None:
        if not self.node.context.ok():
            return
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        for name, task in self._tasks:
            try:
                st = task()
            except Exception as exc:  # a broken status function must not kill the node
                st = Status(ERROR, f"status function failed: {exc}")
            msg.status.append(DiagnosticStatus(
                level=bytes([st.level]), name=name, message=st.message,
                hardware_id=self.hardware_id,
                values=[KeyValue(key=k, value=_text(v)) for k, v in st.values.items()]))
        try:
            self._pub.publish(msg)
        except Exception:
            if self.node.context.ok():
                raise  # shutdown raced the publish otherwise: nothing to report
