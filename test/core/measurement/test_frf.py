"""Tests for fracmon_ros.core.measurement.frf (frequency-response estimation from sampled data)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import TREE

from fracmon_ros.core.measurement.excitation import (
    LogChirp,
    Multisine,
    SteppedSine,
    add_measurement_noise,
    design_multisine,
)
from fracmon_ros.core.measurement.frf import (
    FrequencyResponse,
    StreamingMultisineFRF,
    estimate_frf_chirp,
    estimate_frf_stepped,
    estimate_multisine_frf,
    hold_response,
)
from fracmon_ros.core.networks.tree import tree_compliance, tree_network
from fracmon_ros.core.simulation.simulator import simulate

TARGETS = 10.0 ** (np.arange(-8, 17) / 10)  # 25 targets 10^-0.8 … 10^1.6 rad/s


def _tree_gain(w: np.ndarray) -> np.ndarray:
    return tree_compliance(TREE, w)


def _steady_multisine(plan: Multisine, g: np.ndarray) -> Multisine:
    """The exact steady-state response to ``plan`` of a system with ``G = g`` at the lines."""
    return Multisine(plan.frequencies, plan.harmonics, plan.amplitudes * np.abs(g),
                     plan.phases + np.angle(g), plan.period, plan.sample_period,
                     plan.samples_per_period)


def _errors(r: FrequencyResponse, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ratio = r.response / g
    return np.abs(ratio) - 1, np.angle(ratio)


def _z_scores(r: FrequencyResponse, g: np.ndarray) -> np.ndarray:
    mag, ph = _errors(r, g)
    return np.concatenate([mag / r.magnitude_std, ph / r.phase_std])


# ------------------------------------------------------------------ multisine, synthetic
@pytest.fixture(scope="module")
def coarse_plan() -> Multisine:
    """154.7 s multisine at dt = 0.05 s (3094 samples per period): fast synthetic tests."""
    return design_multisine(TARGETS, 0.05, period=154.7)


def test_noise_free_multisine_is_exact(coarse_plan: Multisine) -> None:
    g = _tree_gain(coarse_plan.frequencies)
    out = _steady_multisine(coarse_plan, g)
    n = coarse_plan.samples_per_period
    for start, length, discard, periods in ((0, 4 * n, 0.5, 3), (5 * n + 123, 2 * n, 0.5, 1),
                                            (0, 3 * n, 0.0, 3), (0, 3 * n, 1.0, 2)):
        f = coarse_plan.samples(start, length)
        x = out.samples(start, length)
        r = estimate_multisine_frf(f, x, coarse_plan, start_index=start, discard=discard)
        assert r.periods == periods
        np.testing.assert_allclose(r.response, g, rtol=1e-10)
        np.testing.assert_array_equal(r.frequencies, coarse_plan.frequencies)
        assert np.all(r.coherence > 1 - 1e-12)
        assert np.all(r.magnitude_std < 1e-10) and np.all(r.phase_std < 1e-10)
        assert np.all(r.noise_variance >= 0)


def test_window_placement_follows_discard(coarse_plan: Multisine) -> None:
    n = coarse_plan.samples_per_period
    d = round(0.5 * n)
    f = coarse_plan.samples(0, d + 2 * n - 1)
    assert estimate_multisine_frf(f, f, coarse_plan).periods == 1
    f = coarse_plan.samples(0, d + 2 * n)
    assert estimate_multisine_frf(f, f, coarse_plan).periods == 2
    with pytest.raises(ValueError, match="no whole period"):
        estimate_multisine_frf(f[: d + n - 1], f[: d + n - 1], coarse_plan)
    # Data that starts one sample after a window start waits for the next window.
    f = coarse_plan.samples(d + 1, 2 * n)
    assert estimate_multisine_frf(f, f, coarse_plan, start_index=d + 1).periods == 1


def test_noise_estimate_is_consistent_with_the_errors(coarse_plan: Multisine) -> None:
    """Standardised errors over 20 seeds have unit spread, one period or several."""
    g = _tree_gain(coarse_plan.frequencies)
    n = coarse_plan.samples_per_period
    f = coarse_plan.samples(0, 4 * n)
    clean = _steady_multisine(coarse_plan, g).samples(0, 4 * n)
    for length, noise in ((round(0.5 * n) + n, "bins"), (4 * n, "pooled"), (4 * n, "scatter")):
        z = []
        for seed in range(20):
            x = add_measurement_noise(clean[:length], 30.0, np.random.default_rng(seed))
            r = estimate_multisine_frf(f[:length], x, coarse_plan, noise=noise)
            z.append(_z_scores(r, g))
            assert np.all((r.coherence > 0.9) & (r.coherence < 1))
        spread = float(np.std(np.concatenate(z)))
        assert 0.5 < spread < 2.0, (noise, spread)
        if noise != "scatter":  # scatter alone has 2(P − 1) = 4 real dof: t-distributed
            assert 0.85 < spread < 1.3, (noise, spread)
    one = estimate_multisine_frf(f[: round(0.5 * n) + n], clean[: round(0.5 * n) + n],
                                 coarse_plan, noise="scatter")
    assert np.all(np.isnan(one.magnitude_std))


def test_hold_response() -> None:
    w = np.array([1.0, 10.0, 40.0])
    dt = 0.01
    zoh = hold_response(w, dt, "zoh")
    np.testing.assert_allclose(np.angle(zoh), -w * dt / 2, rtol=1e-12)
    np.testing.assert_allclose(np.abs(zoh), np.sin(w * dt / 2) / (w * dt / 2), rtol=1e-12)
    np.testing.assert_allclose(hold_response(w, dt, "foh"), np.abs(zoh) ** 2, rtol=1e-12)
    np.testing.assert_array_equal(hold_response(w, dt, None), 1.0)
    with pytest.raises(ValueError, match="hold must be"):
        hold_response(w, dt, "cubic")  # type: ignore[arg-type]


def test_bad_inputs_are_named(coarse_plan: Multisine) -> None:
    f = coarse_plan.samples(0, 2 * coarse_plan.samples_per_period)
    with pytest.raises(ValueError, match="force has .* samples but displacement has"):
        estimate_multisine_frf(f, f[:-1], coarse_plan)
    bad = f.copy()
    bad[7] = np.nan
    with pytest.raises(ValueError, match="displacement has a non-finite value at sample 7"):
        estimate_multisine_frf(f, bad, coarse_plan)
    with pytest.raises(ValueError, match="discard"):
        estimate_multisine_frf(f, f, coarse_plan, discard=-1)
    with pytest.raises(ValueError, match="noise must be one of"):
        estimate_multisine_frf(f, f, coarse_plan, noise="magic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="plan must be a Multisine"):
        estimate_multisine_frf(f, f, "plan")  # type: ignore[arg-type]


def test_frequency_response_dict_round_trip(coarse_plan: Multisine) -> None:
    f = coarse_plan.samples(0, 2 * coarse_plan.samples_per_period)
    x = add_measurement_noise(f, 20.0, 0)
    r = estimate_multisine_frf(f, x, coarse_plan)
    back = FrequencyResponse.from_dict(r.to_dict())
    np.testing.assert_allclose(back.response, r.response, rtol=1e-14)
    np.testing.assert_array_equal(back.magnitude_std, r.magnitude_std)
    assert back.periods == r.periods


# ------------------------------------------------------------------ streaming
def test_streaming_equals_batch_for_any_block_split(coarse_plan: Multisine) -> None:
    n = coarse_plan.samples_per_period
    total = round(0.5 * n) + 4 * n + 500
    f = coarse_plan.samples(0, total)
    x = add_measurement_noise(
        _steady_multisine(coarse_plan, _tree_gain(coarse_plan.frequencies)).samples(0, total),
        30.0, 7)
    d = round(0.5 * n)
    batch_all = estimate_multisine_frf(f, x, coarse_plan)
    rng = np.random.default_rng(11)
    for split in ("random", "ones", "whole"):
        stream = StreamingMultisineFRF(coarse_plan, discard_periods=0.5, window_periods=4)
        single = StreamingMultisineFRF(coarse_plan, discard_periods=0.5, window_periods=1)
        if split == "random":
            cuts = np.cumsum(rng.integers(1, 2500, size=total))
        elif split == "ones":  # one-sample blocks around the first window boundary
            cuts = np.concatenate([np.arange(d - 50, d + 50), [total]])
        else:
            cuts = np.array([total])
        cuts = np.unique(np.clip(cuts, 1, total))
        outs: list[FrequencyResponse] = []
        singles: list[FrequencyResponse] = []
        lo = 0
        for hi in cuts:
            outs += stream.push(f[lo:hi], x[lo:hi], lo)
            singles += single.push(f[lo:hi], x[lo:hi], lo)
            lo = int(hi)
        assert stream.next_index == total
        assert len(outs) == 4 and [o.periods for o in outs] == [1, 2, 3, 4]
        np.testing.assert_allclose(outs[-1].response, batch_all.response, rtol=1e-13)
        np.testing.assert_allclose(outs[-1].magnitude_std, batch_all.magnitude_std, rtol=1e-10)
        # Sliding one-period window: each estimate is the batch estimate of that period alone.
        for p, est in enumerate(singles):
            lo_p = d + p * n
            ref = estimate_multisine_frf(f[lo_p:lo_p + n], x[lo_p:lo_p + n], coarse_plan,
                                         start_index=lo_p)
            np.testing.assert_allclose(est.response, ref.response, rtol=1e-13)
            np.testing.assert_allclose(est.noise_variance, ref.noise_variance, rtol=1e-10)


def test_streaming_gap_raises_and_reset_resyncs(coarse_plan: Multisine) -> None:
    n = coarse_plan.samples_per_period
    d = round(0.5 * n)
    f = coarse_plan.samples(0, d + 5 * n)
    stream = StreamingMultisineFRF(coarse_plan, window_periods=2)
    assert stream.push(f[:1000], f[:1000], 0) == []
    with pytest.raises(ValueError, match="not contiguous .*gap: expected 1000"):
        stream.push(f[1500:2000], f[1500:2000], 1500)
    with pytest.raises(ValueError, match="overlap"):
        stream.push(f[900:2000], f[900:2000], 900)
    assert stream.next_index == 1000  # the refused blocks changed nothing
    assert len(stream.push(f[1000:d + n], f[1000:d + n], 1000)) == 1
    # Drop a stretch, resync: the partial window is discarded, the next whole one is used.
    resume = d + n + 2000
    stream.reset(resume)
    with pytest.raises(ValueError, match="expected"):
        stream.push(f[resume + 1:resume + 10], f[resume + 1:resume + 10], resume + 1)
    out = stream.push(f[resume:d + 3 * n], f[resume:d + 3 * n], resume)
    assert len(out) == 1 and out[0].periods == 2  # the kept period + the new one
    assert stream.periods_completed == 2
    stream.reset(clear_history=True)
    assert stream.latest is None and stream.periods_in_window == 0
    out = stream.push(f[d + 3 * n:], f[d + 3 * n:], d + 3 * n)
    assert [o.periods for o in out] == [1, 2]
    with pytest.raises(ValueError, match="window_periods"):
        StreamingMultisineFRF(coarse_plan, window_periods=0)


# ------------------------------------------------------------------ the 7-layer tree, simulated
@pytest.fixture(scope="module")
def tree_run() -> tuple[Multisine, np.ndarray, np.ndarray]:
    """Flat-output multisine (154.7 s) on the 7-layer tree, FOH simulation at 100 Hz."""
    plan = design_multisine(TARGETS, 0.01, period=154.7, amplitudes="inverse_gain",
                            gain=_tree_gain)
    n = plan.samples_per_period
    f = plan.samples(0, round(0.5 * n) + 3 * n)
    x = simulate(tree_network(TREE), f, 0.01, hold="foh")
    return plan, f, x


def test_tree_40_db_within_1_percent_and_half_degree(tree_run) -> None:
    plan, f, x = tree_run
    g = _tree_gain(plan.frequencies)
    noisy = add_measurement_noise(x, 40.0, np.random.default_rng(2024))
    r = estimate_multisine_frf(f, noisy, plan, discard=0.5, hold="foh")
    assert r.periods == 3
    mag, ph = _errors(r, g)
    assert np.max(np.abs(mag)) < 0.01
    assert np.max(np.abs(np.degrees(ph))) < 0.5
    # One period after half a period of discard is enough too.
    one = estimate_multisine_frf(f[: round(1.5 * plan.samples_per_period)],
                                 noisy[: round(1.5 * plan.samples_per_period)], plan,
                                 hold="foh")
    mag1, ph1 = _errors(one, g)
    assert one.periods == 1
    assert np.max(np.abs(mag1)) < 0.01 and np.max(np.abs(np.degrees(ph1))) < 0.5
    assert np.all(r.coherence > 0.999)


def test_tree_hold_bias_without_correction(tree_run) -> None:
    """Without the FOH correction the ratio of sampled spectra droops by sinc²(ωΔt/2)."""
    plan, f, x = tree_run
    g = _tree_gain(plan.frequencies)
    raw = estimate_multisine_frf(f, x, plan, hold=None)
    mag, _ = _errors(raw, g)
    droop = np.abs(hold_response(plan.frequencies, 0.01, "foh")) - 1
    assert mag[-1] < -0.01  # the top line (39.8 rad/s) misses the 1 % goal uncorrected …
    np.testing.assert_allclose(mag[-5:], droop[-5:], atol=2e-4)  # … by the hold droop
    corrected = estimate_multisine_frf(f, x, plan, hold="foh")
    assert np.max(np.abs(_errors(corrected, g)[0])) < 1e-3


def test_tree_uncertainty_consistent_over_seeds(tree_run) -> None:
    plan, f, x = tree_run
    g = _tree_gain(plan.frequencies)
    z = [_z_scores(estimate_multisine_frf(f, add_measurement_noise(x, 40.0, seed), plan,
                                          discard=0.5, hold="foh"), g) for seed in range(20)]
    spread = float(np.std(np.concatenate(z)))
    assert 0.5 < spread < 2.0
    assert 0.8 < spread < 1.3


# ------------------------------------------------------------------ stepped sine
def _steady_stepped(plan: SteppedSine, g: np.ndarray, count: int) -> np.ndarray:
    line = plan.active_line(0, count)
    pos = np.arange(count) % plan.sweep_samples
    tau = (pos - plan.segment_starts[line]) * plan.sample_period
    return plan.amplitudes[line] * np.abs(g[line]) * np.sin(plan.frequencies[line] * tau
                                                           + np.angle(g[line]))


def test_stepped_sine_noise_free_exact_and_noise_consistent() -> None:
    w = 10.0 ** np.arange(-0.8, 1.61, 0.4)
    plan = SteppedSine(w, np.ones(w.size), 2.3, 1.0, 0.02)  # non-integer dwell on purpose
    g = _tree_gain(w)
    count = 2 * plan.sweep_samples + 17
    f = plan.samples(0, count)
    x = _steady_stepped(plan, g, count)
    r = estimate_frf_stepped(f, x, plan)
    assert r.periods == 2
    np.testing.assert_allclose(r.response, g, rtol=1e-10)
    assert np.all(r.coherence > 1 - 1e-12)
    z = [_z_scores(estimate_frf_stepped(f, add_measurement_noise(x, 30.0, seed), plan), g)
         for seed in range(20)]
    assert 0.8 < float(np.std(np.concatenate(z))) < 1.3
    with pytest.raises(ValueError, match="no complete dwell of line"):
        estimate_frf_stepped(f[:100], x[:100], plan)


def test_stepped_sine_on_simulated_tree() -> None:
    w = 10.0 ** np.arange(-0.8, 1.61, 0.4)
    g = _tree_gain(w)
    settle = np.maximum(2.0, 48.0 * w / (2 * np.pi))  # ≥ 48 s = 3 slowest time constants
    plan = SteppedSine(w, 0.1 / np.abs(g), 3, settle, 0.01)
    f = plan.samples(0, plan.sweep_samples)
    x = add_measurement_noise(simulate(tree_network(TREE), f, 0.01), 40.0, 5)
    r = estimate_frf_stepped(f, x, plan, hold="foh")
    mag, ph = _errors(r, g)
    assert np.max(np.abs(mag)) < 0.01 and np.max(np.abs(np.degrees(ph))) < 0.5


# ------------------------------------------------------------------ log chirp
def test_chirp_noise_free_per_bin_exact() -> None:
    plan = LogChirp(0.2, 20.0, 200.0, 1.0, 0.05)
    n = plan.samples_per_period
    u = plan.samples(0, n)
    h = np.arange(n // 2 + 1)
    gh = np.zeros(h.size, dtype=complex)
    gh[1:] = _tree_gain(2 * np.pi * h[1:] / plan.period)
    period = np.fft.irfft(np.fft.rfft(u) * gh, n)  # exact periodic steady state
    x = np.tile(period, 3)
    f = np.tile(u, 3)
    r = estimate_frf_chirp(f, x, plan, discard=0.5)
    assert r.periods == 2
    np.testing.assert_allclose(r.frequencies, 2 * np.pi * plan.band_harmonics() / plan.period)
    np.testing.assert_allclose(r.response, _tree_gain(r.frequencies), rtol=1e-10)


def test_chirp_bands_on_simulated_tree() -> None:
    plan = LogChirp(0.1, 50.0, 400.0, 1.0, 0.01)
    n = plan.samples_per_period
    f = plan.samples(0, round(2.5 * n))
    x = simulate(tree_network(TREE), f, 0.01)
    centres = 10.0 ** np.arange(-0.8, 1.61, 0.2)
    clean = estimate_frf_chirp(f, x, plan, hold="foh", bands=centres)
    np.testing.assert_array_equal(clean.frequencies, centres)
    mag, ph = _errors(clean, _tree_gain(centres))
    assert np.max(np.abs(mag)) < 1e-3 and np.max(np.abs(np.degrees(ph))) < 0.05
    linear = estimate_frf_chirp(f, x, plan, hold="foh", bands=centres, degree=1)
    assert np.max(np.abs(_errors(linear, _tree_gain(centres))[0])) > 2 * np.max(np.abs(mag))
    noisy = estimate_frf_chirp(f, add_measurement_noise(x, 40.0, 9), plan, hold="foh", bands=5)
    mag, ph = _errors(noisy, _tree_gain(noisy.frequencies))
    assert np.max(np.abs(mag)) < 0.01 and np.max(np.abs(np.degrees(ph))) < 0.5
    with pytest.raises(ValueError, match="holds .* chirp harmonics"):
        estimate_frf_chirp(f, x, plan, bands=40)


def test_estimators_reject_wrong_plan_kind(coarse_plan: Multisine) -> None:
    f = np.zeros(100)
    with pytest.raises(ValueError, match="plan must be a SteppedSine"):
        estimate_frf_stepped(f, f, coarse_plan)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="plan must be a LogChirp"):
        estimate_frf_chirp(f, f, coarse_plan)  # type: ignore[arg-type]
    assert math.isfinite(coarse_plan.rms)
