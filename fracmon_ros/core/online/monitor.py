"""The identifier's logic on plain arrays: block checks, streaming FRF, fit, baseline, detection.

The ``identifier`` node is a thin shell around :class:`OrderMonitor`: it turns each received
``SampleBlock`` into a :class:`Block`, calls :meth:`OrderMonitor.push`, and publishes what comes
back (order estimates, damage alerts) and the counters on ``/diagnostics``.  Offline tests and
the bag replay call the very same methods.

Block checks and stream synchronisation (rejections, gaps, producer and sample-clock restarts,
changes of level) are :class:`~fracmon_ros.core.online.block_guard.BlockGuard`'s; the monitor
restarts the FRF windows at a restart, with the transient discarded again, and resumes them
at a block after a gap.

**Bounded lag.**  :meth:`OrderMonitor.push` = :meth:`~OrderMonitor.ingest` (checks, streaming
FRF: cheap, linear in the samples) + :meth:`~OrderMonitor.estimate` (the fit and its
uncertainty: the expensive part; its CPU time per estimate is measured in BENCHMARKS.md).
A consumer that cannot keep up ingests every block and
then estimates only the newest completed window (``estimate(keep=1)``): the older queued windows
are *skipped* (counted in ``skipped_windows``; each estimate says how many were skipped just
before it), so the lag from the newest block to its estimate stays one fit, whatever the load.
Skipping never hides a change: the newest window shows it first, and the detector's debounce
counts the estimates made.  Offline (``push``) nothing is skipped; ``estimate(ends=...)``
estimates exactly the windows a live run did (from its recorded ``window_end_index``), so a
replay of a run that skipped gives its results again.

Per estimate, beyond the grid fit (each part switchable in :class:`MonitorConfig`;
docs/science.md#online-monitoring):

* **confidence intervals** of the dominant, share-weighted mean and continuous orders, by the
  parametric bootstrap of :func:`~fracmon_ros.core.identification.uncertainty.order_confidence`
  (``bootstrap_samples`` replicates of the measured response with its per-line noise, seeded by
  the window's first sample index, so a replay gives the same intervals);
* the **order spectrum** (:func:`~fracmon_ros.core.identification.order_spectrum.order_spectrum`);
* the **automatic band** (:func:`~fracmon_ros.core.identification.auto_band.choose_band`), chosen
once per plan
  on the first estimate and reported with every estimate; the fit itself stays on all excited
  lines (fitting on the chosen band resolved the orders no better in the demo scenarios, delayed
  the dominant-order step of the spring damage by one estimate, and the damage signatures would
  have to follow the band);
* **detection**: the baseline's intervals are pooled (:func:`~.uncertainty.pool_confidence`,
  overlapping windows counted by the periods they span), and every later estimate is tested
  against them with :func:`~.uncertainty.shift_test` (eq. 2 there: design false-alarm
  probability ``false_alarm`` per estimate); its verdict is OR-ed into the threshold detector of
  :class:`~.diagnosis.DamageDetector` (same debounce and hysteresis);
* **localisation** (with the nominal ``network_spec``): an alert carries the three components
  whose single-damage fit explains the measured response best
  (:func:`~fracmon_ros.core.diagnosis.localization.localize`), with their factors and relative
  likelihoods.  The window that confirms a detection usually straddles the change (a mixture of
  the old and the new response: the right component, but a factor between the two), so that
  localisation is marked ``preliminary``; the first later window lying entirely after the
  window where the change was first seen is localised again and published as an update of the
  same alert (a new ``alert_id``, ``update_of`` the preliminary one's, the same
  ``detection_sample_time``; see :mod:`~fracmon_ros.core.diagnosis.alerts`).  When the
  localisation is decisive
  (:func:`~fracmon_ros.core.diagnosis.detection.classify_localization`) it also names the
  kind, in place of the order/magnitude classification, which fails on a window that straddles
  the change and for mild damage (``classification_source`` says which one named it).

The bootstrap is most of an estimate's cost (more on the ladder, whose refits converge slowly),
the automatic band a one-off search of some forty fits: when the stream runs faster than the
estimates, the identifier lags behind it (the queue on ``/diagnostics`` shows it) — the
sample-time results are the same, only later in wall time.  Measured figures: BENCHMARKS.md.
"""

