"""``identifier``: online fractional-order identification and damage alerts.

Subscribes ``excitation/plan`` (transient-local: a restarted identifier gets it again) and
``response``; all the work is :class:`~fracmon_ros.core.online.monitor.OrderMonitor` (FRF per
sliding
window of ``window_periods`` excitation periods, ``hops`` estimates per period, transient
discarded; fit of the fractional model; baseline from the first ``baseline_estimates``
estimates or from ``baseline_file``; debounced detection and classification; bootstrap
confidence intervals, the order spectrum, the automatic band, the uncertainty-based shift test
and, with the network model of the ``/**`` parameters, the localisation of the damage).
Publishes ``order_estimate`` (every estimate), ``damage_alert`` (on a detection, on the update
of its localisation from the first window after the change, and on clearing) and the
``/diagnostics`` status ``<ns>/identifier: fractional order`` once a second (STALE after
``stale_timeout`` s of wall time without a block arriving, or without a valid one once the
queue is empty).

Liveness under load: blocks are taken in by a worker thread (the executor only queues them, so
``/diagnostics``, the parameter services and shutdown always answer: no callback of the executor
waits for the worker).  The worker ingests every queued block (cheap: the streaming FRF), then
fits the completed windows, but a window that waited more than ``max_lag`` s (1 s) while a
newer one is ready is *skipped*
(``skipped_windows`` on ``/diagnostics``; each ``OrderEstimate`` carries how many it follows and
its latency), so the lag from a block to its estimate stays about one fit whatever the load.
At most ``max_queued_blocks`` blocks wait; beyond that the oldest are dropped (``dropped_blocks``,
WARN; the stream resynchronises as after a gap).  Another publisher of ``order_estimate`` in the
namespace (a second identifier) is reported as WARN.
"""

from __future__ import annotations

import math
import os
import time
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any

from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate, SampleBlock
from rclpy.node import Node

from fracmon_ros.core.diagnosis.alerts import KIND_NAMES
from fracmon_ros.core.diagnosis.detection import Baseline, model_signatures
from fracmon_ros.core.errors import ConfigurationError, FracmonError
from fracmon_ros.core.identification.fit import order_grid
from fracmon_ros.core.measurement.excitation import Multisine
from fracmon_ros.core.online.monitor import MonitorConfig, OrderMonitor
from fracmon_ros.core.online.status import MonitorSnapshot, NodeState, identifier_status

from ..ros.blocks import (
    ALERT_TOPIC,
    BLOCK_SUB_QOS,
    ESTIMATE_TOPIC,
    PLAN_QOS,
    PLAN_TOPIC,
    RESPONSE_TOPIC,
    RESULT_QOS,
    alert_msg,
    block_from_msg,
    estimate_msg,
    plan_from_msg,
)
from ..ros.diagnostics import ERROR, DiagnosticsReporter, Status
from ..ros.params import Param, declare
from ._common import NETWORK_PARAMS, Worker, network_model, run_node

__all__ = ["IdentifierNode", "main", "PARAMS", "monitor_config"]


_DEFAULTS = MonitorConfig()


@dataclass(frozen=True)
class _ConfigParam(Param):
    """A parameter that is the :class:`MonitorConfig` field of the same name."""


def _config_param(name: str, description: str, **options) -> _ConfigParam:
    """The parameter of :class:`MonitorConfig` field ``name``, with the field's default (unless
    ``default`` is given)."""
    default = options.pop("default", getattr(_DEFAULTS, name))
    return _ConfigParam(name, default, description, **options)


def _check_bootstrap(value) -> str | None:
    if 0 < value < 10:
        return f"bootstrap_samples = {value}: use 0 (off) or at least 10"
    return None


def _check_grid(value) -> str | None:
    try:
        order_grid(value, _DEFAULTS.max_order)
    except ConfigurationError as exc:
        return str(exc)
    return None


