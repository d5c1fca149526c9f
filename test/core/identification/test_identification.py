"""Fractional-order identification: the dissertation's reference results (docs/science.md)."""

import numpy as np
import pytest
from scipy.optimize import approx_fprime

from fracmon_ros.core.identification.fit import (
    FitProblem,
    fit_fractional_model,
    format_transfer_function,
    order_grid,
)
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance

TREE_W = 10 ** np.linspace(-0.8, 1.6, 25)
LADDER_W = 10 ** np.linspace(-3.4, 0.6, 41)

# (damage, published J, dominant order, published denominator {order: coefficient}, numerator)
TREE_CASES = [
    ((), 0.3951, 1 / 2, {11 / 6: 1, 2 / 3: 11, 1 / 2: 776, 0: 10}, 562),
    (("spring:1:1=0.1",), 1.3219, 2 / 3, {13 / 6: 1, 2 / 3: 2741, 0: 225}, 3905),
    (("damper:1:1=0.1",), 0.9120, 1 / 3, {4 / 3: 1, 7 / 6: 1, 1 / 3: 130}, 143),
]


def assert_j_matches(j: float, published: float) -> None:
    """J equal to the published value to four significant digits, or lower — never higher."""
    assert j <= published + 0.5e-4, f"J = {j:.5f} is higher than the published {published}"
    assert j > published - 0.05, f"J = {j:.5f} is suspiciously far below {published}"


@pytest.mark.parametrize("damage, j_ref, dominant, den_ref, num_ref", TREE_CASES)
def test_tree_reference_results(damage, j_ref, dominant, den_ref, num_ref):
    g = tree_compliance(TreeSpec(7, 2.0, 1.0, damage=damage), TREE_W)
    fit = fit_fractional_model(TREE_W, g)
    assert_j_matches(fit.J, j_ref)
    assert fit.dominant_order == pytest.approx(dominant, abs=1e-12)
    assert fit.dominant_orders == [pytest.approx(dominant, abs=1e-12)]
    present = {round(a * 6): c for a, c in zip(fit.orders, fit.coefficients, strict=True) if c > 0}
    # the same terms, coefficients as printed in the dissertation (rounded there; 1.39 vs 1)
    assert set(present) == {round(a * 6) for a in den_ref}
    for alpha, c_ref in den_ref.items():
        assert present[round(alpha * 6)] == pytest.approx(c_ref, rel=0.4 if c_ref == 1 else 0.03)
    assert fit.numerator == pytest.approx(num_ref, rel=0.01)
    assert abs(fit.shares.sum() - 1) < 1e-12


def test_ladder_reference_healthy():
    g = ladder_compliance(LadderSpec(1000, 100.0, 1.0), LADDER_W)
    fit = fit_fractional_model(LADDER_W, g)
    assert_j_matches(fit.J, 0.3495)
    assert fit.dominant_order == pytest.approx(0.5)
    half = fit.coefficients[np.argmin(np.abs(fit.orders - 0.5))]
    assert half == pytest.approx(74, rel=0.03)  # ≈ 7/(s^{7/6} + 2s + s^{2/3} + 74 s^{1/2} + 0.03)
    assert fit.numerator == pytest.approx(7, rel=0.1)


@pytest.mark.parametrize("factor, dominant", [(0.1, 0.44), (0.01, 0.22)])
def test_ladder_first_spring_at_resolution_001(factor, dominant):
    g = ladder_compliance(LadderSpec(1000, 100.0, 1.0, damage=(f"spring:1={factor}",)), LADDER_W)
    fit = fit_fractional_model(LADDER_W, g, resolution="0.01", max_order="2.2")
    assert fit.orders.size == 221
    assert fit.dominant_order == pytest.approx(dominant, abs=1e-9)


def test_result_does_not_depend_on_grid_rounding():
    g = tree_compliance(TreeSpec(7, damage=("spring:1:1=0.1",)), TREE_W)
    exact = fit_fractional_model(TREE_W, g)
    rounded = fit_fractional_model(TREE_W, g, orders=np.arange(0, 13 / 6 + 1e-9, 1 / 6))
    divided = fit_fractional_model(TREE_W, g, orders=np.array([k / 6 for k in range(14)]))
    assert rounded.J == pytest.approx(exact.J, abs=1e-6)
    assert divided.J == pytest.approx(exact.J, abs=1e-6)


