"""Alerts: provenance in fields, the text made from them, the localisation-based kind."""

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
    make_alert,
)
from fracmon_ros.core.diagnosis.baseline import Baseline, Estimate
from fracmon_ros.core.diagnosis.detection import Assessment, DamageDetector, classify_localization
from fracmon_ros.core.diagnosis.localization import Candidate, Identifiability, Localization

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
    alert = make_alert(_assessment(), BASE, 118.5, 7, "tree7").with_shift_test(SHIFT)
    assert (alert.alert_id, alert.update_of, alert.level) == (7, 0, LEVEL_ERROR)
    assert alert.classification_source == "order_signature" and not alert.localized
    assert math.isnan(alert.localization_window[0]) and not alert.preliminary
    assert alert.message == alert_text(alert) == (
        "tree7: stiffness loss suspected: dominant order 0.5 -> 0.667 (shift +0.167), mean "
        "order 0.497 -> 0.606 (+0.109), |G| +3.75 dB, severity 0.65; first seen at "
        "t = 118.5 s, confirmed at t = 128.3 s; uncertainty test: continuous order shift "
        "+0.1344 (beyond ±0.0368), mean order shift +0.1087 (beyond ±0.0501) -> shifted")
    located = alert.with_localization(_loc(), (100.0, 128.3), preliminary=True)
    assert located.localized and located.preliminary
    assert located.localization_window == (100.0, 128.3)
    assert located.suspected_components == ("spring:1:1", "damper:2:1", "spring:2:1")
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
    same = alert.with_kind(KIND_DAMPING_LOSS, "localization")
    assert same.classification_source == "localization" and same.message == alert.message
    other = alert.with_kind(KIND_STIFFNESS_LOSS, "localization")
    assert (other.kind, other.kind_name, other.order_signature_kind) == (
        KIND_STIFFNESS_LOSS, "stiffness_loss", KIND_DAMPING_LOSS)
    assert other.message.startswith("tree7: stiffness loss suspected")
    assert other.message.endswith(
        "; kind from the localisation (the shifts alone suggested damping loss)")


def test_cleared_alert():
    cleared = make_alert(_assessment(), BASE, 118.5, 3, "tree7", cleared=True)
    assert cleared.level == LEVEL_OK and cleared.classification_source == "none"
    assert cleared.with_shift_test(SHIFT) is cleared
    assert cleared.with_kind(KIND_STIFFENING, "localization") is cleared
    assert cleared.message == ("tree7: order back to baseline 0.5 (dominant 0.667, mean order "
                               "0.606) at t = 128.3 s")


def _est(t, dom, mean):
    w = np.array([1.0, 2.0, 4.0])
    return Estimate(t, dom, mean, 0.4, (), w, np.full(3, 10 ** (4 / 20)))


def test_detector_numbers_its_alerts():
    base = Baseline.from_estimates([_est(0, 0.5, 0.5), _est(1, 0.5, 0.5)])
    det = DamageDetector(base, debounce=1)
    ids = [det.update(_est(t, q, m)).alert.alert_id
           for t, (q, m) in enumerate([(2 / 3, 0.6), (0.5, 0.5), (2 / 3, 0.6)], start=2)]
    assert ids == [1, 2, 3]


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
