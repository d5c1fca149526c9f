"""Damage alerts: what a detection (or the return to the baseline) reports, with its provenance.

An :class:`Alert` is the content of a ``fracmon_msgs/DamageAlert``.  Where it comes from is in
fields, not in prose:

``alert_id``               its number, unique per alert pipeline (one per monitor), counting
                           from 1;
``update_of``              0 for a new alert, else the ``alert_id`` of the alert it refines (the
                           same detection, localised again from a later window);
``preliminary``            the localisation comes from a window that straddles the change (a
                           mixture of the old and the new response: the right component, but a
                           factor between the two), so an update follows;
``localization_window``    first and last sample time of the window the localisation was made
                           from (NaN, NaN without localisation);
``classification_source``  where ``kind`` comes from: ``"order_signature"`` — the signs of the
                           order and magnitude shifts
                           (:func:`~fracmon_ros.core.diagnosis.detection.classify_damage`);
                           ``"localization"`` — the kind the localisation names
                           (:func:`~fracmon_ros.core.diagnosis.pipeline.classify_localization`);
                           ``"none"`` — a return to the baseline names no kind.

Its text (:attr:`Alert.message`, logged and published) is made from the fields by
:func:`alert_text` alone, so text and fields cannot disagree.  An alert is built in one place,
the alert pipeline (:mod:`~fracmon_ros.core.diagnosis.pipeline`); this module holds only the
record and its text.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

from fracmon_ros.core.diagnosis.kinds import (
    KIND_DAMPING_INCREASE,
    KIND_DAMPING_LOSS,
    KIND_NAMES,
    KIND_STIFFENING,
    KIND_STIFFNESS_LOSS,
    KIND_UNKNOWN,
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
)

__all__ = [
    "KIND_UNKNOWN", "KIND_STIFFNESS_LOSS", "KIND_DAMPING_LOSS", "KIND_STIFFENING",
    "KIND_DAMPING_INCREASE", "KIND_NAMES", "LEVEL_OK", "LEVEL_WARN", "LEVEL_ERROR",
    "ClassificationSource", "ShiftStatistic", "Alert", "alert_text", "NAN_WINDOW",
]

ClassificationSource = Literal["none", "order_signature", "localization"]
"""Where an alert's kind comes from (see the module docstring)."""

NAN_WINDOW = (math.nan, math.nan)
"""The ``localization_window`` of an alert without localisation."""


class ShiftStatistic(NamedTuple):
    """One statistic of the uncertainty-based shift test.

    (:func:`~fracmon_ros.core.identification.uncertainty.shift_test`.)

    Attributes
    ----------
    name
        ``"continuous"`` or ``"mean"`` (order).
    delta
        Its shift against the baseline.
    threshold
        The shift it may have without being called shifted (±).
    beyond
        ``|delta| > threshold``.
    """

    name: str
    """``"continuous"`` or ``"mean"`` (order)."""
    delta: float
    """Its shift against the baseline."""
    threshold: float
    """The shift it may have without being called shifted (±)."""
    beyond: bool