def test_recovers_an_exact_fractional_model():
    w = np.logspace(-2, 2, 30)
    s = 1j * w
    g = 3.0 / (s ** (2 / 3) + 0.5 * s ** (1 / 6) + 2.0)
    fit = fit_fractional_model(w, g)
    # J = Σ|r_i| is not smooth at r = 0, so SQP stops short of the exact zero, where depends
    # on the arithmetic: J 2.4e-6 … 1.23e-4 and max relative error 1.4e-7 … 3.6e-5 measured
    # under plain, NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4", OPENBLAS_CORETYPE=Haswell /
    # Sandybridge and OPENBLAS_NUM_THREADS=2 (the crumbs it leaves differ too); bounds ≈ 8×
    assert fit.J < 1e-3  # 30 points: mean relative error < 3.3e-5
    np.testing.assert_allclose(fit.evaluate(w), g, rtol=3e-4)
    # denominator 1/3·(s^{2/3} + 0.5 s^{1/6} + 2): shares 2/3.5 at order 0, 1/3.5 at 2/3
    assert fit.dominant_order == 0.0
    np.testing.assert_allclose(fit.shares[[0, 1, 4]], [2 / 3.5, 0.5 / 3.5, 1 / 3.5], atol=1e-3)


def test_numerator_orders():
    w = np.logspace(-1, 1, 20)
    s = 1j * w
    g = (1 + 0.5 * s**0.5) / (s + 2 * s**0.5 + 1)
    plain = fit_fractional_model(w, g)
    with_num = fit_fractional_model(w, g, numerator_orders=(0.0, 0.5))
    assert with_num.J < 1e-5 < plain.J
    assert "s^(1/2)" in format_transfer_function(with_num).split("/ (")[0]


def test_analytic_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    g = tree_compliance(TreeSpec(7), TREE_W)
    grid = order_grid()
    problem = FitProblem(TREE_W / 3.0, g, grid, np.array([0.0, 0.5]))
    theta = rng.uniform(0.1, 2.0, grid.size + 1)
    _, grad = problem(theta)
    numeric = approx_fprime(theta, lambda t: problem(t)[0], 1e-7)
    np.testing.assert_allclose(grad, numeric, rtol=1e-4, atol=1e-6)


def test_order_grid():
    grid = order_grid("1/6", "13/6")
    assert grid.size == 14 and grid[3] == 0.5 and grid[-1] == 13 / 6
    assert order_grid("0.01", "2.2").size == 221
    with pytest.raises(ValueError, match="does not divide"):
        order_grid("0.07", "13/6")
    with pytest.raises(ValueError, match="must be positive"):
        order_grid("0", "2")


@pytest.mark.parametrize("w, g, message", [
    (np.array([1.0, 2.0]), np.array([1.0 + 0j]), "same length"),
    (np.array([-1.0, 2.0]), np.array([1.0, 1.0 + 0j]), "positive"),
    (np.array([1.0, 2.0]), np.array([np.nan, 1.0 + 0j]), "finite"),
])
def test_bad_data_is_refused(w, g, message):
    with pytest.raises(ValueError, match=message):
        fit_fractional_model(w, g)


@pytest.mark.parametrize("scale", [1e-4, 1e3])
def test_fit_does_not_depend_on_the_gain_of_the_data(scale):
    g = tree_compliance(TreeSpec(7, damage=("damper:1:1=0.1",)), TREE_W)
    ref = fit_fractional_model(TREE_W, g)
    scaled = fit_fractional_model(TREE_W, scale * g)
    assert scaled.J == pytest.approx(ref.J, abs=1e-9)
    assert scaled.dominant_order == ref.dominant_order
    assert scaled.numerator == pytest.approx(scale * ref.numerator, rel=1e-4)


def test_rescaled_ladder_gives_the_same_fit():
    # k = 1 over 10^-5.4…10^-1.4 is the k = 100 ladder over 10^-3.4…10^0.6 with ω scaled by 100
    w1 = 10 ** np.linspace(-5.4, -1.4, 41)
    fit1 = fit_fractional_model(w1, ladder_compliance(LadderSpec(1000, 1.0, 1.0), w1))
    assert_j_matches(fit1.J, 0.3495)
    assert fit1.dominant_order == pytest.approx(0.5)
