"""The identifier's configuration, grouped by what each part configures.

:class:`MonitorConfig` holds one settings record per concept:

==================  ===========================  =============================================
``windows``         :class:`WindowSettings`      how the windows are measured (transient,
                                                 length, hop, hold; chirp bands; no-plan H1)
``fit``             :class:`FitSettings`         the order grid of the fit
``bootstrap``       :class:`BootstrapSettings`   the confidence intervals
``band``            :class:`BandSettings`        the automatic band
``detection``       :class:`DetectionSettings`   baseline, thresholds, debounce, shift test
``localization``    :class:`LocalizationSettings`  the nominal network and its candidates
``guard``           :class:`~.block_guard.GuardLimits`  the limits of the block checks
==================  ===========================  =============================================

plus the network's name and the queue length.  Every leaf field is named as the identifier
node's ROS parameter it comes from (docs/ros_interface.md), and the names are unique across the
groups, so :meth:`MonitorConfig.of` builds a configuration from flat parameter values and
:meth:`MonitorConfig.flat` gives them back.  It imports no science (the standard library and
the block checks' limits only).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

from fracmon_ros.core.online.block_guard import GuardLimits

if TYPE_CHECKING:  # annotations only: the network specs pull in numpy and the admittances
    from fracmon_ros.core.networks.ladder import LadderSpec
    from fracmon_ros.core.networks.tree import TreeSpec

__all__ = ["BandSettings", "BootstrapSettings", "DetectionSettings", "FitSettings",
           "LocalizationSettings", "MonitorConfig", "WindowSettings"]


@dataclass(frozen=True)
class WindowSettings:
    """How the window sources (:mod:`.windows`) measure the response.

    Attributes
    ----------
    discard_periods
        Periods discarded after a (re)start (the transient).
    window_periods
        Excitation periods averaged per window.
    hops
        Estimates per excitation period (sliding window hop = period / hops).
    hold
        Hold correction of the FRF (the simulator's hold); None for none.
    chirp_bands_per_decade
        Log-chirp plans: log-spaced bands per decade the response is reported on.
    unplanned_segment_samples, unplanned_segments
        No-plan mode: samples per Welch segment, and segments per window (50 % overlap).
    unplanned_min_coherence
        No-plan mode: least coherence of a fitted line in the first window.
    unplanned_max_drop_db
        No-plan mode: fitted lines lie at most this far below the median excited line (dB).
    unplanned_lines_per_decade
        No-plan mode: lines kept per decade (log thinning).
    unplanned_band
        No-plan mode: only lines inside (low, high) rad/s; None: wherever they pass.
    """

    discard_periods: float = 1.0
    """Periods discarded after a (re)start: after half a period the transient still biases the
    lines by ~0.1 % (several σ at 40 dB), after one period by ~0.005 %."""
    window_periods: int = 1
    """Excitation periods averaged per window."""
    hops: int = 4
    """Estimates per excitation period (sliding window hop = period / hops)."""
    hold: str | None = "foh"
    """Hold correction of the FRF (the simulator's hold); None for none."""
    chirp_bands_per_decade: int = 10
    """Log-chirp plans: the response is reported on this many log-spaced bands per decade."""
    unplanned_segment_samples: int = 8192
    """No-plan mode: samples per Welch segment (the resolution 2π/(L Δt) must resolve the
    lowest frequency of interest: 0.077 rad/s at 8192 × 0.01 s)."""
    unplanned_segments: int = 8
    """No-plan mode: segments per window (50 % overlapped: 2·8 − 1 = 15 averages)."""
    unplanned_min_coherence: float = 0.9
    """No-plan mode: least coherence of a fitted line in the first window."""
    unplanned_max_drop_db: float = 20.0
    """No-plan mode: fitted lines lie at most this far below the median excited line."""
    unplanned_lines_per_decade: int = 10
    """No-plan mode: lines kept per decade (log thinning)."""
    unplanned_band: tuple[float, float] | None = None
    """No-plan mode: only lines inside (low, high) rad/s (low 0 or high ∞: that side open);
    None: wherever they pass."""


@dataclass(frozen=True)
class FitSettings:
    """The order grid of :func:`~fracmon_ros.core.identification.fit.fit_fractional_model`.

    Attributes
    ----------
    resolution
        Grid step of the orders (a fraction, as text).
    max_order
        Highest order of the grid (as text).
    tie_ratio
        Orders whose share is within this ratio of the largest are dominant too.
    """

    resolution: str = "1/6"
    """Grid step of the orders."""
    max_order: str = "13/6"
    """Highest order of the grid."""
    tie_ratio: float = 0.8
    """Orders whose share is within this ratio of the largest are dominant too."""

    def options(self) -> dict[str, Any]:
        """The keyword arguments of the fit (and of the fits the signatures are made with).

        Returns
        -------
        dict
            ``resolution``, ``max_order`` and ``tie_ratio``.
        """
        return {"resolution": self.resolution, "max_order": self.max_order,
                "tie_ratio": self.tie_ratio}


@dataclass(frozen=True)
class BootstrapSettings:
    """The parametric bootstrap of the confidence intervals
    (:func:`~fracmon_ros.core.identification.uncertainty.order_confidence`).

    Attributes
    ----------
    bootstrap_samples
        Replicates per estimate (0: none; else ≥ 10).
    confidence_level
        Level of the intervals.
    noise_floor
        Lower bound of the per-line relative noise 1-σ of the intervals and the localisation.
    """

    bootstrap_samples: int = 100
    """Replicates per estimate for the confidence intervals and the shift test (0: none — NaN
    intervals, threshold detector only; else ≥ 10)."""
    confidence_level: float = 0.9
    """Level of the intervals."""
    noise_floor: float = 1e-4
    """Lower bound of the per-line relative noise 1-σ used for the intervals and the
    localisation: the noise-bin estimate is itself uncertain, a noise-free simulation has none,
    and it does not see the residual transient."""


@dataclass(frozen=True)
class BandSettings:
    """The automatic band (:func:`~fracmon_ros.core.identification.auto_band.band_search`).

    Attributes
    ----------
    auto_band
        Choose (and report) the band where the dominant order is clearest, once per plan.
    band_fits_per_estimate
        Window fits of the band search done with each estimate (0: all at the first one).
    """

    auto_band: bool = True
    """Choose (and report) the band where the dominant order is clearest, once per plan."""
    band_fits_per_estimate: int = 0
    """Window fits of the band search done with each estimate (0: the whole search at the
    first estimate; the identifier node spreads it, so its latency stays about one estimate:
    the band is then reported from a later estimate on)."""


@dataclass(frozen=True)
class DetectionSettings:
    """The baseline and the detector (:class:`~fracmon_ros.core.diagnosis.detection.DamageDetector`,
    :func:`~fracmon_ros.core.identification.uncertainty.shift_test`).

    Attributes
    ----------
    baseline_estimates
        Estimates averaged into the learned baseline.
    baseline_settle
        Estimates at most dropped from the start of the baseline while the response settles.
    dominant_threshold, mean_threshold, n_sigma, debounce, clear_ratio, magnitude_deadband_db
        The detector's parameters of the same names
        (:class:`~fracmon_ros.core.diagnosis.detection.DamageDetector`): shift of the dominant
        order that counts as a change, floor of the mean-order threshold, its least number of
        baseline standard deviations, consecutive estimates to change the state, the
        hysteresis of clearing, and the magnitude dead band (dB).
    false_alarm
        Design false-alarm probability per estimate of the shift test.
    baseline_miss
        Probability that the baseline is further off than the shift test allows for.
    """

    baseline_estimates: int = 3
    """Estimates averaged into the learned baseline."""
    baseline_settle: int = 0
    """Estimates at most dropped from the start of the baseline while the response settles: a
    learning estimate that the shift test finds shifted from the newest one is dropped (the
    transient of the start, not yet decayed, is not the healthy network); 0: none.  For
    excitation periods not much longer than the network's slowest time constant, where the
    discarded periods leave part of the transient in the first windows."""
    dominant_threshold: float = 0.1
    mean_threshold: float = 0.05
    n_sigma: float = 4.0
    debounce: int = 2
    clear_ratio: float = 0.5
    magnitude_deadband_db: float = 0.5
    false_alarm: float = 1e-4
    """Design false-alarm probability per estimate of the shift test."""
    baseline_miss: float = 0.01
    """Probability that the baseline is further off than the shift test allows for."""

    def detector_options(self) -> dict[str, Any]:
        """The keyword arguments of the detector (and of its
        :meth:`~fracmon_ros.core.diagnosis.detection.DamageDetector.tune`).

        Returns
        -------
        dict
            ``dominant_threshold``, ``mean_threshold``, ``n_sigma``, ``debounce``,
            ``clear_ratio`` and ``magnitude_deadband_db``.
        """
        return {"dominant_threshold": self.dominant_threshold,
                "mean_threshold": self.mean_threshold, "n_sigma": self.n_sigma,
                "debounce": self.debounce, "clear_ratio": self.clear_ratio,
                "magnitude_deadband_db": self.magnitude_deadband_db}


@dataclass(frozen=True)
class LocalizationSettings:
    """The localisation of alerts (:func:`~fracmon_ros.core.diagnosis.localization.localize`).

    Attributes
    ----------
    network_spec
        The nominal network; None: no localisation.
    localization_pairs
        Ladder: candidate pairs 1 … this.
    """

    network_spec: TreeSpec | LadderSpec | None = None
    """The nominal network: alerts then carry the localisation; None for none."""
    localization_pairs: int = 50
    """Ladder: candidate pairs 1 … this."""


_GROUPS = (("windows", WindowSettings), ("fit", FitSettings), ("bootstrap", BootstrapSettings),
           ("band", BandSettings), ("detection", DetectionSettings),
           ("localization", LocalizationSettings), ("guard", GuardLimits))


@dataclass
class MonitorConfig:
    """The configuration of an :class:`~.monitor.OrderMonitor` (module docstring).

    Attributes
    ----------
    network
        The network's name in messages and on ``/diagnostics``.
    max_queued_windows
        Completed windows kept for :meth:`~.monitor.OrderMonitor.estimate`.
    windows, fit, bootstrap, band, detection, localization, guard
        The settings of each concept (the table of the module docstring).
    """

    network: str = ""
    """The network's name in messages and on ``/diagnostics``."""
    max_queued_windows: int = 64
    """Completed windows kept for :meth:`~.monitor.OrderMonitor.estimate`; older ones are
    skipped."""
    windows: WindowSettings = field(default_factory=WindowSettings)
    fit: FitSettings = field(default_factory=FitSettings)
    bootstrap: BootstrapSettings = field(default_factory=BootstrapSettings)
    band: BandSettings = field(default_factory=BandSettings)
    detection: DetectionSettings = field(default_factory=DetectionSettings)
    localization: LocalizationSettings = field(default_factory=LocalizationSettings)
    guard: GuardLimits = field(default_factory=GuardLimits)

    @classmethod
    def of(cls, **values: Any) -> MonitorConfig:
        """A configuration from flat field names (the identifier's parameter names).

        Parameters
        ----------
        **values
            Leaf fields by name (``hops=2``, ``bootstrap_samples=0``, ``network="tree7"``…);
            the others keep their defaults.

        Returns
        -------
        MonitorConfig
            Each value in its group.

        Raises
        ------
        TypeError
            A name that is no field of any group.
        """
        groups = {}
        for group, kind in _GROUPS:
            names = [f.name for f in fields(kind) if f.name in values]
            groups[group] = kind(**{name: values.pop(name) for name in names})
        return cls(**values, **groups)

    def flat(self) -> dict[str, Any]:
        """Every leaf field by name (the inverse of :meth:`of`).

        Returns
        -------
        dict
            Field name → value, ``network`` and ``max_queued_windows`` first, then each
            group's fields.
        """
        out: dict[str, Any] = {"network": self.network,
                               "max_queued_windows": self.max_queued_windows}
        for group, kind in _GROUPS:
            settings = getattr(self, group)
            out.update({f.name: getattr(settings, f.name) for f in fields(kind)})
        return out
