"""Order spectrum: local orders from phase and slope, their noise, which band moved, figure."""

import numpy as np
import pytest

from fracmon_ros.core.identification.order_spectrum import moved_band, order_spectrum
from fracmon_ros.core.identification.uncertainty import add_line_noise
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance
from fracmon_ros.figures.spectrum import plot_order_spectrum

TREE_W = 10 ** np.linspace(-0.8, 1.6, 25)


@pytest.mark.parametrize("q", [0.5, 1 / 3, 1.7])
def test_pure_power_law_has_its_order_everywhere(q):
    w = np.sort(10 ** np.random.default_rng(1).uniform(-2, 2, 30))   # non-uniform spacing
    g = 3.0 * (1j * w) ** (-q)
    sp = order_spectrum(w, g)
    np.testing.assert_allclose(sp.phase_order, q, atol=1e-12)
    np.testing.assert_allclose(sp.slope_order, q, atol=1e-9)
    assert np.all(np.isnan(sp.phase_order_std))


def test_half_order_tree_mid_band():
    sp = order_spectrum(TREE_W, tree_compliance(TreeSpec(7), TREE_W))
    mid = (TREE_W > 0.5) & (TREE_W < 10)
    np.testing.assert_allclose(sp.phase_order[mid], 0.5, atol=0.02)
    np.testing.assert_allclose(sp.slope_order[mid], 0.5, atol=0.04)


def test_unwrapped_phase_beyond_180_degrees():
    w = 10 ** np.linspace(-1, 1, 21)
    g = (1j * w) ** (-2.5)                      # −225°: wraps in (−π, π]
    np.testing.assert_allclose(order_spectrum(w, g).phase_order, 2.5, atol=1e-12)


def test_propagated_noise_matches_monte_carlo():
    g = tree_compliance(TreeSpec(7), TREE_W)
    sigma = np.linspace(1e-3, 3e-3, TREE_W.size)
    sp = order_spectrum(TREE_W, g, sigma, sigma)
    rng = np.random.default_rng(4)
    draws = np.array([[*order_spectrum(TREE_W, add_line_noise(g, sigma, sigma, rng)).phase_order,
                       *order_spectrum(TREE_W, add_line_noise(g, sigma, sigma, rng)).slope_order]
                      for _ in range(2000)])
    n = TREE_W.size
    np.testing.assert_allclose(draws[:, :n].std(axis=0), sp.phase_order_std, rtol=0.1)
    np.testing.assert_allclose(draws[:, n:].std(axis=0), sp.slope_order_std, rtol=0.1)


def test_moved_band_wide_for_input_damage_narrow_for_deep_damage():
    sigma = 4e-4
    base = order_spectrum(TREE_W, tree_compliance(TreeSpec(7), TREE_W), sigma, sigma)
    near = order_spectrum(TREE_W, tree_compliance(TreeSpec(7, damage=("spring:1:1=0.1",)),
                                                  TREE_W), sigma, sigma)
    deep = order_spectrum(TREE_W, tree_compliance(TreeSpec(7, damage=("spring:7:1=0.1",)),
                                                  TREE_W), sigma, sigma)
    wide = moved_band(base, near)
    narrow = moved_band(base, deep)
    assert wide.fraction > 0.6 and wide.decades > 1.5
    assert 0 < narrow.fraction < 0.3
    assert narrow.high < 1.0                   # deep damage: only the low-frequency end
    assert not moved_band(base, base).moved.any()
    assert np.isnan(moved_band(base, base).low)


def test_plot_writes_png(tmp_path):
    base = order_spectrum(TREE_W, tree_compliance(TreeSpec(7), TREE_W), 1e-3, 1e-3)
    dmg = order_spectrum(TREE_W, tree_compliance(TreeSpec(7, damage=("damper:1:1=0.1",)),
                                                 TREE_W))
    out = plot_order_spectrum([("healthy", base), ("damper:1:1 ×0.1", dmg)],
                              tmp_path / "spectrum.png", title="order spectrum")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError):
        plot_order_spectrum([], tmp_path / "x.png")


def test_errors():
    with pytest.raises(ValueError, match="same length"):
        order_spectrum(TREE_W, np.ones(3))
    with pytest.raises(ValueError, match="distinct"):
        order_spectrum(np.array([1.0, 1.0, 2.0]), np.ones(3, complex))
    a = order_spectrum(TREE_W, np.ones(25, complex))
    b = order_spectrum(TREE_W[:-1], np.ones(24, complex))
    with pytest.raises(ValueError, match="different lines"):
        moved_band(a, b)
