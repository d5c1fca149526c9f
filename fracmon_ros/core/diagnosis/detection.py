"""Diagnosis: is the identified fractional order still the healthy one, and if not, what changed?

A :class:`~fracmon_ros.core.diagnosis.baseline.Baseline` is learned from the first estimates of a
healthy run (:mod:`~fracmon_ros.core.diagnosis.baseline`). A :class:`DamageDetector` compares every
later estimate against it: a change is *detected* when the dominant order has moved by at least
``dominant_threshold`` or the mean order by at least ``max(mean_threshold, n_sigma·σ_mean)`` in
``debounce`` consecutive estimates, and *cleared* again only when both shifts stay below
``clear_ratio`` times their thresholds for ``debounce`` consecutive estimates (hysteresis: a shift
hovering at a threshold does not chatter). A second verdict per estimate (the identifier's
uncertainty-based :func:`~fracmon_ros.core.identification.uncertainty.shift_test`) can be OR-ed in
(``update(estimate, shifted)``): it counts as beyond the thresholds, and clearing then needs it
False too.

Classification (:func:`classify_damage`) uses the sign of the order shift and of the mean change of
``|G|`` over the band in dB (weakening makes the network more compliant: ``|G|`` up).  The signs
come from the coverage tree itself (7 layers, k = 2, b = 1, band 10^−0.8 … 10^1.6 rad/s; checked in
``test/core/diagnosis/test_diagnosis.py`` by fitting ``tree_compliance`` for the first spring and
damper at ×0.1
and ×10):

==============  ===========  ===============  ==========================================
kind            order shift  magnitude shift  tree, first component
==============  ===========  ===============  ==========================================
stiffness loss  up           up (> 0 dB)      ``k₁₁ ×0.1``: 1/2 → 2/3, +4.4 dB
damping loss    down         up               ``b₁₁ ×0.1``: 1/2 → 1/3, +4.8 dB
stiffening      up           down (< 0 dB)    ``k₁₁ ×10``: mean order +0.05, −3.1 dB
damping incr.   down         down             ``b₁₁ ×10``: mean order −0.06, −2.9 dB
==============  ===========  ===============  ==========================================

Note that *strengthening* a component moves the order the same way as weakening it: the half-order
balance of a tree needs spring and damper admittances of equal weight, and a spring much stiffer
(or much softer) than its damper leaves the damper branch (order 1 in admittance) in charge, which
raises the compliance order, while an extreme damper leaves the spring branch (order 0) in charge.
The magnitude separates weakening from strengthening.

The detector only decides *that* the state changed (:class:`DetectorUpdate`: the event and the
sample time where the change was first seen); the alert is built from that by the alert pipeline
(:mod:`~fracmon_ros.core.diagnosis.pipeline`), which also holds the second classification, read
off a decisive localisation.

Everything here is plain Python/numpy; the identifier node calls exactly these functions.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from fracmon_ros.core.diagnosis.baseline import Baseline, Estimate
from fracmon_ros.core.diagnosis.kinds import (
    KIND_DAMPING_INCREASE,
    KIND_DAMPING_LOSS,
    KIND_NAMES,
    KIND_STIFFENING,
    KIND_STIFFNESS_LOSS,
    KIND_UNKNOWN,
)
from fracmon_ros.core.errors import ConfigurationError

__all__ = [
    "Assessment", "DetectorUpdate", "DamageDetector", "classify_damage", "severity_of",
    "Signature", "model_signatures",
]


@dataclass(frozen=True)
class Signature:
    """Predicted (order shift, magnitude shift) of one kind of change of a known network.

    Attributes
    ----------
    kind
        The kind code.
    component
        The change the prediction is for, in damage syntax (e.g. ``spring:1:1=0.1``).
    order_shift
        Predicted order shift.
    magnitude_shift_db
        Predicted change of ``|G|`` (dB).
    """

    kind: int
    component: str
    """The change the prediction is for, in damage syntax (e.g. ``spring:1:1=0.1``)."""
    order_shift: float
    magnitude_shift_db: float


ORDER_SCALE = 0.1
"""Scale of an order shift against ``MAGNITUDE_SCALE_DB`` when comparing with signatures."""
MAGNITUDE_SCALE_DB = 3.0


def classify_damage(order_shift: float, magnitude_shift_db: float,
                    order_deadband: float = 0.0, magnitude_deadband_db: float = 0.5,
                    signatures: Sequence[Signature] | None = None) -> int:
    """The kind of change from the order shift and the magnitude shift (dB).

    Without ``signatures``: the sign table of the module docstring (the coverage tree's).  With
    ``signatures`` (predicted by :func:`model_signatures` for the monitored network): among the
    signatures whose magnitude shift has the measured sign (weakening raises ``|G|`` in every
    passive network), the nearest in ``(Δq/0.1, ΔdB/3)``.  The sign table does not hold for every
    formation — on the 1000-vehicle ladder a weaker first spring *lowers* the order — so the
    identifier uses the signatures of its network model when it has one.

    Parameters
    ----------
    order_shift
        Signed order shift against the baseline (:meth:`DamageDetector.assess`).
    magnitude_shift_db
        Mean change of ``|G|`` over the band (dB).
    order_deadband, magnitude_deadband_db
        Shifts within ± these name no kind.
    signatures
        Predicted shifts of the monitored network (:func:`model_signatures`); None: the sign
        table.

    Returns
    -------
    int
        The kind code (:mod:`.kinds`); ``KIND_UNKNOWN`` when a shift is NaN or within its dead
        band.

    Notes
    -----
    Signatures are compared in the scaled distance
    ``hypot((Δq − Δq_s)/ORDER_SCALE, (ΔdB − ΔdB_s)/MAGNITUDE_SCALE_DB)``; the sign table comes
    from fitting ``tree_compliance`` of the coverage tree (Leyden 2018, ch. 4) for the first
    spring and damper at ×0.1 and ×10.
    """
    if not (math.isfinite(order_shift) and math.isfinite(magnitude_shift_db)):
        return KIND_UNKNOWN
    if abs(order_shift) <= order_deadband or abs(magnitude_shift_db) <= magnitude_deadband_db:
        return KIND_UNKNOWN
    if signatures:
        same_side = [s for s in signatures if math.isfinite(s.magnitude_shift_db)
                     and math.isfinite(s.order_shift)
                     and (s.magnitude_shift_db > 0) == (magnitude_shift_db > 0)]
        if same_side:
            best = min(same_side, key=lambda s: math.hypot(
                (s.order_shift - order_shift) / ORDER_SCALE,
                (s.magnitude_shift_db - magnitude_shift_db) / MAGNITUDE_SCALE_DB))
            return best.kind
    if magnitude_shift_db > 0:
        return KIND_STIFFNESS_LOSS if order_shift > 0 else KIND_DAMPING_LOSS
    return KIND_STIFFENING if order_shift > 0 else KIND_DAMPING_INCREASE


def severity_of(dominant_shift: float, mean_shift: float, magnitude_shift: float) -> float:
    """Severity 0 … 1: ``min(1, max(|Δq_dom|, |Δq_mean|)/0.5 + |ΔdB|/12)``.

    Parameters
    ----------
    dominant_shift, mean_shift
        Shifts of the dominant and the share-weighted mean order (NaN counts as 0).
    magnitude_shift
        Shift of ``|G|`` (dB; NaN counts as 0).

    Returns
    -------
    float
        The severity in [0, 1].

    Notes
    -----
    Scaled so that one grid step of the dominant order (1/6) with ~4 dB (the first tree spring at
    10 %) is ≈ 0.7, and a shift of 1/2 in order or 12 dB in magnitude alone is 1 (a project
    convention; alerts from 0.5 on are ERROR, :func:`~.pipeline.make_alert`).
    """
    dq = max(abs(dominant_shift) if math.isfinite(dominant_shift) else 0.0,
             abs(mean_shift) if math.isfinite(mean_shift) else 0.0)
    db = abs(magnitude_shift) if math.isfinite(magnitude_shift) else 0.0
    return float(min(1.0, dq / 0.5 + db / 12.0))


@dataclass(frozen=True)
class Assessment:
    """One estimate compared with the baseline.

    Attributes
    ----------
    sample_time
        Sample time of the estimate (s).
    dominant_order, mean_order
        The estimate's dominant and share-weighted mean order.
    dominant_shift, mean_shift
        Their shifts against the baseline.
    order_shift
        Signed order shift used for classification: the dominant shift if the dominant order
        moved, else the mean-order shift.
    magnitude_shift_db
        Mean change of ``|G|`` over the band (dB).
    exceeded
        Beyond the detection thresholds.
    below_clear
        Below the clearing thresholds (hysteresis).
    kind
        The kind code (:func:`classify_damage`).
    severity
        0 … 1 (:func:`severity_of`).
    """

    sample_time: float
    dominant_order: float
    mean_order: float
    dominant_shift: float
    mean_shift: float
    order_shift: float
    """Signed order shift used for classification: the dominant shift if the dominant order moved,
    else the mean-order shift."""
    magnitude_shift_db: float
    exceeded: bool
    """Beyond the detection thresholds."""
    below_clear: bool
    """Below the clearing thresholds (hysteresis)."""
    kind: int
    severity: float

    @property
    def kind_name(self) -> str:
        """Name of :attr:`kind`."""
        return KIND_NAMES[self.kind]


@dataclass(frozen=True)
class DetectorUpdate:
    """Result of :meth:`DamageDetector.update`: the assessment and whether the state changed.

    Attributes
    ----------
    assessment
        The estimate against the baseline.
    active
        A change is detected (and not cleared) after this estimate.
    event
        ``"detected"`` or ``"cleared"`` when the state changed with this estimate, else None.
    onset_time
        With an event: sample time of the first estimate of the debounce streak that changed the
        state (where the change, or the return, was first seen); else NaN.
    """

    assessment: Assessment
    active: bool
    """A change is detected (and not cleared) after this estimate."""
    event: str | None
    """``"detected"`` or ``"cleared"`` when the state changed with this estimate, else None."""
    onset_time: float = math.nan
    """With an event: sample time of the first estimate of the debounce streak that changed
    the state (where the change, or the return, was first seen); else NaN."""


class DamageDetector:
    """Debounced threshold detector of order shifts against a :class:`Baseline`.

    Parameters
    ----------
    baseline
        The healthy reference.
    dominant_threshold
        Shift of the dominant order that counts as a change (> 0).
    mean_threshold
        Floor of the mean-order threshold (> 0).
    n_sigma
        The mean-order threshold is at least ``n_sigma`` baseline standard deviations.
    debounce
        Consecutive estimates needed to change the state (≥ 1).
    clear_ratio
        Hysteresis: clearing needs both shifts below this fraction of their thresholds
        (in (0, 1]).
    magnitude_deadband_db
        Magnitude shifts within ± this classify as unknown.
    signatures
        Predicted shifts of the monitored network (:func:`model_signatures`); None: the sign
        table of the module docstring.

    Raises
    ------
    ConfigurationError
        A threshold, the debounce or the ratio out of its range.

    Notes
    -----
    Detection: ``|Δq_dom| ≥ θ_dom`` or ``|Δq_mean| ≥ max(θ_mean, n_σ·σ_mean)`` in ``debounce``
    consecutive estimates; clearing: both below ``clear_ratio`` times their thresholds in
    ``debounce`` consecutive estimates (docs/science.md#online-monitoring).
    """

    def __init__(self, baseline: Baseline, dominant_threshold: float = 0.1,
                 mean_threshold: float = 0.05, n_sigma: float = 4.0, debounce: int = 2,
                 clear_ratio: float = 0.5, magnitude_deadband_db: float = 0.5,
                 signatures: Sequence[Signature] | None = None) -> None:
        if dominant_threshold <= 0 or mean_threshold <= 0:
            raise ConfigurationError("detection thresholds must be positive")
        if debounce < 1:
            raise ConfigurationError(f"debounce {debounce} must be ≥ 1")
        if not 0 < clear_ratio <= 1:
            raise ConfigurationError(f"clear_ratio {clear_ratio} must be in (0, 1]")
        if n_sigma < 0 or magnitude_deadband_db < 0:
            raise ConfigurationError("n_sigma and magnitude_deadband_db must be non-negative")
        self.baseline = baseline
        self.tune(dominant_threshold, mean_threshold, n_sigma, debounce, clear_ratio,
                  magnitude_deadband_db)
        self.signatures = list(signatures) if signatures else None
        self.active = False
        self.streak: list[Assessment] = []
        self.detections = 0
        self.last: Assessment | None = None

    def tune(self, dominant_threshold: float, mean_threshold: float, n_sigma: float,
             debounce: int, clear_ratio: float, magnitude_deadband_db: float) -> None:
        """New thresholds, debounce and hysteresis (the node's run-time parameters); the
        detection state and the streak are kept.

        Parameters
        ----------
        dominant_threshold, mean_threshold, n_sigma, debounce, clear_ratio, magnitude_deadband_db
            As for the constructor (not checked again).
        """
        self.dominant_threshold = float(dominant_threshold)
        self.mean_threshold_floor = float(mean_threshold)
        self.n_sigma = float(n_sigma)
        self.debounce = int(debounce)
        self.clear_ratio = float(clear_ratio)
        self.magnitude_deadband_db = float(magnitude_deadband_db)

    @property
    def mean_threshold(self) -> float:
        """The mean-order threshold ``max(mean_threshold, n_sigma·σ_mean)``."""
        return max(self.mean_threshold_floor, self.n_sigma * self.baseline.mean_order_std)

    def assess(self, estimate: Estimate, shifted: bool | None = None) -> Assessment:
        """Compare one estimate with the baseline (no state change).

        Parameters
        ----------
        estimate
            The estimate.
        shifted
            The verdict of a second test (the identifier's uncertainty-based
            :func:`~fracmon_ros.core.identification.uncertainty.shift_test`), OR-ed into the
            detection; when given, clearing also needs it False.  None: thresholds only.

        Returns
        -------
        Assessment
            The shifts, whether they exceed the thresholds or lie below the clearing ones,
            the kind (:func:`classify_damage`) and the severity (:func:`severity_of`).

        Notes
        -----
        The order shift classified is the dominant one when ``|Δq_dom| ≥ θ_dom``, else the
        mean-order shift; the magnitude shift is
        :meth:`~fracmon_ros.core.diagnosis.baseline.Baseline.magnitude_shift_db`.
        """
        b = self.baseline
        dom_shift = estimate.dominant_order - b.dominant_order
        mean_shift = estimate.mean_order - b.mean_order
        mag = b.magnitude_shift_db(estimate)
        exceeded = (abs(dom_shift) >= self.dominant_threshold
                    or abs(mean_shift) >= self.mean_threshold)
        below = (abs(dom_shift) < self.clear_ratio * self.dominant_threshold
                 and abs(mean_shift) < self.clear_ratio * self.mean_threshold)
        if shifted is not None:
            exceeded = exceeded or bool(shifted)
            below = below and not shifted
        order_shift = dom_shift if abs(dom_shift) >= self.dominant_threshold else mean_shift
        kind = classify_damage(order_shift, mag, magnitude_deadband_db=self.magnitude_deadband_db,
                               signatures=self.signatures)
        return Assessment(float(estimate.sample_time), float(estimate.dominant_order),
                          float(estimate.mean_order), float(dom_shift), float(mean_shift),
                          float(order_shift), float(mag), bool(exceeded), bool(below), kind,
                          severity_of(dom_shift, mean_shift, mag))

    def update(self, estimate: Estimate, shifted: bool | None = None) -> DetectorUpdate:
        """Assess one estimate and advance the debounce/hysteresis state.

        Parameters
        ----------
        estimate, shifted
            As in :meth:`assess`.

        Returns
        -------
        DetectorUpdate
            The assessment, the state after it and the event (with the sample time where the
            streak that caused it began) when the state changed.
        """
        a = self.assess(estimate, shifted)
        self.last = a
        flips = a.below_clear if self.active else a.exceeded
        self.streak = self.streak + [a] if flips else []
        if len(self.streak) < self.debounce:
            return DetectorUpdate(a, self.active, None)
        onset = self.streak[0].sample_time
        self.streak = []
        self.active = not self.active
        if self.active:
            self.detections += 1
        return DetectorUpdate(a, self.active, "detected" if self.active else "cleared", onset)

    def reset(self, baseline: Baseline | None = None) -> None:
        """Forget the state (and optionally replace the baseline).

        Parameters
        ----------
        baseline
            The new baseline; None keeps it.
        """
        if baseline is not None:
            self.baseline = baseline
        self.active = False
        self.streak = []
        self.last = None


def estimates_from(items: Iterable[tuple[float, object]]) -> list[Estimate]:
    """``[(sample_time, FitResult), …]`` → estimates (convenience for offline use)."""
    return [Estimate.from_fit(fit, t) for t, fit in items]


SIGNATURE_CHANGES = ((KIND_STIFFNESS_LOSS, "spring", 0.1), (KIND_DAMPING_LOSS, "damper", 0.1),
                     (KIND_STIFFENING, "spring", 10.0), (KIND_DAMPING_INCREASE, "damper", 10.0))
"""The changes whose predicted shifts stand for the four kinds (the first spring and damper)."""


def model_signatures(compliance, frequencies: np.ndarray, first_address: str,
                     fit=None, **fit_options) -> list[Signature]:
    """Predicted shifts of the four kinds for a network model.

    ``compliance(w, damage)`` is the exact ``G(jω)`` of the network with ``damage`` (a list of
    damage strings); ``first_address`` addresses the first spring/damper (``"1:1"`` on a tree,
    ``"1"`` on a ladder).  Each kind is represented by its first component at ×0.1 (losses) or
    ×10 (gains); the shifts are those :class:`DamageDetector` would measure (same fit, same
    order-shift rule).

    Parameters
    ----------
    compliance
        ``compliance(w, damage) -> G(jω)`` of the network model.
    frequencies
        The lines the monitor measures on (rad/s).
    first_address
        Address of the first spring/damper.
    fit
        The fit (default :func:`~fracmon_ros.core.identification.fit.fit_fractional_model`).
    **fit_options
        Its options (the monitor's order grid).

    Returns
    -------
    list of Signature
        One per kind, in the order of :data:`SIGNATURE_CHANGES`.
    """
    from fracmon_ros.core.identification.fit import fit_fractional_model

    fit = fit or fit_fractional_model
    w = np.asarray(frequencies, float)

    def estimate(damage):
        with np.errstate(all="ignore"):
            return Estimate.from_fit(fit(w, compliance(w, damage), **fit_options), 0.0)

    base = Baseline.from_estimates([estimate([])])
    detector = DamageDetector(base)
    out = []
    for kind, element, factor in SIGNATURE_CHANGES:
        change = f"{element}:{first_address}={factor:g}"
        a = detector.assess(estimate([change]))
        out.append(Signature(kind, change, a.order_shift, a.magnitude_shift_db))
    return out
