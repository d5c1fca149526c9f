"""Diagnosis core: baseline, debounced detection, hysteresis, classification against the tree."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import TREE

from fracmon_ros.core.diagnosis.alerts import (
    KIND_DAMPING_INCREASE,
    KIND_DAMPING_LOSS,
    KIND_STIFFENING,
    KIND_STIFFNESS_LOSS,
    KIND_UNKNOWN,
    LEVEL_ERROR,
    LEVEL_OK,
)
from fracmon_ros.core.diagnosis.baseline import (
    Baseline,
    BaselineLearner,
    Estimate,
    magnitude_shift_db,
)
from fracmon_ros.core.diagnosis.detection import DamageDetector, classify_damage, severity_of
from fracmon_ros.core.diagnosis.pipeline import make_alert
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.networks.tree import tree_compliance

W = 10 ** (np.arange(25) / 10 - 0.8)


def _fit_estimate(damage=(), t=0.0):
    g = tree_compliance(TREE.with_damage(damage), W)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = fit_fractional_model(W, g)
    return Estimate.from_fit(fit, t)


@pytest.fixture(scope="module")
def healthy():
    return _fit_estimate()


@pytest.fixture(scope="module")
def baseline(healthy):
    return Baseline.from_estimates([healthy], network="tree7")


@pytest.mark.parametrize("damage, kind, dominant", [
    ("spring:1:1=0.1", KIND_STIFFNESS_LOSS, 2 / 3),
    ("damper:1:1=0.1", KIND_DAMPING_LOSS, 1 / 3),
    ("spring:1:1=10", KIND_STIFFENING, 1 / 2),
    ("damper:1:1=10", KIND_DAMPING_INCREASE, 1 / 2),
])
def test_four_kinds_against_tree_model(baseline, damage, kind, dominant):
    """The classification signs are the tree's: fit tree_compliance for ×0.1 and ×10."""
    est = _fit_estimate([damage], t=100.0)
    assert est.dominant_order == pytest.approx(dominant, abs=1e-9)
    det = DamageDetector(baseline, debounce=1)
    a = det.assess(est)
    assert a.exceeded
    assert a.kind == kind, (damage, a)
    # weakening raises |G|, strengthening lowers it
    weakening = damage.endswith("=0.1")
    assert (a.magnitude_shift_db > 2.0) if weakening else (a.magnitude_shift_db < -2.0)
    assert 0.0 < a.severity <= 1.0
    up = det.update(est)
    assert up.event == "detected" and up.assessment.kind == kind
    assert make_alert(up.assessment, baseline, up.onset_time, 1).level >= 1


def test_reference_orders_and_shares(healthy):
    assert healthy.dominant_order == pytest.approx(0.5)
    assert healthy.J == pytest.approx(0.3951, abs=2e-4)
    assert 0.45 < healthy.mean_order < 0.55


def test_classify_table():
    assert classify_damage(+0.1, +3) == KIND_STIFFNESS_LOSS
    assert classify_damage(-0.1, +3) == KIND_DAMPING_LOSS
    assert classify_damage(+0.1, -3) == KIND_STIFFENING
    assert classify_damage(-0.1, -3) == KIND_DAMPING_INCREASE
    assert classify_damage(+0.1, 0.2) == KIND_UNKNOWN
    assert classify_damage(float("nan"), 3) == KIND_UNKNOWN


def test_severity_bounds():
    assert severity_of(0, 0, 0) == 0
    assert severity_of(1, 1, 100) == 1
    assert 0.6 < severity_of(1 / 6, 0.12, 4.35) < 0.8


def _est(t, dom, mean, mag_db=0.0):
    w = np.array([1.0, 2.0, 4.0])
    return Estimate(t, dom, mean, 0.4, (), w, np.full(3, 10 ** (mag_db / 20)))


def test_debounce_and_hysteresis():
    base = Baseline.from_estimates([_est(0, 0.5, 0.5), _est(1, 0.5, 0.5)])
    det = DamageDetector(base, dominant_threshold=0.1, mean_threshold=0.05, debounce=2,
                         clear_ratio=0.5)
    # a single outlier does not trigger
    assert det.update(_est(2, 2 / 3, 0.6, 4)).event is None
    assert det.update(_est(3, 0.5, 0.5)).event is None
    assert not det.active
    assert det.update(_est(4, 2 / 3, 0.6, 4)).event is None
    up = det.update(_est(5, 2 / 3, 0.62, 4))
    assert up.event == "detected" and det.active
    assert up.onset_time == 4 and up.assessment.sample_time == 5
    alert = make_alert(up.assessment, base, up.onset_time, 1)
    assert alert.detection_sample_time == 4 and alert.sample_time == 5
    assert alert.kind == KIND_STIFFNESS_LOSS and alert.level == LEVEL_ERROR
    assert "stiffness loss" in alert.message
    # hovering between clear and detect thresholds keeps it active (hysteresis)
    for t in range(6, 10):
        assert det.update(_est(t, 0.5, 0.535, 1)).event is None
    assert det.active
    assert det.update(_est(10, 0.5, 0.51)).event is None
    down = det.update(_est(11, 0.5, 0.505))
    assert down.event == "cleared" and not det.active and down.onset_time == 10
    assert make_alert(down.assessment, base, down.onset_time, 2, cleared=True).level == LEVEL_OK


def test_sigma_threshold():
    base = Baseline.from_estimates([_est(0, 0.5, 0.45), _est(1, 0.5, 0.55)])
    assert base.mean_order_std == pytest.approx(0.05)
    det = DamageDetector(base, mean_threshold=0.01, n_sigma=3)
    assert det.mean_threshold == pytest.approx(0.15)
    assert not det.assess(_est(2, 0.5, 0.6)).exceeded


def test_baseline_learner_and_json(tmp_path, healthy):
    learner = BaselineLearner(3, network="tree7")
    assert learner.add(healthy) is None and learner.remaining == 2
    assert learner.add(healthy) is None
    base = learner.add(healthy)
    assert base.count == 3 and base.dominant_order == 0.5 and base.dominant_order_std == 0
    path = tmp_path / "baseline.json"
    base.save(path)
    again = Baseline.load(path)
    assert again.network == "tree7"
    np.testing.assert_allclose(again.log_magnitude, base.log_magnitude)
    assert again.magnitude_shift_db(healthy) == pytest.approx(0.0, abs=1e-12)
    path.write_text("{}")
    with pytest.raises(ValueError, match="format"):
        Baseline.load(path)
    path.write_text("not json")
    with pytest.raises(ValueError, match="not JSON"):
        Baseline.load(path)
    with pytest.raises(ValueError, match="baseline file"):
        Baseline.load(tmp_path / "missing.json")


def test_magnitude_shift_matches_lines():
    wr = np.array([1.0, 2.0, 3.0])
    lr = np.log([1.0, 1.0, 1.0])
    assert magnitude_shift_db(np.array([2.0, 3.0]), np.array([10.0, 10.0]), wr, lr) == \
        pytest.approx(20.0)
    assert math.isnan(magnitude_shift_db(np.array([5.0]), np.array([1.0]), wr, lr))


def test_estimate_validation():
    with pytest.raises(ValueError, match="magnitudes"):
        Estimate(0, 0.5, 0.5, 0, (), np.ones(3), np.ones(2))
    with pytest.raises(ValueError, match="not finite"):
        Estimate(0, float("nan"), 0.5)
