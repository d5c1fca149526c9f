"""Tests for fracmon_ros.core.fractional.models (GL time stepping of the ch.-3 models)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, solve_ivp
from scipy.linalg import solve_triangular, toeplitz
from scipy.special import gamma

from fracmon_ros.core.fractional.models import (
    BLOCK,
    half_order_tree_model_gain,
    model_symbol,
    root_acceleration_test_input,
    root_acceleration_test_velocity,
    solve_fractional_force_model,
    solve_fractional_model,
    solve_lower_toeplitz,
)

# ------------------------------------------------------------------ helpers


def talbot_inverse(
    transform: Callable[[np.ndarray], np.ndarray], t: np.ndarray, m: int = 20
) -> np.ndarray:
    """Inverse Laplace transform by the fixed Talbot contour (Abate & Valkó 2004).

    Independent of any time stepping; about 1e-12 absolute accuracy with ``m = 20``
    for the smooth, decaying transforms used here (checked on e^-t, sin t, t^0.5).
    """
    k = np.arange(1, m)
    theta = k * np.pi / m
    cot = 1.0 / np.tan(theta)
    out = np.empty(len(t))
    for i, ti in enumerate(t):
        r = 2.0 * m / (5.0 * ti)
        s = r * theta * (cot + 1j)
        sigma = theta + (theta * cot - 1.0) * cot
        head = 0.5 * (transform(np.array([r + 0j]))[0] * np.exp(r * ti)).real
        body = np.sum((np.exp(ti * s) * transform(s) * (1.0 + 1j * sigma)).real)
        out[i] = r / m * (head + body)
    return out


def test_talbot_helper_is_accurate() -> None:
    t = np.array([0.3, 1.0, 2.5, 6.0])
    np.testing.assert_allclose(
        talbot_inverse(lambda s: 1.0 / (s * s + 1.0), t), np.sin(t), atol=1e-10
    )
    np.testing.assert_allclose(
        talbot_inverse(lambda s: s**-1.5, t), np.sqrt(t) / gamma(1.5), atol=1e-10
    )


def _grid(dt: float, t_end: float) -> np.ndarray:
    return np.arange(int(round(t_end / dt)) + 1) * dt


def _checkpoints(dt: float, t_end: float, step: float = 0.25) -> np.ndarray:
    """Sample indices of t = step, 2·step, …, t_end (exact multiples of dt)."""
    stride = int(round(step / dt))
    return np.arange(stride, int(round(t_end / dt)) + 1, stride)


# ------------------------------------------------------ root-acceleration input


def test_root_input_values() -> None:
    t = np.array([-0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0])
    inp = root_acceleration_test_input(t)
    np.testing.assert_array_equal(inp.acceleration, [0, 1, 1, -1, -1, 0, 0])
    np.testing.assert_allclose(inp.displacement, [0, 0, 0.125, 0.5, 0.875, 1.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(
        root_acceleration_test_velocity(t), [0, 0, 0.5, 1.0, 0.5, 0.0, 0.0], atol=1e-15
    )


def test_root_input_displacement_is_double_integral() -> None:
    dt = 1e-4
    t = _grid(dt, 3.0)
    inp = root_acceleration_test_input(t)
    vel = cumulative_trapezoid(inp.acceleration, t, initial=0.0)
    np.testing.assert_allclose(vel, root_acceleration_test_velocity(t), atol=2 * dt)
    disp = cumulative_trapezoid(vel, t, initial=0.0)
    np.testing.assert_allclose(disp, inp.displacement, atol=4 * dt)


def test_half_order_gain() -> None:
    assert half_order_tree_model_gain(2.0, 1.0) == pytest.approx(np.sqrt(2.0), rel=1e-15)
    with pytest.raises(ValueError, match="k \\(spring constant\\) must be finite and > 0"):
        half_order_tree_model_gain(0.0, 1.0)
    with pytest.raises(ValueError, match="b \\(damping constant\\)"):
        half_order_tree_model_gain(1.0, -1.0)


# ------------------------------------------------------------- Toeplitz solve


@pytest.mark.parametrize("n", [0, 1, 5, BLOCK, BLOCK + 1, 3 * BLOCK - 7, 1000])
def test_lower_toeplitz_matches_dense_solve(n: int) -> None:
    rng = np.random.default_rng(n)
    a = np.concatenate([[3.0], 0.5 * rng.standard_normal(max(n - 1, 0)) / np.arange(1, n) ** 1.5])
    r = rng.standard_normal(n)
    if n:
        expected = solve_triangular(toeplitz(a[:n], np.zeros(n)), r, lower=True)
    else:
        expected = np.empty(0)
    for method in ("direct", "fft"):
        x = solve_lower_toeplitz(a, r, method=method)
        assert x.shape == (n,)
        scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
        np.testing.assert_allclose(x, expected, rtol=0, atol=1e-12 * scale)


def test_lower_toeplitz_short_coefficients_padded() -> None:
    # a = [1, -1]: x is the running sum of r.
    r = np.arange(1.0, 400.0)
    for method in ("direct", "fft"):
        x = solve_lower_toeplitz([1.0, -1.0], r, method=method)
        np.testing.assert_allclose(x, np.cumsum(r), rtol=1e-12)


def test_lower_toeplitz_rejects_singular() -> None:
    with pytest.raises(ValueError, match="a\\[0\\] must be non-zero"):
        solve_lower_toeplitz([0.0, 1.0], np.ones(3))


def test_model_symbol() -> None:
    dt, q, g, m = 0.01, 0.5, 2.0, 3.0
    a = model_symbol(6, dt, q, g, m)
    w = [1.0, -0.5, -0.125, -0.0625, -5 / 128, -7 / 256]
    expected = g * dt**-q * np.array(w) + m / dt**2 * np.array([1.0, -2.0, 1.0, 0, 0, 0])
    np.testing.assert_allclose(a, expected, rtol=1e-14)


# ------------------------------------------------- analytic and ODE references


@pytest.mark.parametrize("q", [0.5, 1.0 / 3.0, 2.0 / 3.0])
@pytest.mark.parametrize("power", [1.0, 2.0])
def test_massless_force_model_is_riemann_liouville_integral(q: float, power: float) -> None:
    # gain D^q x = t^a  ->  x = Γ(a+1)/Γ(a+1+q) t^(a+q) / gain, GL error O(dt), constant < 1.
    gain = 2.0
    for dt in (2e-3, 1e-3):
        t = _grid(dt, 2.0)
        x = solve_fractional_force_model(t**power, dt, q, gain, 0.0)
        exact = gamma(power + 1) / gamma(power + 1 + q) * t ** (power + q) / gain
        assert np.max(np.abs(x - exact)) < 1.0 * dt


def _ivp_reference(
    t: np.ndarray, mass: float, damping: float, stiffness: float, force: Callable[[float], float]
) -> np.ndarray:
    """x(t) of mass·ẍ + damping·ẋ + stiffness·x = force(t) from rest at t = 0, by solve_ivp."""

    def rhs(tt: float, y: np.ndarray) -> list[float]:
        return [y[1], (force(tt) - damping * y[1] - stiffness * y[0]) / mass]

    sol = solve_ivp(
        rhs, (0.0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853"
    )
    return sol.y[0]


def test_order_one_force_model_matches_ode() -> None:
    # q = 1: m ẍ + g ẋ = f (implicit Euler); error O(dt), halves with dt.
    m, g = 1.5, 0.8
    force = np.sin
    errors = []
    for dt in (2e-3, 1e-3):
        t = _grid(dt, 6.0)
        idx = _checkpoints(dt, 6.0)
        x = solve_fractional_force_model(force(t), dt, 1.0, g, m)
        ref = _ivp_reference(t[idx], m, g, 0.0, force)
        errors.append(np.max(np.abs(x[idx] - ref)))
        assert errors[-1] < 2.0 * dt
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)


def test_order_zero_force_model_matches_ode() -> None:
    # q = 0: m ẍ + g x = f, a spring-mass oscillator; backward differences, O(dt).
    m, g = 1.0, 4.0
    dt = 1e-3
    t = _grid(dt, 5.0)
    idx = _checkpoints(dt, 5.0)
    x = solve_fractional_force_model(np.cos(t), dt, 0.0, g, m)
    ref = _ivp_reference(t[idx], m, 0.0, g, np.cos)
    assert np.max(np.abs(x[idx] - ref)) < 5.0 * dt


def test_order_one_motion_model_matches_ode() -> None:
    # q = 1: m ẍ + g ẋ = g u̇ with the root-acceleration input u = x_11.
    m, g = 1.0, np.sqrt(2.0)
    dt = 1e-3
    t = _grid(dt, 6.0)
    idx = _checkpoints(dt, 6.0)
    u = root_acceleration_test_input(t).displacement
    x = solve_fractional_model(u, dt, 1.0, g, m)

    def rhs(tt: float, y: np.ndarray) -> list[float]:
        return [y[1], g * (float(root_acceleration_test_velocity(tt)) - y[1]) / m]

    sol = solve_ivp(rhs, (0.0, 6.0), [0.0, 0.0], t_eval=t[idx], rtol=1e-11, atol=1e-13,
                    method="DOP853", max_step=0.05)
    assert np.max(np.abs(x[idx] - sol.y[0])) < 1.0 * dt


@pytest.mark.parametrize("q", [0.5, 2.0 / 3.0, 1.0 / 3.0])
def test_tree_model_root_input_matches_laplace_inverse(q: float) -> None:
    # m ẍ + g D^q x = g D^q x_11 with x_11 the double integral of the root acceleration.
    # X = G U, G = g s^q/(m s² + g s^q).  x_11 = y(t) − 2y(t−1) + y(t−2) with y = t²/2 H(t),
    # so x = z(t) − 2 z(t−1) + z(t−2), z = L⁻¹[G/s³] by Talbot inversion.
    m, g = 1.0, half_order_tree_model_gain(2.0, 1.0)

    def z(tau: np.ndarray) -> np.ndarray:
        out = np.zeros_like(tau)
        pos = tau > 0
        out[pos] = talbot_inverse(lambda s: g * s**q / (m * s**2 + g * s**q) / s**3, tau[pos])
        return out

    errors = []
    for dt in (2e-3, 1e-3):
        t = _grid(dt, 8.0)
        idx = _checkpoints(dt, 8.0)
        x = solve_fractional_model(root_acceleration_test_input(t).displacement, dt, q, g, m)
        tt = t[idx]
        exact = z(tt) - 2.0 * z(tt - 1.0) + z(tt - 2.0)
        errors.append(np.max(np.abs(x[idx] - exact)))
        assert errors[-1] < 1.0 * dt
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)


@pytest.mark.parametrize("q", [0.5, 1.0 / 3.0])
def test_fractional_force_model_matches_laplace_inverse(q: float) -> None:
    # m ẍ + g D^q x = t e^(−t): X = 1 / ((s+1)² (m s² + g s^q)).
    m, g = 2.0, 0.7
    dt = 1e-3
    t = _grid(dt, 8.0)
    idx = _checkpoints(dt, 8.0)
    x = solve_fractional_force_model(t * np.exp(-t), dt, q, g, m)
    exact = talbot_inverse(lambda s: 1.0 / ((s + 1.0) ** 2 * (m * s**2 + g * s**q)), t[idx])
    assert np.max(np.abs(x[idx] - exact)) < 1.0 * dt


# --------------------------------------------------------- fft versus direct


@pytest.mark.parametrize(
    ("q", "gain", "mass"),
    [(0.5, np.sqrt(2.0), 1.0), (1.0 / 3.0, 1.0, 0.2), (2.0 / 3.0, 0.3, 5.0), (0.0, 1.0, 1.0),
     (1.0, 1.0, 1.0), (0.5, 1.0, 0.0)],
)
def test_force_model_fft_matches_direct(q: float, gain: float, mass: float) -> None:
    dt = 1e-3
    n = 3001
    t = np.arange(n) * dt
    f = np.sin(3.0 * t) + 0.5
    x_fft = solve_fractional_force_model(f, dt, q, gain, mass, method="fft")
    x_dir = solve_fractional_force_model(f, dt, q, gain, mass, method="direct")
    assert np.max(np.abs(x_fft - x_dir)) / np.max(np.abs(x_dir)) < 1e-9


@pytest.mark.parametrize(("q", "mass"), [(0.5, 1.0), (1.0 / 3.0, 0.3), (2.0 / 3.0, 4.0)])
def test_motion_model_fft_matches_direct(q: float, mass: float) -> None:
    dt = 2e-3
    t = _grid(dt, 6.0)
    u = root_acceleration_test_input(t).displacement
    x_fft = solve_fractional_model(u, dt, q, 1.3, mass, method="fft")
    x_dir = solve_fractional_model(u, dt, q, 1.3, mass, method="direct")
    assert np.max(np.abs(x_fft - x_dir)) / np.max(np.abs(x_dir)) < 1e-9


def test_massless_motion_model_is_identity() -> None:
    u = np.linspace(0.0, 1.0, 50) ** 2
    x = solve_fractional_model(u, 0.01, 0.5, 2.0, 0.0)
    np.testing.assert_array_equal(x, u)
    assert x is not u


def test_tree_model_settles_to_root_displacement() -> None:
    # The static gain of g s^q/(m s² + g s^q) is 1: x_last → x_11 = 1 (slowly, power law).
    dt = 5e-3
    t = _grid(dt, 60.0)
    u = root_acceleration_test_input(t).displacement
    x = solve_fractional_model(u, dt, 0.5, np.sqrt(2.0), 1.0)
    assert abs(x[-1] - 1.0) < 0.05


# ------------------------------------------------------------- bad inputs


def test_bad_inputs_raise() -> None:
    u = np.zeros(10)
    with pytest.raises(ValueError, match="dt must be finite and > 0"):
        solve_fractional_model(u, -1.0, 0.5, 1.0, 1.0)
    with pytest.raises(ValueError, match="gain must be finite and > 0"):
        solve_fractional_model(u, 0.1, 0.5, 0.0, 1.0)
    with pytest.raises(ValueError, match="mass must be finite and >= 0"):
        solve_fractional_force_model(u, 0.1, 0.5, 1.0, -1.0)
    with pytest.raises(ValueError, match="both 0"):
        solve_fractional_force_model(u, 0.1, 0.5, 0.0, 0.0)
    with pytest.raises(ValueError, match="q must be finite and >= 0"):
        solve_fractional_force_model(u, 0.1, -0.5, 1.0, 1.0)
    with pytest.raises(ValueError, match="u must be a 1-D array"):
        solve_fractional_model(np.zeros((3, 3)), 0.1, 0.5, 1.0, 1.0)
    with pytest.raises(ValueError, match="f contains non-finite"):
        solve_fractional_force_model(np.array([0.0, np.inf]), 0.1, 0.5, 1.0, 1.0)
    with pytest.raises(ValueError, match="method must be one of"):
        solve_fractional_force_model(u, 0.1, 0.5, 1.0, 1.0, method="bogus")  # type: ignore[arg-type]
