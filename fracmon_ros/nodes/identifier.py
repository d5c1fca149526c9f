"""``identifier``: online fractional-order identification and damage alerts.

Subscribes ``excitation/plan`` (transient-local: a restarted identifier gets it again) and
``response``; all the work is an :class:`~fracmon_ros.core.online.session.IdentifierSession`
around :class:`~fracmon_ros.core.online.monitor.OrderMonitor` (FRF per sliding window of
``window_periods`` excitation periods, ``hops`` estimates per period, transient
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

Publishers are identities (:mod:`fracmon_ros.ros.sources`): ``response`` and ``excitation/plan``
each follow one source, the node named by ``response_source`` / ``plan_source`` or else the
first publisher heard; blocks and plans of any other publisher are counted and ignored, and
``/diagnostics`` lists the publishers of each input (WARN when another node publishes one,
or messages were ignored: :meth:`~fracmon_ros.core.online.sources.SourceSelector.rivals`).
"""

from __future__ import annotations

import math
import os
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate, SampleBlock

from fracmon_ros.core.diagnosis.baseline import Baseline
from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.identification.fit import order_grid
from fracmon_ros.core.online.config import MonitorConfig
from fracmon_ros.core.online.session import IdentifierSession
from fracmon_ros.core.online.status import MonitorSnapshot, NodeState, identifier_status

