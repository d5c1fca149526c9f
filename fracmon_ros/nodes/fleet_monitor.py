"""``fleet_monitor``: one health summary of every formation, in the spirit of
``diagnostic_aggregator``.

Subscribes to ``/diagnostics`` (every node's statuses, named ``<namespace>/<node>: <what>``;
the namespace is the formation) and, for each formation heard, to ``<formation>/damage_alert``
(the damage detections it counts: new alerts, not their updates or clearings).  Every
``publish_period`` s it publishes on ``/diagnostics_agg`` a ``DiagnosticArray`` with the fleet's
status (``/fleet``) and one ``/fleet/<formation>`` status per formation, worst first (ERROR,
STALE, WARN, OK; STALE when a formation's statuses stop arriving for ``stale_after`` s), and the
fleet's status alone on ``/diagnostics_toplevel_state``
(:func:`fracmon_ros.core.fleet.summary.fleet_summary`, :mod:`fracmon_ros.ros.fleet`).  Its own
``/diagnostics`` status counts the formations and the ignored (malformed) statuses (WARN while
new ones keep arriving).
"""

from __future__ import annotations

import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fracmon_msgs.msg import DamageAlert

from fracmon_ros.core.fleet.summary import (
    StatusRecord,
    fleet_summary,
    is_detection,
    merge_into,
    parse_name,
)

from ..ros.diagnostics import OK, WARN, DiagnosticsReporter, Status, status_name
from ..ros.fleet import (
    AGG_TOPIC,
    DIAGNOSTICS_SUB_QOS,
    FLEET_QOS,
    TOPLEVEL_TOPIC,
    fleet_array,
    records_of,
    toplevel_status,
)
from ..ros.node import FracmonNode
from ..ros.params import Param, declare
from ..ros.topics import ALERT_TOPIC, DIAGNOSTICS_TOPIC, RESULT_QOS
from ._common import run_node

__all__ = ["FleetMonitorNode", "main", "PARAMS"]

PARAMS = (
    Param("stale_after", 5.0, "A formation (or one of its nodes) is STALE after this long "
          "(wall s) without a status.", low=0.1, high=3600.0, dynamic=True),
    Param("publish_period", 1.0, "Seconds between two summaries on /diagnostics_agg.",
          low=0.05, high=3600.0),
)


class FleetMonitorNode(FracmonNode):
    def __init__(self, **options: Any) -> None:
        """``options``: rclpy ``Node`` keyword arguments (``namespace``, ``context``,
        ``cli_args``, …), e.g. from a formation host."""
        super().__init__("fleet_monitor", **options)
        self.p = declare(self, PARAMS)
        self._latest: dict[str, StatusRecord] = {}
        self._ignored = 0
        self._reported_ignored = 0
        self._alerts: dict[str, set[tuple[int, float]]] = {}
        self._alert_subs: dict[str, object] = {}
        self._own = status_name(self, "")
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics,
                                 DIAGNOSTICS_SUB_QOS)
        self.agg_pub = self.create_publisher(DiagnosticArray, AGG_TOPIC, FLEET_QOS)
        self.top_pub = self.create_publisher(DiagnosticStatus, TOPLEVEL_TOPIC, FLEET_QOS)
        self.timer = self.create_timer(float(self.p.publish_period), self._publish)
        self.diag = DiagnosticsReporter(self)
        self.diag.add("fleet", self._status)
        self.get_logger().info(f"summarising {DIAGNOSTICS_TOPIC} on {AGG_TOPIC} every "
                               f"{float(self.p.publish_period):g} s")

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        records = [r for r in records_of(msg, time.monotonic())
                   if not r.name.startswith(self._own)]
        self._ignored += merge_into(self._latest, records, float(self.p.stale_after))
        for rec in records:
            parsed = parse_name(rec.name)
            if parsed is not None and parsed[0] and parsed[0] not in self._alert_subs:
                self._watch_alerts(parsed[0])

    def _watch_alerts(self, formation: str) -> None:
        self._alerts[formation] = set()
        self._alert_subs[formation] = self.create_subscription(
            DamageAlert, f"/{formation}/{ALERT_TOPIC}",
            lambda m, f=formation: self._on_alert(f, m), RESULT_QOS)

    def _on_alert(self, formation: str, msg: DamageAlert) -> None:
        if is_detection(msg.level, msg.update_of):
            # a restarted identifier numbers its alerts from 1 again; a redelivered
            # (transient-local) alert is the same pair
            self._alerts[formation].add((int(msg.alert_id), float(msg.detection_sample_time)))

    def _summary(self):
        return fleet_summary(self._latest, time.monotonic(), float(self.p.stale_after),
                             {f: len(ids) for f, ids in self._alerts.items()})

    def _publish(self) -> None:
        summary = self._summary()
        self.agg_pub.publish(fleet_array(summary, self.get_clock().now().nanoseconds * 1e-9))
        self.top_pub.publish(toplevel_status(summary))

    def _status(self) -> Status:
        summary = self._summary()
        values = {"formations": len(summary.formations), "statuses": len(self._latest),
                  "ignored_statuses": self._ignored}
        new, self._reported_ignored = self._ignored - self._reported_ignored, self._ignored
        if new:
            return Status(WARN, f"{summary.message}; {new} malformed statuses ignored since "
                          "the last report", values)
        return Status(OK, summary.message, values)


def main(args=None) -> int:
    return run_node(FleetMonitorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
