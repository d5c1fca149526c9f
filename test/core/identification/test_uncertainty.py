"""Order uncertainty: noise model, fast refits, bootstrap coverage, alert design."""

import math

import numpy as np
import pytest
from scipy.stats import norm

from fracmon_ros.core.diagnosis.roc import roc_table
from fracmon_ros.core.identification.continuous import fit_continuous_orders
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.identification.uncertainty import (
    GridRefit,
    OrderConfidence,
    add_line_noise,
    detector_thresholds,
    line_noise_std,
    order_confidence,
    pool_confidence,
    shift_test,
    shift_threshold,
)
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance

TREE_W = 10 ** np.linspace(-0.8, 1.6, 25)
SIGMA_40 = line_noise_std(40.0, TREE_W.size)


def test_line_noise_mapping():
    # eq. (1): flat output, 25 lines, 15470 samples, one period: 0.01·sqrt(25/15470)
    np.testing.assert_allclose(SIGMA_40, 0.01 * math.sqrt(25 / 15470))
    assert line_noise_std(20.0, 25, 15470, periods=4)[0] == pytest.approx(
        0.1 * math.sqrt(25 / 15470) / 2)
    u = np.linspace(1, 2, 25)
    s = line_noise_std(40.0, 25, output_weights=u)
    assert s[0] / s[-1] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="finite"):
        line_noise_std(float("inf"), 25)
    with pytest.raises(ValueError):
        line_noise_std(40.0, 25, samples_per_period=10)


def test_add_line_noise_has_the_stated_spread():
    g = tree_compliance(TreeSpec(7), TREE_W)
    sigma = np.linspace(1e-3, 5e-3, TREE_W.size)
    draws = np.array([add_line_noise(g, sigma, 2 * sigma, i) for i in range(4000)]) / g - 1
    np.testing.assert_allclose(draws.real.std(axis=0), sigma, rtol=0.06)
    np.testing.assert_allclose(draws.imag.std(axis=0), 2 * sigma, rtol=0.06)


@pytest.mark.parametrize("damage", [(), ("spring:1:1=0.5",), ("damper:1:1=0.1",)])
def test_warm_refit_equals_the_full_fit(damage):
    g = tree_compliance(TreeSpec(7, damage=damage), TREE_W)
    full = fit_fractional_model(TREE_W, g)
    refit = GridRefit(TREE_W)
    theta = refit.theta_from_fit(full)
    same = refit.statistics(theta)
    assert same.dominant_order == full.dominant_order
    assert same.mean_order == pytest.approx(full.mean_order, abs=1e-12)
    rng = np.random.default_rng(len(damage))
    for _ in range(3):
        gn = add_line_noise(g, 10 * SIGMA_40, 10 * SIGMA_40, rng)      # 20 dB
        warm, cold = refit.refit(gn, theta), fit_fractional_model(TREE_W, gn)
        assert warm.dominant_orders == cold.dominant_orders
        assert warm.mean_order == pytest.approx(cold.mean_order, abs=1e-5)
        assert warm.J <= cold.J + 1e-6


def test_order_confidence_fields_and_errors():
    g = tree_compliance(TreeSpec(7), TREE_W)
    oc = order_confidence(TREE_W, add_line_noise(g, SIGMA_40, SIGMA_40, 1), SIGMA_40, SIGMA_40,
                          n_boot=30, rng=2)
    assert oc.dominant_order == 0.5 and oc.dominant_ci == (0.5, 0.5)
    assert oc.dominant_distribution == {0.5: 1.0}
    assert oc.mean_ci[0] < oc.mean_order < oc.mean_ci[1]
    assert oc.continuous_ci[0] < oc.continuous_order < oc.continuous_ci[1]
    assert 0 < oc.mean_std < 1e-3 and 0 < oc.continuous_std < 1e-3
    d = oc.as_dict()
    assert d["dominant_distribution"] == {"0.5": 1.0} and d["method"] == oc.method
    with pytest.raises(ValueError, match="level"):
        order_confidence(TREE_W, g, SIGMA_40, SIGMA_40, level=1.5)
    with pytest.raises(ValueError, match="method"):
        order_confidence(TREE_W, g, SIGMA_40, SIGMA_40, method="bca")


@pytest.mark.slow
def test_confidence_interval_coverage():
    """90 % intervals (default method, n_boot = 40) of the mean and continuous orders cover the
    noise-free values in 80–97 % of 100 noisy trials at 40 dB (binomial ±3σ around 0.9, with
    allowance for the small bootstrap)."""
    g = tree_compliance(TreeSpec(7), TREE_W)
    fit0 = fit_fractional_model(TREE_W, g)
    cont0 = fit_continuous_orders(TREE_W, g, grid_fit=fit0, terms=(1,))
    rng = np.random.default_rng(17)
    cover_mean = cover_cont = 0
    trials = 100
    for _ in range(trials):
        gn = add_line_noise(g, SIGMA_40, SIGMA_40, rng)
        oc = order_confidence(TREE_W, gn, SIGMA_40, SIGMA_40, n_boot=40, rng=rng,
                              warm_start=fit0, continuous_start=cont0)
        cover_mean += oc.mean_ci[0] <= fit0.mean_order <= oc.mean_ci[1]
        cover_cont += oc.continuous_ci[0] <= cont0.single_order <= oc.continuous_ci[1]
    assert 0.80 <= cover_mean / trials <= 0.97
    assert 0.80 <= cover_cont / trials <= 0.97


