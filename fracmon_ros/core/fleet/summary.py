"""Fleet health: every formation's state in one line, from the nodes' ``/diagnostics`` statuses.

What ``diagnostic_aggregator`` does for a robot, for a fleet of formations.  A status is named
``"<namespace>/<node>: <what>"``; its *formation* is the namespace without the leading ``/``
(``/f1/identifier: fractional order`` → ``f1``).  Statuses of nodes in the global namespace
(the recorder) belong to no formation.

:func:`merge` keeps the latest record per status name: a record replaces the one held unless it
was stamped earlier (an array overtaken on the way) while the held one is still fresh, so
reordered and duplicated arrays change nothing and a node whose clock restarted is still heard.
Records with a name of another shape or a level outside OK … STALE are ignored and counted.

:func:`fleet_summary` then rates each formation at wall time ``now``, first match:

STALE   every status of the formation is older than ``stale_after`` s (it stopped reporting:
        "no status from any node for N s", no worst node);
worst   otherwise the worst of its statuses, a status older than ``stale_after`` s counting as
        STALE ("<node>: no status for N s"); severity ERROR > STALE > WARN > OK — a confirmed
        fault first, then lost information (which may hide one), then warnings.

The formation's message is the worst status's, prefixed with its node (and how many more are
at that level, unless OK); the order and baseline are the identifier's (its ``order`` and
``baseline_order`` key-values), the alert count is given by the caller (the alerts of
``<formation>/damage_alert``).  Formations are listed worst first, then by name (``f2`` before
``f10``); the fleet's level is the worst formation's.

:class:`FormationTimeline` holds one formation's estimates and alerts over sample time, e.g.
read from a bag (``<formation>/order_estimate``, ``<formation>/damage_alert``); :func:`fleet_grid`
puts many of them on one grid of formations × time bins (the order's shift from each
formation's baseline), worst formation first, for a heat map that stays readable at 100
formations.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from fracmon_ros.core.diagnosis.alerts import LEVEL_ERROR as ERROR
from fracmon_ros.core.diagnosis.alerts import LEVEL_OK as OK
from fracmon_ros.core.diagnosis.alerts import LEVEL_WARN as WARN
from fracmon_ros.core.online.status import LEVEL_STALE as STALE

__all__ = ["LEVEL_NAMES", "SEVERITY", "StatusRecord", "FormationHealth", "FleetSummary",
           "parse_name", "merge", "merge_into", "fleet_summary", "TimelineAlert",
           "FormationTimeline", "formation_of_topic", "is_detection", "FleetGrid", "fleet_grid",
           "timeline_baseline"]

LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}
SEVERITY = {OK: 0, WARN: 1, STALE: 2, ERROR: 3}
"""Rank of a level when formations are compared (higher: worse)."""

_NAME = re.compile(r"^(?P<ns>(?:/[A-Za-z0-9_~]+)*)/(?P<node>[A-Za-z0-9_]+): (?P<what>.+)$")


@dataclass(frozen=True)
class StatusRecord:
    """One ``DiagnosticStatus`` as received.

    Attributes
    ----------
    name
        ``"<namespace>/<node>: <what>"``.
    level
        The status level.
    message
        Its message.
    stamp
        The array's header stamp (s, the publishing node's clock).
    received
        Arrival time (s, the receiver's monotonic clock; ``now`` is on the same clock).
    values
        Its key-values.
    hardware_id
        Its hardware id.
    """

    name: str
    level: int
    message: str
    stamp: float
    """The array's header stamp (s, the publishing node's clock)."""
    received: float
    """Arrival time (s, the receiver's monotonic clock; ``now`` is on the same clock)."""
    values: Mapping[str, str] = field(default_factory=dict)
    hardware_id: str = ""


@dataclass(frozen=True)
class FormationHealth:
    """One formation's line of the summary.

    Attributes
    ----------
    formation
        The formation (namespace).
    level, message
        Its health and why.
    worst_node
        The node that set the level.
    order
        The identifier's last dominant order (nan: none yet).
    baseline
        The identifier's baseline dominant order (nan: not learned yet).
    alerts
        Damage alerts received.
    nodes
        Statuses heard from the formation.
    age
        Seconds since its newest status arrived.
    hardware_id
        The formation's hardware id.
    """

    formation: str
    level: int
    message: str
    worst_node: str
    order: float
    """The identifier's last dominant order (nan: none yet)."""
    baseline: float
    """The identifier's baseline dominant order (nan: not learned yet)."""
    alerts: int
    nodes: int
    """Statuses heard from the formation."""
    age: float
    """Seconds since its newest status arrived."""
    hardware_id: str = ""

    @property
    def level_name(self) -> str:
        """Name of :attr:`level`."""
        return LEVEL_NAMES[self.level]


@dataclass(frozen=True)
class FleetSummary:
    """The fleet's health: its level and message, and each formation's.

    Attributes
    ----------
    level, message
        The fleet's (the worst formation's level).
    formations
        One line per formation, worst first.
    """
    level: int
    message: str
    formations: tuple[FormationHealth, ...]
    """Worst first."""

    @property
    def level_name(self) -> str:
        """Name of :attr:`level`."""
        return LEVEL_NAMES[self.level]


def parse_name(name: str) -> tuple[str, str, str] | None:
    """``(formation, node, what)`` of a status name.

    Parameters
    ----------
    name
        ``"<namespace>/<node>: <what>"``, or ``diagnostic_updater``'s ``"<node>: <what>"``.

    Returns
    -------
    tuple of str or None
        Formation ``""`` for the global namespace (also for ``"<node>: <what>"``); None when the
        name has neither form.
    """
    if not isinstance(name, str):
        return None
    # diagnostic_updater names its statuses "<node>: <what>", without the namespace
    m = _NAME.match(name if name.startswith("/") else "/" + name)
    if m is None:
        return None
    return m["ns"].lstrip("/"), m["node"], m["what"]


def _valid(rec: object) -> bool:
    return (isinstance(rec, StatusRecord) and parse_name(rec.name) is not None
            and isinstance(rec.level, int) and rec.level in LEVEL_NAMES
            and all(math.isfinite(t) for t in (rec.stamp, rec.received)))


def merge(latest: Mapping[str, StatusRecord], records: Iterable[object], stale_after: float
          ) -> tuple[dict[str, StatusRecord], int]:
    """``latest`` updated with ``records`` (module docstring) and how many were ignored.

    Parameters
    ----------
    latest
        The newest record per status name.
    records
        Received records (anything that is not a valid :class:`StatusRecord` is ignored).
    stale_after
        Seconds after which a held record is replaced even by an older stamp (a restarted
        node's clock).

    Returns
    -------
    tuple
        ``(updated copy of latest, records ignored)``.
    """
    out = dict(latest)
    return out, merge_into(out, records, stale_after)


def merge_into(latest: dict[str, StatusRecord], records: Iterable[object], stale_after: float
               ) -> int:
    """:func:`merge` in place.

    A monitor's own table: O(records) per array, not O(table) as a copy per array would be.

    Parameters
    ----------
    latest
        The newest record per status name.
    records
        Received records (anything that is not a valid :class:`StatusRecord` is ignored).
    stale_after
        Seconds after which a held record is replaced even by an older stamp (a restarted
        node's clock).

    Returns
    -------
    int
        Records ignored.
    """
    ignored = 0
    for rec in records:
        if not _valid(rec):
            ignored += 1
            continue
        held = latest.get(rec.name)
        if (held is None or rec.stamp >= held.stamp
                or rec.received - held.received > stale_after):
            latest[rec.name] = rec
    return ignored


def _number(values: Mapping[str, str], key: str) -> float:
    try:
        return float(values[key])
    except (KeyError, TypeError, ValueError):
        return math.nan


def _natural(name: str) -> list[object]:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def _formation(name: str, records: list[StatusRecord], alerts: int, now: float,
               stale_after: float) -> FormationHealth:
    rated = []  # (level, node, message) with silence as STALE
    for rec in records:
        node = parse_name(rec.name)[1]
        silent = now - rec.received
        rated.append((STALE, node, f"no status for {silent:.1f} s") if silent > stale_after
                     else (rec.level, node, rec.message))
    age = now - max(r.received for r in records)
    level, node, text = max(rated, key=lambda r: SEVERITY[r[0]])
    more = sum(1 for r in rated if r[0] == level) - 1 if level != OK else 0
    message = f"{node}: {text}" + (f" (+{more} more {LEVEL_NAMES[level]})" if more else "")
    if age > stale_after:
        node, message = "", f"no status from any node for {age:.1f} s"
    with_order = sorted((r for r in records if "order" in r.values), key=lambda r: r.name)
    ident = with_order[0] if with_order else None
    values = ident.values if ident is not None else {}
    hardware = ident.hardware_id if ident is not None else records[0].hardware_id
    return FormationHealth(name, level, message, node, _number(values, "order"),
                           _number(values, "baseline_order"), alerts, len(records), age,
                           hardware)


def fleet_summary(latest: Mapping[str, StatusRecord], now: float, stale_after: float,
                  alerts: Mapping[str, int] | None = None) -> FleetSummary:
    """Each formation's health at ``now``, worst first, and the fleet's (module docstring).

    Parameters
    ----------
    latest
        The newest record per status name.
    now
        The time (s, the clock of ``StatusRecord.received``).
    stale_after
        Seconds without a status after which a formation is STALE.
    alerts
        Damage alerts per formation.

    Returns
    -------
    FleetSummary
    """
    groups: dict[str, list[StatusRecord]] = {}
    for rec in sorted(latest.values(), key=lambda r: r.name):
        parsed = parse_name(rec.name)
        if parsed is not None and parsed[0]:
            groups.setdefault(parsed[0], []).append(rec)
    alerts = alerts or {}
    rows = [_formation(f, recs, int(alerts.get(f, 0)), now, stale_after)
            for f, recs in groups.items()]
    rows.sort(key=lambda h: (-SEVERITY[h.level], _natural(h.formation)))
    if not rows:
        return FleetSummary(STALE, "no formation reports", ())
    counts = Counter(h.level for h in rows)
    text = ", ".join(f"{counts[lv]} {LEVEL_NAMES[lv]}" for lv in sorted(
        counts, key=lambda lv: -SEVERITY[lv]))
    noun = "formation" if len(rows) == 1 else "formations"
    return FleetSummary(rows[0].level, f"{len(rows)} {noun}: {text}", tuple(rows))


def formation_of_topic(topic: str, leaf: str) -> str | None:
    """The formation of ``<namespace>/<leaf>``.

    Parameters
    ----------
    topic
        A topic name, e.g. ``"/f1/order_estimate"``.
    leaf
        Its expected last part, e.g. ``"order_estimate"``.

    Returns
    -------
    str or None
        ``"f1"``; None when ``topic`` is not ``<namespace>/<leaf>`` with a namespace.
    """
    head, sep, tail = topic.rpartition("/")
    return head.lstrip("/") if sep and tail == leaf and head.strip("/") else None


def is_detection(level: int, update_of: int) -> bool:
    """Whether a ``DamageAlert`` is a new damage alert (not an update of one, nor a clearing).

    Parameters
    ----------
    level
        The alert's level.
    update_of
        The alert it updates (0: none).

    Returns
    -------
    bool
    """
    return level > OK and update_of == 0


@dataclass(frozen=True)
class TimelineAlert:
    """One damage alert on a formation's timeline.

    Attributes
    ----------
    time
        Detection sample time (s).
    level
        The alert's level.
    kind
        The kind's name.
    preliminary
        From a window that straddles the change.
    update_of
        The alert it updates (0: none).
    """
    time: float
    """Detection sample time (s)."""
    level: int
    kind: str
    preliminary: bool
    update_of: int

    @property
    def is_detection(self) -> bool:
        """A new damage alert (:func:`is_detection`)."""
        return is_detection(self.level, self.update_of)


@dataclass
class FormationTimeline:
    """One formation's dominant orders and alerts against sample time, in arrival order.

    Attributes
    ----------
    times, orders
        Sample times (s) and dominant orders of the estimates.
    ci_low, ci_high
        Their confidence interval (nan: none).
    alerts
        The alerts.
    baseline
        The baseline dominant order the alerts were raised against (nan: no alert).
    """

    times: list[float] = field(default_factory=list)
    orders: list[float] = field(default_factory=list)
    ci_low: list[float] = field(default_factory=list)
    ci_high: list[float] = field(default_factory=list)
    alerts: list[TimelineAlert] = field(default_factory=list)
    baseline: float = math.nan
    """The baseline dominant order the alerts were raised against (nan: no alert)."""

    def add_estimate(self, time: float, order: float, low: float, high: float) -> None:
        """Append one estimate.

        Parameters
        ----------
        time
            Its sample time (s).
        order
            Its dominant order.
        low, high
            Its confidence interval (nan: none).
        """
        self.times.append(time)
        self.orders.append(order)
        self.ci_low.append(low)
        self.ci_high.append(high)

    def add_alert(self, alert: TimelineAlert, baseline: float) -> None:
        """Append one alert.

        Parameters
        ----------
        alert
            The alert.
        baseline
            The baseline order it was raised against (kept when finite).
        """
        self.alerts.append(alert)
        if math.isfinite(baseline):
            self.baseline = baseline

    @property
    def detections(self) -> int:
        """Number of new damage alerts."""
        return sum(a.is_detection for a in self.alerts)


@dataclass(frozen=True)
class FleetGrid:
    """Formations × time bins of a fleet's timelines, worst formation first (:func:`fleet_grid`).

    Attributes
    ----------
    names
        The formations, worst first.
    edges
        Bin edges (s).
    shift
        ``shift[i, j]``: the dominant order of formation ``names[i]``'s last estimate in bin ``j``
        (``edges[j] ≤ t < edges[j + 1]``) minus its baseline, carried forward over bins without
        an estimate (NaN before the first).
    baselines
        Each formation's baseline (:func:`timeline_baseline`).
    alerts
        ``alerts[i]``: its detections as (time, level, kind).
    """

    names: tuple[str, ...]
    edges: np.ndarray
    shift: np.ndarray
    baselines: np.ndarray
    alerts: tuple[tuple[tuple[float, int, str], ...], ...]


def timeline_baseline(tl: FormationTimeline, first: int = 3) -> float:
    """The baseline order of a timeline.

    Parameters
    ----------
    tl
        The timeline.
    first
        Estimates the median is taken over.

    Returns
    -------
    float
        The one its alerts name, else the median of its first ``first`` dominant orders (the
        identifier's baseline is learned from its first estimates); NaN without estimates.
    """
    if math.isfinite(tl.baseline):
        return tl.baseline
    return float(np.median(tl.orders[:first])) if tl.orders else math.nan


def _worst_key(name: str, tl: FormationTimeline) -> tuple:
    """Worst first: highest alert level, most detections, earliest detection, then by name."""
    found = [a for a in tl.alerts if a.is_detection]
    level = max((a.level for a in found), default=0)
    first = min((a.time for a in found), default=math.inf)
    return (-level, -len(found), first, _natural(name))


def fleet_grid(timelines: Mapping[str, FormationTimeline], bins: int = 120) -> FleetGrid:
    """The heat-map data of ``timelines``.

    Parameters
    ----------
    timelines
        Timeline per formation.
    bins
        Equal bins of sample time from 0 (or the earliest time, if negative) to the latest
        estimate or alert.

    Returns
    -------
    FleetGrid
        Computed in O(estimates + formations × bins).
    """
    names = sorted(timelines, key=lambda n: _worst_key(n, timelines[n]))
    times = [t for tl in timelines.values() for t in (*tl.times, *(a.time for a in tl.alerts))
             if math.isfinite(t)]
    lo = min(0.0, min(times, default=0.0))
    hi = max(times, default=1.0)
    edges = np.linspace(lo, hi if hi > lo else lo + 1.0, int(bins) + 1)
    shift = np.full((len(names), int(bins)), np.nan)
    baselines = np.full(len(names), np.nan)
    alerts = []
    for i, name in enumerate(names):
        tl = timelines[name]
        baselines[i] = timeline_baseline(tl)
        t = np.asarray(tl.times, float)
        if t.size:
            # the last estimate in each bin (estimates arrive in time order), carried forward
            j = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, int(bins) - 1)
            _, back = np.unique(j[::-1], return_index=True)
            last = j.size - 1 - back
            row = np.full(int(bins), np.nan)
            row[j[last]] = np.asarray(tl.orders, float)[last] - baselines[i]
            filled = np.where(np.isfinite(row), np.arange(int(bins)), -1)
            idx = np.maximum.accumulate(filled)
            shift[i] = np.where(idx >= 0, row[np.maximum(idx, 0)], np.nan)
        alerts.append(tuple((a.time, a.level, a.kind) for a in tl.alerts if a.is_detection))
    return FleetGrid(tuple(names), edges, shift, baselines, tuple(alerts))
