"""Tests for fracmon_ros.core.measurement.sliding (fixed-grid windows over a block stream)."""

from __future__ import annotations

import numpy as np
import pytest

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.measurement.sliding import SlidingWindows


def _stream(windows, blocks):
    out = []
    for first, size in blocks:
        n = np.arange(first, first + size, dtype=float)
        out += [(start, f.copy(), x.copy()) for start, f, x in windows.push(n, -n, first)]
    return out


def test_windows_end_on_the_grid_after_the_origin_whatever_the_blocks():
    for size in (7, 30, 100, 333):
        w = SlidingWindows(window=40, hop=25, origin=10)
        blocks = [(i, size) for i in range(0, 400, size)]
        stop = blocks[-1][0] + size
        got = _stream(w, blocks)
        # the first window starts at the origin; every later one a hop on, up to the last sample
        assert [start + 40 for start, _, _ in got] == list(range(60, stop + 1, 25))
        for start, f, x in got:  # each window holds exactly its samples
            assert np.array_equal(f, np.arange(start, start + 40)) and np.array_equal(x, -f)


def test_a_gap_restarts_and_no_window_spans_it():
    w = SlidingWindows(window=40, hop=25)
    got = _stream(w, [(0, 60), (60, 40), (130, 50), (180, 50)])
    assert w.discontinuities == 1 and w.next_index == 230
    # 50, 75, 100 before the gap; after it the first end with a whole window of new data: 175
    assert [s for s, _, _ in got] == [10, 35, 60, 135, 160, 185]
    assert all(s >= 130 for s, _, _ in got[3:])


def test_refusals():
    with pytest.raises(ConfigurationError, match="positive integers"):
        SlidingWindows(0, 5)
    with pytest.raises(InputDataError, match="shapes"):
        SlidingWindows(10, 5).push(np.zeros(3), np.zeros(4), 0)
