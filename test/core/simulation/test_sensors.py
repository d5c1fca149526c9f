"""Tests for fracmon_ros.core.simulation.sensors (simulated jittered, lossy sensor streams)."""

from __future__ import annotations

import numpy as np
import pytest

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.networks.tree import TreeSpec, tree_network
from fracmon_ros.core.simulation.sensors import SensorReadout, SensorSampler
from fracmon_ros.core.simulation.simulator import NetworkSimulator

H = 0.002  # grid spacing (s)


def _signal(t):
    return np.sin(7.0 * t) + 0.1 * t


def _blocks(sampler, seconds=10.0, block=250):
    stamps, values = [], []
    for start in range(0, int(seconds / H), block):
        t0 = start * H
        s, v = sampler.sample(t0, H, _signal(t0 + H * np.arange(block)))
        stamps.append(s)
        values.append(v)
    return np.concatenate(stamps), np.concatenate(values)


def test_nominal_stream_is_regular_and_exact_for_a_linear_signal():
    s = SensorSampler(200.0)
    stamps, values = _blocks(s)
    assert np.allclose(np.diff(stamps), 1 / 200, rtol=0, atol=1e-12)
    assert stamps[0] == 0.0 and stamps[-1] <= 10.0 - H
    assert stamps.size == pytest.approx(10.0 * 200, abs=2)
    # linear interpolation of a grid of 2 ms: ≤ h²/8 · max|y''| = 49 · 4e-6 / 8
    assert np.max(np.abs(values - _signal(stamps))) <= H**2 / 8 * 49 * 1.01


def test_jitter_and_drops_follow_their_settings():
    s = SensorSampler(200.0, jitter=0.05, drop=0.01, phase=0.3, seed=4)
    stamps, values = _blocks(s, seconds=60.0)
    nominal = np.round(stamps * 200.0 - 0.3)
    offset = stamps * 200.0 - 0.3 - nominal
    assert np.all(np.abs(offset) <= 0.05 + 1e-9)
    assert np.std(offset) == pytest.approx(0.05 / np.sqrt(3), rel=0.05)  # uniform on ±0.05
    assert np.all(np.diff(stamps) > 0)
    lost = 60.0 * 200 - stamps.size
    assert lost == s.dropped
    assert 0.006 < s.dropped / (60.0 * 200) < 0.014  # 1 % ± 4σ of the binomial
    assert np.max(np.abs(values - _signal(stamps))) <= H**2 / 8 * 49 * 1.01


def test_refusals():
    with pytest.raises(ConfigurationError, match="rate"):
        SensorSampler(0.0)
    with pytest.raises(ConfigurationError, match="jitter"):
        SensorSampler(100.0, jitter=0.5)
    with pytest.raises(ConfigurationError, match="drop"):
        SensorSampler(100.0, drop=1.0)


def test_fine_grid_simulation_matches_the_coarse_one_at_its_samples():
    """The claim SensorReadout rests on: FOH force interpolated onto a finer grid and simulated
    exactly there gives the coarse simulation's values at the coarse samples."""
    net = tree_network(TreeSpec(4, 2.0, 1.0))
    dt, m = 0.01, 5
    f = np.random.default_rng(0).standard_normal(400)
    coarse = NetworkSimulator(net, dt).step_block(f)
    fine_t = dt / m * np.arange(m * (f.size - 1) + 1)
    fine = NetworkSimulator(net, dt / m).step_block(np.interp(fine_t, dt * np.arange(f.size), f))
    assert np.max(np.abs(fine[::m] - coarse)) < 1e-9 * np.max(np.abs(coarse))


def test_readout_blocks_join_and_converge_with_the_grid():
    net = tree_network(TreeSpec(4, 2.0, 1.0))
    dt = 0.01
    f = np.sin(3.0 * dt * np.arange(2000)) + np.sin(30.0 * dt * np.arange(2000))
    out = {}
    for m in (None, 64):  # the default (8: a quarter of the sensor period) and a finer grid
        r = SensorReadout(net, dt, rate=200.0, jitter=0.05, oversample=m)
        msgs = [r.step_block(i * dt, f[i:i + 250]) for i in range(0, f.size, 250)]
        out[m] = (np.concatenate([b.force_stamps for b in msgs]),
                  np.concatenate([b.force for b in msgs]),
                  np.concatenate([b.displacement_stamps for b in msgs]),
                  np.concatenate([b.displacement for b in msgs]))
    fs, fv, xs, xv = out[None]
    assert np.allclose(np.diff(fs), 1 / 200, atol=0.1 / 200)  # ±5 % jitter on each stamp
    phase = xs * 200 - 0.5  # the displacement sensor at phase ½ of the force sensor's
    assert np.max(np.abs(phase - np.round(phase))) <= 0.05 + 1e-9
    assert fs[-1] <= 19.99 + 1e-9 and fs.size >= 3997  # every message up to the last sample
    # the force is exact (piecewise linear); the response converges as h² with the fine grid
    assert np.array_equal(out[64][0], fs)
    assert np.max(np.abs(out[64][1] - fv)) < 1e-12
    assert np.array_equal(out[64][2], xs)
    # jittered stamps fall between fine grid points: h²/8·max|x''| at h = 1.25 ms (measured
    # 4.4e-5 of the std)
    assert np.max(np.abs(out[64][3] - xv)) < 2e-4 * np.std(xv)
