"""What the monitor produces per window and per block: plain records, no science imported.

:class:`EstimateResult` (one identified window) and :class:`PushResult` (what one block
produced) are read by the ROS layer (``fracmon_ros.ros.topics`` turns them into messages) and by
nodes that never estimate, so this module imports only numpy and the standard library at run
time; the types of their fields are imported for annotations only.  The received
:class:`~.block_guard.Block` is as light and is re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fracmon_ros.core.online.block_guard import Block, BlockVerdict

if TYPE_CHECKING:  # annotations only (the fit, the uncertainty and the localisation need scipy)
    from fracmon_ros.core.diagnosis.alerts import Alert
    from fracmon_ros.core.diagnosis.baseline import Baseline, Estimate
    from fracmon_ros.core.diagnosis.detection import Assessment
    from fracmon_ros.core.diagnosis.localization import Localization
    from fracmon_ros.core.identification.auto_band import BandChoice
    from fracmon_ros.core.identification.fit import FitResult
    from fracmon_ros.core.identification.order_spectrum import OrderSpectrum
    from fracmon_ros.core.identification.uncertainty import OrderConfidence, ShiftDecision
    from fracmon_ros.core.measurement.frf import FrequencyResponse

__all__ = ["Block", "EstimateResult", "PushResult"]


@dataclass
class EstimateResult:
    """One identified window.

    Attributes
    ----------
    fit
        The fit.
    frf
        The frequency response the fit was made to.
    estimate
        What diagnosis takes of it.
    window_start_index, window_end_index
        The window's samples.
    sample_time
        Sample time of the last sample of the window (s).
    periods_averaged
        Periods (dwells, sweeps, segments) averaged.
    model
        The fitted model, as text.
    baseline_ready
        A baseline existed when this estimate was made (it was assessed against it).
    assessment, alert, event
        The detector's assessment, the alert raised and the event (``"detected"``,
        ``"cleared"``), if any.
    baseline_completed
        This estimate completed the baseline.
    skipped_before
        Completed windows skipped just before this one (the consumer fell behind).
    fit_seconds, fit_cpu_seconds
        Wall time, and CPU time of the thread that did it, of the fit and of the uncertainty,
        spectrum, band and localisation work (in a process of many threads, as a formation
        host, the wall time also holds the waits for the GIL and for a core).
    confidence, spectrum, shift, band, localization
        Confidence of the orders, order spectrum, shift test, automatic band and localisation,
        each None when not made.
    """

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
    fit_cpu_seconds: float = 0.0
    """The same work's CPU time (``time.thread_time``: this thread's)."""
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
        """The local orders of the :attr:`spectrum` at the fit's lines.

        Returns
        -------
        tuple of ndarray
            ``(phase order, slope order)``, both sorted by frequency; NaN where the window has no
            order spectrum.
        """
        if self.spectrum is None:
            nan = np.full(np.size(self.fit.frequencies), np.nan)
            return nan, nan
        return self.spectrum.phase_order, self.spectrum.slope_order


@dataclass
class PushResult(BlockVerdict):
    """What one block produced (deferred blocks: see :meth:`OrderMonitor.replay_early`).

    Attributes
    ----------
    estimates, alerts
        The estimates made and alerts raised.
    baseline
        Set when the baseline was completed by this block.
    skipped
        Completed windows skipped (not estimated) by this call.
    completed
        End indices (exclusive) of the windows this block completed (:meth:`ingest`).
    """

    estimates: list[EstimateResult] = field(default_factory=list)
    alerts: list[Alert] = field(default_factory=list)
    baseline: Baseline | None = None
    """Set when the baseline was completed by this block."""
    skipped: int = 0
    """Completed windows skipped (not estimated) by this call."""
    completed: list[int] = field(default_factory=list)
    """End indices (exclusive) of the windows this block completed (:meth:`ingest`)."""

    def merge(self, other: PushResult) -> PushResult:
        """``self`` with the estimates, alerts, events and skips of ``other`` appended.

        Parameters
        ----------
        other
            A later result.

        Returns
        -------
        PushResult
            ``self``.
        """
        self.estimates += other.estimates
        self.alerts += other.alerts
        self.events += other.events
        self.baseline = other.baseline if other.baseline is not None else self.baseline
        self.skipped += other.skipped
        return self
