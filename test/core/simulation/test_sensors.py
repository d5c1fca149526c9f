"""Tests for fracmon_ros.core.simulation.sensors (simulated jittered, lossy sensor streams)."""

from __future__ import annotations

import numpy as np
import pytest

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.simulation.sensors import SensorSampler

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
