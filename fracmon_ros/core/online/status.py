"""The identifier's health on ``/diagnostics``: level, message and key-values, from plain numbers.

:func:`identifier_status` is a pure function of what the monitor showed after the last batch
(:class:`MonitorSnapshot`), what the node knows at report time (:class:`NodeState`: wall-clock
arrival times, its queue, the other publishers) and the wall time ``now``.  Rules, first match:

STALE   nothing arrives: no response block received yet, or none for ``stale_after`` s; or,
        with the queue empty, no *valid* block yet or none for ``stale_after`` s.  A backlog of
        queued blocks (fits slower than sample time) is not a live excitation, so blocks
        waiting in the queue keep the status from STALE only while blocks keep arriving.
        Message ``no excitation plan yet`` before the plan, else what is missing.
alert   a damage is detected and not cleared: the alert's level (WARN or ERROR) and text.
WARN    since the previous report blocks were rejected, plans refused, internal errors
        happened or blocks were dropped (overload), or another node publishes estimates on the
        same topic (two identifiers in one namespace?): the OK text, then the problems.
OK      ``learning baseline (k/n estimates)``; then the last dominant order and the baseline's
        (``monitoring`` before the first estimate against it).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fracmon_ros.core.diagnosis.alerts import KIND_NAMES, LEVEL_OK, LEVEL_WARN, Alert
from fracmon_ros.core.online.block_guard import REJECT_REASONS

if TYPE_CHECKING:  # annotations only: the fleet view reads statuses without the science
    from fracmon_ros.core.diagnosis.baseline import Baseline
    from fracmon_ros.core.diagnosis.detection import Assessment
    from fracmon_ros.core.diagnosis.localization import Localization
    from fracmon_ros.core.online.monitor import OrderMonitor
    from fracmon_ros.core.online.results import EstimateResult

__all__ = ["LEVEL_STALE", "MonitorSnapshot", "NodeState", "StatusReport", "identifier_status"]

LEVEL_STALE = 3
"""``DiagnosticStatus.STALE`` (OK, WARN, ERROR are the alert levels 0, 1, 2)."""

_PROBLEMS = (("rejected", "bad blocks skipped"), ("rejected_plans", "plans refused"),
             ("internal_errors", "internal errors"), ("dropped", "blocks dropped (overloaded)"))
"""Counters whose increase since the previous report is a problem, and what it is called."""


@dataclass(frozen=True)
class MonitorSnapshot:
    """What ``/diagnostics`` shows of the monitor, copied after each batch.

    The reporting thread never touches the monitor.

    Attributes
    ----------
    counters
        The monitor's counters.
    last, assessment, baseline, alert, active, localization
        Its last estimate, assessment, baseline, alert, detection state and localisation.
    lines
        The lines the windows are measured on (None: no plan yet, or not fixed yet).
    unplanned
        No plan is expected (the monitor estimates by H1 whatever arrives).
    learned, to_learn
        Baseline estimates learned and needed.
    latency
        Wall seconds from the arrival of the block completing the last window to its estimate.
    latency_p50, latency_p99, latency_max
        Median, 99th percentile and largest latency (s).
    lag_sample
        Sample time of the newest block taken in minus that of the last estimate (s).
    """

    counters: Counter[str]
    last: EstimateResult | None = None
    assessment: Assessment | None = None
    baseline: Baseline | None = None
    alert: Alert | None = None
    active: bool = False
    lines: np.ndarray | None = None
    """The lines the windows are measured on (None: no plan yet, or not fixed yet)."""
    unplanned: bool = False
    """No plan is expected (the monitor estimates by H1 whatever arrives)."""
    localization: Localization | None = None
    learned: int = 0
    to_learn: int = 0
    latency: float = float("nan")
    """Wall seconds from the arrival of the block completing the last window to its estimate."""
    latency_p50: float = float("nan")
    latency_p99: float = float("nan")
    latency_max: float = float("nan")
    lag_sample: float = float("nan")
    """Sample time of the newest block taken in minus that of the last estimate (s)."""

    @classmethod
    def of(cls, monitor: OrderMonitor, latencies: Sequence[float], max_latency: float,
           newest_sample_time: float) -> MonitorSnapshot:
        """The snapshot of ``monitor``.

        Parameters
        ----------
        monitor
            The monitor.
        latencies
            The recent latencies (s), oldest first.
        max_latency
            The largest so far (s).
        newest_sample_time
            Sample time of the newest block taken in (s).

        Returns
        -------
        MonitorSnapshot
        """
        det = monitor.detector
        lat = np.array(latencies) if latencies else np.full(1, np.nan)
        last = monitor.last_estimate
        return cls(
            Counter(monitor.counters), last, None if det is None else det.last,
            monitor.baseline, monitor.last_alert, monitor.active, _lines(monitor),
            monitor.unplanned,
            monitor.last_localization, monitor.learner.count - monitor.learner.remaining,
            monitor.learner.count, float(lat[-1]), float(np.median(lat)),
            float(np.percentile(lat, 99)), max_latency if latencies else float("nan"),
            newest_sample_time - last.sample_time if last is not None else float("nan"))


@dataclass(frozen=True)
class NodeState:
    """What the node knows at report time (wall times on one monotonic clock, s).

    Attributes
    ----------
    last_arrival
        When the last response block arrived (None: none yet).
    last_valid
        When the last block that was not rejected was taken in (None: none yet).
    queued
        Blocks queued or being processed.
    stale_after
        Seconds without input after which the status is STALE.
    dropped
        Blocks dropped so far because the queue was full.
    fit_seconds
        Wall seconds of every estimate's work so far (reported as ``fit_wall_s``).
    other_publishers
        Other publishers on the estimate topic.
    estimate_topic
        The estimate topic.
    last_error
        The last processing error, if any.
    reported
        The counters (and ``dropped``) at the previous report.
    fit_cpu_seconds
        CPU seconds of the same work as ``fit_seconds`` (reported as ``fit_cpu_s``).
    """

    last_arrival: float | None
    """When the last response block arrived (None: none yet)."""
    last_valid: float | None
    """When the last block that was not rejected was taken in (None: none yet)."""
    queued: int
    """Blocks queued or being processed."""
    stale_after: float
    dropped: int
    """Blocks dropped so far because the queue was full."""
    fit_seconds: float
    other_publishers: int
    """Other publishers on the estimate topic."""
    estimate_topic: str
    last_error: str = ""
    reported: Counter[str] = field(default_factory=Counter)
    """The counters (and ``dropped``) at the previous report."""
    fit_cpu_seconds: float = float("nan")
    """CPU seconds of the same work (reported as ``fit_cpu_s``; NaN: not measured)."""


@dataclass(frozen=True)
class StatusReport:
    """The identifier's status.

    Attributes
    ----------
    level, message, values
        The ``DiagnosticStatus`` level, message and key-values.
    reported
        The counters (and ``dropped``) of this report: the next one's
        :attr:`NodeState.reported`.
    """
    level: int
    message: str
    values: dict[str, object]
    reported: Counter[str]
    """The counters (and ``dropped``) of this report: the next one's :attr:`NodeState.reported`."""