PARAMS = (
    _config_param("discard_periods", "Excitation periods discarded at the start (transient).",
                  low=0.0, high=1000.0),
    _config_param("window_periods", "Excitation periods averaged per estimate.", low=1,
                  high=1000),
    _config_param("hops", "Estimates per excitation period (sliding window).", low=1, high=64),
    Param("hold", _DEFAULTS.hold or "none", "Hold correction of the measured FRF: foh, zoh or "
          "none.", choices=("foh", "zoh", "none")),
    _config_param("resolution", "Order grid resolution, e.g. 1/6 or 0.01.", check=_check_grid),
    _config_param("max_order", "Highest order of the grid."),
    _config_param("tie_ratio", "Orders whose share is within this ratio of the largest are "
                  "dominant too.", low=0.0, high=1.0),
    _config_param("baseline_estimates", "Estimates averaged into the healthy baseline.", low=1,
                  high=10000),
    Param("baseline_file", "", "JSON baseline: loaded if it exists, else the learned one is "
          "saved there; empty = learn, keep in memory."),
    _config_param("dominant_threshold", "Detection: shift of the dominant order.", low=1e-6,
                  high=10.0, dynamic=True),
    _config_param("mean_threshold", "Detection: shift of the share-weighted mean order "
                  "(floor).", low=1e-6, high=10.0, dynamic=True),
    _config_param("n_sigma", "Detection: mean-order shift in baseline standard deviations.",
                  low=0.0, high=1000.0, dynamic=True),
    _config_param("debounce", "Consecutive estimates beyond (or back within) the thresholds.",
                  low=1, high=1000, dynamic=True),
    _config_param("clear_ratio", "Hysteresis: clear below this fraction of the thresholds.",
                  low=0.01, high=1.0, dynamic=True),
    _config_param("magnitude_deadband_db", "Magnitude shifts within ±this are 'unknown' kind.",
                  low=0.0, high=100.0, dynamic=True),
    Param("stale_timeout", 5.0, "Wall seconds without a block arriving (or, once the queue is "
          "empty, without a valid one) before STALE.", low=0.01,
          high=1e6),
    Param("network_name", _DEFAULTS.network, "Network name for messages and /diagnostics; "
          "empty = from the plan's frame_id."),
    Param("classification", "model", "Damage kind from the signatures predicted by the network "
          "model (network, layers/vehicles, k, b, masses), or from the coverage tree's sign "
          "table (signs).", choices=("model", "signs")),
    _config_param("bootstrap_samples", "Parametric-bootstrap replicates per estimate for the "
                  "confidence intervals of the orders and the uncertainty-based shift test; 0 = "
                  "off (NaN intervals, threshold detector only).", low=0, high=100000,
                  check=_check_bootstrap),
    _config_param("confidence_level", "Level of the confidence intervals.", low=0.5,
                  high=0.9999),
    _config_param("false_alarm", "Design false-alarm probability per estimate of the shift "
                  "test.", low=1e-12, high=0.5),
    _config_param("noise_floor", "Lower bound of the per-line relative noise used for the "
                  "intervals and the localisation.", low=1e-12, high=1.0),
    _config_param("auto_band", "Choose the band where the dominant order is clearest once per "
                  "plan (reported with each estimate; the fit stays on all lines)."),
    # one window fit per estimate: the search is spread, the node's latency stays one estimate
    _config_param("band_fits_per_estimate", "Window fits of the automatic-band search made "
                  "with each estimate (0: the whole search, ~40 fits, at the first estimate).",
                  default=1, low=0, high=1000),
    Param("localize", True, "Alerts name the suspected components, fitted with the network "
          "model (network, layers/vehicles, k, b, masses)."),
    Param("max_lag", 1.0, "Wall seconds a completed window may wait for its fit; older ones "
          "are skipped (counted) when a newer window is ready, so estimates stay current.",
          low=0.0, high=3600.0, dynamic=True),
    Param("max_queued_blocks", 2000, "Blocks waiting for the worker before the oldest are "
          "dropped (counted, reported).", low=1, high=1000000),
    _config_param("max_block_samples", "Longest block accepted (samples); longer ones are "
                  "rejected as too_long.", low=1, high=1 << 26),
    Param("excitation", "planned", "planned: measure on the plan published on excitation/plan "
          "(multisine, stepped sine or chirp); unplanned: H1 with Welch averaging of whatever "
          "force arrives (broadband or operational), plans ignored.",
          choices=("planned", "unplanned")),
    _config_param("chirp_bands_per_decade", "Chirp plans: log-spaced bands per decade the "
                  "response is reported on.", low=1, high=100),
    _config_param("unplanned_segment_samples", "Unplanned: samples per Welch segment (sets the "
                  "resolution 2π/(L·Δt)).", low=16, high=1 << 24),
    _config_param("unplanned_segments", "Unplanned: segments per window (50 % overlapped).",
                  low=2, high=10000),
    _config_param("unplanned_min_coherence", "Unplanned: lines fitted need at least this "
                  "coherence in the first window.", low=0.0, high=1.0),
    _config_param("unplanned_max_drop_db", "Unplanned: lines fitted are excited at most this "
                  "far below the median excited line.", low=0.0, high=200.0),
    _config_param("unplanned_lines_per_decade", "Unplanned: lines kept per decade (log "
                  "thinning).", low=1, high=10000),
    Param("unplanned_band_low", 0.0, "Unplanned: lowest line fitted (rad/s); 0 = no limit.",
          low=0.0, high=1e9),
    Param("unplanned_band_high", 0.0, "Unplanned: highest line fitted (rad/s); 0 = no limit.",
          low=0.0, high=1e9),
    *NETWORK_PARAMS,
)

