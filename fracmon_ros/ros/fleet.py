"""Fleet health as ``diagnostic_msgs``: ``/diagnostics`` statuses in, ``/diagnostics_agg`` out.

The aggregated array follows ``diagnostic_aggregator``: one status for the whole fleet (name
``/fleet``: the worst formation's level, the count per level) first, then one per formation
(name ``/fleet/<formation>``, worst first) with the key-values ``order``, ``baseline``,
``alerts``, ``worst_node``, ``nodes`` and ``age_s``; the fleet's status alone goes on
``/diagnostics_toplevel_state``.  :func:`fleet_rows` reads such an array back (``fracmon fleet``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fracmon_ros.core.fleet.summary import LEVEL_NAMES, FleetSummary, StatusRecord
from fracmon_ros.core.identification.formatting import format_order

from .topics import from_time, to_time

__all__ = ["AGG_TOPIC", "TOPLEVEL_TOPIC", "FLEET_QOS", "DIAGNOSTICS_SUB_QOS", "FLEET_PREFIX",
           "records_of",
           "fleet_array", "toplevel_status", "fleet_rows"]

AGG_TOPIC = "/diagnostics_agg"
TOPLEVEL_TOPIC = "/diagnostics_toplevel_state"
FLEET_PREFIX = "/fleet"
FLEET_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       history=HistoryPolicy.KEEP_LAST)
"""The latest summary, also for a viewer that starts later."""
DIAGNOSTICS_SUB_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.VOLATILE,
                                 history=HistoryPolicy.KEEP_LAST)
"""The aggregator's ``/diagnostics`` subscription: every node of every formation publishes its
array about the same second, so a shallow reader history would drop arrays while the executor
works through a burst (keep-last discards the oldest unread one)."""


def _level(raw: object) -> int:
    """A ``DiagnosticStatus.level`` (bytes in rclpy) as an int (-1: unreadable)."""
    if isinstance(raw, (bytes, bytearray)):
        return raw[0] if len(raw) == 1 else -1
    return raw if isinstance(raw, int) else -1


def records_of(msg: DiagnosticArray, received: float) -> Iterator[StatusRecord]:
    """The statuses of one ``/diagnostics`` array, stamped with its header and ``received``."""
    stamp = from_time(msg.header.stamp)
    for st in msg.status:
        yield StatusRecord(st.name, _level(st.level), st.message, stamp, received,
                           {kv.key: kv.value for kv in st.values}, st.hardware_id)


def _order_text(value: float) -> str:
    return format_order(value) if math.isfinite(value) else ""


def _status(level: int, name: str, message: str, values: dict[str, object],
            hardware_id: str = "") -> DiagnosticStatus:
    return DiagnosticStatus(level=bytes([level]), name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


def toplevel_status(summary: FleetSummary) -> DiagnosticStatus:
    """The fleet's own status (worst formation's level, the count per level)."""
    counts = {name.lower(): 0 for name in LEVEL_NAMES.values()}
    for f in summary.formations:
        counts[f.level_name.lower()] += 1
    return _status(summary.level, FLEET_PREFIX, summary.message,
                   {"formations": len(summary.formations), **counts})


def fleet_array(summary: FleetSummary, stamp: float) -> DiagnosticArray:
    """``/diagnostics_agg``: the fleet's status, then one per formation, worst first."""
    msg = DiagnosticArray()
    msg.header.stamp = to_time(stamp)
    msg.status.append(toplevel_status(summary))
    for f in summary.formations:
        msg.status.append(_status(
            f.level, f"{FLEET_PREFIX}/{f.formation}", f.message,
            {"order": _order_text(f.order), "baseline": _order_text(f.baseline),
             "alerts": f.alerts, "worst_node": f.worst_node, "nodes": f.nodes,
             "age_s": f"{f.age:.1f}"}, f.hardware_id))
    return msg


def fleet_rows(msg: DiagnosticArray) -> tuple[dict[str, str], list[dict[str, str]]]:
    """The fleet's status and the formations' of a ``/diagnostics_agg`` array, as text dicts
    (``level``, ``name``, ``message``, ``hardware_id`` and the key-values), in their order."""
    rows = []
    for st in msg.status:
        level = _level(st.level)
        rows.append({"level": LEVEL_NAMES.get(level, str(level)), "name": st.name,
                     "message": st.message, "hardware_id": st.hardware_id,
                     **{kv.key: kv.value for kv in st.values}})
    fleet = next((r for r in rows if r["name"] == FLEET_PREFIX), {})
    prefix = FLEET_PREFIX + "/"
    formations = [r | {"formation": r["name"][len(prefix):]} for r in rows
                  if r["name"].startswith(prefix)]
    return fleet, formations
