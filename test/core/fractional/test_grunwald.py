"""Tests for fracmon_ros.core.fractional.grunwald (Grünwald–Letnikov weights and derivatives)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import binom, gamma

from fracmon_ros.core.fractional.grunwald import causal_convolve, gl_derivative, gl_weights

# ------------------------------------------------------------------ weights


def test_weights_half_order_first_terms() -> None:
    # (1 - z)^(1/2) = 1 - z/2 - z^2/8 - z^3/16 - 5 z^4/128 - ...
    w = gl_weights(0.5, 5)
    np.testing.assert_allclose(w, [1.0, -0.5, -0.125, -0.0625, -5.0 / 128.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("q", [0.37, 0.5, 1.5, -0.5, 2.3])
def test_weights_match_binomial(q: float) -> None:
    j = np.arange(60)
    expected = (-1.0) ** j * binom(q, j)
    np.testing.assert_allclose(gl_weights(q, 60), expected, rtol=1e-12, atol=1e-15)


def test_weights_integer_order_terminate() -> None:
    np.testing.assert_array_equal(gl_weights(2, 6), [1.0, -2.0, 1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(gl_weights(0, 4), [1.0, 0.0, 0.0, 0.0])


def test_weights_partial_sums_are_weights_of_order_minus_one() -> None:
    # (1 - z)^q / (1 - z) = (1 - z)^(q-1): cumulative sums of w^(q) are w^(q-1).
    q = 0.6
    np.testing.assert_allclose(
        np.cumsum(gl_weights(q, 200)), gl_weights(q - 1.0, 200), rtol=1e-12, atol=1e-15
    )


def test_weights_empty_and_bad_n() -> None:
    assert gl_weights(0.5, 0).shape == (0,)
    with pytest.raises(ValueError, match="n must be >= 0"):
        gl_weights(0.5, -1)
    with pytest.raises(ValueError, match="n must be an integer"):
        gl_weights(0.5, 3.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="q must be finite"):
        gl_weights(float("nan"), 3)


# ------------------------------------------------------------- derivatives


def _grid(dt: float, t_end: float) -> np.ndarray:
    return np.arange(int(round(t_end / dt)) + 1) * dt


def _max_error_away_from_zero(
    power: float, q: float, dt: float, t_min: float = 0.5, t_end: float = 2.0
) -> float:
    """Max |GL D^q t^p − Γ(p+1)/Γ(p+1−q) t^(p−q)| on [t_min, t_end]."""
    t = _grid(dt, t_end)
    approx = gl_derivative(t**power, q, dt)
    exact = gamma(power + 1.0) / gamma(power + 1.0 - q) * t ** (power - q)
    mask = t >= t_min
    return float(np.max(np.abs(approx - exact)[mask]))


def test_half_derivative_of_t() -> None:
    # D^(1/2) t = 2 sqrt(t/pi); GL error is O(dt) at fixed t > 0 (constant below 1 here).
    dt = 1e-3
    t = _grid(dt, 2.0)
    d = gl_derivative(t, 0.5, dt)
    exact = 2.0 * np.sqrt(t / np.pi)
    mask = t >= 0.5
    assert np.max(np.abs(d - exact)[mask]) < 1.0 * dt


def test_half_derivative_of_t_squared() -> None:
    # D^(1/2) t^2 = Γ(3)/Γ(2.5) t^1.5
    dt = 1e-3
    t = _grid(dt, 2.0)
    d = gl_derivative(t**2, 0.5, dt)
    exact = gamma(3.0) / gamma(2.5) * t**1.5
    assert np.max(np.abs(d - exact)) < 2.0 * dt


@pytest.mark.parametrize("power", [1.0, 2.0])
@pytest.mark.parametrize("q", [0.5, 1.0 / 3.0, 0.8])
def test_first_order_convergence(power: float, q: float) -> None:
    e1 = _max_error_away_from_zero(power, q, 4e-3)
    e2 = _max_error_away_from_zero(power, q, 1e-3)
    observed_order = np.log(e1 / e2) / np.log(4.0)
    assert 0.9 < observed_order < 1.1


def test_negative_order_is_fractional_integral() -> None:
    # D^(-1/2) t = Γ(2)/Γ(2.5) t^1.5 (Riemann–Liouville integral), O(dt)
    dt = 1e-3
    t = _grid(dt, 2.0)
    d = gl_derivative(t, -0.5, dt)
    exact = gamma(2.0) / gamma(2.5) * t**1.5
    assert np.max(np.abs(d - exact)) < 1.0 * dt


@pytest.mark.parametrize("q", [0.3, 0.5, 1.7, -0.5])
def test_fft_matches_direct(q: float) -> None:
    rng = np.random.default_rng(1234)
    f = np.cumsum(rng.standard_normal(3000))
    dt = 0.01
    d_fft = gl_derivative(f, q, dt, method="fft")
    d_dir = gl_derivative(f, q, dt, method="direct")
    rel = np.max(np.abs(d_fft - d_dir)) / np.max(np.abs(d_dir))
    assert rel < 1e-10


def test_order_one_is_backward_difference() -> None:
    rng = np.random.default_rng(7)
    f = rng.standard_normal(500)
    dt = 0.02
    expected = np.diff(f, prepend=0.0) / dt
    for method in ("fft", "direct"):
        d = gl_derivative(f, 1.0, dt, method=method)
        np.testing.assert_allclose(d, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)))


def test_order_zero_is_identity() -> None:
    rng = np.random.default_rng(8)
    f = rng.standard_normal(400)
    for method in ("fft", "direct"):
        np.testing.assert_allclose(gl_derivative(f, 0.0, 0.1, method=method), f, atol=1e-13)


def test_order_minus_one_is_rectangle_rule() -> None:
    rng = np.random.default_rng(9)
    f = rng.standard_normal(300)
    dt = 0.05
    np.testing.assert_allclose(gl_derivative(f, -1.0, dt), dt * np.cumsum(f), atol=1e-12)


def test_axis_argument() -> None:
    rng = np.random.default_rng(10)
    f = rng.standard_normal((200, 3))
    d = gl_derivative(f, 0.4, 0.01, axis=0)
    for c in range(3):
        np.testing.assert_allclose(d[:, c], gl_derivative(f[:, c], 0.4, 0.01), atol=1e-12)
    d_direct = gl_derivative(f, 0.4, 0.01, method="direct", axis=0)
    np.testing.assert_allclose(d, d_direct, atol=1e-11)


def test_causal_convolve_small_example() -> None:
    y = causal_convolve([1.0, 2.0, 3.0, 4.0], [1.0, 0.0, -1.0], method="direct")
    np.testing.assert_array_equal(y, [1.0, 2.0, 2.0])
    np.testing.assert_allclose(causal_convolve([1.0, 2.0, 3.0], [1.0, 0.0, -1.0]), y, atol=1e-14)


def test_bad_inputs_raise() -> None:
    f = np.ones(10)
    with pytest.raises(ValueError, match="dt must be a finite positive"):
        gl_derivative(f, 0.5, 0.0)
    with pytest.raises(ValueError, match="method must be one of"):
        gl_derivative(f, 0.5, 0.1, method="slow")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="non-finite"):
        gl_derivative(np.array([1.0, np.nan]), 0.5, 0.1)
    with pytest.raises(ValueError, match="scalar"):
        gl_derivative(1.0, 0.5, 0.1)
    with pytest.raises(ValueError, match="h has 2 entries"):
        causal_convolve([1.0, 2.0], f)