DETECTOR_PARAMS = ("dominant_threshold", "mean_threshold", "n_sigma", "debounce", "clear_ratio",
                   "magnitude_deadband_db")


def monitor_config(p) -> MonitorConfig:
    """The :class:`MonitorConfig` of the identifier's parameters (with the nominal network of
    the network parameters when ``localize`` is set)."""
    spec = network_model(p).spec if bool(getattr(p, "localize", False)) else None
    # each value as its field's type (a params file may give 4 for 4.0)
    same = {s.name: type(getattr(_DEFAULTS, s.name))(getattr(p, s.name))
            for s in PARAMS if isinstance(s, _ConfigParam)}
    low, high = float(p.unplanned_band_low), float(p.unplanned_band_high)
    band = (low, high or math.inf) if low or high else None  # 0: that side open
    return MonitorConfig(**same, hold=None if p.hold == "none" else str(p.hold),
                         network=str(p.network_name), network_spec=spec, unplanned_band=band)


class IdentifierNode(Node):
    def __init__(self, **options: Any) -> None:
        """``options``: rclpy ``Node`` keyword arguments (``namespace``, ``context``,
        ``cli_args``, …), e.g. from a formation host."""
        super().__init__("identifier", **options)
        self.p = declare(self, PARAMS)
        self.network = str(self.p.network_name)
        baseline = None
        self.baseline_path = str(self.p.baseline_file)
        if self.baseline_path and os.path.exists(self.baseline_path):
            baseline = Baseline.load(self.baseline_path)
            self.get_logger().info(
                f"baseline loaded from {self.baseline_path}: dominant order "
                f"{baseline.dominant_order:.3g}, mean order {baseline.mean_order:.3f}")
        self.monitor = OrderMonitor(monitor_config(self.p), baseline)
        self.unplanned = self.monitor.unplanned = self.p.excitation == "unplanned"
        self.signatures_pending = self.unplanned
        self.unplanned_refused = False
        self.snapshot = MonitorSnapshot(Counter())
        self.last_valid_wall: float | None = None
        self.last_arrival_wall: float | None = None
        self.reported: Counter[str] = Counter()
        self.fit_seconds = 0.0
        self.dropped_blocks = 0
        self.arrivals: dict[int, float] = {}
        """Window end index → wall time of the block that completed it (for the latency)."""
        self.latencies: deque[float] = deque(maxlen=256)
        self.max_latency = 0.0
        self.newest_sample_time = float("nan")
        self.last_error = ""
        self.closing = False
        self.worker = Worker("identifier", self._on_worker_error,
                             capacity=int(self.p.max_queued_blocks), on_drop=self._on_drop,
                             after_batch=self._estimate)
        self.estimate_pub = self.create_publisher(OrderEstimate, ESTIMATE_TOPIC, RESULT_QOS)
        self.alert_pub = self.create_publisher(DamageAlert, ALERT_TOPIC, RESULT_QOS)
        self.create_subscription(ExcitationPlan, PLAN_TOPIC,
                                 lambda m: self.worker.submit(lambda: self._plan(m)), PLAN_QOS)
        self.create_subscription(SampleBlock, RESPONSE_TOPIC, self._on_block, BLOCK_SUB_QOS)
        self.p.on_change(self._on_params)
        self.diag = DiagnosticsReporter(self, hardware_id=self.network)
        self.diag.add("fractional order", self._status)
        self.get_logger().info("waiting for the excitation plan and response blocks")

    # -- executor thread (never waits for the worker) -------------------------------------------
    def _on_params(self, changed: dict) -> None:
        if any(name in changed for name in DETECTOR_PARAMS):
            self.worker.submit(self._update_detector)

    def _on_block(self, msg: SampleBlock) -> None:
        self.last_arrival_wall = now = time.monotonic()
        self.worker.submit(lambda: self._ingest(msg, now), droppable=True)

    def _on_drop(self, _job) -> None:
        self.dropped_blocks += 1
        self.get_logger().warning(
            f"identifier overloaded: {self.dropped_blocks} response blocks dropped so far "
            f"(more than max_queued_blocks = {int(self.p.max_queued_blocks)} waiting)",
            throttle_duration_sec=2.0)

    def _on_worker_error(self, exc: BaseException) -> None:
        self.last_error = f"{type(exc).__name__}: {exc}"
        self.monitor.counters["internal_errors"] += 1
        self.get_logger().error(f"processing failed: {self.last_error}")

    # -- worker thread --------------------------------------------------------------------------
    def _update_detector(self) -> None:
        cfg = monitor_config(self.p)
        cfg.network = self.monitor.config.network
        self.monitor.config = cfg
        det = self.monitor.detector
        if det is not None:
            det.dominant_threshold = cfg.dominant_threshold
            det.mean_threshold_floor = cfg.mean_threshold
            det.n_sigma = cfg.n_sigma
            det.debounce = cfg.debounce
            det.clear_ratio = cfg.clear_ratio
            det.magnitude_deadband_db = cfg.magnitude_deadband_db

    def _plan(self, msg: ExcitationPlan) -> None:
        if self.unplanned:
            self.monitor.counters["ignored_plans"] += 1
            return
        try:
            plan = plan_from_msg(msg)
            if not self.network and msg.header.frame_id:
                self.network = msg.header.frame_id
                self.monitor.config.network = self.network
                self.diag.hardware_id = self.network
            new = self.monitor.set_plan(plan, int(msg.plan_id), float(msg.start_time))
        except FracmonError as exc:
            self.monitor.counters["rejected_plans"] += 1
            self.last_error = f"excitation plan refused: {exc}"
            self.get_logger().error(self.last_error)
            self._take_snapshot()
            return
        if new and self.p.classification == "model":
            self._signatures(self.monitor.lines)
        if new:
            for out in self.monitor.replay_early():
                self._report_block(out)
            lines = self.monitor.lines
            every = self.monitor.source.window_samples * plan.sample_period
            if isinstance(plan, Multisine):
                every /= self.monitor.config.hops * self.monitor.config.window_periods
            self.get_logger().info(
                f"plan {msg.plan_id} ({type(plan).__name__}): {lines.size} lines "
                f"{lines[0]:.4g}…{lines[-1]:.4g} rad/s, period {plan.period:.6g} s; "
                f"estimates every {every:.4g} s of sample time")
        self._take_snapshot()

    def _start_unplanned(self, sample_period: float) -> bool:
        """No plan: H1 by Welch averaging on whatever force arrives (``excitation: unplanned``).
        False (logged once, on /diagnostics as ``last_error``) when the settings cannot measure
        blocks of this sample period (e.g. a band beyond its Nyquist frequency)."""
        try:
            self.monitor.set_unplanned(sample_period)
        except FracmonError as exc:
            self.unplanned_refused = True
            self.last_error = f"unplanned mode refused: {exc}"
            self.get_logger().error(self.last_error)
            self._take_snapshot()
            return False
        src = self.monitor.source
        self.get_logger().info(
            f"unplanned excitation: H1 on windows of {src.window_samples} samples "
            f"({src.window_samples * sample_period:.4g} s), an estimate every "
            f"{src.hop * sample_period:.4g} s; lines fixed by the first window's coherence")
        return True

    def _signatures(self, lines) -> None:
        model = network_model(self.p)
        cfg = self.monitor.config
        sigs = model_signatures(model.compliance, lines, model.input_address,
                                resolution=cfg.resolution, max_order=cfg.max_order,
                                tie_ratio=cfg.tie_ratio)
        self.monitor.set_signatures(sigs)
        self.get_logger().info(
            f"damage signatures of {model.name} on these lines: " + "; ".join(
                f"{KIND_NAMES[s.kind]} ({s.component}): order {s.order_shift:+.3f}, "
                f"|G| {s.magnitude_shift_db:+.2f} dB" for s in sigs))

    def _ingest(self, msg: SampleBlock, arrival: float) -> None:
        block = block_from_msg(msg)
        if self.unplanned and self.monitor.source is None:
            if self.unplanned_refused or not self._start_unplanned(block.sample_period):
                return
        out = self.monitor.ingest(block)
        if self.unplanned and self.signatures_pending and self.monitor.source.lines is not None:
            self.signatures_pending = False  # the first window fixed the lines
            if self.p.classification == "model":
                self._signatures(self.monitor.source.line_frequencies)
        for end in out.completed:
            self.arrivals[end] = arrival
        if out.rejected is None and not out.deferred:
            self.newest_sample_time = self.monitor.plan_start_time + (
                self.monitor.expected_index - 1) * self.monitor.source.sample_period
        self._report_block(out)

    def _report_block(self, out) -> None:
        """Log what ingesting one block said (rejections, events); publish its estimates (the
        blocks kept before the plan are replayed with estimates)."""
        if out.deferred:
            return
        if out.rejected is not None:
            self.get_logger().warning(f"block skipped ({out.rejected}): {out.message}",
                                      throttle_duration_sec=2.0)
            return
        self.last_valid_wall = time.monotonic()
        for event in out.events:
            self.get_logger().warning(event)
        self._publish(out)

    def _estimate(self) -> None:
        """After each batch: fit the newest completed window (skip the stale ones)."""
        if self.monitor.queued_windows:
            self._forget_unqueued()  # skipped while ingesting (more than max_queued_windows)
            # windows completed within max_lag s are current, the newest always; at most one
            # period of them (a huge block completes hundreds at once)
            now, max_lag = time.monotonic(), float(self.p.max_lag)
            current = sum(1 for t in self.arrivals.values() if now - t <= max_lag)
            keep = max(1, min(current, self.monitor.config.hops))
            self._publish(self.monitor.estimate(keep=keep))
            self._forget_unqueued()
        self._take_snapshot()

    def _forget_unqueued(self) -> None:
        """Drop the arrival times of windows no longer queued (estimated or skipped)."""
        queued = {w.end for w in self.monitor.windows}
        self.arrivals = {e: t for e, t in self.arrivals.items() if e in queued}

    def _publish(self, out) -> None:
        if self.closing:
            return
        for result in out.estimates:
            self.fit_seconds += result.fit_seconds
            arrival = self.arrivals.pop(result.window_end_index + 1, None)
            latency = float("nan") if arrival is None else time.monotonic() - arrival
            if arrival is not None:
                self.latencies.append(latency)
                self.max_latency = max(self.max_latency, latency)
            self.estimate_pub.publish(estimate_msg(result, self.network, latency))
            ci = result.confidence
            spread = "" if ci is None else (
                f" [{ci.mean_ci[0]:.4f}, {ci.mean_ci[1]:.4f}], continuous "
                f"{ci.continuous_order:.4f} ± {ci.continuous_std:.2g}")
            skipped = (f" ({result.skipped_before} stale windows skipped)"
                       if result.skipped_before else "")
            self.get_logger().info(
                f"t={result.sample_time:.1f} s: dominant order {result.fit.dominant_order:.3g} "
                f"mean {result.fit.mean_order:.3f}{spread} J {result.fit.J:.3f}  "
                f"{result.model}{skipped}", throttle_duration_sec=0.0)
        if out.baseline is not None:
            b = out.baseline
            self.get_logger().info(
                f"baseline learned from {b.count} estimates: dominant order "
                f"{b.dominant_order:.3g} ± {b.dominant_order_std:.2g}, mean order "
                f"{b.mean_order:.3f} ± {b.mean_order_std:.2g}")
            if self.baseline_path:
                try:
                    b.save(self.baseline_path)
                except OSError as exc:
                    self.get_logger().error(f"cannot save baseline: {exc}")
        for alert in out.alerts:
            self.alert_pub.publish(alert_msg(alert, self.network))
            # one call site per severity: rclpy refuses to change it between calls
            if alert.level < ERROR:
                self.get_logger().warning(alert.message)
            else:
                self.get_logger().error(alert.message)
        if out.alerts:
            self._take_snapshot()
            self.diag.publish_now()

    def _take_snapshot(self) -> None:
        self.snapshot = MonitorSnapshot.of(self.monitor, self.latencies, self.max_latency,
                                           self.newest_sample_time)

    # -- diagnostics ----------------------------------------------------------------------------
    def _status(self) -> Status:
        node = NodeState(self.last_arrival_wall, self.last_valid_wall, self.worker.pending,
                         float(self.p.stale_timeout), self.dropped_blocks, self.fit_seconds,
                         self.count_publishers(self.estimate_pub.topic_name) - 1,
                         self.estimate_pub.topic_name, self.last_error, self.reported)
        report = identifier_status(self.snapshot, node, time.monotonic())
        self.reported = report.reported
        return Status(report.level, report.message, report.values)

    def close(self) -> None:
        """Stop the worker before the node goes: nothing is published after shutdown."""
        self.closing = True
        if not self.worker.stop(timeout=5.0):
            self.get_logger().warning("worker still busy after 5 s; exiting anyway")


def main(args=None) -> int:
    return run_node(IdentifierNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
