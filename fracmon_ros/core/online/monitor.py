"""The identifier's orchestration on plain arrays: block checks, windows, fit, baseline, alerts.

The ``identifier`` node is a thin shell around :class:`OrderMonitor` (through
:class:`~fracmon_ros.core.online.session.IdentifierSession`): it turns each received
``SampleBlock`` into a :class:`~.block_guard.Block`, calls :meth:`OrderMonitor.push`, and
publishes what comes back (order estimates, damage alerts) and the counters on
``/diagnostics``.  Offline tests and the bag replay call the very same methods.

The monitor only orchestrates; each part is another module's:

* block checks and stream synchronisation (rejections, gaps, producer and sample-clock
  restarts, changes of level): :class:`~.block_guard.BlockGuard`; the monitor restarts the
  windows at a restart, with the transient discarded again, and resumes them at a block after
  a gap;
* the windows and their responses: :mod:`.windows`;
* the configuration, grouped by concept: :mod:`.config`; the records it returns:
  :mod:`.results`;
* the automatic band: :class:`~.band.AutoBand`;
* the alert, from the detector's verdict to its localisation and update:
  :mod:`fracmon_ros.core.diagnosis.pipeline`, called once per assessed estimate.

**Bounded lag.**  :meth:`OrderMonitor.push` = :meth:`~OrderMonitor.ingest` (checks, streaming
FRF: cheap, linear in the samples) + :meth:`~OrderMonitor.estimate` (the fit and its
uncertainty: the expensive part; its cost is in BENCHMARKS.md).  A consumer that cannot keep up
ingests every block and then estimates only the newest completed window (``estimate(keep=1)``):
the older queued windows are *skipped* (counted in ``skipped_windows``; each estimate says how
many were skipped just before it), so the lag from the newest block to its estimate stays one
fit, whatever the load.  Skipping never hides a change: the newest window shows it first, and
the detector's debounce counts the estimates made.  Offline (``push``) nothing is skipped;
``estimate(ends=...)`` estimates exactly the windows a live run did (from its recorded
``window_end_index``), so a replay of a run that skipped gives its results again.

Per estimate, beyond the grid fit (each part switchable in :class:`~.config.MonitorConfig`;
docs/science.md#online-monitoring):

* **confidence intervals** of the dominant, share-weighted mean and continuous orders, by the
  parametric bootstrap of :func:`~fracmon_ros.core.identification.uncertainty.order_confidence`
  (``bootstrap_samples`` replicates of the measured response with its per-line noise, seeded by
  the window's first sample index, so a replay gives the same intervals);
* the **order spectrum** (:func:`~fracmon_ros.core.identification.order_spectrum.order_spectrum`);
* the **automatic band** (:class:`~.band.AutoBand`), chosen once per plan on the first
  estimate and reported with every estimate; the fit itself stays on all excited lines
  (fitting on the chosen band resolved the orders no better in the demo scenarios, delayed the
  dominant-order step of the spring damage by one estimate, and the damage signatures would
  have to follow the band);
* **detection**: the baseline's intervals are pooled (:func:`~.uncertainty.pool_confidence`,
  overlapping windows counted by the periods they span), and every later estimate is tested
  against them with :func:`~.uncertainty.shift_test` (eq. 2 there: design false-alarm
  probability ``false_alarm`` per estimate); its verdict is OR-ed into the threshold detector of
  :class:`~.diagnosis.detection.DamageDetector` (same debounce and hysteresis);
* **the alert** (:class:`~fracmon_ros.core.diagnosis.pipeline.AlertStage`), with the
  **localisation** when the nominal ``network_spec`` is known: the three components whose
  single-damage fit explains the measured response best
  (:func:`~fracmon_ros.core.diagnosis.localization.localize`), a ``preliminary`` one from a
  window that straddles the change, and its update from the first window entirely after it.

The bootstrap is most of an estimate's cost (more on the ladder, whose refits converge slowly),
the automatic band a one-off search of some forty fits: when the stream runs faster than the
estimates, the identifier lags behind it (the queue on ``/diagnostics`` shows it) — the
sample-time results are the same, only later in wall time.
"""

