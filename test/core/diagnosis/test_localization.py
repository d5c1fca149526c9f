"""Damage localisation: exact candidate responses, seeded noisy trials, identifiability, CLI."""

import json

import numpy as np
import pytest

from fracmon_ros.cli import main
from fracmon_ros.core.diagnosis.localization import (
    candidate_set,
    identifiability,
    localize,
)
from fracmon_ros.core.identification.uncertainty import add_line_noise, line_noise_std
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance
from fracmon_ros.core.networks.model import network_model
from fracmon_ros.core.networks.tree import TreeSpec, critical_components, tree_compliance

TREE_W = 10 ** np.linspace(-0.8, 1.6, 25)
LADDER_W = 10 ** np.linspace(-3.4, 0.6, 41)


@pytest.fixture(scope="module")
def tree_set():
    return candidate_set(TreeSpec(7), TREE_W)


@pytest.mark.parametrize("masses", [0.0, [0.3, 0.1, 0.0, 0.2, 0.0, 0.0, 0.5]])
def test_tree_candidates_match_the_recursion(masses):
    spec = TreeSpec(7, masses=masses)
    cs = candidate_set(spec, TREE_W)
    assert len(cs.components) == 254 and cs.critical.sum() == 14
    rng = np.random.default_rng(1)
    factors = np.exp(rng.uniform(np.log(1e-4), np.log(1e4), 254))
    factors[:4] = [0.0, 1.0, np.inf, 1e-4]
    g = cs.response(factors)
    for i, (name, f) in enumerate(zip(cs.components, factors, strict=True)):
        ref = tree_compliance(spec.with_damage([f"{name}={f}"]), TREE_W)
        np.testing.assert_allclose(g[i], ref, rtol=1e-12)
    np.testing.assert_allclose(cs.healthy, tree_compliance(spec, TREE_W), rtol=1e-13)


@pytest.mark.parametrize("spec", [LadderSpec(1000), LadderSpec(30, masses=0.1)])
def test_ladder_candidates_match_the_recursion(spec):
    cs = candidate_set(spec, LADDER_W)
    assert len(cs.components) == min(50, spec.vehicles - 1) + min(50, spec.vehicles)
    rng = np.random.default_rng(2)
    factors = np.exp(rng.uniform(np.log(1e-4), np.log(1e4), len(cs.components)))
    g = cs.response(factors)
    for i, (name, f) in enumerate(zip(cs.components, factors, strict=True)):
        ref = ladder_compliance(spec.with_damage([f"{name}={f}"]), LADDER_W)
        np.testing.assert_allclose(g[i], ref, rtol=1e-11)


def test_grid_of_factors_has_the_same_values(tree_set):
    f = np.array([0.1, 1.0, 7.0])
    grid = tree_set.response(np.broadcast_to(f, (254, 3)))
    for k in range(3):
        np.testing.assert_allclose(grid[:, k], tree_set.response(np.full(254, f[k])), rtol=1e-14)


@pytest.mark.slow
def test_critical_single_damage_at_40_db_is_found(tree_set):
    """Target: true component in the top three in ≥ 90 % of seeded trials, factor within
    20 % — every critical component, factors 0.5 and two log-uniform draws in [0.05, 0.5]."""
    sigma = line_noise_std(40.0, TREE_W.size)
    rng = np.random.default_rng(20240601)
    hits = total = 0
    errors = []
    for comp in critical_components(7):
        for factor in [0.5, *np.exp(rng.uniform(np.log(0.05), np.log(0.5), 2))]:
            g = tree_compliance(TreeSpec(7, damage=(f"{comp}={factor}",)), TREE_W)
            loc = localize(TREE_W, add_line_noise(g, sigma, sigma, rng), sigma, sigma,
                           candidates=tree_set)
            total += 1
            if loc.rank_of(comp) <= 3:
                err = abs(loc.candidate(comp).factor / factor - 1)
                errors.append(err)
                hits += err <= 0.2
    assert hits / total >= 0.9, f"only {hits}/{total} found with factor within 20 %"
    assert len(errors) == total


@pytest.mark.slow
def test_likelihoods_and_intervals(tree_set):
    sigma = line_noise_std(40.0, TREE_W.size)
    g = tree_compliance(TreeSpec(7, damage=("damper:1:1=0.3",)), TREE_W)
    rng = np.random.default_rng(5)
    inside = 0
    trials = 40
    for _ in range(trials):
        loc = localize(TREE_W, add_line_noise(g, sigma, sigma, rng), sigma, sigma,
                       candidates=tree_set)
        best = loc.best
        assert best.component == "damper:1:1"
        inside += best.factor_low <= 0.3 <= best.factor_high
        assert best.factor_high / best.factor_low < 1.05
        # at the true component the fit is at the noise level: χ² ~ χ²(49), mean 49
        assert best.chi2 < 100
        assert loc.evidence > 1e3
    weights = np.array([c.likelihood for c in loc.candidates])
    assert weights.sum() == pytest.approx(1.0)
    assert np.all(np.diff([c.chi2 for c in loc.candidates]) >= 0)
    # the Fisher 1-σ interval covers the true factor ≈ 68 % of the time (binomial ±2.4σ)
    assert 0.5 <= inside / trials <= 0.86