from __future__ import annotations

import itertools
import time
from collections import Counter, deque
from collections.abc import Collection, Generator, Iterator
from dataclasses import dataclass, field, fields

import numpy as np

from fracmon_ros.core.diagnosis.alerts import Alert, make_alert
from fracmon_ros.core.diagnosis.baseline import Baseline, BaselineLearner, Estimate
from fracmon_ros.core.diagnosis.detection import (
    Assessment,
    DamageDetector,
    DetectorUpdate,
    Signature,
    classify_localization,
)
from fracmon_ros.core.diagnosis.localization import (
    CandidateSet,
    Localization,
    candidate_set,
    localize,
)
from fracmon_ros.core.errors import DATA_FAILURES, ConfigurationError
from fracmon_ros.core.identification.auto_band import BandChoice, band_search
from fracmon_ros.core.identification.fit import FitResult, fit_fractional_model
from fracmon_ros.core.identification.formatting import format_order, format_transfer_function
from fracmon_ros.core.identification.order_spectrum import OrderSpectrum, order_spectrum
from fracmon_ros.core.identification.uncertainty import (
    OrderConfidence,
    ShiftDecision,
    order_confidence,
    pool_confidence,
    shift_test,
)
from fracmon_ros.core.measurement.excitation import LogChirp, Multisine, SteppedSine
from fracmon_ros.core.measurement.frf import FrequencyResponse
from fracmon_ros.core.networks.ladder import LadderSpec
from fracmon_ros.core.networks.tree import TreeSpec
from fracmon_ros.core.online.block_guard import (
    REJECT_REASONS,
    Block,
    BlockGuard,
    BlockVerdict,
    GuardLimits,
)
from fracmon_ros.core.online.windows import (
    Window,
    WindowSettings,
    WindowSource,
    plan_lines,
    window_source,
)

Plan = Multisine | SteppedSine | LogChirp
"""The excitation plans the monitor measures on (no plan: :meth:`OrderMonitor.set_unplanned`)."""

__all__ = ["Block", "MonitorConfig", "EstimateResult", "PushResult", "OrderMonitor", "Plan",
           "REJECT_REASONS"]