from __future__ import annotations

import time
from collections import Counter, deque
from collections.abc import Collection

import numpy as np

from fracmon_ros.core.diagnosis.alerts import Alert
from fracmon_ros.core.diagnosis.baseline import Baseline, BaselineLearner, Estimate
from fracmon_ros.core.diagnosis.detection import DamageDetector, Signature
from fracmon_ros.core.diagnosis.localization import (
    CandidateSet,
    Localization,
    candidate_set,
    localize,
)
from fracmon_ros.core.diagnosis.pipeline import AlertStage, SampleClock
from fracmon_ros.core.errors import DATA_FAILURES, ConfigurationError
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
from fracmon_ros.core.online.band import AutoBand
from fracmon_ros.core.online.block_guard import REJECT_REASONS, Block, BlockGuard
from fracmon_ros.core.online.config import MonitorConfig
from fracmon_ros.core.online.results import EstimateResult, PushResult
from fracmon_ros.core.online.windows import Window, WindowSource, plan_lines, window_source

Plan = Multisine | SteppedSine | LogChirp
"""The excitation plans the monitor measures on (no plan: :meth:`OrderMonitor.set_unplanned`)."""

__all__ = ["Block", "MonitorConfig", "EstimateResult", "PushResult", "OrderMonitor", "Plan",
           "REJECT_REASONS"]


