"""Tests for fracmon_ros.core.fractional.pade (Padé approximants of s^q)."""

from __future__ import annotations

import numpy as np
import pytest

from fracmon_ros.core.fractional.pade import (
    pade_fractional_power,
    pade_frequency_response,
    pade_state_space,
)


def test_first_order_q095_is_dissertation_ratio() -> None:
    # Leyden ch. 6: s^0.95 ≈ (1 + 39 s)/(39 + s) about s = 1 (monic denominator).
    num, den = pade_fractional_power(0.95, 1, 1.0)
    np.testing.assert_allclose(num, [39.0, 1.0], rtol=1e-12, atol=0)
    np.testing.assert_allclose(den, [1.0, 39.0], rtol=1e-12, atol=0)


@pytest.mark.parametrize("q", [0.2, 0.5, 0.93, 1.5, -0.4])
@pytest.mark.parametrize("s0", [0.1, 1.0, 7.0])
def test_first_order_closed_form(q: float, s0: float) -> None:
    # R_1(s) = s0^q ((1+q) s + (1−q) s0) / ((1−q) s + (1+q) s0), made monic.
    num, den = pade_fractional_power(q, 1, s0)
    lead = 1.0 - q
    np.testing.assert_allclose(den, [1.0, (1.0 + q) * s0 / lead], rtol=1e-12)
    np.testing.assert_allclose(
        num, s0**q * np.array([1.0 + q, (1.0 - q) * s0]) / lead, rtol=1e-12
    )


@pytest.mark.parametrize("order", [1, 2, 3, 4])
@pytest.mark.parametrize("q", [0.3, 0.5, 0.95])
@pytest.mark.parametrize("s0", [0.5, 1.0, 4.0])
def test_matches_power_at_expansion_point(order: int, q: float, s0: float) -> None:
    num, den = pade_fractional_power(q, order, s0)
    assert den[0] == 1.0
    # value and first derivative of s^q at the real point s = s0
    value = np.polyval(num, s0) / np.polyval(den, s0)
    assert value == pytest.approx(s0**q, rel=1e-12)
    dnum, dden = np.polyder(num), np.polyder(den)
    nv, dv = np.polyval(num, s0), np.polyval(den, s0)
    slope = (np.polyval(dnum, s0) * dv - nv * np.polyval(dden, s0)) / dv**2
    assert slope == pytest.approx(q * s0 ** (q - 1.0), rel=1e-10)
    # on the imaginary axis: |R(j s0)| = s0^q exactly (s ↦ s0²/s symmetry)
    r = pade_frequency_response(q, order, s0, s0)
    assert abs(r) == pytest.approx(s0**q, rel=1e-12)


def test_phase_at_s0_approaches_q_pi_over_2() -> None:
    # The phase at ω = s0 is not exact; it converges to qπ/2 with the order.
    q = 0.95
    errs = [
        abs(np.angle(pade_frequency_response(q, n, 1.0, 1.0)) - q * np.pi / 2)
        for n in (1, 2, 3, 4)
    ]
    # first order: (1 + 39j)/(39 + j) = (78 + 1520j)/1522, phase atan(1520/78) vs 85.5°
    first_order_error = np.degrees(np.arctan2(1520.0, 78.0)) - 85.5
    assert np.degrees(errs[0]) == pytest.approx(first_order_error, abs=1e-9)
    assert 1.5 < np.degrees(errs[0]) < 1.6  # the approximant, not the arithmetic above
    assert all(b < 0.5 * a for a, b in zip(errs, errs[1:], strict=False))


@pytest.mark.parametrize("q", [0.1, 0.5, 0.95])
@pytest.mark.parametrize("s0", [0.3, 1.0, 10.0])
def test_error_decreases_with_order_on_band(q: float, s0: float) -> None:
    w = np.logspace(np.log10(s0 / 3.0), np.log10(3.0 * s0), 41)
    exact = (1j * w) ** q
    errors = []
    for order in (1, 2, 3, 4):
        r = pade_frequency_response(q, order, s0, w)
        errors.append(float(np.max(np.abs(r - exact) / np.abs(exact))))
    assert all(b < 0.5 * a for a, b in zip(errors, errors[1:], strict=False))
    assert errors[-1] < 0.01


@pytest.mark.parametrize("order", [1, 2, 3, 4])
@pytest.mark.parametrize("q", [0.05, 0.3, 0.5, 0.7, 0.95])
@pytest.mark.parametrize("s0", [0.2, 1.0, 5.0])
def test_poles_and_zeros_in_left_half_plane(order: int, q: float, s0: float) -> None:
    num, den = pade_fractional_power(q, order, s0)
    poles, zeros = np.roots(den), np.roots(num)
    assert np.all(poles.real < 0.0)
    assert np.all(zeros.real < 0.0)
    # for 0 < q < 1 they are real and negative (interlacing on the negative axis)
    assert np.max(np.abs(poles.imag)) < 1e-8 * np.max(np.abs(poles))


@pytest.mark.parametrize("order", [1, 2, 3])
def test_state_space_realises_transfer_function(order: int) -> None:
    q, s0 = 0.93, 1.0
    a, b, c, d = pade_state_space(q, order, s0)
    assert a.shape == (order, order)
    assert b.shape == (order, 1)
    assert c.shape == (1, order)
    assert d.shape == (1, 1)
    num, den = pade_fractional_power(q, order, s0)
    for s in (0.3j, 1.0 + 0.0j, 2.0 + 1.0j, 10.0j):
        tf_ss = (c @ np.linalg.solve(s * np.eye(order) - a, b) + d)[0, 0]
        assert tf_ss == pytest.approx(np.polyval(num, s) / np.polyval(den, s), rel=1e-12)
    assert np.all(np.linalg.eigvals(a).real < 0.0)


def test_frequency_response_shape_and_default_formula() -> None:
    w = np.array([[0.5, 1.0], [2.0, 3.0]])
    r = pade_frequency_response(0.95, 1, 1.0, w)
    assert r.shape == w.shape
    np.testing.assert_allclose(r, (1 + 39j * w) / (39 + 1j * w), rtol=1e-13)


def test_bad_inputs_raise() -> None:
    with pytest.raises(ValueError, match="is an integer"):
        pade_fractional_power(1.0, 1, 1.0)
    with pytest.raises(ValueError, match="order must be >= 1"):
        pade_fractional_power(0.5, 0, 1.0)
    with pytest.raises(ValueError, match="order must be an integer"):
        pade_fractional_power(0.5, 1.5, 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="s0 must be a finite expansion point > 0"):
        pade_fractional_power(0.5, 1, -1.0)
    with pytest.raises(ValueError, match="q must be finite"):
        pade_fractional_power(float("inf"), 1, 1.0)
    with pytest.raises(ValueError, match="w contains non-finite"):
        pade_frequency_response(0.5, 1, 1.0, [1.0, np.nan])
