"""Alerts: provenance in fields, the text made from them, the pipeline that builds and refines
them (the localisation-based kind, numbering, the preliminary alert and its update)."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from fracmon_ros.core.diagnosis.alerts import (
    KIND_DAMPING_LOSS,
    KIND_STIFFENING,
    KIND_STIFFNESS_LOSS,
    LEVEL_ERROR,
    LEVEL_OK,
    alert_text,
)
from fracmon_ros.core.diagnosis.baseline import Baseline, Estimate
from fracmon_ros.core.diagnosis.detection import Assessment, DamageDetector, DetectorUpdate
from fracmon_ros.core.diagnosis.localization import Candidate, Identifiability, Localization
from fracmon_ros.core.diagnosis.pipeline import (
    AlertStage,
    SampleClock,
    classify_localization,
    make_alert,
    refine,
)

BASE = Baseline(0.5, 0.0, 0.497, 0.001, 0.4, np.zeros(0), np.zeros(0), np.zeros(0), 3)
SHIFT = SimpleNamespace(shifted=True, statistics={
    "continuous": {"delta": 0.1344, "threshold": 0.0368, "shifted": True},
    "mean": {"delta": 0.1087, "threshold": 0.0501, "shifted": True}})


def _assessment(kind: int = KIND_STIFFNESS_LOSS, t: float = 128.3) -> Assessment:
    return Assessment(t, 2 / 3, 0.606, 1 / 6, 0.109, 1 / 6, 3.75, True, False, kind, 0.65)


def _loc(spring_factor: float = 0.129, evidence: float = 50.0,
         identifiable: bool = True) -> Localization:
    def cand(component, factor, likelihood):
        return Candidate(component, factor, 10.0, likelihood, True, factor, factor)

    return Localization([cand("spring:1:1", spring_factor, 0.95),
                         cand("damper:2:1", 0.5, 0.04), cand("spring:2:1", 0.0754, 0.01)],
                        10.0 + evidence, 25,
                        [Identifiability("spring:1:1", True, 40.0, identifiable)], 3.0,
                        ["a note"])


def test_text_is_made_from_the_fields():
    alert = make_alert(_assessment(), BASE, 118.5, 7, "tree7", shift=SHIFT)
    assert (alert.alert_id, alert.update_of, alert.level) == (7, 0, LEVEL_ERROR)
    assert alert.classification_source == "order_signature" and not alert.localized
    assert math.isnan(alert.localization_window[0]) and not alert.preliminary
    assert alert.message == alert_text(alert) == (
        "tree7: stiffness loss suspected: dominant order 0.5 -> 0.667 (shift +0.167), mean "
        "order 0.497 -> 0.606 (+0.109), |G| +3.75 dB, severity 0.65; first seen at "
        "t = 118.5 s, confirmed at t = 128.3 s; uncertainty test: continuous order shift "
        "+0.1344 (beyond ±0.0368), mean order shift +0.1087 (beyond ±0.0501) -> shifted")
    located = refine(alert, _loc(), (100.0, 128.3), preliminary=True)
    assert located.localized and located.preliminary
    assert located.localization_window == (100.0, 128.3)
    assert located.suspected_components == ("spring:1:1", "damper:2:1", "spring:2:1")
    # the localisation names the kind the shifts named: the text does not mention it
    assert located.classification_source == "localization"
    assert located.message == alert.message + (
        "; suspected (localisation from a window that straddles the change (preliminary: the "
        "factor lies between the old and the new value)): spring:1:1 x0.129 (likelihood 0.95), "
        "damper:2:1 x0.5 (likelihood 0.04), spring:2:1 x0.0754 (likelihood 0.01); a note")
    # the same fields, the same text; an update says so, from its fields alone
    assert dataclasses.replace(located).message == located.message
    update = dataclasses.replace(located, alert_id=8, update_of=7, preliminary=False)
    assert update.message.startswith("update: tree7: stiffness loss suspected")
    assert "(localisation from the first window entirely after the change)" in update.message


def test_kind_from_the_localisation_is_noted_only_when_it_differs():
    alert = make_alert(_assessment(KIND_DAMPING_LOSS), BASE, 118.5, 1, "tree7")
    same = dataclasses.replace(alert, classification_source="localization")
    assert same.message == alert.message
    other = refine(alert, _loc(), (100.0, 128.3), preliminary=False)  # names a spring loss
    assert (other.kind, other.kind_name, other.order_signature_kind) == (
        KIND_STIFFNESS_LOSS, "stiffness_loss", KIND_DAMPING_LOSS)
    assert other.classification_source == "localization"
    assert other.message.startswith("tree7: stiffness loss suspected")
    assert "; kind from the localisation (the shifts alone suggested damping loss); " \
           "suspected (localisation from a window after the change)" in other.message


def test_refinement_without_a_decisive_localisation():
    alert = make_alert(_assessment(KIND_DAMPING_LOSS), BASE, 118.5, 2, "tree7")
    assert refine(alert, None, (100.0, 128.3), preliminary=True) is alert
    vague = refine(alert, _loc(evidence=5.0), (100.0, 128.3), preliminary=True)
    assert (vague.kind, vague.classification_source) == (KIND_DAMPING_LOSS, "order_signature")
    assert vague.localized and vague.preliminary
    # an update keeps the kind of the alert it refines
    earlier = dataclasses.replace(alert, kind=KIND_STIFFENING, classification_source="localization")
    kept = refine(alert, _loc(evidence=5.0), (130.0, 160.0), False, earlier)
    assert (kept.kind, kept.classification_source) == (KIND_STIFFENING, "localization")


def test_cleared_alert():
    cleared = make_alert(_assessment(), BASE, 118.5, 3, "tree7", cleared=True, shift=SHIFT)
    assert cleared.level == LEVEL_OK and cleared.classification_source == "none"
    assert cleared.shift_statistics == () and not cleared.shifted
    assert refine(cleared, _loc(spring_factor=10.0), (0.0, 1.0), True) is cleared
    assert cleared.message == ("tree7: order back to baseline 0.5 (dominant 0.667, mean order "
                               "0.606) at t = 128.3 s")


def _est(t, dom, mean):
    w = np.array([1.0, 2.0, 4.0])
    return Estimate(t, dom, mean, 0.4, (), w, np.full(3, 10 ** (4 / 20)))


def test_stage_numbers_its_alerts():
    base = Baseline.from_estimates([_est(0, 0.5, 0.5), _est(1, 0.5, 0.5)])
    det = DamageDetector(base, debounce=1)
    stage, clock = AlertStage(), SampleClock(0.0, 1.0)
    alerts = [stage.step(det.update(_est(t, q, m)), base, None, t, clock, lambda: None).alert
              for t, (q, m) in enumerate([(2 / 3, 0.6), (0.5, 0.5), (2 / 3, 0.6)], start=2)]
    assert [a.alert_id for a in alerts] == [1, 2, 3]
    assert [a.level == LEVEL_OK for a in alerts] == [False, True, False]


def test_stage_updates_a_preliminary_alert_once():
    """A detection from a window that begins at or before the onset sample is preliminary; the
    first window beginning after it is localised again and published as its update."""
    a = _assessment(t=12.0)
    detected = DetectorUpdate(a, True, "detected", onset_time=10.0)
    calls = []

    def localize():
        calls.append(1)
        return _loc()

    stage, clock = AlertStage(), SampleClock(2.0, 0.5)  # onset at t = 10 s: sample 16
    first = stage.step(detected, BASE, None, 16, clock, localize, "tree7")
    assert first.alert.preliminary and first.alert.localization_window == (10.0, 12.0)
    assert first.localization is not None and len(calls) == 1
    later = DetectorUpdate(dataclasses.replace(a, sample_time=13.0), True, None)
    assert stage.step(later, BASE, None, 16, clock, localize).alert is None  # not after yet
    assert len(calls) == 1
    update = stage.step(later, BASE, None, 17, clock, localize, "tree7").alert
    assert (update.alert_id, update.update_of, update.preliminary) == (2, 1, False)
    assert update.detection_sample_time == 10.0 and update.message.startswith("update: tree7")
    assert stage.step(later, BASE, None, 18, clock, localize).alert is None  # only once
    assert len(calls) == 2
    # a detection from a window after the onset is final at once
    final = stage.step(detected, BASE, None, 17, clock, localize).alert
    assert not final.preliminary and stage.pending is None


@pytest.mark.parametrize("loc, kind", [
    (_loc(), KIND_STIFFNESS_LOSS),                     # a spring below nominal
    (_loc(spring_factor=10.0), KIND_STIFFENING),      # above
    (_loc(evidence=5.0), None),                        # no clear damage
    (_loc(identifiable=False), None),                  # best candidate not identifiable
    (None, None),
])
def test_classify_localization(loc, kind):
    assert classify_localization(loc) == kind
    if loc is not None:  # 95-96 % of the likelihood on one kind: decisive at 0.9, not at 0.99
        assert classify_localization(loc, share=0.99) is None
