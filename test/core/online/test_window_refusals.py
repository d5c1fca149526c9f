"""Window sources refuse settings that cannot measure the blocks, with the reason."""

from __future__ import annotations

import pytest

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.online.windows import BroadbandWindows, WindowSettings, window_source


def test_unplanned_band_below_the_welch_resolution_or_above_nyquist():
    # 8192 × 0.01 s: lines 0.077 rad/s apart
    with pytest.raises(ConfigurationError, match=r"unplanned_segment_samples ≥ 32768"):
        BroadbandWindows(0.01, WindowSettings(unplanned_band=(0.05, 10.0)))
    with pytest.raises(ConfigurationError, match="Nyquist"):
        BroadbandWindows(0.01, WindowSettings(unplanned_band=(0.2, 400.0)))
    with pytest.raises(ConfigurationError, match="H1 averages"):
        BroadbandWindows(0.01, WindowSettings(unplanned_segments=1))
    assert BroadbandWindows(0.01, WindowSettings(unplanned_band=(0.2, 300.0))).hop == 16384


def test_no_plan_needs_the_sample_period():
    with pytest.raises(ConfigurationError, match="sample period"):
        window_source(None, WindowSettings())


def test_an_open_side_of_the_band_is_not_checked():
    # the identifier's unplanned_band_low/high = 0 leave that side open (0, ∞)
    assert BroadbandWindows(0.01, WindowSettings(unplanned_band=(0.0, 10.0))).hop == 16384
    assert BroadbandWindows(0.01, WindowSettings(unplanned_band=(0.2, float("inf")))).hop == 16384