def _estimate_values(snap: MonitorSnapshot) -> dict[str, object]:
    values: dict[str, object] = {}
    last, loc, lines = snap.last, snap.localization, snap.lines
    if last is not None:
        values.update(order=last.fit.dominant_order, mean_order=last.fit.mean_order,
                      J=last.fit.J, band_low=float(last.fit.frequencies.min()),
                      band_high=float(last.fit.frequencies.max()),
                      dominant_orders=",".join(f"{q:.4g}" for q in last.fit.dominant_orders),
                      last_estimate_sample_time=last.sample_time)
        ci = last.confidence
        if ci is not None:
            values.update(order_ci=f"{ci.dominant_ci[0]:.4g}…{ci.dominant_ci[1]:.4g}",
                          mean_order_ci=f"{ci.mean_ci[0]:.5g}…{ci.mean_ci[1]:.5g}",
                          continuous_order=ci.continuous_order,
                          continuous_order_ci=f"{ci.continuous_ci[0]:.5g}…"
                                              f"{ci.continuous_ci[1]:.5g}")
        if last.shift is not None:
            ratios = [v["ratio"] for v in last.shift.statistics.values() if "ratio" in v]
            values.update(shift_test="shifted" if last.shift.shifted else "within",
                          shift_ratio=max(ratios) if ratios else float("nan"))
        if last.band is not None:
            values.update(auto_band_low=last.band.low, auto_band_high=last.band.high,
                          auto_band_order=last.band.fit.dominant_order)
    if loc is not None:
        values["suspected_components"] = ", ".join(
            f"{c.component} x{c.factor:.3g} ({c.likelihood:.2f})" for c in loc.top(3))
    elif lines is not None and np.size(lines):
        values.update(band_low=float(np.min(lines)), band_high=float(np.max(lines)))
    base = snap.baseline
    if base is not None:
        values.update(baseline_order=base.dominant_order, baseline_mean_order=base.mean_order)
    if snap.assessment is not None:
        a = snap.assessment
        values.update(shift=a.dominant_shift, mean_shift=a.mean_shift,
                      magnitude_shift_db=a.magnitude_shift_db, severity=a.severity)
    return values