def test_healthy_response_says_no_clear_damage(tree_set):
    sigma = line_noise_std(40.0, TREE_W.size)
    g = add_line_noise(tree_compliance(TreeSpec(7), TREE_W), sigma, sigma, 3)
    loc = localize(TREE_W, g, sigma, sigma, candidates=tree_set)
    assert loc.evidence < 9.0
    assert any("no clear damage" in n for n in loc.notes)


def test_identifiability_depends_on_the_noise(tree_set):
    quiet = {i.component: i for i in identifiability(tree_set, 4e-4, 4e-4)}
    noisy = {i.component: i for i in identifiability(tree_set, 7e-3, 7e-3)}
    for comp in critical_components(7):
        assert quiet[comp].identifiable and noisy[comp].identifiable
    # the deepest components off the critical edges barely change the response (Leyden §3.4)
    for comp in ("spring:7:64", "damper:7:1"):
        assert not quiet[comp].critical
        assert not noisy[comp].identifiable
        assert noisy[comp].max_effect_sigma < quiet[comp].max_effect_sigma
    assert sum(i.identifiable for i in noisy.values()) < 254


def test_non_identifiable_top_candidates_are_flagged(tree_set):
    sigma = np.full(TREE_W.size, 7e-3)
    g = tree_compliance(TreeSpec(7, damage=("spring:7:64=0.1",)), TREE_W)
    loc = localize(TREE_W, add_line_noise(g, sigma, sigma, 9), sigma, sigma, candidates=tree_set)
    text = " ".join(loc.notes)
    assert "no clear damage" in text or "not identifiable" in text


@pytest.mark.parametrize("element", ["spring", "damper"])
def test_ladder_pairs_are_located(element):
    spec = LadderSpec(1000)
    cs = candidate_set(spec, LADDER_W)
    sigma = line_noise_std(40.0, LADDER_W.size)
    rng = np.random.default_rng(11)
    for p in (1, 10, 25, 50):
        comp = f"{element}:{p}"
        g = ladder_compliance(spec.with_damage([f"{comp}=0.3"]), LADDER_W)
        loc = localize(LADDER_W, add_line_noise(g, sigma, sigma, rng), sigma, sigma,
                       candidates=cs)
        assert loc.rank_of(comp) <= 3
        assert loc.candidate(comp).factor == pytest.approx(0.3, rel=0.2)


def test_candidate_lists_and_errors():
    assert network_model(TreeSpec(2)).candidates() == [
        "spring:1:1", "damper:1:1", "spring:2:1", "damper:2:1", "spring:2:2", "damper:2:2"]
    assert network_model(LadderSpec(3)).candidates(pairs=50) == [
        "spring:1", "damper:1", "spring:2", "damper:2", "damper:3"]
    with pytest.raises(ValueError, match="TreeSpec or LadderSpec"):
        candidate_set(object(), TREE_W)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="nominal"):
        candidate_set(TreeSpec(3, damage=("spring:1:1=0.5",)), TREE_W)
    with pytest.raises(ValueError, match="not in a 3-layer tree"):
        candidate_set(TreeSpec(3), TREE_W, components=["spring:4:1"])
    with pytest.raises(ValueError, match="outside"):
        candidate_set(LadderSpec(5), TREE_W, components=["spring:5"])
    g = tree_compliance(TreeSpec(3), TREE_W)
    with pytest.raises(ValueError, match="magnitude_std"):
        localize(TREE_W, g, 0.0, 1e-3, spec=TreeSpec(3))
    with pytest.raises(ValueError, match="bounds"):
        localize(TREE_W, g, 1e-3, 1e-3, spec=TreeSpec(3), bounds=(2.0, 3.0))


def test_cli_localize_json(capsys):
    assert main(["localize", "--damage", "spring:2:1=0.3", "--snr", "40", "--seed", "4",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [c["component"] for c in out["candidates"]][0] == "spring:2:1"
    assert len(out["candidates"]) == 3
    for c in out["candidates"]:
        assert set(c) >= {"component", "factor", "likelihood"}
    assert out["candidates"][0]["factor"] == pytest.approx(0.3, rel=0.05)
    assert out["truth"] == ["spring:2:1=0.3"]
    assert out["candidate_count"] == 254 and len(out["identifiability"]) == 254
    assert out["notes"]


def test_cli_localize_table_and_ladder(capsys):
    assert main(["localize", "--network", "ladder", "--vehicles", "200", "--damage",
                 "damper:3=0.2", "--top", "2", "--pairs", "10"]) == 0
    text = capsys.readouterr().out
    assert "damper:3" in text and "rank" in text
    assert main(["localize", "--snr", "nan"]) == 2
