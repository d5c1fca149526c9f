"""Tests for fracmon_ros.core.measurement.excitation (multisine, stepped sine, log chirp,
measurement noise)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import TREE

from fracmon_ros.core.measurement.excitation import (
    LogChirp,
    Multisine,
    SteppedSine,
    add_measurement_noise,
    crest_factor,
    design_multisine,
    nearest_harmonics,
    plan_from_dict,
    schroeder_phases,
    shortest_distinct_period,
)
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance

TARGETS = 10.0 ** (np.arange(-8, 17) / 10)  # 25 targets 10^-0.8 … 10^1.6 rad/s
DT = 0.01


def _distinct(period: float) -> bool:
    h = nearest_harmonics(TARGETS, period)
    return bool(h.min() >= 1 and np.unique(h).size == h.size)


# ------------------------------------------------------------------ period choice
def test_shortest_distinct_period_reference_targets() -> None:
    t_star = shortest_distinct_period(TARGETS)
    assert abs(t_star - 89.4) < 0.5
    assert _distinct(t_star * (1 + 1e-9))
    # Nothing shorter works: brute force on a fine grid below T*.
    grid = np.arange(math.pi / TARGETS[0], t_star, 0.005)
    assert not any(_distinct(t) for t in grid)


def test_shortest_distinct_period_whole_samples_and_min_period() -> None:
    t_star = shortest_distinct_period(TARGETS)
    t_dt = shortest_distinct_period(TARGETS, sample_period=DT)
    n = round(t_dt / DT)
    assert t_star < t_dt <= t_star + DT
    assert _distinct(n * DT) and not _distinct((n - 1) * DT)
    t_min = shortest_distinct_period(TARGETS, min_period=100.0)
    assert t_min >= 100.0 and _distinct(t_min * (1 + 1e-9))
    assert not any(_distinct(t) for t in np.arange(100.0, t_min, 0.01))


def test_design_default_period_is_shortest_distinct() -> None:
    plan = design_multisine(TARGETS, DT)
    assert abs(plan.period - 89.4) < 0.5
    assert plan.period == plan.samples_per_period * plan.sample_period
    assert np.unique(plan.harmonics).size == TARGETS.size
    np.testing.assert_allclose(plan.frequencies, 2 * np.pi * plan.harmonics / plan.period,
                               rtol=1e-15)
    assert abs(plan.fundamental - 0.0703) < 0.001


def test_154_7_s_period_keeps_lines_within_3_percent() -> None:
    plan = design_multisine(TARGETS, DT, period=154.7)
    dev = np.abs(plan.frequencies / TARGETS - 1)
    assert dev.max() < 0.03
    assert abs(plan.fundamental - 0.04061) < 1e-5
    short = design_multisine(TARGETS, DT)
    assert np.abs(short.frequencies / TARGETS - 1).max() > 0.03  # why the longer period exists


# ------------------------------------------------------------------ multisine samples
def test_multisine_exactly_periodic_and_matches_formula() -> None:
    plan = design_multisine(TARGETS, DT, period=154.7)
    n = plan.samples_per_period
    for start in (0, 17, n - 3, 10**9 + 5, -n - 7):
        np.testing.assert_array_equal(plan.samples(start, 500), plan.samples(start + n, 500))
        np.testing.assert_array_equal(plan.samples(start, 500),
                                      plan.samples(start + 1000 * n, 500))
    idx = np.arange(2000)
    t = idx * DT
    direct = np.sum(plan.amplitudes[:, None]
                    * np.sin(plan.frequencies[:, None] * t[None, :] + plan.phases[:, None]),
                    axis=0)
    np.testing.assert_allclose(plan.samples(0, 2000), direct, rtol=0, atol=1e-12)
    # Blocks concatenate to the long signal.
    whole = plan.samples(123, 3000)
    parts = np.concatenate([plan.samples(123, 1000), plan.samples(1123, 2000)])
    np.testing.assert_array_equal(whole, parts)


def test_multisine_rms_and_line_spectrum() -> None:
    plan = design_multisine(TARGETS, DT, period=154.7, rms=2.5)
    u = plan.samples(0, plan.samples_per_period)
    assert math.isclose(float(np.sqrt(np.mean(u**2))), 2.5, rel_tol=1e-12)
    assert math.isclose(plan.rms, 2.5, rel_tol=1e-12)
    spectrum = np.fft.rfft(u) * 2 / u.size
    np.testing.assert_allclose(spectrum[plan.harmonics], plan.line_spectrum, atol=1e-12)
    other = np.setdiff1d(np.arange(spectrum.size), plan.harmonics)
    assert np.max(np.abs(spectrum[other])) < 1e-12


def test_inverse_gain_amplitudes_flatten_the_output() -> None:
    spec = TREE
    at_targets = design_multisine(TARGETS, DT, period=154.7, amplitudes="inverse_gain",
                                  gain=np.abs(tree_compliance(spec, TARGETS)))
    prod = at_targets.amplitudes * np.abs(tree_compliance(spec, TARGETS))
    np.testing.assert_allclose(prod, prod[0], rtol=1e-12)
    at_lines = design_multisine(TARGETS, DT, period=154.7, amplitudes="inverse_gain",
                                gain=lambda w: tree_compliance(spec, w))
    out = at_lines.amplitudes * np.abs(tree_compliance(spec, at_lines.frequencies))
    np.testing.assert_allclose(out, out[0], rtol=1e-12)
    # Flat output: ≈ 24 dB more on the high lines than on the low ones for this tree.
    ratio = at_lines.amplitudes[-1] / at_lines.amplitudes[0]
    assert 10 < ratio < 25


# ------------------------------------------------------------------ phases and crest factor
def test_schroeder_formula_for_consecutive_flat_lines() -> None:
    k = np.arange(1, 26)
    phases = schroeder_phases(k, np.ones(k.size))
    expected = -np.pi * k * (k - 1) / k.size
    np.testing.assert_allclose(np.exp(1j * phases), np.exp(1j * expected), atol=1e-12)


def test_schroeder_crest_factor_consecutive_lines_beats_random_and_in_phase() -> None:
    period = 100.0
    targets = 2 * np.pi * np.arange(1, 26) / period
    plan = design_multisine(targets, 0.1, period=period)
    cf = plan.crest_factor()
    n = np.arange(plan.samples_per_period)

    def crest(phases: np.ndarray) -> float:
        ms = Multisine(plan.frequencies, plan.harmonics, plan.amplitudes, phases, plan.period,
                       plan.sample_period, plan.samples_per_period)
        return crest_factor(ms.samples(0, n.size))

    in_phase = crest(np.full(25, np.pi / 2))  # all cosines peak together: sqrt(2K)
    assert math.isclose(in_phase, math.sqrt(50), rel_tol=1e-9)
    rng = np.random.default_rng(0)
    random_cf = [crest(rng.uniform(-np.pi, np.pi, 25)) for _ in range(20)]
    assert cf < 2.0
    assert cf < min(random_cf)
    assert cf < crest(np.zeros(25))


def test_log_grid_crest_factor_and_refinement() -> None:
    plan = design_multisine(TARGETS, DT, period=154.7)
    cf = plan.crest_factor()
    assert cf < math.sqrt(2 * TARGETS.size) / 1.5  # far below the in-phase worst case
    rng = np.random.default_rng(1)
    base = plan.samples_per_period

    def crest(phases: np.ndarray) -> float:
        ms = Multisine(plan.frequencies, plan.harmonics, plan.amplitudes, phases, plan.period,
                       plan.sample_period, base)
        return ms.crest_factor()

    random_cf = np.array([crest(rng.uniform(-np.pi, np.pi, TARGETS.size)) for _ in range(20)])
    refined = design_multisine(TARGETS, DT, period=154.7, crest_iterations=100)
    assert refined.crest_factor() < cf
    assert refined.crest_factor() < np.median(random_cf)
    assert math.isclose(refined.rms, plan.rms, rel_tol=1e-12)
    np.testing.assert_array_equal(refined.harmonics, plan.harmonics)


# ------------------------------------------------------------------ errors and round trip
def test_design_errors_name_the_problem() -> None:
    with pytest.raises(ValueError, match="both fall on harmonic"):
        design_multisine(TARGETS, DT, period=60.0)
    with pytest.raises(ValueError, match="Nyquist"):
        design_multisine(TARGETS, 0.1, period=154.7)
    with pytest.raises(ValueError, match="strictly increasing"):
        design_multisine(TARGETS[::-1], DT)
    with pytest.raises(ValueError, match="targets must be positive"):
        design_multisine(np.array([-1.0, 1.0]), DT)
    with pytest.raises(ValueError, match="needs gain"):
        design_multisine(TARGETS, DT, amplitudes="inverse_gain")
    with pytest.raises(ValueError, match="amplitudes must be 'flat'"):
        design_multisine(TARGETS, DT, amplitudes="pink")
    with pytest.raises(ValueError, match="sample_period"):
        design_multisine(TARGETS, 0.0)
    with pytest.raises(ValueError, match="below half the fundamental"):
        design_multisine(TARGETS, DT, period=10.0)
    plan = design_multisine(TARGETS, DT)
    with pytest.raises(ValueError, match="count"):
        plan.samples(0, -1)
    with pytest.raises(ValueError, match="start_index"):
        plan.samples(0.5, 3)  # type: ignore[arg-type]


def test_multisine_consistency_checks() -> None:
    plan = design_multisine(TARGETS, DT)
    with pytest.raises(ValueError, match="is not harmonic"):
        Multisine(plan.frequencies * 1.01, plan.harmonics, plan.amplitudes, plan.phases,
                  plan.period, plan.sample_period, plan.samples_per_period)
    with pytest.raises(ValueError, match="must equal samples_per_period"):
        Multisine(plan.frequencies, plan.harmonics, plan.amplitudes, plan.phases,
                  plan.period + 1, plan.sample_period, plan.samples_per_period)


def test_multisine_dict_round_trip() -> None:
    plan = design_multisine(TARGETS, DT, period=154.7, amplitudes="inverse_gain",
                            gain=np.abs(tree_compliance(TreeSpec(7), TARGETS)))
    data = json.loads(json.dumps(plan.to_dict()))
    back = Multisine.from_dict(data)
    assert back == plan
    np.testing.assert_array_equal(back.samples(5, 100), plan.samples(5, 100))
    with pytest.raises(ValueError, match="expected 'multisine'"):
        Multisine.from_dict({**data, "kind": "chirp"})
    assert plan_from_dict(data) == plan
    with pytest.raises(ValueError, match="plan kind must be one of"):
        plan_from_dict({**data, "kind": "noise"})


# ------------------------------------------------------------------ stepped sine
def test_stepped_sine_schedule_and_samples() -> None:
    w = np.array([0.5, 2.0, 7.0])
    plan = SteppedSine(w, np.array([1.0, 0.5, 0.25]), 3, 2.0, DT)
    sched = plan.schedule
    assert sched[0, 0] == 0 and np.all(sched[1:, 0] == sched[:-1, 2])
    np.testing.assert_array_equal(plan.dwell_samples, np.rint(3 * 2 * np.pi / (w * DT)))
    np.testing.assert_array_equal(plan.settle_samples, np.rint(2 * 2 * np.pi / (w * DT)))
    assert plan.sweep_samples == sched[-1, 2]
    # Each dwell holds three cycles to within half a sample.
    cycles = plan.dwell_samples * DT * w / (2 * np.pi)
    assert np.all(np.abs(cycles - 3) <= 0.5 * DT * w / (2 * np.pi) + 1e-12)
    line = plan.active_line(0, plan.sweep_samples)
    for k in range(3):
        assert np.all(line[sched[k, 0]:sched[k, 2]] == k)
    u = plan.samples(0, plan.sweep_samples)
    lo, hi = sched[1, 0], sched[1, 2]
    tau = np.arange(hi - lo) * DT
    np.testing.assert_allclose(u[lo:hi], 0.5 * np.sin(2.0 * tau), atol=1e-14)
    np.testing.assert_array_equal(plan.samples(10, 50), plan.samples(10 + plan.sweep_samples, 50))
    mask = plan.in_dwell(0, plan.sweep_samples)
    assert mask.sum() == plan.dwell_samples.sum()
    assert plan.dwell_range(2, sweep=1) == (plan.sweep_samples + sched[2, 1],
                                            plan.sweep_samples + sched[2, 2])
    assert plan_from_dict(json.loads(json.dumps(plan.to_dict()))) == plan


def test_stepped_sine_errors() -> None:
    with pytest.raises(ValueError, match="Nyquist"):
        SteppedSine(np.array([400.0]), np.array([1.0]), 3, 1, DT)
    with pytest.raises(ValueError, match="dwell_periods must be positive"):
        SteppedSine(np.array([1.0]), np.array([1.0]), 0, 1, DT)
    with pytest.raises(ValueError, match="one per line"):
        SteppedSine(np.array([1.0, 2.0]), np.array([1.0, 1.0, 1.0]), 3, 1, DT)


# ------------------------------------------------------------------ log chirp
def test_log_chirp_periodic_continuous_and_in_band() -> None:
    plan = LogChirp(0.2, 20.0, 300.0, 1.5, DT)
    n = plan.samples_per_period
    np.testing.assert_array_equal(plan.samples(7, 1000), plan.samples(7 + 3 * n, 1000))
    assert abs(plan.start_frequency / 0.2 - 1) <= 1 / (2 * plan.cycles) + 1e-12
    assert math.isclose(plan.stop_frequency / plan.start_frequency, 100.0, rel_tol=1e-12)
    u = plan.samples(0, n + 1)
    # Continuous across the wrap: the step there is no larger than a step at the top frequency.
    assert abs(u[n] - u[n - 1]) <= 1.5 * plan.stop_frequency * DT * 1.01
    assert np.max(np.abs(u)) <= 1.5
    power = np.abs(np.fft.rfft(u[:n])) ** 2
    band = plan.band_harmonics()
    assert power[band].sum() / power.sum() > 0.95
    assert plan_from_dict(json.loads(json.dumps(plan.to_dict()))) == plan


def test_log_chirp_errors() -> None:
    with pytest.raises(ValueError, match="Nyquist"):
        LogChirp(0.1, 500.0, 100.0, 1.0, DT)
    with pytest.raises(ValueError, match="must differ"):
        LogChirp(1.0, 1.0, 100.0, 1.0, DT)
    with pytest.raises(ValueError, match="duration"):
        LogChirp(0.1, 1.0, 0.0, 1.0, DT)


# ------------------------------------------------------------------ measurement noise
def test_add_measurement_noise_snr() -> None:
    x = np.sin(np.linspace(0, 200, 200_000)) * 3.0
    noisy = add_measurement_noise(x, 40.0, np.random.default_rng(3))
    ratio = np.sqrt(np.mean((noisy - x) ** 2)) / np.sqrt(np.mean(x**2))
    assert math.isclose(ratio, 0.01, rel_tol=0.01)
    np.testing.assert_array_equal(noisy, add_measurement_noise(x, 40.0, 3))
    fixed = add_measurement_noise(np.zeros(100_000), 20.0, 1, reference_rms=2.0)
    assert math.isclose(float(np.std(fixed)), 0.2, rel_tol=0.02)
    with pytest.raises(ValueError, match="reference_rms"):
        add_measurement_noise(x, 40.0, 1, reference_rms=-1.0)