def _stream_values(snap: MonitorSnapshot, node: NodeState) -> dict[str, object]:
    c = snap.counters
    values: dict[str, object] = dict(
        estimates=c["estimates"], blocks=c["blocks"], rejected_blocks=c["rejected"],
        **{f"rejected_{r}": c[f"rejected_{r}"] for r in REJECT_REASONS},
        gaps=c["gaps"], lost_samples=c["lost_samples"],
        producer_restarts=c["producer_restarts"], clock_restarts=c["clock_restarts"],
        sequence_glitches=c["sequence_glitches"], level_changes=c["level_changes"],
        fit_failures=c["fit_failures"], rejected_plans=c["rejected_plans"],
        internal_errors=c["internal_errors"], skipped_windows=c["skipped_windows"],
        dropped_blocks=node.dropped, queued_blocks=node.queued,
        latency_s=snap.latency, latency_p50_s=snap.latency_p50,
        latency_p99_s=snap.latency_p99, latency_max_s=snap.latency_max,
        lag_sample_s=snap.lag_sample, fit_wall_s=node.fit_seconds,
        fit_cpu_s=node.fit_cpu_seconds)
    if node.last_error:
        values["last_error"] = node.last_error
    return values


def _stale(snap: MonitorSnapshot, node: NodeState, now: float) -> str | None:
    """Why the stream is stale (module docstring), or None."""
    arrived, valid, queued, after = node.last_arrival, node.last_valid, node.queued, \
        node.stale_after
    if not (arrived is None or now - arrived > after or (
            queued == 0 and (valid is None or now - valid > after))):
        return None
    if snap.lines is None and not snap.unplanned:
        return "no excitation plan yet"
    if arrived is None:
        return "no response blocks yet"
    if now - arrived > after:
        return f"no response block received for {now - arrived:.1f} s" + (
            f" ({queued} still queued)" if queued else "")
    return ("no valid response block yet" if valid is None else
            f"no valid response block for {now - valid:.1f} s")


def identifier_status(snap: MonitorSnapshot, node: NodeState, now: float) -> StatusReport:
    """Level, message and key-values of the identifier's status at wall time ``now``.

    Parameters
    ----------
    snap
        The monitor's snapshot.
    node
        What the node knows.
    now
        Wall time (s, the clock of ``node``).

    Returns
    -------
    StatusReport
        By the rules of the module docstring, first match.
    """
    values = _estimate_values(snap) | _stream_values(snap, node)
    reported = Counter(snap.counters)
    reported["dropped"] = node.dropped
    stale = _stale(snap, node, now)
    if stale is not None:
        return StatusReport(LEVEL_STALE, stale, values, reported)
    alert, base, last = snap.alert, snap.baseline, snap.last
    if snap.active and alert is not None:
        values["kind"] = KIND_NAMES[alert.kind]
        return StatusReport(alert.level, alert.message, values, reported)
    if base is None:
        text = f"learning baseline ({snap.learned}/{snap.to_learn} estimates)"
    else:
        text = (f"dominant order {last.fit.dominant_order:.3g} (baseline "
                f"{base.dominant_order:.3g})" if last is not None else "monitoring")
    problems = [f"{n} {what}" for n, what in (
        (reported[key] - node.reported[key], what) for key, what in _PROBLEMS) if n > 0]
    values["other_estimate_publishers"] = node.other_publishers
    if node.other_publishers > 0:
        problems.append(f"{node.other_publishers} other publisher(s) on {node.estimate_topic} "
                        "(two identifiers in one namespace?)")
    if problems:
        return StatusReport(LEVEL_WARN, f"{text}; " + "; ".join(problems), values, reported)
    return StatusReport(LEVEL_OK, text, values, reported)


def _lines(monitor: OrderMonitor) -> np.ndarray | None:
    """The plan's lines, or with no plan those the first window fixed (None before)."""
    if monitor.lines is not None:
        return monitor.lines
    return getattr(monitor.source, "line_frequencies", None)
