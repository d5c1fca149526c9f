"""The fit on data this project did not make: exact recovery on wide bands, never worse than a
model one knows, finer grids never worse than coarser ones, readable coefficients.

Tolerances: exact data are fitted to J ~ 1e-14 (measured 3e-15 … 2e-13 under plain arithmetic,
``NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4"`` and ``OPENBLAS_CORETYPE=Haswell``); the tests ask
for J ≤ 1e-6, the issue's bound.  Comparisons of J between fits of the same data allow 1e-9
relative: the two runs do the same arithmetic on different grids (``nested`` below), so J can
differ only in its last bits.
"""

from __future__ import annotations

import numpy as np
import pytest

from fracmon_ros.core.identification.equation_error import equation_error_fit
from fracmon_ros.core.identification.fit import (
    NESTED_RESOLUTIONS,
    PRUNE_SHARE,
    cost_j,
    fit_fractional_model,
)
from fracmon_ros.core.identification.formatting import format_transfer_function

BANDS = [(-2, 2), (-3, 3)]
GRIDS = [("1/6", "13/6"), ("0.01", "2.2")]


def power_form(w: np.ndarray, terms: dict[float, float], numerator: float) -> np.ndarray:
    """``numerator / Σ c s^α`` with ``s^α = (jω)^α`` (complex power)."""
    s = 1j * w
    return numerator / sum(c * s**a for a, c in terms.items())


def polar_form(w: np.ndarray, terms: dict[float, float], numerator: float) -> np.ndarray:
    """The same model with ``s^α = ω^α e^{jαπ/2}``: equal to :func:`power_form` up to rounding."""
    return numerator / sum(c * w**a * np.exp(1j * np.pi / 2 * a) for a, c in terms.items())


