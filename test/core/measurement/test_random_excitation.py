"""Tests for fracmon_ros.core.measurement.random_excitation (band-limited random force)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.measurement.random_excitation import BandLimitedNoise

DT = 0.01


def test_blocks_in_any_order_give_the_same_signal():
    u = BandLimitedNoise(0.5, 20.0, 2.0, DT, seed=3, segment=1 << 12)
    whole = u.samples(0, 20000)
    parts = [u.samples(i, 1234) for i in range(0, 20000, 1234)][::-1][::-1]
    assert np.array_equal(np.concatenate(parts)[:20000], whole)
    assert np.array_equal(u.samples(7777, 50), whole[7777:7827])
    assert not np.array_equal(BandLimitedNoise(0.5, 20.0, 2.0, DT, seed=4,
                                               segment=1 << 12).samples(0, 100), whole[:100])


def test_stationary_rms_and_flat_band_limited_spectrum():
    u = BandLimitedNoise(2.0, 20.0, 2.0, DT, seed=1, segment=1 << 12)
    x = u.samples(0, 1 << 18)
    # stationary: the RMS of every 1/8 of the record is the same to the scatter of an estimate
    # from ~ 20 s·(bandwidth) independent values
    rms = np.sqrt(np.mean(x.reshape(8, -1) ** 2, axis=1))
    assert np.all(np.abs(rms / 2.0 - 1) < 0.05)
    f, p = signal.welch(x, fs=1 / DT, nperseg=1 << 12)
    w = 2 * np.pi * f
    inside = (w > 2.5) & (w < 18.0)
    below, above = (w > 0) & (w < 0.8), w > 25.0
    # flat inside (Welch scatter of 127 averages is 9 % per bin: 0.45 is 5σ); outside, the
    # segments' sine window leaks (its sidelobes fall as 1/Δω²): measured −29 dB at 8–13
    # generator bins below the band, −65 dB from 33 bins above it
    level = np.median(p[inside])
    assert np.max(np.abs(p[inside] / level - 1)) < 0.45
    assert np.max(p[below]) < 3e-3 * level and np.max(p[above]) < 1e-5 * level


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"low": 0.0}, "band"), ({"high": 1e4}, "band"), ({"rms": 0.0}, "rms"),
    ({"segment": 7}, "segment"), ({"sample_period": -1.0}, "sample_period"),
    ({"low": 1e-4, "high": 2e-4}, "no DFT bin"),
])
def test_refusals(kwargs, match):
    settings = {"low": 0.5, "high": 20.0, "rms": 1.0, "sample_period": DT, **kwargs}
    with pytest.raises(ConfigurationError, match=match):
        BandLimitedNoise(**settings)