class OrderMonitor:
    """Streaming identification and damage detection for one network drive point.

    Parameters
    ----------
    config
        The configuration (default: :class:`~.config.MonitorConfig`'s defaults).
    baseline
        A loaded baseline, kept for every plan with its lines; None: learned from the first
        ``baseline_estimates`` estimates.

    Raises
    ------
    ConfigurationError
        ``hops`` below 1.

    Notes
    -----
    Windows of ``window_periods`` excitation periods slide by ``hop`` = ``1/hops`` of a period:
    ``hops`` staggered :class:`~fracmon_ros.core.measurement.frf.StreamingMultisineFRF` streams,
    stream ``j`` on the window grid ``base + D + j·N/hops + p·N`` (``D`` =
    ``discard_periods``·N, ``base`` = the sample where the transient began: 0, or the block
    after a producer restart); the other plans' windows: :mod:`.windows`.
    """

    def __init__(self, config: MonitorConfig | None = None,
                 baseline: Baseline | None = None) -> None:
        self.counters: Counter[str] = Counter()
        config = config or MonitorConfig()
        self.guard = BlockGuard(config.guard, self.counters)
        """Block checks and stream position; its limits are the config's."""
        self.config = config
        self.signatures: list[Signature] | None = None
        self.alerting = AlertStage()
        """The alert pipeline: numbering, preliminary alerts and their updates."""
        if self.config.windows.hops < 1:
            raise ConfigurationError(f"hops = {self.config.windows.hops} must be ≥ 1")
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
        self.learner = self._learner()
        self.detector: DamageDetector | None = (self._detector(baseline)
                                                if baseline is not None else None)
        self.windows: deque[Window] = deque()
        """Completed windows not estimated yet."""
        self.skipped_pending = 0
        """Windows skipped since the last estimate (reported with the next one)."""
        self.last_estimate: EstimateResult | None = None
        self.last_alert: Alert | None = None
        self.last_block_stamp = float("nan")
        self.auto_band = AutoBand()
        """The automatic band of the current plan's lines."""
        self.candidates: CandidateSet | None = None
        """Localisation candidates on the plan's lines."""
        self.learning_confidence: list[tuple[OrderConfidence, int, int]] = []
        self.baseline_confidence = self._confidence_of(baseline)
        """Pooled :class:`~.uncertainty.OrderConfidence` of the baseline (None: no shift test)."""
        self.last_localization: Localization | None = None

    def replay_early(self) -> list[PushResult]:
        """Push the blocks that arrived before the plan (call after :meth:`set_plan`).

        Returns
        -------
        list of PushResult
            One per kept block, in the order received; empty while there is no window source.
        """
        if self.source is None:
            return []
        return [self.push(block) for block in self.guard.take_early()]

    @property
    def config(self) -> MonitorConfig:
        """The configuration in use (:meth:`reconfigure` replaces it)."""
        return self._config

    @config.setter
    def config(self, config: MonitorConfig) -> None:
        self._config = config
        self.guard.limits = config.guard

    @property
    def band(self):
        """The automatic band of the current plan (:class:`~.auto_band.BandChoice`; None: not
        chosen yet, or none)."""
        return self.auto_band.choice

    def reconfigure(self, config: MonitorConfig) -> None:
        """Use ``config`` from now on; a running detector takes its thresholds, debounce and
        hysteresis (:meth:`~.diagnosis.detection.DamageDetector.tune`) and keeps its state.

        Parameters
        ----------
        config
            The new configuration (the block checks take its ``guard`` limits).
        """
        self.config = config
        if self.detector is not None:
            self.detector.tune(**config.detection.detector_options())

    @property
    def expected_index(self) -> int | None:
        """Sample index the next block should start at (None: not known)."""
        return self.guard.expected_index

    # -- set-up --------------------------------------------------------------------------------
    def _learner(self) -> BaselineLearner:
        return BaselineLearner(self.config.detection.baseline_estimates, self.config.network)

    def _detector(self, baseline: Baseline) -> DamageDetector:
        return DamageDetector(baseline, **self.config.detection.detector_options(),
                              signatures=self.signatures)

    def set_signatures(self, signatures) -> None:
        """Classify with these model signatures (:func:`~.diagnosis.model_signatures`).

        Parameters
        ----------
        signatures
            The predicted shifts of the monitored network; None (or empty) for the sign table.
        """
        self.signatures = list(signatures) if signatures else None
        if self.detector is not None:
            self.detector.signatures = self.signatures

    def set_plan(self, plan: Plan, plan_id: int | None = None,
                 start_time: float = 0.0) -> bool:
        """Use an excitation plan (the windows of each kind: :mod:`.windows`).

        Parameters
        ----------
        plan
            A :class:`~fracmon_ros.core.measurement.excitation.Multisine`, ``SteppedSine`` or
            ``LogChirp``.
        plan_id
            Its identity (the same id and plan again: no change).
        start_time
            Sample time of its sample 0 (s).

        Returns
        -------
        bool
            True when this is a new plan: the stream restarts; a baseline (learned or loaded)
            is kept when its lines are the plan's, else a learned one is learned again.

        Raises
        ------
        ConfigurationError
            A loaded baseline whose lines are not the plan's; settings the plan cannot be
            measured with.
        """
        if self.plan is not None:
            same = _same_plan(plan, self.plan)
            if (plan_id is not None and plan_id == self.plan_id and same) or (
                    plan_id is None and same):
                return False
        lines = plan_lines(plan, self.config.windows)
        if self.baseline is not None and not _lines_match(lines, self.baseline):
            if self.fixed_baseline:
                raise ConfigurationError(
                    f"the loaded baseline has {self.baseline.frequencies.size} lines "
                    f"{_band(self.baseline.frequencies)}, the excitation plan "
                    f"{lines.size} lines {_band(lines)}")
            self._relearn()
        if self.plan is None or not _same_lines(lines, self.lines):
            self.auto_band.reset()
            self.candidates = None
        self.plan, self.plan_id, self.plan_start_time = plan, plan_id, float(start_time)
        self.lines = lines
        self.source = window_source(plan, self.config.windows)
        self.guard.start(plan.sample_period)
        self.windows.clear()
        self.counters["plans"] += 1
        return True

    def set_unplanned(self, sample_period: float) -> None:
        """No plan: estimate by H1 with Welch averaging whatever force arrives
        (:class:`~.windows.BroadbandWindows`).

        Parameters
        ----------
        sample_period
            Sample period of the blocks (s); a learned baseline is learned again, a loaded
            one kept.

        Raises
        ------
        ConfigurationError
            Settings that cannot measure blocks of this sample period.
        """
        if self.baseline is not None and not self.fixed_baseline:
            self._relearn()
        self.auto_band.reset()
        self.candidates = None
        self.plan, self.plan_id, self.plan_start_time, self.lines = None, None, 0.0, None
        self.unplanned = True
        self.source = window_source(None, self.config.windows, sample_period)
        self.guard.start(sample_period)
        self.windows.clear()

    def _relearn(self) -> None:
        self.baseline = None
        self.detector = None
        self.learner = self._learner()
        self.learning_confidence = []
        self.baseline_confidence = None
        self.alerting.forget()

    @staticmethod
    def _confidence_of(baseline: Baseline | None) -> OrderConfidence | None:
        if baseline is None or not baseline.confidence:
            return None
        return OrderConfidence.from_dict(baseline.confidence)

    # -- per block -----------------------------------------------------------------------------
    def push(self, block: Block) -> PushResult:
        """Ingest one block and estimate every window it completed (nothing skipped).

        Parameters
        ----------
        block
            The received block.

        Returns
        -------
        PushResult
            The block's verdict (:meth:`ingest`) merged with the estimates of the queued
            windows (:meth:`estimate`); a rejected or deferred block estimates nothing.
        """
        out = self.ingest(block)
        if out.rejected is None and not out.deferred:
            out.merge(self.estimate())
        return out

    def ingest(self, block: Block) -> PushResult:
        """Check one block (:class:`~.block_guard.BlockGuard`) and feed it to the FRF streams;
        the windows it completes are queued for :meth:`estimate`.

        Parameters
        ----------
        block
            The received block.

        Returns
        -------
        PushResult
            The verdict (rejected or deferred, with the reason), else the stream's events, the
            end indices of the windows completed and the windows skipped because more than
            ``max_queued_windows`` are queued.

        Notes
        -----
        A restart (producer, sample clock, level) restarts the window source at the block,
        transient discarded again, and drops the queued windows; a start or a gap resumes it
        at the block.
        """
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

        Parameters
        ----------
        keep
            Estimate only the ``keep`` newest, skip the older ones (a consumer that fell
            behind: ``keep=1``); None: all.
        ends
            Estimate only windows whose last sample index (``window_end_index``) is in it,
            skip the others (reproduce a live run); None: all.

        Returns
        -------
        PushResult
            The estimates, the alerts, the baseline if one was completed, the skip count.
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
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            with np.errstate(all="ignore"):
                fit = fit_fractional_model(w, g, **c.fit.options())
        except DATA_FAILURES:
            self.counters["fit_failures"] += 1
            return None
        clock = SampleClock(self.plan_start_time, self.source.sample_period)
        t_end = clock.time(end - 1)
        sm, sp = self._line_noise(frf, g)
        conf = self._order_confidence(w, g, sm, sp, fit, start)
        spectrum = _spectrum(w, g, sm, sp)
        if self.auto_band.advance(frf, w, g, c.band, c.fit):
            self.counters["band_failures"] += 1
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
            self._learn(result, conf, frf)
        else:
            result.shift = self._shift(conf)
            update = self.detector.update(est, None if result.shift is None
                                          else result.shift.shifted)
            result.assessment, result.event = update.assessment, update.event
            if update.event == "cleared":
                self.last_localization = None
            result.alert, result.localization = self.alerting.step(
                update, self.detector.baseline, result.shift, start, clock,
                lambda: self._localize(w, g, sm, sp), c.network)
        result.fit_seconds = time.perf_counter() - t0
        result.fit_cpu_seconds = time.thread_time() - c0
        self.last_estimate = result
        return result

    def _learn(self, result: EstimateResult, conf: OrderConfidence | None,
               frf: FrequencyResponse) -> None:
        """One more estimate for the baseline (after :meth:`_settle`); the detector starts once
        it is complete."""
        if conf is not None:
            self._settle(conf)
        base = self.learner.add(result.estimate)
        if conf is not None:
            self.learning_confidence.append((conf, result.window_start_index,
                                             result.window_end_index))
        if base is not None:
            base.confidence = self._pool_baseline(frf)
            self.baseline_confidence = self._confidence_of(base)
            self.baseline = base
            self.detector = self._detector(base)
            result.baseline_completed = True

    def _settle(self, conf: OrderConfidence) -> None:
        """Drop the oldest learning estimates that the shift test finds shifted from ``conf``,
        the newest, at most ``baseline_settle`` in all.

        The first windows after a start still hold the network's transient (the coverage
        tree's slowest mode decays with a 16 s time constant: one discarded period of a 18 s
        multisine leaves a third of it), which biases the first estimates towards the
        transient's direction; a baseline averaged over them is shifted from the settled
        network, and the detector then alarms on every healthy formation once the transient
        has gone (a WARN ``unknown`` on every one of 100 healthy formations at 1×, mean order
        0.484 → 0.499).  Each dropped estimate is counted (``baseline_settling_drops``)."""
        d = self.config.detection
        while (self.learning_confidence and self.learner.dropped < d.baseline_settle
               and len(self.learning_confidence) == len(self.learner.estimates)):
            first = self.learning_confidence[0][0]
            if not shift_test(first, conf, d.false_alarm, d.baseline_miss).shifted:
                return
            self.learning_confidence.pop(0)
            self.learner.drop_first()
            self.counters["baseline_settling_drops"] += 1

    # -- uncertainty and localisation ------------------------------------------------------------
    def _line_noise(self, frf: FrequencyResponse, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-line relative 1-σ of |G| and 1-σ of ∠G (rad), floored at ``noise_floor``."""
        floor = max(float(self.config.bootstrap.noise_floor), 1e-12)
        out = []
        for std in (getattr(frf, "magnitude_std", None), getattr(frf, "phase_std", None)):
            a = (np.full(g.shape, floor) if std is None or np.size(std) != g.size
                 else np.asarray(std, float))
            out.append(np.where(np.isfinite(a), np.maximum(a, floor), floor))
        return out[0], out[1]

    def _order_confidence(self, w: np.ndarray, g: np.ndarray, sm: np.ndarray, sp: np.ndarray,
                          fit: FitResult, start: int) -> OrderConfidence | None:
        b = self.config.bootstrap
        if b.bootstrap_samples <= 0:
            return None
        try:
            with np.errstate(all="ignore"):
                return order_confidence(w, g, sm, sp, n_boot=int(b.bootstrap_samples),
                                        rng=np.random.default_rng(max(0, int(start))),
                                        level=b.confidence_level, fit=fit,
                                        tie_ratio=self.config.fit.tie_ratio)
        except DATA_FAILURES:
            self.counters["confidence_failures"] += 1
            return None

    def _shift(self, conf: OrderConfidence | None) -> ShiftDecision | None:
        """The shift test against the baseline's pooled confidence (None: either is missing)."""
        if self.baseline_confidence is None or conf is None:
            return None
        d = self.config.detection
        return shift_test(self.baseline_confidence, conf, d.false_alarm, d.baseline_miss)

    def _pool_baseline(self, frf: FrequencyResponse) -> dict | None:
        """The learned baseline's pooled confidence; overlapping windows count by the periods
        of data they span (three one-period windows a quarter period apart: 1.5)."""
        n = self.config.detection.baseline_estimates
        items = self.learning_confidence[:n]
        if not items or len(items) < n:
            return None
        span = items[-1][2] - items[0][1] + 1
        window = max(1, self.source.window_samples)
        return pool_confidence([ci for ci, _, _ in items], effective=span / window).as_dict()

    def _localize(self, w: np.ndarray, g: np.ndarray, sm: np.ndarray,
                  sp: np.ndarray) -> Localization | None:
        loc_settings = self.config.localization
        if loc_settings.network_spec is None:
            return None
        try:
            if self.candidates is None or self.candidates.frequencies.shape != w.shape or \
                    not np.allclose(self.candidates.frequencies, w):
                self.candidates = candidate_set(loc_settings.network_spec, w,
                                                pairs=loc_settings.localization_pairs)
            with np.errstate(all="ignore"):
                loc = localize(w, g, sm, sp, candidates=self.candidates)
        except DATA_FAILURES:
            self.counters["localization_failures"] += 1
            return None
        self.last_localization = loc
        return loc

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
