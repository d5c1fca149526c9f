"""Automatic band: windows, the excited-lines guarantee, and the choice on the tree."""

import numpy as np
import pytest

from fracmon_ros.core.identification.auto_band import band_windows, choose_band
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance

TREE_W = 10 ** np.linspace(-0.8, 1.6, 25)


def test_windows_respect_minimum_width():
    wins = band_windows(TREE_W, min_lines=8, min_decades=1.0, edge_step=1)
    assert (0, 25) in wins
    for a, b in wins:
        assert b - a >= 8
        assert np.log10(TREE_W[b - 1] / TREE_W[a]) >= 1.0 - 1e-9
    assert len(wins) == sum(25 - n + 1 for n in range(11, 26))   # ≥ 11 lines = 1 decade
    assert len(band_windows(TREE_W, edge_step=2)) < len(wins) / 2


@pytest.mark.slow
def test_never_outside_the_excited_lines():
    """Non-excited lines carry garbage; no window ever fitted may contain one."""
    rng = np.random.default_rng(0)
    w = np.sort(np.concatenate([TREE_W, 10 ** rng.uniform(-2, 3, 15)]))
    g = tree_compliance(TreeSpec(7), w)
    excited = np.isin(w, TREE_W)
    g[~excited] = rng.standard_normal((~excited).sum()) * 1e3 + 1j
    coherence = np.where(excited, 0.99, 0.0)
    coherence[np.flatnonzero(excited)[5]] = 0.1          # one excited line drowned in noise
    allowed = set(w[excited & (coherence >= 0.5)])
    seen: list[np.ndarray] = []

    def recording_fit(wf, gf):
        seen.append(wf.copy())
        return fit_fractional_model(wf, gf, max_iter=20)

    choice = choose_band(w, g, excited=excited, coherence=coherence, fit=recording_fit,
                         edge_step=4)
    assert seen
    for wf in seen:
        assert set(wf) <= allowed
    assert set(w[choice.indices]) <= allowed
    assert min(allowed) <= choice.low <= choice.high <= max(allowed)
    np.testing.assert_array_equal(choice.frequencies, w[choice.indices])


@pytest.mark.slow
def test_tree_choices():
    healthy = tree_compliance(TreeSpec(7), TREE_W)
    c = choose_band(TREE_W, healthy, edge_step=3)
    assert c.fit.dominant_order == pytest.approx(0.5)
    assert c.best.margin > 0.95
    # 100× stiffer first spring: the full band cannot decide between 1/2 and 2/3 (tie); the
    # chosen window resolves one order much more clearly
    g = tree_compliance(TreeSpec(7, damage=("spring:1:1=100",)), TREE_W)
    full = fit_fractional_model(TREE_W, g)
    shares = np.sort(full.shares)[::-1]
    c = choose_band(TREE_W, g, edge_step=3)
    assert len(c.fit.dominant_orders) == 1
    assert c.best.margin > (shares[0] - shares[1]) + 0.2
    assert c.indices.size >= 8
    d = c.as_dict()
    assert d["windows_evaluated"] == len(c.windows) and d["band_low"] == c.low


def test_errors():
    g = tree_compliance(TreeSpec(3), TREE_W)
    with pytest.raises(ValueError, match="fewer than two"):
        choose_band(TREE_W, g, excited=np.zeros(25, bool))
    with pytest.raises(ValueError, match="one flag per line"):
        choose_band(TREE_W, g, excited=np.ones(3, bool))
    with pytest.raises(ValueError):
        band_windows(TREE_W, min_lines=1)