@dataclass
class MonitorConfig(GuardLimits):
    """Parameters of the identifier (the node's ROS parameters of the same names); the limits of
    the block checks are :class:`~.block_guard.GuardLimits`'."""

    discard_periods: float = 1.0
    """Periods discarded after a (re)start: after half a period the transient still biases the
    lines by ~0.1 % (several σ at 40 dB), after one period by ~0.005 %."""
    window_periods: int = 1
    hops: int = 4
    """Estimates per excitation period (sliding window hop = period / hops)."""
    hold: str | None = "foh"
    """Hold correction of the FRF (the simulator's hold); None for none."""
    resolution: str = "1/6"
    max_order: str = "13/6"
    tie_ratio: float = 0.8
    baseline_estimates: int = 3
    dominant_threshold: float = 0.1
    mean_threshold: float = 0.05
    n_sigma: float = 4.0
    debounce: int = 2
    clear_ratio: float = 0.5
    magnitude_deadband_db: float = 0.5
    max_queued_windows: int = 64
    """Completed windows kept for :meth:`OrderMonitor.estimate`; older ones are skipped."""
    network: str = ""
    bootstrap_samples: int = 100
    """Bootstrap replicates per estimate for the confidence intervals and the shift test
    (0: none — NaN intervals, threshold detector only; else ≥ 10)."""
    confidence_level: float = 0.9
    false_alarm: float = 1e-4
    """Design false-alarm probability per estimate of the shift test."""
    baseline_miss: float = 0.01
    """Probability that the baseline is further off than the shift test allows for."""
    noise_floor: float = 1e-4
    """Lower bound of the per-line relative noise 1-σ used for the intervals and the
    localisation: the noise-bin estimate is itself uncertain, a noise-free simulation has none,
    and it does not see the residual transient."""
    auto_band: bool = True
    """Choose (and report) the band where the dominant order is clearest, once per plan."""
    band_fits_per_estimate: int = 0
    """Window fits of the band search done with each estimate (0: the whole search, ~40
    fits, at the first estimate; the identifier node spreads it, so its latency stays about one
    estimate: the band is then reported from a later estimate on)."""
    network_spec: TreeSpec | LadderSpec | None = None
    """The nominal network: alerts then carry the localisation; None for none."""
    localization_pairs: int = 50
    """Ladder: candidate pairs 1 … this."""
    chirp_bands_per_decade: int = 10
    """Log-chirp plans: the response is reported on this many log-spaced bands per decade."""
    unplanned_segment_samples: int = 8192
    """No-plan mode: samples per Welch segment (the resolution 2π/(L Δt) must resolve the
    lowest frequency of interest: 0.077 rad/s at 8192 × 0.01 s)."""
    unplanned_segments: int = 8
    """No-plan mode: segments per window (50 % overlapped: 2·8 − 1 = 15 averages)."""
    unplanned_min_coherence: float = 0.9
    unplanned_max_drop_db: float = 20.0
    unplanned_lines_per_decade: int = 10
    unplanned_band: tuple[float, float] | None = None
    """No-plan mode: only lines inside (low, high) rad/s (low 0 or high ∞: that side open);
    None: wherever they pass."""

    @property
    def window_settings(self) -> WindowSettings:
        """The fields the window sources read (:mod:`.windows`)."""
        return WindowSettings(**{f.name: getattr(self, f.name) for f in fields(WindowSettings)})


@dataclass
class EstimateResult:
    """One identified window."""

    fit: FitResult
    frf: FrequencyResponse
    """The frequency response the fit was made to."""
    estimate: Estimate
    window_start_index: int
    window_end_index: int
    sample_time: float
    """Sample time of the last sample of the window (s)."""
    periods_averaged: int
    model: str
    baseline_ready: bool
    """A baseline existed when this estimate was made (it was assessed against it)."""
    assessment: Assessment | None = None
    alert: Alert | None = None
    event: str | None = None
    baseline_completed: bool = False
    """This estimate completed the baseline."""
    skipped_before: int = 0
    """Completed windows skipped just before this one (the consumer fell behind)."""
    fit_seconds: float = 0.0
    """Wall time of the fit and of the uncertainty, spectrum, band and localisation work."""
    confidence: OrderConfidence | None = None
    """Confidence of the orders (None without bootstrap)."""
    spectrum: OrderSpectrum | None = None
    """Order spectrum at the fitted lines (None: zero or non-finite lines)."""
    shift: ShiftDecision | None = None
    """Shift test against the baseline's pooled confidence."""
    band: BandChoice | None = None
    """The automatic band of this plan (reported, not fitted)."""
    localization: Localization | None = None
    """Localisation of this window, when one was made (alerts)."""

    def local_orders(self) -> tuple[np.ndarray, np.ndarray]:
        """The local orders of the :attr:`spectrum` (phase, slope) at the fit's lines, both
        sorted by frequency; NaN where the window has no order spectrum."""
        if self.spectrum is None:
            nan = np.full(np.size(self.fit.frequencies), np.nan)
            return nan, nan
        return self.spectrum.phase_order, self.spectrum.slope_order


@dataclass
class PushResult(BlockVerdict):
    """What one block produced (deferred blocks: see :meth:`OrderMonitor.replay_early`)."""

    estimates: list[EstimateResult] = field(default_factory=list)
    alerts: list[Alert] = field(default_factory=list)
    baseline: Baseline | None = None
    """Set when the baseline was completed by this block."""
    skipped: int = 0
    """Completed windows skipped (not estimated) by this call."""
    completed: list[int] = field(default_factory=list)
    """End indices (exclusive) of the windows this block completed (:meth:`ingest`)."""

    def merge(self, other: PushResult) -> PushResult:
        """``self`` with the estimates, alerts, events and skips of ``other`` appended."""
        self.estimates += other.estimates
        self.alerts += other.alerts
        self.events += other.events
        self.baseline = other.baseline if other.baseline is not None else self.baseline
        self.skipped += other.skipped
        return self


