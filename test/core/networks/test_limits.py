"""Chapter-5 large-network limits and the tree's half-order band width."""

import numpy as np
import pytest

from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance
from fracmon_ros.core.networks.limits import (
    half_order_band_widths,
    ladder_input_admittance_limit,
    ladder_limit_admittance,
    tree_compliances_up_to,
    tree_limit_admittance,
)
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance


@pytest.mark.parametrize("mass", [0.0, 0.01])
def test_long_ladder_converges_to_the_implicit_operator(mass):
    w = np.logspace(-2, 1, 7)
    s = 1j * w
    y1, y2 = 100.0, 1.0 * s
    g = ladder_compliance(LadderSpec(20000, 100.0, 1.0, masses=mass), w)
    limit = ladder_input_admittance_limit(s, y1, y2, mass)
    np.testing.assert_allclose(1.0 / g, limit, rtol=1e-9)
    # the dissertation's operator solves Y² − (a + 2Y1) Y + Y1² = 0
    y_eq = ladder_limit_admittance(s, y1, y2, mass)
    a = mass * s**2 + y2
    residual = y_eq**2 - (a + 2 * y1) * y_eq + y1**2
    np.testing.assert_allclose(residual, 0, atol=1e-8 * np.abs(y_eq**2).max())


def test_massless_tree_limit_is_sqrt_y1_y2():
    w = np.logspace(-1, 1, 5)
    s = 1j * w
    deep = tree_compliance(TreeSpec(60, 2.0, 1.0), w)
    np.testing.assert_allclose(1.0 / deep, tree_limit_admittance(s, 2.0, 1.0 * s), rtol=1e-6)
    np.testing.assert_allclose(tree_limit_admittance(s, 2.0, s), np.sqrt(2.0 * s), rtol=1e-14)


def test_tree_limit_with_mass_is_a_root_of_the_cubic_and_matches_deep_trees():
    w = np.logspace(-1, 1, 5)
    s = 1j * w
    m = 0.05
    y = tree_limit_admittance(s, 2.0, s, mass=m)
    a = m * s**2
    cubic = y**3 - a * y**2 - (a * (2.0 + s) + 2.0 * s) * y - a * 2.0 * s
    assert np.max(np.abs(cubic)) < 1e-9
    deep = tree_compliance(TreeSpec(80, 2.0, 1.0, masses=m), w)
    np.testing.assert_allclose(1.0 / deep, y, rtol=1e-6)


def test_layer_sweep_matches_tree_compliance():
    w = np.logspace(-2, 2, 21)
    for n, g in enumerate(tree_compliances_up_to(6, 2.0, 1.0, w), start=1):
        np.testing.assert_allclose(g, tree_compliance(TreeSpec(n, 2.0, 1.0), w), rtol=1e-12)


def test_half_order_band_widths():
    result = half_order_band_widths(100)
    width = result["width"]
    # one layer: phase −atan(ωb/k) within 45 ± 2.5° ⇔ ω b/k ∈ [tan 42.5°, tan 47.5°]
    expected_one = np.log10(np.tan(np.radians(47.5)) / np.tan(np.radians(42.5)))
    assert width[0] == pytest.approx(expected_one, abs=2e-3)
    assert np.all(np.isfinite(width))
    assert np.all(np.diff(width) > 0)  # the band grows with every layer
    # the band stays centred on k/b = 2 rad/s (log10 2 ≈ 0.301)
    centre = 0.5 * (result["low"] + result["high"])
    assert np.all(np.abs(centre - np.log10(2.0)) < 0.2)
    assert 5.0 < width[-1] < 9.0  # dissertation fit 1.07·100^0.41 ≈ 7.1 decades