@dataclass(frozen=True)
class Alert:
    """Content of a ``fracmon_msgs/DamageAlert``.

    Attributes
    ----------
    level
        ``LEVEL_OK`` (a return to the baseline), ``LEVEL_WARN`` or ``LEVEL_ERROR``.
    kind
        The kind code (:mod:`.kinds`).
    baseline_order, current_order, order_shift
        Dominant order of the baseline and of the estimate that raised the alert, and
        ``current_order − baseline_order``.
    baseline_mean_order, current_mean_order, mean_order_shift
        The same for the share-weighted mean order.
    magnitude_shift_db
        Mean change of ``|G|`` over the band (dB).
    severity
        0 … 1 (:func:`~.detection.severity_of`).
    detection_sample_time
        Sample time of the estimate where the change was first seen (s).
    sample_time
        Sample time of the estimate that raised this alert (s).
    alert_id, update_of, preliminary, localization_window, classification_source
        Provenance, as in the module docstring.
    network
        Name of the monitored network.
    order_signature_kind
        The kind the order and magnitude shifts give (``kind`` unless the localisation named
        another).
    shift_statistics, shifted
        The shift test's statistics and its verdict.
    suspected_components, estimated_factors, likelihoods, localization_notes
        The localisation's candidates, their factors and likelihoods, and its notes.
    """

    level: int
    kind: int
    baseline_order: float
    """Dominant order of the baseline."""
    current_order: float
    """Dominant order of the estimate that raised the alert."""
    order_shift: float
    """``current_order − baseline_order``."""
    baseline_mean_order: float
    current_mean_order: float
    mean_order_shift: float
    magnitude_shift_db: float
    severity: float
    detection_sample_time: float
    """Sample time of the estimate where the change was first seen (s)."""
    sample_time: float
    """Sample time of the estimate that raised this alert (s)."""
    alert_id: int
    update_of: int = 0
    network: str = ""
    order_signature_kind: int = KIND_UNKNOWN
    """The kind the order and magnitude shifts give (``kind`` unless the localisation named
    another)."""
    classification_source: ClassificationSource = "none"
    shift_statistics: tuple[ShiftStatistic, ...] = ()
    shifted: bool = False
    """The verdict of the shift test (meaningful with ``shift_statistics``)."""
    suspected_components: tuple[str, ...] = ()
    estimated_factors: tuple[float, ...] = ()
    likelihoods: tuple[float, ...] = ()
    localization_window: tuple[float, float] = NAN_WINDOW
    localization_notes: tuple[str, ...] = ()
    preliminary: bool = False

    @property
    def kind_name(self) -> str:
        """Name of :attr:`kind`."""
        return KIND_NAMES[self.kind]

    @property
    def localized(self) -> bool:
        """The alert carries a localisation."""
        return math.isfinite(self.localization_window[0])

    @property
    def message(self) -> str:
        """The human-readable text (:func:`alert_text`)."""
        return alert_text(self)


def _words(kind: int) -> str:
    return KIND_NAMES[kind].replace("_", " ")


def alert_text(alert: Alert) -> str:
    """The alert's text, from its fields: what changed and how much; the shift test's numbers;
    that the localisation named the kind; the localisation's candidates, where its window lies
    and its notes.  An update starts ``update:``.

    Parameters
    ----------
    alert
        The alert.

    Returns
    -------
    str
        One line, parts separated by ``"; "``.
    """
    a = alert
    head = f"{a.network}: " if a.network else ""
    if a.level == LEVEL_OK:
        return (f"{head}order back to baseline {a.baseline_order:.3g} (dominant "
                f"{a.current_order:.3g}, mean order {a.current_mean_order:.3f}) at "
                f"t = {a.sample_time:.1f} s")
    parts = [f"{'update: ' if a.update_of else ''}{head}{_words(a.kind)} suspected: dominant "
             f"order {a.baseline_order:.3g} -> {a.current_order:.3g} (shift "
             f"{a.order_shift:+.3f}), mean order {a.baseline_mean_order:.3f} -> "
             f"{a.current_mean_order:.3f} ({a.mean_order_shift:+.3f}), |G| "
             f"{a.magnitude_shift_db:+.2f} dB, severity {a.severity:.2f}; first seen at "
             f"t = {a.detection_sample_time:.1f} s, confirmed at t = {a.sample_time:.1f} s"]
    if a.shift_statistics:
        parts.append("uncertainty test: " + ", ".join(
            f"{s.name} order shift {s.delta:+.4f} ({'beyond' if s.beyond else 'within'} "
            f"±{s.threshold:.4f})" for s in a.shift_statistics)
            + (" -> shifted" if a.shifted else ""))
    if a.classification_source == "localization" and a.kind != a.order_signature_kind:
        parts.append(f"kind from the localisation (the shifts alone suggested "
                     f"{_words(a.order_signature_kind)})")
    if a.localized:
        where = ("from a window that straddles the change (preliminary: the factor lies "
                 "between the old and the new value)" if a.preliminary
                 else "from the first window entirely after the change" if a.update_of
                 else "from a window after the change")
        parts.append(f"suspected (localisation {where}): " + ", ".join(
            f"{c} x{f:.3g} (likelihood {p:.2f})" for c, f, p in zip(
                a.suspected_components, a.estimated_factors, a.likelihoods, strict=True)))
        parts += a.localization_notes
    return "; ".join(parts)
