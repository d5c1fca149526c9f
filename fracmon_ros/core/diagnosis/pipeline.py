"""The alert pipeline: detector → assessment → alert → refinement by localisation, in one place.

Each stage is a function of what it needs and nothing else:

1. **detector** — :meth:`~.detection.DamageDetector.update` turns an estimate (and the shift
   test's verdict) into a :class:`~.detection.DetectorUpdate`: the
   :class:`~.detection.Assessment` against the baseline and, when the debounced state
   changed, the event and the sample time the change was first seen;
2. **alert** — :func:`make_alert` builds the :class:`~.alerts.Alert` of an event from the
   assessment, the baseline's orders, the onset time, its number and the shift test's
   statistics, in one construction (kind from the order signature);
3. **refinement** — :func:`refine` adds a localisation (the top three candidates, the window
   they come from, whether that window straddles the change) and, where the localisation is
   decisive (:func:`classify_localization`), the kind it names.

:class:`AlertStage` runs the three for one monitor: it numbers the alerts and remembers the
preliminary alert of a detection whose window straddled the change, so that the first later
window lying entirely after the window where the change was first seen is localised again and
published as an *update* of the same alert (a new ``alert_id``, ``update_of`` the preliminary
one's, the same ``detection_sample_time``).  The localisation itself is passed in as a
callable, made only when a stage needs it (it fits the network model: the costly part).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import NamedTuple

from fracmon_ros.core.diagnosis.alerts import Alert, ShiftStatistic
from fracmon_ros.core.diagnosis.baseline import Baseline
from fracmon_ros.core.diagnosis.detection import Assessment, DetectorUpdate
from fracmon_ros.core.diagnosis.kinds import (
    KIND_DAMPING_INCREASE,
    KIND_DAMPING_LOSS,
    KIND_STIFFENING,
    KIND_STIFFNESS_LOSS,
    KIND_UNKNOWN,
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
)
from fracmon_ros.core.diagnosis.localization import Localization
from fracmon_ros.core.identification.uncertainty import ShiftDecision

__all__ = ["AlertStage", "SampleClock", "StageOutput", "classify_localization", "make_alert",
           "refine", "shift_statistics"]


def shift_statistics(shift: ShiftDecision | None) -> tuple[ShiftStatistic, ...]:
    """The continuous- and mean-order statistics of a shift test, as an alert carries them.

    Parameters
    ----------
    shift
        The outcome of :func:`~fracmon_ros.core.identification.uncertainty.shift_test`, or
        None (no test).

    Returns
    -------
    tuple of ShiftStatistic
        One per statistic the test has, ``continuous`` first; empty without a test.
    """
    if shift is None:
        return ()
    return tuple(ShiftStatistic(name, float(st["delta"]), float(st["threshold"]),
                                bool(st["shifted"]))
                 for name in ("continuous", "mean")
                 if (st := shift.statistics.get(name)) is not None)


def make_alert(assessment: Assessment, baseline: Baseline, onset_time: float, alert_id: int,
               network: str = "", *, cleared: bool = False, update_of: int = 0,
               shift: ShiftDecision | None = None) -> Alert:
    """The alert of a detection, or (``cleared``) of the return to the baseline.

    Parameters
    ----------
    assessment
        The assessment of the estimate that raised the alert.
    baseline
        The baseline it was assessed against (its dominant and mean orders are reported).
    onset_time
        Sample time where the change was first seen (s): ``detection_sample_time``.
    alert_id, update_of
        Its number, and the number of the alert it refines (0: a new alert).
    network
        The network's name, for the text.
    cleared
        A return to the baseline: level OK, no kind, no shift statistics.
    shift
        The shift test of the same estimate; its statistics are carried by a detection.

    Returns
    -------
    Alert
        Kind from the assessment's order signature (``classification_source``
        ``"order_signature"``); level ERROR from severity 0.5 on, else WARN.
    """
    a = assessment
    stats: tuple[ShiftStatistic, ...] = ()
    shifted = False
    if cleared:
        level, kind, source = LEVEL_OK, KIND_UNKNOWN, "none"
    else:
        level = LEVEL_ERROR if a.severity >= 0.5 else LEVEL_WARN
        kind, source = a.kind, "order_signature"
        if shift is not None:
            stats, shifted = shift_statistics(shift), bool(shift.shifted)
    return Alert(level, kind, baseline.dominant_order, a.dominant_order, a.dominant_shift,
                 baseline.mean_order, a.mean_order, a.mean_shift, a.magnitude_shift_db,
                 a.severity, float(onset_time), a.sample_time, int(alert_id), int(update_of),
                 network, kind, source, stats, shifted)


def classify_localization(loc: Localization | None, share: float = 0.9,
                          evidence: float = 9.0) -> int | None:
    """The kind a decisive localisation names, or None.

    Parameters
    ----------
    loc
        The localisation (None: none was made).
    share
        Likelihood the candidates of one kind must hold together.
    evidence
        Least ``χ²_healthy − χ²_best`` (9: 3 σ for one parameter).

    Returns
    -------
    int or None
        The kind code, or None when the localisation is not decisive.

    Notes
    -----
    The second classification, beside the signs of the shifts
    (:func:`~.detection.classify_damage`): every candidate names a kind by its element and the
    direction of its factor (a spring below 1: stiffness loss, above: stiffening; a damper:
    damping loss / increase); the kind whose candidates hold at least ``share`` of the
    likelihood wins — provided the data show a clear damage (``χ²_healthy − χ²_best ≥
    evidence``) and the best candidate is identifiable from this sensor.  This fits the
    network model itself, so it holds where the shift signatures do not: on a window that
    straddles the change (on the ladder the signs called the first spring's loss a damping
    loss there), and for mild damage.
    """
    if loc is None or loc.evidence < evidence:
        return None
    if not any(i.component == loc.best.component and i.identifiable
               for i in loc.identifiability):
        return None
    weights: Counter[int] = Counter()
    for c in loc.candidates:
        if c.factor == 1.0:
            continue
        weaker = c.factor < 1.0
        if c.component.startswith("spring"):
            weights[KIND_STIFFNESS_LOSS if weaker else KIND_STIFFENING] += c.likelihood
        elif c.component.startswith("damper"):
            weights[KIND_DAMPING_LOSS if weaker else KIND_DAMPING_INCREASE] += c.likelihood
    if not weights:
        return None
    kind, weight = weights.most_common(1)[0]
    return kind if weight >= share else None


def refine(alert: Alert, loc: Localization | None, window: tuple[float, float],
           preliminary: bool, earlier: Alert | None = None) -> Alert:
    """A detection's alert refined by a localisation.

    Parameters
    ----------
    alert
        The alert of :func:`make_alert` (a return to the baseline is returned unchanged).
    loc
        The localisation of the window; None: none (the alert keeps its fields, or the
        earlier alert's kind).
    window
        First and last sample time of the window ``loc`` was made from (s).
    preliminary
        That window straddles the change (an update will follow).
    earlier
        For an update, the preliminary alert it refines: its kind is kept unless this
        localisation is decisive.

    Returns
    -------
    Alert
        With the kind a decisive localisation names (:func:`classify_localization`,
        ``classification_source`` ``"localization"``), else the earlier alert's kind and
        source, else its own; and with the top three candidates of ``loc``, their factors and
        likelihoods, ``window``, the notes and ``preliminary``.
    """
    if alert.level == LEVEL_OK:
        return alert
    changes: dict[str, object] = {}
    kind = classify_localization(loc)
    if kind is not None:
        changes.update(kind=kind, classification_source="localization")
    elif earlier is not None:
        changes.update(kind=earlier.kind, classification_source=earlier.classification_source)
    if loc is not None:
        top = loc.top(3)
        changes.update(suspected_components=tuple(c.component for c in top),
                       estimated_factors=tuple(float(c.factor) for c in top),
                       likelihoods=tuple(float(c.likelihood) for c in top),
                       localization_window=(float(window[0]), float(window[1])),
                       localization_notes=tuple(loc.notes), preliminary=bool(preliminary))
    return dataclasses.replace(alert, **changes) if changes else alert


class SampleClock(NamedTuple):
    """Sample index ↔ sample time of a stream: ``t = start_time + index·sample_period``.

    Attributes
    ----------
    start_time
        Sample time of index 0 (s).
    sample_period
        ``Δt`` (s).
    """

    start_time: float
    sample_period: float

    def time(self, index: int) -> float:
        """Sample time of sample ``index`` (s).

        Parameters
        ----------
        index
            Sample index.

        Returns
        -------
        float
        """
        return self.start_time + index * self.sample_period

    def index(self, time: float) -> int:
        """The sample index nearest to sample time ``time``.

        Parameters
        ----------
        time
            Sample time (s).

        Returns
        -------
        int
        """
        return int(round((time - self.start_time) / self.sample_period))


class StageOutput(NamedTuple):
    """What :meth:`AlertStage.step` gives for one estimate.

    Attributes
    ----------
    alert
        The alert to publish (a detection, its update, or a return to the baseline), or None.
    localization
        The localisation made for it (None: none was made, or it failed).
    """

    alert: Alert | None
    """The alert to publish (a detection, its update, or a return to the baseline)."""
    localization: Localization | None
    """The localisation made for it (None: none was made, or it failed)."""


@dataclass(frozen=True)
class _Pending:
    onset_index: int
    """Last sample index of the window where the change was first seen."""
    alert: Alert
    """The preliminary alert."""


class AlertStage:
    """The alert pipeline of one monitor (module docstring): numbering and updates.

    Parameters
    ----------
    alert_ids
        Numbers for the alerts (default: 1, 2, …).
    """

    def __init__(self, alert_ids: Iterator[int] | None = None) -> None:
        self.alert_ids = itertools.count(1) if alert_ids is None else alert_ids
        self.pending: _Pending | None = None
        """A preliminary alert waiting for a window entirely after the change."""

    def forget(self) -> None:
        """Drop a waiting update (the baseline is learned again)."""
        self.pending = None

    def step(self, update: DetectorUpdate, baseline: Baseline, shift: ShiftDecision | None,
             first_index: int, clock: SampleClock,
             localize: Callable[[], Localization | None], network: str = "") -> StageOutput:
        """The alert of one assessed estimate, if any.

        Parameters
        ----------
        update
            The detector's update for the estimate.
        baseline
            The baseline the detector assessed it against.
        shift
            The shift test of the estimate (None: none).
        first_index
            Sample index of the first sample of the estimate's window.
        clock
            The stream's sample clock (window and onset indices ↔ times).
        localize
            Makes the window's localisation (None when there is none); called only for a
            detection or an update.
        network
            The network's name, for the text.

        Returns
        -------
        StageOutput
            The alert and the localisation made for it.

        Notes
        -----
        A detection is localised at once; when its window begins at or before the sample
        where the change was first seen, the alert is ``preliminary`` and its update is due
        at the first window that begins after that sample (and is published only when that
        window's localisation succeeds).  A return to the baseline drops a pending update.
        """
        window = (clock.time(first_index), update.assessment.sample_time)
        if update.event == "cleared":
            self.pending = None
            return StageOutput(make_alert(update.assessment, baseline, update.onset_time,
                                          next(self.alert_ids), network, cleared=True), None)
        if update.event == "detected":
            onset_index = clock.index(update.onset_time)
            loc = localize()
            alert = refine(make_alert(update.assessment, baseline, update.onset_time,
                                      next(self.alert_ids), network, shift=shift),
                           loc, window, preliminary=first_index <= onset_index)
            self.pending = _Pending(onset_index, alert) if alert.preliminary else None
            return StageOutput(alert, loc)
        if (self.pending is not None and update.active
                and first_index > self.pending.onset_index):
            earlier = self.pending.alert
            self.pending = None
            loc = localize()
            if loc is None:
                return StageOutput(None, None)
            fresh = make_alert(update.assessment, baseline, earlier.detection_sample_time,
                               next(self.alert_ids), network, update_of=earlier.alert_id,
                               shift=shift)
            return StageOutput(refine(fresh, loc, window, False, earlier), loc)
        return StageOutput(None, None)