class OrderMonitor:
    """Streaming identification and damage detection for one network drive point.

    Windows of ``window_periods`` excitation periods slide by ``hop`` = ``1/hops`` of a period:
    ``hops`` staggered :class:`~fracmon_ros.core.measurement.frf.StreamingMultisineFRF` streams,
    stream ``j``
    on the window grid ``base + D + j·N/hops + p·N`` (``D`` = ``discard_periods``·N, ``base`` =
    the sample where the transient began: 0, or the block after a producer restart).
    """

    def __init__(self, config: MonitorConfig | None = None,
                 baseline: Baseline | None = None) -> None:
        self.counters: Counter[str] = Counter()
        self.guard = BlockGuard(config, self.counters)
        """Block checks and stream position; its limits are the config's."""
        self.config = config or MonitorConfig()
        self.signatures: list[Signature] | None = None
        self.alert_ids: Iterator[int] = itertools.count(1)
        """Numbers of this monitor's alerts (its detectors' and its updates)."""
        if self.config.hops < 1:
            raise ConfigurationError(f"hops = {self.config.hops} must be ≥ 1")
        self.plan: Plan | None = None
        self.plan_id: int | None = None
        self.plan_start_time = 0.0
        self.lines: np.ndarray | None = None
        """The lines (rad/s) of the plan's windows (None: no plan, or not known yet)."""
        self.unplanned = False
        """No plan is expected: :meth:`set_unplanned` (a node may set it before the first block,
        whose sample period the source needs)."""
        self.source: WindowSource | None = None
        """Where the windows come from (:mod:`.windows`): the plan's, or H1 with no plan."""
        self.fixed_baseline = baseline is not None
        self.baseline: Baseline | None = baseline
        self.learner = BaselineLearner(self.config.baseline_estimates, self.config.network)
        self.detector: DamageDetector | None = (self._detector(baseline)
                                                if baseline is not None else None)
        self.windows: deque[Window] = deque()
        """Completed windows not estimated yet."""
        self.skipped_pending = 0
        """Windows skipped since the last estimate (reported with the next one)."""
        self.last_estimate: EstimateResult | None = None
        self.last_alert: Alert | None = None
        self.last_block_stamp = float("nan")
        self.band: BandChoice | None = None
        """The automatic band of the current plan."""
        self._band_tried = False
        self._band_search: Generator[None, None, BandChoice] | None = None
        """The running automatic-band search (a :func:`~.auto_band.band_search`)."""
        self.candidates: CandidateSet | None = None
        """Localisation candidates on the plan's lines."""
        self.learning_confidence: list[tuple[OrderConfidence, int, int]] = []
        self.baseline_confidence = self._confidence_of(baseline)
        """Pooled :class:`~.uncertainty.OrderConfidence` of the baseline (None: no shift test)."""
        self.pending_update: tuple[int, Alert] | None = None
        """A preliminary alert waiting for a window entirely after the change: (last sample
        index of the window where the change was first seen, the alert)."""
        self.last_localization: Localization | None = None

    def replay_early(self) -> list[PushResult]:
        """Push the blocks that arrived before the plan (call after :meth:`set_plan`)."""
        if self.source is None:
            return []
        return [self.push(block) for block in self.guard.take_early()]

    @property
    def config(self) -> MonitorConfig:
        return self._config

    @config.setter
    def config(self, config: MonitorConfig) -> None:
        self._config = config
        self.guard.limits = config

    def reconfigure(self, config: MonitorConfig) -> None:
        """Use ``config`` from now on; a running detector takes its thresholds, debounce and
        hysteresis (:meth:`~.diagnosis.detection.DamageDetector.tune`) and keeps its state."""
        self.config = config
        if self.detector is not None:
            self.detector.tune(config.dominant_threshold, config.mean_threshold, config.n_sigma,
                               config.debounce, config.clear_ratio,
                               config.magnitude_deadband_db)

    @property
    def expected_index(self) -> int | None:
        """Sample index the next block should start at (None: not known)."""
        return self.guard.expected_index

    # -- set-up --------------------------------------------------------------------------------
    def _detector(self, baseline: Baseline) -> DamageDetector:
        c = self.config
        return DamageDetector(baseline, c.dominant_threshold, c.mean_threshold, c.n_sigma,
                              c.debounce, c.clear_ratio, c.magnitude_deadband_db, c.network,
                              self.signatures, alert_ids=self.alert_ids)

    def set_signatures(self, signatures) -> None:
        """Classify with these model signatures (:func:`~.diagnosis.model_signatures`); None
        for the sign table."""
        self.signatures = list(signatures) if signatures else None
        if self.detector is not None:
            self.detector.signatures = self.signatures

    def set_plan(self, plan: Plan, plan_id: int | None = None,
                 start_time: float = 0.0) -> bool:
        """Use excitation ``plan`` (a :class:`~fracmon_ros.core.measurement.excitation.Multisine`,
        ``SteppedSine`` or ``LogChirp``; the windows of each kind: :mod:`.windows`).

        Returns True when this is a new plan: the stream restarts; a baseline (learned or
        loaded) is kept when its lines are the plan's, else a learned one is learned again (a
        loaded one raises ConfigurationError).
        """
        if self.plan is not None:
            same = _same_plan(plan, self.plan)
            if (plan_id is not None and plan_id == self.plan_id and same) or (
                    plan_id is None and same):
                return False
        lines = plan_lines(plan, self.config.window_settings)
        if self.baseline is not None and not _lines_match(lines, self.baseline):
            if self.fixed_baseline:
                raise ConfigurationError(
                    f"the loaded baseline has {self.baseline.frequencies.size} lines "
                    f"{_band(self.baseline.frequencies)}, the excitation plan "
                    f"{lines.size} lines {_band(lines)}")
            self._relearn()
        if self.plan is None or not _same_lines(lines, self.lines):
            self.band, self._band_tried, self.candidates = None, False, None
            self._band_search = None
        self.plan, self.plan_id, self.plan_start_time = plan, plan_id, float(start_time)
        self.lines = lines
        self.source = window_source(plan, self.config.window_settings)
        self.guard.start(plan.sample_period)
        self.windows.clear()
        self.counters["plans"] += 1
        return True

    def set_unplanned(self, sample_period: float) -> None:
        """No plan: estimate by H1 with Welch averaging whatever force arrives
        (:class:`~.windows.BroadbandWindows`), blocks of ``sample_period`` s."""
        if self.baseline is not None and not self.fixed_baseline:
            self._relearn()
        self.band, self._band_tried, self.candidates, self._band_search = None, False, None, None
        self.plan, self.plan_id, self.plan_start_time, self.lines = None, None, 0.0, None
        self.unplanned = True
        self.source = window_source(None, self.config.window_settings, sample_period)
        self.guard.start(sample_period)
        self.windows.clear()

    def _relearn(self) -> None:
        self.baseline = None
        self.detector = None
        self.learner = BaselineLearner(self.config.baseline_estimates, self.config.network)
        self.learning_confidence = []
        self.baseline_confidence = None
        self.pending_update = None

    @staticmethod
    def _confidence_of(baseline: Baseline | None) -> OrderConfidence | None:
        if baseline is None or not baseline.confidence:
            return None
        return OrderConfidence.from_dict(baseline.confidence)

    # -- per block -----------------------------------------------------------------------------
    def push(self, block: Block) -> PushResult:
        """Ingest one block and estimate every window it completed (nothing skipped)."""
        out = self.ingest(block)
        if out.rejected is None and not out.deferred:
            out.merge(self.estimate())
        return out

    def ingest(self, block: Block) -> PushResult:
        """Check one block (:class:`~.block_guard.BlockGuard`) and feed it to the FRF streams;
        the windows it completes are queued for :meth:`estimate`."""
        verdict = self.guard.admit(block)
        if verdict.deferred or verdict.rejected is not None:
            return PushResult(rejected=verdict.rejected, message=verdict.message,
                              deferred=verdict.deferred)
        out = PushResult(events=verdict.events)
        if verdict.restart:
            self.source.restart(block.first_index)
            self.windows.clear()
        elif verdict.start or verdict.gap:
            self.source.resync(block.first_index)
        self.last_block_stamp = block.stamp
        self.counters["blocks"] += 1
        self.counters["samples"] += block.count
        f = np.asarray(block.force, float)
        x = np.asarray(block.displacement, float)
        completed = self.source.push(f, x, block.first_index)
        self.windows.extend(completed)
        out.completed = [w.end for w in completed]
        out.skipped = self._drop_windows(self.config.max_queued_windows)
        return out

    def _drop_windows(self, keep: int) -> int:
        """Skip all but the ``keep`` newest queued windows; how many were skipped."""
        skipped = max(0, len(self.windows) - max(0, keep))
        for _ in range(skipped):
            self.windows.popleft()
        return self._skip(skipped)

    def _skip(self, n: int) -> int:
        self.counters["skipped_windows"] += n
        self.skipped_pending += n
        return n

    @property
    def queued_windows(self) -> int:
        """Completed windows waiting for :meth:`estimate`."""
        return len(self.windows)

    def estimate(self, keep: int | None = None, ends: Collection[int] | None = None
                 ) -> PushResult:
        """Estimate the queued windows, oldest first.

        ``keep``: estimate only the ``keep`` newest, skip the older ones (a consumer that fell
        behind: ``keep=1``); None: all.  ``ends``: estimate only windows whose last sample
        index (``window_end_index``) is in it, skip the others (reproduce a live run).
        """
        out = PushResult()
        if keep is not None:
            out.skipped += self._drop_windows(keep)
        while self.windows:
            window = self.windows.popleft()
            if ends is not None and window.end - 1 not in ends:
                out.skipped += self._skip(1)
                continue
            result = self._estimate(window)
            if result is None:
                continue
            result.skipped_before, self.skipped_pending = self.skipped_pending, 0
            out.estimates.append(result)
            if result.baseline_completed:
                out.baseline = self.baseline
            if result.alert is not None:
                out.alerts.append(result.alert)
                self.last_alert = result.alert
        return out

    def _estimate(self, window: Window) -> EstimateResult | None:
        c = self.config
        frf, start, end = window.response, window.start, window.end
        w = np.asarray(frf.frequencies, float)
        g = np.asarray(frf.response, complex)
        t0 = time.perf_counter()
        try:
            with np.errstate(all="ignore"):
                fit = fit_fractional_model(w, g, resolution=c.resolution, max_order=c.max_order,
                                           tie_ratio=c.tie_ratio)
        except DATA_FAILURES:
            self.counters["fit_failures"] += 1
            return None
        dt = self.source.sample_period
        t_end = self.plan_start_time + (end - 1) * dt
        sm, sp = self._line_noise(frf, g)
        conf = self._order_confidence(w, g, sm, sp, fit, start)
        spectrum = _spectrum(w, g, sm, sp)
        self._choose_band(frf, w, g)
        est = Estimate.from_fit(fit, t_end, w, np.abs(g))
        self.counters["estimates"] += 1
        model = format_transfer_function(fit)
        if self.band is not None:
            model += f"  [auto band {_band(self.band.frequencies)}: order " \
                     f"{format_order(self.band.fit.dominant_order)}]"
        result = EstimateResult(fit, frf, est, start, end - 1, t_end, int(frf.periods), model,
                                self.detector is not None, confidence=conf, spectrum=spectrum,
                                band=self.band)
        if self.detector is None:
            base = self.learner.add(est)
            if conf is not None:
                self.learning_confidence.append((conf, start, end - 1))
            if base is not None:
                base.confidence = self._pool_baseline(frf)
                self.baseline_confidence = self._confidence_of(base)
                self.baseline = base
                self.detector = self._detector(base)
                result.baseline_completed = True
        else:
            shifted = None
            if self.baseline_confidence is not None and conf is not None:
                result.shift = shift_test(self.baseline_confidence, conf, c.false_alarm,
                                          c.baseline_miss)
                shifted = result.shift.shifted
            update = self.detector.update(est, shifted)
            result.assessment = update.assessment
            result.event = update.event
            result.alert = self._localized_alert(update, result, w, g, sm, sp, start)
        result.fit_seconds = time.perf_counter() - t0
        self.last_estimate = result
        return result

    # -- uncertainty, band, localisation ---------------------------------------------------------
    def _line_noise(self, frf: FrequencyResponse, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-line relative 1-σ of |G| and 1-σ of ∠G (rad), floored at ``noise_floor``."""
        floor = max(float(self.config.noise_floor), 1e-12)
        out = []
        for std in (getattr(frf, "magnitude_std", None), getattr(frf, "phase_std", None)):
            a = (np.full(g.shape, floor) if std is None or np.size(std) != g.size
                 else np.asarray(std, float))
            out.append(np.where(np.isfinite(a), np.maximum(a, floor), floor))
        return out[0], out[1]

    def _order_confidence(self, w: np.ndarray, g: np.ndarray, sm: np.ndarray, sp: np.ndarray,
                          fit: FitResult, start: int) -> OrderConfidence | None:
        c = self.config
        if c.bootstrap_samples <= 0:
            return None
        try:
            with np.errstate(all="ignore"):
                return order_confidence(w, g, sm, sp, n_boot=int(c.bootstrap_samples),
                                        rng=np.random.default_rng(max(0, int(start))),
                                        level=c.confidence_level, fit=fit,
                                        tie_ratio=c.tie_ratio)
        except DATA_FAILURES:
            self.counters["confidence_failures"] += 1
            return None

    def _pool_baseline(self, frf: FrequencyResponse) -> dict | None:
        """The learned baseline's pooled confidence; overlapping windows count by the periods
        of data they span (three one-period windows a quarter period apart: 1.5)."""
        items = self.learning_confidence[: self.config.baseline_estimates]
        if not items or len(items) < self.config.baseline_estimates:
            return None
        span = items[-1][2] - items[0][1] + 1
        window = max(1, self.source.window_samples)
        return pool_confidence([ci for ci, _, _ in items], effective=span / window).as_dict()

    def _choose_band(self, frf: FrequencyResponse, w: np.ndarray, g: np.ndarray) -> None:
        """Search the automatic band on the plan's first window, ``band_fits_per_estimate``
        window fits per estimate (0: all at once), so the search never stalls the stream."""
        c = self.config
        if not c.auto_band or (self._band_tried and self._band_search is None):
            return
        if not self._band_tried:
            self._band_tried = True

            def fit(wb, gb):
                return fit_fractional_model(wb, gb, resolution=c.resolution,
                                            max_order=c.max_order, tie_ratio=c.tie_ratio)

            self._band_search = band_search(w, g, coherence=getattr(frf, "coherence", None),
                                            fit=fit)
        steps = c.band_fits_per_estimate if c.band_fits_per_estimate > 0 else None
        try:
            with np.errstate(all="ignore"):
                while steps is None or steps > 0:
                    next(self._band_search)
                    steps = None if steps is None else steps - 1
        except StopIteration as done:
            self.band, self._band_search = done.value, None
        except DATA_FAILURES:
            self.counters["band_failures"] += 1
            self.band, self._band_search = None, None

    def _localize(self, w: np.ndarray, g: np.ndarray, sm: np.ndarray,
                  sp: np.ndarray) -> Localization | None:
        c = self.config
        if c.network_spec is None:
            return None
        try:
            if self.candidates is None or self.candidates.frequencies.shape != w.shape or \
                    not np.allclose(self.candidates.frequencies, w):
                self.candidates = candidate_set(c.network_spec, w,
                                                pairs=c.localization_pairs)
            with np.errstate(all="ignore"):
                loc = localize(w, g, sm, sp, candidates=self.candidates)
        except DATA_FAILURES:
            self.counters["localization_failures"] += 1
            return None
        self.last_localization = loc
        return loc

    def _localized_alert(self, update: DetectorUpdate, result: EstimateResult, w, g, sm, sp,
                         start: int) -> Alert | None:
        """The detector's alert with the shift test and the localisation; or the update of a
        preliminary one (a window lying entirely after the window where the change was first
        seen, localised again)."""
        alert = update.alert
        if update.event == "cleared":
            self.pending_update = None
            self.last_localization = None
        dt = self.source.sample_period
        window = (self.plan_start_time + start * dt, result.sample_time)
        if update.event == "detected":
            onset_end = int(round((alert.detection_sample_time - self.plan_start_time) / dt))
            loc = self._localize(w, g, sm, sp)
            result.localization = loc
            alert = _classified(alert.with_shift_test(result.shift), loc).with_localization(
                loc, window, preliminary=start <= onset_end)
            self.pending_update = (onset_end, alert) if alert.preliminary else None
            return alert
        if (alert is None and self.pending_update is not None and self.detector.active
                and start > self.pending_update[0]):
            earlier = self.pending_update[1]
            self.pending_update = None
            loc = self._localize(w, g, sm, sp)
            result.localization = loc
            if loc is None:
                return None
            fresh = make_alert(update.assessment, self.detector.baseline,
                               earlier.detection_sample_time, next(self.alert_ids),
                               self.config.network, update_of=earlier.alert_id)
            return _classified(fresh.with_shift_test(result.shift), loc, earlier
                               ).with_localization(loc, window, preliminary=False)
        return alert

    # -- state for diagnostics -----------------------------------------------------------------
    @property
    def active(self) -> bool:
        """A damage is detected (and not cleared)."""
        return bool(self.detector is not None and self.detector.active)


def _band(w) -> str:
    w = np.asarray(w, float)
    return f"{w.min():.4g}…{w.max():.4g} rad/s" if w.size else "(none)"


def _lines_match(lines: np.ndarray, baseline: Baseline) -> bool:
    w = np.sort(np.asarray(lines, float))
    return w.size == baseline.frequencies.size and bool(
        np.allclose(w, baseline.frequencies, rtol=1e-6))


def _same_plan(a, b) -> bool:
    if not (isinstance(a, Multisine) and isinstance(b, Multisine)):
        return type(a) is type(b) and a == b
    return (np.size(a.frequencies) == np.size(b.frequencies)
            and np.allclose(a.frequencies, b.frequencies, rtol=1e-12)
            and np.allclose(a.amplitudes, b.amplitudes, rtol=1e-12)
            and np.allclose(a.phases, b.phases, rtol=1e-12)
            and abs(a.sample_period - b.sample_period) <= 1e-15)


def _same_lines(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    return (a is not None and b is not None and np.size(a) == np.size(b)
            and bool(np.allclose(a, b, rtol=1e-12)))


def _spectrum(w, g, sm, sp) -> OrderSpectrum | None:
    try:
        return order_spectrum(w, g, sm, sp)
    except DATA_FAILURES:
        return None


def _classified(alert: Alert, loc: Localization | None, earlier: Alert | None = None) -> Alert:
    """``alert`` with the kind a decisive localisation names
    (:func:`~fracmon_ros.core.diagnosis.detection.classify_localization`); else, for an update,
    the kind of the alert it refines; else its own (the order signature's)."""
    kind = classify_localization(loc)
    if kind is not None:
        return alert.with_kind(kind, "localization")
    if earlier is not None:
        return alert.with_kind(earlier.kind, earlier.classification_source)
    return alert
