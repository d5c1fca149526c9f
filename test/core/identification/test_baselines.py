"""The comparison methods of ``fracmon paper`` (fracmon_ros.core.identification.baselines)."""

import numpy as np
import pytest

from fracmon_ros.core.identification.baselines import (
    commensurate_orders,
    from_fit_result,
    integer_order_fit,
    levy_fit,
    minimax_lp_fit,
    normalised_dominant,
    vinagre_fit,
    vinagre_weights,
)
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance

W = np.logspace(-2, 2, 30)
S = 1j * W
EXACT = 2.0 / (1.0 + 3.0 * S**0.5 + 0.5 * S**1.5)   # commensurate order 1/2, n = 3, m = 0


@pytest.mark.parametrize("method", [levy_fit, vinagre_fit])
def test_levy_and_vinagre_recover_an_exact_commensurate_model(method):
    fit = method(W, EXACT, q="1/2", n=3)
    np.testing.assert_allclose(fit.orders, [0, 0.5, 1.0, 1.5])
    # scaled so the highest order has coefficient 1: (2·2) / (2 + 6 s^½ + 0 s + s^{3/2})
    np.testing.assert_allclose(fit.coefficients, [2.0, 6.0, 0.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(fit.numerator_coefficients, [4.0], rtol=1e-9)
    np.testing.assert_allclose(fit.evaluate(W), EXACT, rtol=1e-9)
    assert fit.J < 1e-8
    assert fit.dominant_order == 0.5


@pytest.mark.parametrize("method", [levy_fit, vinagre_fit])
def test_levy_recovers_a_numerator(method):
    g = (1.0 + 2.0 * S**0.5) / (1.0 + S**0.5 + 4.0 * S)
    fit = method(W, g, q="1/2", n=2, m=1)
    np.testing.assert_allclose(fit.evaluate(W), g, rtol=1e-9)
    np.testing.assert_allclose(fit.numerator_coefficients, [0.25, 0.5], rtol=1e-9)


def test_vinagre_weights_are_trapezoid_steps_over_two_omega_squared():
    w = np.array([1.0, 2.0, 4.0])
    np.testing.assert_allclose(vinagre_weights(w), [1 / 2, 3 / 8, 2 / 32])


def test_minimax_lp_matches_the_chebyshev_optimum_of_a_tiny_problem():
    # one real coefficient a, e_i = 1 − a g_i with g = 1, 2, 4: the best a = 2/(1 + 4) = 0.4
    # equalises the extreme errors, t* = (4 − 1)/(4 + 1) = 0.6
    fit = minimax_lp_fit(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 4.0], dtype=complex),
                         orders=[0.0])
    assert fit.extra["t"] == pytest.approx(0.6, abs=1e-9)
    # reported as 1/a over a unit highest-order coefficient
    assert fit.numerator_coefficients[0] == pytest.approx(2.5, rel=1e-9)


def test_minimax_lp_recovers_an_exact_model_with_zero_error():
    fit = minimax_lp_fit(W, EXACT, orders=[0.0, 0.5, 1.0, 1.5])
    assert fit.extra["t"] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(fit.evaluate(W), EXACT, rtol=1e-7)


def test_integer_fit_uses_orders_zero_to_four_and_the_common_record():
    w = 10 ** np.arange(-0.8, 1.6001, 0.1)
    g = tree_compliance(TreeSpec(7), w)
    fit = integer_order_fit(w, g)
    np.testing.assert_array_equal(fit.orders, [0, 1, 2, 3, 4])
    assert fit.method == "integer"
    assert np.all(fit.coefficients >= 0)
    assert fit.J == pytest.approx(np.sum(np.abs(fit.evaluate(w) - g) / np.abs(g)))


def test_our_record_and_the_integer_fit_scale_with_the_data():
    w = 10 ** np.arange(-0.8, 1.6001, 0.1)
    g = tree_compliance(TreeSpec(7), w)
    fit = fit_fractional_model(w, g)
    record = from_fit_result(fit)
    assert record.J == fit.J == pytest.approx(0.3951, abs=5e-5)
    assert record.dominant_orders == fit.dominant_orders
    np.testing.assert_allclose(record.evaluate(w), fit.evaluate(w), rtol=1e-12)
    base, scaled = integer_order_fit(w, g), integer_order_fit(w, 100.0 * g)
    assert scaled.J == pytest.approx(base.J, abs=1e-6)
    # J pins the coefficients less tightly than itself: with other SIMD/BLAS kernels
    # (NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4", OPENBLAS_CORETYPE=Haswell) the SQP's end point
    # for the scaled data moved by 3.3e-6 relative while J agreed to 1e-6
    np.testing.assert_allclose(scaled.numerator_coefficients,
                               100.0 * base.numerator_coefficients, rtol=2e-5)


def test_record_text_and_normalised_dominant():
    w = 10 ** np.arange(-0.8, 1.6001, 0.1)
    record = from_fit_result(fit_fractional_model(w, tree_compliance(TreeSpec(7), w)))
    assert record.method == "ours" and record.transfer_function().startswith("561.7 / (s^(11/6) +")
    # at ω0 = 100 the s^(3/2) term (1000) outweighs 6 s^(1/2) (60)
    assert normalised_dominant(np.array([0, 0.5, 1.5]), np.array([2.0, 6.0, 1.0]), 100.0) == [1.5]


def test_clear_errors():
    with pytest.raises(ValueError, match="commensurate order"):
        commensurate_orders(0, 3)
    with pytest.raises(ValueError, match="same length"):
        levy_fit(W, EXACT[:-1])
    with pytest.raises(ValueError, match="non-zero"):
        vinagre_fit(W, np.zeros_like(EXACT))