def complex_noise(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / np.sqrt(2)


def present(fit) -> dict[float, float]:
    return {float(a): float(c) for a, c in zip(fit.orders, fit.coefficients, strict=True) if c > 0}


# 1/(s^½ + 1) (the issue's case), 2/(s^1.5 + 0.78 s^½ + 1), 3/(s^0.7 + 0.5 s^0.2 + 2)
MODELS = [({0.5: 1.0, 0.0: 1.0}, 1.0), ({1.5: 1.0, 0.5: 0.78, 0.0: 1.0}, 2.0),
          ({0.0: 2.0, 0.2: 0.5, 0.7: 1.0}, 3.0)]


def on_grid(terms: dict[float, float], resolution: str) -> bool:
    step = 6 if resolution == "1/6" else 100
    return all(abs(a * step - round(a * step)) < 1e-9 for a in terms)


@pytest.mark.parametrize("band", BANDS, ids=lambda b: f"1e{b[0]}-1e{b[1]}")
@pytest.mark.parametrize("form", [power_form, polar_form], ids=["power", "polar"])
@pytest.mark.parametrize("model, grid", [(m, g) for m in range(len(MODELS)) for g in GRIDS
                                         if on_grid(MODELS[m][0], g[0])],
                         ids=lambda v: v[0] if isinstance(v, tuple) else f"model{v}")
def test_exact_in_model_data_is_recovered_on_wide_bands(band, form, model, grid):
    terms, numerator = MODELS[model]
    resolution, top = grid
    w = np.logspace(*band, 41)
    fit = fit_fractional_model(w, form(w, terms, numerator), resolution=resolution, max_order=top)
    assert fit.J <= 1e-6
    got = present(fit)
    assert sorted(got) == pytest.approx(sorted(terms), abs=1e-12)
    # the printed convention: the highest order present has coefficient 1
    top_order = max(terms)
    for alpha, c in terms.items():
        assert got[min(got, key=lambda a: abs(a - alpha))] == pytest.approx(
            c / terms[top_order], rel=1e-6)
    assert fit.numerator == pytest.approx(numerator / terms[top_order], rel=1e-6)


@pytest.mark.parametrize("band", BANDS, ids=lambda b: f"1e{b[0]}-1e{b[1]}")
def test_last_bit_rounding_of_the_input_does_not_change_the_fit(band):
    w = np.logspace(*band, 41)
    terms, numerator = MODELS[1]
    a = fit_fractional_model(w, power_form(w, terms, numerator), resolution="0.01", max_order="2.2")
    b = fit_fractional_model(w, polar_form(w, terms, numerator), resolution="0.01", max_order="2.2")
    assert a.J <= 1e-6 and b.J <= 1e-6
    assert sorted(present(a)) == sorted(present(b))
    np.testing.assert_allclose(a.coefficients, b.coefficients, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("model", [0, 1])
@pytest.mark.parametrize("grid", GRIDS, ids=lambda g: g[0])
def test_noisy_data_fit_is_never_worse_than_the_true_model(seed, model, grid):
    terms, numerator = MODELS[model]
    w = np.logspace(-2, 2, 41)
    true = power_form(w, terms, numerator)
    g = true * (1 + 0.01 * complex_noise(seed, w.size))
    fit = fit_fractional_model(w, g, resolution=grid[0], max_order=grid[1])
    assert fit.J <= cost_j(true, g)


def nested_pairs():
    w = np.logspace(-2, 2, 41)
    for seed in range(3):
        for model in (0, 1):
            terms, numerator = MODELS[model]
            yield (f"model {model} seed {seed}", w,
                   power_form(w, terms, numerator) * (1 + 0.01 * complex_noise(seed, w.size)))
    from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance
    from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance
    tree_w = 10 ** np.linspace(-0.8, 1.6, 25)
    yield "tree damper", tree_w, tree_compliance(TreeSpec(7, damage=("damper:1:1=0.1",)), tree_w)
    ladder_w = 10 ** np.linspace(-3.4, 0.6, 41)
    yield "ladder", ladder_w, ladder_compliance(LadderSpec(1000, 100.0, 1.0), ladder_w)


@pytest.mark.parametrize("name, w, g", list(nested_pairs()), ids=lambda v: v if isinstance(
    v, str) else "")
def test_a_finer_grid_never_gives_a_higher_j(name, w, g):
    coarse = fit_fractional_model(w, g, resolution="0.1", max_order="2.2")
    fine = fit_fractional_model(w, g, resolution="0.01", max_order="2.2")
    finer = fit_fractional_model(w, g, resolution="0.005", max_order="2.2")
    assert fine.J <= coarse.J * (1 + 1e-9)
    assert finer.J <= coarse.J * (1 + 1e-9)


def test_nested_resolutions_are_the_documented_ones():
    from fractions import Fraction
    assert NESTED_RESOLUTIONS == (Fraction(1, 10), Fraction(1, 6))


def test_readable_coefficients_on_noisy_data():
    """1 % noise on 1/(s^½ + 1): the 0.01 grid used to print crumbs and a spurious top order;
    now each printed term carries a share of the denominator above PRUNE_SHARE somewhere in the
    band, unless dropping it would raise J (and then it is reported)."""
    w = np.logspace(-2, 2, 41)
    g = power_form(w, *MODELS[0]) * (1 + 0.01 * complex_noise(0, w.size))
    fit = fit_fractional_model(w, g, resolution="0.01", max_order="2.2")
    assert sorted(present(fit)) == [0.0, 0.5]
    assert format_transfer_function(fit).startswith("1 / (s^(1/2) + 1")
    sizes = np.array(list(present(fit).values())) * w[:, None] ** np.array(list(present(fit)))
    assert np.all((sizes / sizes.sum(axis=1, keepdims=True)).max(axis=0) >= PRUNE_SHARE)


def test_the_issue_example_reads_as_its_model():
    """About 2/(s^1.5 + 0.78 s^½ + 1) with 1 % noise on 61 lines: the top order printed is 3/2
    (no spurious s^(5/3) term blown up by the scaling), numerator ≈ 2."""
    w = np.logspace(-2, 2, 61)
    terms, numerator = MODELS[1]
    g = power_form(w, terms, numerator) * (1 + 0.01 * complex_noise(7, w.size))
    for resolution, top in GRIDS:
        fit = fit_fractional_model(w, g, resolution=resolution, max_order=top)
        got = present(fit)
        assert max(got) == pytest.approx(1.5, abs=0.02), format_transfer_function(fit)
        assert fit.numerator == pytest.approx(2.0, rel=0.1)
        assert max(got.values()) < 10


def test_equation_error_start_is_exact_on_in_model_data():
    """The first NNLS iterate alone solves exact in-model data (J ~ 1e-14) on 10^-3 … 10^3."""
    w_hat = np.logspace(-3, 3, 41)
    orders = np.arange(14) / 6
    s = 1j * w_hat
    g = 1 / (s**0.5 + 1)
    den = np.power.outer(s, orders)

    def cost(theta):
        return cost_j(1 / (den @ theta), g)

    theta, j = equation_error_fit(den, np.zeros((w_hat.size, 0)), g, cost)
    assert j <= 1e-9
    np.testing.assert_allclose(theta[[0, 3]], [1.0, 1.0], rtol=1e-9)
    assert np.all(np.delete(theta, [0, 3]) < 1e-9)
