"""Structure selection (BIC over nested numerators) and robust line weights of ``identify_frf``.

Noise: complex Gaussian, relative to |G|, fixed seeds.  The BIC margins seen with these seeds
are ≥ 10 between the chosen structure and the next one, so the choice does not hinge on the last
bits of the arithmetic.
"""

from __future__ import annotations

import numpy as np
import pytest

from fracmon_ros.core.identification.frf_fit import identify_frf
from fracmon_ros.core.identification.robust import coherence_weights, huber_weights
from fracmon_ros.core.identification.structure import bic, numerator_ladder

W = np.logspace(-2, 2, 41)
S = 1j * W


def noisy(g: np.ndarray, level: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return g * (1 + level * (rng.standard_normal(g.size) + 1j * rng.standard_normal(g.size))
                / np.sqrt(2))


def test_ladder_is_nested_and_capped():
    ladder = numerator_ladder("1/6", "13/6")
    assert [n[-1] for n in ladder] == pytest.approx([0, 0.5, 1, 1.5, 13 / 6])
    for small, big in zip(ladder, ladder[1:], strict=False):
        assert set(small) < set(big)
    fine = numerator_ladder("0.01", "2.2")  # numerator orders on the 0.1 grid, not 221 of them
    assert len(fine[-1]) == 23 and fine[-1][1] == pytest.approx(0.1)
    assert numerator_ladder("1/6", "1/2")[-1] == pytest.approx((0, 1 / 6, 1 / 3, 1 / 2))


@pytest.mark.parametrize("g, top", [
    (1 / (S**0.5 + 1), 0.0),                                       # dissertation's structure
    ((1 + 0.5 * S**0.5) / (1 + 2 * S**0.5 + S ** (7 / 6)), 0.5),
    ((1 + 3 * S) / (1 + S**0.5 + S ** (7 / 6)), 1.0),
])
@pytest.mark.parametrize("seed", [1, 2])
def test_selection_picks_the_true_structure_and_rejects_overfits(g, top, seed):
    fit = identify_frf(W, noisy(g, 0.01, seed))
    structure = fit.extra["structure"]
    assert structure["chosen"]["numerator_orders"][-1] == pytest.approx(top)
    scores = sorted(c["bic"] for c in structure["candidates"])
    assert scores[1] - scores[0] > 2.0  # a clear choice, not a tie
    # every larger structure fits at least as well (nested, warm-started) but scores worse
    bigger = [c for c in structure["candidates"] if c["numerator_orders"][-1] > top]
    assert all(c["J_weighted"] <= structure["chosen"]["J_weighted"] * 1.02 for c in bigger)


def test_bic_counts_terms():
    assert bic(1.0, 20, 3) - bic(1.0, 20, 2) == pytest.approx(np.log(40))
    assert bic(0.5, 20, 2) < bic(1.0, 20, 2)


def test_robust_weighting_ignores_a_few_wild_lines():
    g_true = 1 / (S**0.5 + 1)
    g = noisy(g_true, 0.002, 3)
    wild = np.array([5, 20, 38])
    g[wild] *= np.array([3.0, 0.2j, -1.5])  # gross errors: a factor 3, 5 and a sign flip
    good = np.setdiff1d(np.arange(W.size), wild)

    def error_on_good_lines(fit):
        return float(np.max(np.abs(fit.evaluate(W[good]) - g_true[good]) / np.abs(g_true[good])))

    robust = identify_frf(W, g)
    plain = identify_frf(W, g, robust=False)
    assert sorted(d["omega"] for d in robust.extra["down_weighted"]) == pytest.approx(W[wild])
    assert all(d["weight"] < 0.2 for d in robust.extra["down_weighted"])
    assert robust.extra["structure"]["chosen"]["numerator_orders"] == [0.0]
    assert error_on_good_lines(robust) < 0.01       # the model of the good lines (noise 0.2 %)
    # the L1 cost alone is already fairly robust; the re-weighting must not lose to it
    assert error_on_good_lines(robust) <= error_on_good_lines(plain) * 1.001


def test_clean_data_are_not_down_weighted():
    fit = identify_frf(W, noisy(1 / (S**0.5 + 1), 0.01, 4))
    assert fit.extra["down_weighted"] == []


def test_coherence_weights_follow_the_random_error():
    u = coherence_weights(np.array([0.0, 0.5, 0.9, 1.0]))
    assert u[0] == 0 and u[-1] == 1
    # |γ|/√(1−γ²) relative to the capped γ² = 0.999
    assert u[1] == pytest.approx(1.0 / np.sqrt(0.999 / 0.001))
    assert u[2] / u[1] == pytest.approx(3.0)
    assert huber_weights(np.array([1.0, 1.0, 1.0, 50.0])).tolist() == [1, 1, 1, 0.2]


def test_coherence_zero_lines_do_not_count():
    g = 1 / (S**0.5 + 1)
    bad = g.copy()
    bad[::4] *= 2.0                       # every 4th line corrupted, and marked by coherence 0
    coherence = np.ones(W.size)
    coherence[::4] = 0.0
    fit = identify_frf(W, bad, coherence=coherence, robust=False)
    assert fit.extra["J_weighted"] < 1e-6
    assert fit.as_dict()["orders"] == pytest.approx([0.0, 0.5])