from ..ros.diagnostics import ERROR, DiagnosticsReporter, Status
from ..ros.node import FracmonNode
from ..ros.params import Param, declare
from ..ros.sources import GraphQuery, InputSources
from ..ros.topics import (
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
from ._common import NETWORK_PARAMS, network_model, run_node
from ._worker import Worker

__all__ = ["IdentifierNode", "main", "PARAMS", "monitor_config"]


_DEFAULTS = MonitorConfig().flat()


@dataclass(frozen=True)
class _ConfigParam(Param):
    """A parameter that is the :class:`MonitorConfig` (leaf) field of the same name."""


def _config_param(name: str, description: str, **options) -> _ConfigParam:
    """The parameter of :class:`MonitorConfig` field ``name``, with the field's default (unless
    ``default`` is given)."""
    default = options.pop("default", _DEFAULTS[name])
    return _ConfigParam(name, default, description, **options)


def _check_bootstrap(value) -> str | None:
    if 0 < value < 10:
        return f"bootstrap_samples = {value}: use 0 (off) or at least 10"
    return None


def _check_grid(value) -> str | None:
    try:
        order_grid(value, _DEFAULTS["max_order"])
    except ConfigurationError as exc:
        return str(exc)
    return None


PARAMS = (
    _config_param("discard_periods", "Excitation periods discarded at the start (transient).",
                  low=0.0, high=1000.0),
    _config_param("window_periods", "Excitation periods averaged per estimate.", low=1,
                  high=1000),
    _config_param("hops", "Estimates per excitation period (sliding window).", low=1, high=64),
    Param("hold", _DEFAULTS["hold"] or "none", "Hold correction of the measured FRF: foh, zoh or "
          "none.", choices=("foh", "zoh", "none")),
    _config_param("resolution", "Order grid resolution, e.g. 1/6 or 0.01.", check=_check_grid),
    _config_param("max_order", "Highest order of the grid."),
    _config_param("tie_ratio", "Orders whose share is within this ratio of the largest are "
                  "dominant too.", low=0.0, high=1.0),
    _config_param("baseline_estimates", "Estimates averaged into the healthy baseline.", low=1,
                  high=10000),
    _config_param("baseline_settle", "Estimates at most dropped from the start of the "
                  "baseline while the response settles (one the shift test finds shifted from "
                  "the newest is the start's transient); 0 = none.", low=0, high=1000),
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
    Param("network_name", _DEFAULTS["network"], "Network name for messages and /diagnostics; "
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
    # -- followed sources (ros/sources.py) --
    Param("response_source", "", "Node (fully qualified) whose response blocks are used; empty "
          "= the first publisher heard. Other publishers' blocks are counted and ignored."),
    Param("plan_source", "", "Node (fully qualified) whose excitation plans are used; empty = "
          "the first publisher heard."),
    *NETWORK_PARAMS,
)

DETECTOR_PARAMS = ("dominant_threshold", "mean_threshold", "n_sigma", "debounce", "clear_ratio",
                   "magnitude_deadband_db")


def monitor_config(p) -> MonitorConfig:
    """The :class:`MonitorConfig` of the identifier's parameters (with the nominal network of
    the network parameters when ``localize`` is set)."""
    spec = network_model(p).spec if bool(getattr(p, "localize", False)) else None
    # each value as its field's type (a params file may give 4 for 4.0)
    same = {s.name: type(_DEFAULTS[s.name])(getattr(p, s.name))
            for s in PARAMS if isinstance(s, _ConfigParam)}
    low, high = float(p.unplanned_band_low), float(p.unplanned_band_high)
    band = (low, high or math.inf) if low or high else None  # 0: that side open
    return MonitorConfig.of(**same, hold=None if p.hold == "none" else str(p.hold),
                            network=str(p.network_name), network_spec=spec,
                            unplanned_band=band)


class IdentifierNode(FracmonNode):
    """The ROS shell of an :class:`~fracmon_ros.core.online.session.IdentifierSession`:
    parameters in, messages in and out, ``/diagnostics``; the session does the rest."""

    def __init__(self, **options: Any) -> None:
        """``options``: rclpy ``Node`` keyword arguments (``namespace``, ``context``,
        ``cli_args``, …), e.g. from a formation host."""
        super().__init__("identifier", **options)
        self.p = declare(self, PARAMS)
        baseline = None
        self.baseline_path = str(self.p.baseline_file)
        if self.baseline_path and os.path.exists(self.baseline_path):
            baseline = Baseline.load(self.baseline_path)
            self.get_logger().info(
                f"baseline loaded from {self.baseline_path}: dominant order "
                f"{baseline.dominant_order:.3g}, mean order {baseline.mean_order:.3f}")
        model = network_model(self.p) if self.p.classification == "model" else None
        self.session = IdentifierSession(monitor_config(self.p), baseline,
                                         unplanned=self.p.excitation == "unplanned",
                                         model=model, log=self.get_logger())
        self.snapshot = MonitorSnapshot(Counter())
        self.last_valid_wall: float | None = None
        self.last_arrival_wall: float | None = None
        self.reported: Counter[str] = Counter()
        self.dropped_blocks = 0
        self.closing = False
        self.worker = Worker("identifier", self._on_worker_error,
                             capacity=int(self.p.max_queued_blocks), on_drop=self._on_drop,
                             after_batch=self._estimate)
        self.estimate_pub = self.create_publisher(OrderEstimate, ESTIMATE_TOPIC, RESULT_QOS)
        self._estimate_publishers = GraphQuery(  # a second identifier here: this one included
            lambda: self.count_publishers(self.estimate_pub.topic_name))
        self.alert_pub = self.create_publisher(DamageAlert, ALERT_TOPIC, RESULT_QOS)
        self.sources = InputSources(self, {RESPONSE_TOPIC: str(self.p.response_source),
                                           PLAN_TOPIC: str(self.p.plan_source)})  # followed sources
        self.create_subscription(ExcitationPlan, PLAN_TOPIC, lambda m, info: self.sources.accept(
            PLAN_TOPIC, info) and self.worker.submit(lambda: self._plan(m)), PLAN_QOS)
        self.create_subscription(SampleBlock, RESPONSE_TOPIC, self._on_block, BLOCK_SUB_QOS)
        self.p.on_change(self._on_params)
        self.diag = DiagnosticsReporter(self, hardware_id=self.session.network)
        self.diag.add("fractional order", self._status)
        self.get_logger().info("waiting for the excitation plan and response blocks")

    # -- executor thread (never waits for the worker) -------------------------------------------
    def _on_params(self, changed: dict) -> None:
        if any(name in changed for name in DETECTOR_PARAMS):
            self.worker.submit(lambda: self.session.reconfigure(monitor_config(self.p)))

    def _on_block(self, msg: SampleBlock, info) -> None:
        if not self.sources.accept(RESPONSE_TOPIC, info):  # another publisher's
            return
        self.last_arrival_wall = now = time.monotonic()
        self.worker.submit(lambda: self._ingest(msg, now), droppable=True)

    def _on_drop(self, _job) -> None:
        self.dropped_blocks += 1
        self.get_logger().warning(
            f"identifier overloaded: {self.dropped_blocks} response blocks dropped so far "
            f"(more than max_queued_blocks = {int(self.p.max_queued_blocks)} waiting)",
            throttle_duration_sec=2.0)

    def _on_worker_error(self, exc: BaseException) -> None:
        self.get_logger().error(f"processing failed: {self.session.internal_error(exc)}")

    # -- worker thread --------------------------------------------------------------------------
    def _plan(self, msg: ExcitationPlan) -> None:
        for out in self.session.plan(lambda: plan_from_msg(msg), int(msg.plan_id),
                                     float(msg.start_time), msg.header.frame_id):
            self._report_block(out)
        self.diag.hardware_id = self.session.network
        self._take_snapshot()

    def _ingest(self, msg: SampleBlock, arrival: float) -> None:
        out = self.session.ingest(block_from_msg(msg), arrival)
        if out is not None:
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
        out = self.session.estimate(time.monotonic(), float(self.p.max_lag))
        if out is not None:
            self._publish(out)
        self._take_snapshot()

    def _publish(self, out) -> None:
        if self.closing:
            return
        network = self.session.network
        for result in out.estimates:
            latency = self.session.latency(result, time.monotonic())
            self.estimate_pub.publish(estimate_msg(result, network, latency))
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
            self.alert_pub.publish(alert_msg(alert, network))
            # one call site per severity: rclpy refuses to change it between calls
            if alert.level < ERROR:
                self.get_logger().warning(alert.message)
            else:
                self.get_logger().error(alert.message)
        if out.alerts:
            self._take_snapshot()
            self.diag.publish_now()

    def _take_snapshot(self) -> None:
        self.snapshot = self.session.snapshot()

    # -- diagnostics ----------------------------------------------------------------------------
    def _status(self) -> Status:
        node = NodeState(self.last_arrival_wall, self.last_valid_wall, self.worker.pending,
                         float(self.p.stale_timeout), self.dropped_blocks,
                         self.session.fit_seconds,
                         self._estimate_publishers() - 1,
                         self.estimate_pub.topic_name, self.session.last_error, self.reported,
                         self.session.fit_cpu_seconds)
        report = identifier_status(self.snapshot, node, time.monotonic())
        self.reported = report.reported
        return self.sources.merge(Status(report.level, report.message, report.values))

    def close(self) -> None:
        """Stop the worker before the node goes: nothing is published after shutdown."""
        self.closing = True
        if not self.worker.stop():
            self.get_logger().info("stopping: the running fit is cancelled")


def main(args=None) -> int:
    return run_node(IdentifierNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
