"""Continuous orders: the 100×-stiffer first spring, model selection, Jacobian, warm starts."""

import numpy as np
import pytest
from scipy.optimize import approx_fprime

from fracmon_ros.core.identification.continuous import (
    _Residuals,
    fit_continuous_model,
    fit_continuous_orders,
)
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.identification.uncertainty import add_line_noise
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance

TREE_W = 10 ** np.linspace(-0.8, 1.6, 25)


def test_stiff_first_spring_gives_about_0_59():
    """spring:1:1 = 100 on the 7-layer tree, 25 lines 10^-0.8…10^1.6 → ≈ 0.59
    (the dissertation's value on a 0.01 grid), here without any grid."""
    g = tree_compliance(TreeSpec(7, damage=("spring:1:1=100",)), TREE_W)
    grid = fit_fractional_model(TREE_W, g)
    assert grid.dominant_orders == pytest.approx([0.5, 2 / 3])  # the 1/6 grid cannot say
    fit = fit_continuous_orders(TREE_W, g, grid_fit=grid)
    assert fit.dominant_order == pytest.approx(0.59, abs=0.03)
    assert fit.single_order == pytest.approx(0.59, abs=0.03)
    # same answer from the fixed starts (no grid fit)
    assert fit_continuous_orders(TREE_W, g).dominant_order == pytest.approx(
        fit.dominant_order, abs=1e-4)
    d = fit.as_dict()
    assert d["selected_terms"] in (1, 2) and len(d["models"]) == 2


@pytest.mark.parametrize("damage, low, high", [((), 0.48, 0.53),
                                               (("spring:1:1=0.1",), 0.64, 0.70),
                                               (("damper:1:1=0.1",), 0.30, 0.37)])
def test_reference_cases_move_as_the_grid_fit(damage, low, high):
    g = tree_compliance(TreeSpec(7, damage=damage), TREE_W)
    fit = fit_continuous_orders(TREE_W, g, grid_fit=fit_fractional_model(TREE_W, g))
    assert low <= fit.dominant_order <= high


def _model(w, numerator, coefs, orders):
    s = 1j * w
    return numerator / sum(c * s**a for c, a in zip(coefs, orders, strict=True))


def test_information_criterion_picks_the_true_number_of_terms():
    rng = np.random.default_rng(3)
    sigma = 1e-3
    one = _model(TREE_W, 2.0, [1.0, 0.3], [0.37, 0.0])
    fit1 = fit_continuous_orders(TREE_W, add_line_noise(one, sigma, sigma, rng), sigma, sigma,
                                 scale="known")
    assert fit1.terms == 1
    assert fit1.single_order == pytest.approx(0.37, abs=0.01)
    two = _model(TREE_W, 5.0, [0.05, 3.0, 0.2], [1.6, 0.45, 0.0])
    fit2 = fit_continuous_orders(TREE_W, add_line_noise(two, sigma, sigma, rng), sigma, sigma,
                                 scale="known")
    assert fit2.terms == 2
    np.testing.assert_allclose(fit2.selected.orders, [0.0, 0.45, 1.6], atol=0.02)
    # coefficients come back in rad/s units, highest order normalised to 1
    np.testing.assert_allclose(fit2.selected.coefficients, [4.0, 60.0, 1.0], rtol=0.1)
    assert fit2.selected.numerator == pytest.approx(100.0, rel=0.1)
    np.testing.assert_allclose(fit2.selected.evaluate(TREE_W), two, rtol=1e-2)
    assert fit1.model(1).bic < fit1.model(2).bic
    assert fit2.model(2).aic < fit2.model(1).aic


def test_jacobian_is_the_derivative_of_the_residuals():
    g = tree_compliance(TreeSpec(7), TREE_W)
    w_hat = TREE_W / np.exp(np.mean(np.log(TREE_W)))
    sm = np.linspace(1e-3, 2e-3, TREE_W.size)
    res = _Residuals(w_hat, g, 1 / sm, 1 / sm, 2)
    theta = np.array([0.3, -2.0, 0.4, -1.0, 0.55, 1.7])
    jac = res.jacobian(theta)
    numeric = np.column_stack([approx_fprime(theta, lambda t, i=i: res(t)[i], 1e-7)
                               for i in range(jac.shape[0])]).T
    np.testing.assert_allclose(jac, numeric, rtol=1e-4, atol=1e-3)


def test_warm_start_reproduces_the_full_fit():
    g = tree_compliance(TreeSpec(7, damage=("spring:1:1=0.5",)), TREE_W)
    full = fit_continuous_orders(TREE_W, g, 4e-4, 4e-4, grid_fit=fit_fractional_model(TREE_W, g))
    rng = np.random.default_rng(8)
    for _ in range(5):
        gn = add_line_noise(g, 4e-3, 4e-3, rng)
        cold = fit_continuous_orders(TREE_W, gn, 4e-3, 4e-3)
        warm = fit_continuous_orders(TREE_W, gn, 4e-3, 4e-3, initial=full.models)
        assert warm.single_order == pytest.approx(cold.single_order, abs=1e-6)
        assert warm.model(2).chi2 <= cold.model(2).chi2 * (1 + 1e-6)


def test_errors():
    g = tree_compliance(TreeSpec(3), TREE_W)
    with pytest.raises(ValueError, match="criterion"):
        fit_continuous_orders(TREE_W, g, criterion="hqc")
    with pytest.raises(ValueError, match="at least"):
        fit_continuous_model(TREE_W[:5], g[:5], 2)
    with pytest.raises(ValueError, match="magnitude_std"):
        fit_continuous_model(TREE_W, g, 1, magnitude_std=-1.0)
    with pytest.raises(ValueError, match="start"):
        fit_continuous_model(TREE_W, g, 1, starts=[[0.2, 0.5]])