@pytest.mark.slow
def test_false_alarms_in_1000_healthy_estimates():
    """Target: fewer than one false alarm in 1000 healthy estimates at 40 dB (design
    1e-4 per estimate).  Estimates by the fast warm-started refits (equal to the full fit,
    test above)."""
    g = tree_compliance(TreeSpec(7), TREE_W)
    rng = np.random.default_rng(1000)
    baseline = order_confidence(TREE_W, add_line_noise(g, SIGMA_40, SIGMA_40, rng), SIGMA_40,
                                SIGMA_40, n_boot=100, rng=rng)
    fit0 = fit_fractional_model(TREE_W, g)
    refit = GridRefit(TREE_W)
    theta0 = refit.theta_from_fit(fit0)
    one = fit_continuous_orders(TREE_W, g, grid_fit=fit0, terms=(1,)).model(1)
    alarms = 0
    largest = 0.0
    for _ in range(1000):
        gn = add_line_noise(g, SIGMA_40, SIGMA_40, rng)
        est = refit.refit(gn, theta0)
        cont = fit_continuous_orders(TREE_W, gn, terms=(1,), initial=[one])   # uniform weights
        d = shift_test(baseline, {"dominant_order": est.dominant_order,
                                  "mean_order": est.mean_order,
                                  "continuous_order": cont.single_order})
        alarms += d.shifted
        largest = max(largest, d.statistics["mean"]["ratio"], d.statistics["continuous"]["ratio"])
    assert alarms == 0, f"{alarms} false alarms (largest shift/threshold {largest:.2f})"
    assert largest < 1.0


@pytest.mark.slow
def test_detection_of_half_strength_first_spring_and_damper():
    """Target: k₁₁ ≤ 0.5k or b₁₁ ≤ 0.5b detected in ≥ 99 % of trials within two
    estimates (two excitation periods) at 40 dB."""
    table = roc_table(snr_db=(40.0,), factors=(0.5, 0.1), trials=100, n_boot=50, rng=6)
    for row in table.rows:
        if row.component == "healthy":
            assert row.detection_within_two == 0.0
        else:
            assert row.detection_within_two >= 0.99, row
    # the grid's dominant and mean orders alone cannot see k₁₁ = 0.5k (mean order moves by
    # 4e-4); the continuous order does
    spring = next(r for r in table.rows if r.component == "spring:1:1" and r.factor == 0.5)
    assert spring.by_statistic["continuous"] >= 0.99
    assert spring.by_statistic["dominant"] == 0.0


def test_shift_test_and_thresholds():
    g = tree_compliance(TreeSpec(7), TREE_W)
    base = order_confidence(TREE_W, g, SIGMA_40, SIGMA_40, n_boot=30, rng=3)
    same = {"dominant_order": base.dominant_order, "mean_order": base.mean_order,
            "continuous_order": base.continuous_order}
    assert not shift_test(base, same).shifted
    moved = dict(same, dominant_order=2 / 3)
    d = shift_test(base, moved)
    assert d.shifted and d.statistics["dominant"]["shifted"]
    # eq. (2) for an estimate as noisy as the baseline: (z_a + z_b)·se_b
    z = shift_threshold(1e-4, 2) + norm.isf(0.01 / 2)
    threshold = z * base.mean_std
    nudge = dict(same, mean_order=base.mean_order + 0.9 * threshold)
    assert not shift_test(base, nudge).shifted
    nudge["mean_order"] = base.mean_order + 1.1 * threshold
    d = shift_test(base, nudge)
    assert d.statistics["mean"]["shifted"]
    assert d.statistics["mean"]["threshold"] == pytest.approx(threshold)
    th = detector_thresholds(base)
    assert th["mean_threshold"] == pytest.approx(threshold)
    assert th["dominant_threshold"] == pytest.approx(1 / 12)
    assert shift_threshold(1e-4, 1) < shift_threshold(1e-4, 2)
    # a baseline pooled from four estimates has half the standard error
    pooled = pool_confidence([base] * 4)
    assert pooled.mean_std == pytest.approx(base.mean_std / 2)
    assert pooled.mean_order == pytest.approx(base.mean_order)
    assert pooled.dominant_distribution == {0.5: 1.0}
    # overlapping windows: four estimates spanning two periods are worth two independent ones
    overlapped = pool_confidence([base] * 4, effective=2.0)
    assert overlapped.mean_std == pytest.approx(base.mean_std / math.sqrt(2))
    assert overlapped.continuous_std == pytest.approx(base.continuous_std / math.sqrt(2))
    # a baseline file keeps it (without the bootstrap samples)
    again = OrderConfidence.from_dict(pooled.as_dict())
    assert again.as_dict() == pooled.as_dict() and not again.samples
    with pytest.raises(ValueError, match="missing"):
        OrderConfidence.from_dict({"level": 0.9})
    with pytest.raises(ValueError, match="unknown"):
        shift_test(base, same, statistics=("median",))
