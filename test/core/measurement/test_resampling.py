"""Tests for fracmon_ros.core.measurement.resampling (two stamped streams → one uniform grid)."""

from __future__ import annotations

import numpy as np
import pytest

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.measurement.resampling import StreamResampler

DT = 0.01
BLOCK = 50
OMEGA = 40.0  # rad/s, the top of the tree's band


def _force(t):
    return np.sin(OMEGA * t) + 0.5 * np.cos(3.0 * t)


def _disp(t):
    return 0.2 * np.sin(OMEGA * t + 0.3) - np.sin(0.7 * t)


def _stamps(rate: float, seconds: float, rng, jitter: float = 0.0, drop: float = 0.0,
            offset: float = 0.0) -> np.ndarray:
    """Nominal stamps at ``rate`` with uniform jitter (fraction of the period) and drops."""
    period = 1.0 / rate
    t = offset + np.arange(int(seconds * rate)) * period
    t = t + rng.uniform(-jitter, jitter, t.size) * period
    return t[rng.random(t.size) >= drop]


def _feed(res, messages):
    """``messages``: (stream, stamp, value) in arrival order; pull after every message."""
    blocks = []
    for stream, stamp, value in messages:
        res.push(stream, stamp, value)
        blocks += res.pull()
    return blocks


def _interleave(tf, tx, rng, shuffle_within: float = 0.0):
    msgs = [("force", t, _force(t)) for t in tf] + [("displacement", t, _disp(t)) for t in tx]
    arrival = np.array([m[1] for m in msgs]) + rng.uniform(0, shuffle_within, len(msgs))
    return [msgs[i] for i in np.argsort(arrival, kind="stable")]


def _check_blocks(blocks, bound_f, bound_x):
    for b in blocks:
        t = b.start_index * DT + np.arange(b.force.size) * DT
        assert np.max(np.abs(b.force - _force(t))) < bound_f
        assert np.max(np.abs(b.displacement - _disp(t))) < bound_x


def test_regular_streams_give_contiguous_blocks_within_the_interpolation_bound():
    rng = np.random.default_rng(0)
    tf = _stamps(500.0, 20.0, rng, offset=0.0013)
    tx = _stamps(200.0, 20.0, rng, offset=0.0041)
    res = StreamResampler(DT, BLOCK)
    blocks = _feed(res, _interleave(tf, tx, rng))
    # linear interpolation: error ≤ Δ²/8 · max|y''| (Δ the input spacing)
    _check_blocks(blocks, (1 / 500) ** 2 / 8 * (OMEGA**2 + 4.5) * 1.01,
                  (1 / 200) ** 2 / 8 * (0.2 * OMEGA**2 + 0.49) * 1.01)
    assert all(b.force.size == BLOCK for b in blocks)
    starts = [b.start_index for b in blocks]
    assert starts == list(range(starts[0], starts[0] + BLOCK * len(blocks), BLOCK))
    assert starts[0] == 1  # first grid point where both streams have started (t = 0.01 s)
    assert len(blocks) * BLOCK * DT >= 19.0
    c = res.counters
    assert (c.late, c.duplicates, c.non_finite, c.gaps, c.restarts) == (0, 0, 0, 0, 0)
    assert c.received == {"force": tf.size, "displacement": tx.size}


def test_jitter_drops_and_reordering_lose_nothing():
    """5 % timing jitter, 1 % dropped messages, arrival shuffled within 20 ms (< the window)."""
    rng = np.random.default_rng(1)
    tf = _stamps(500.0, 20.0, rng, jitter=0.05, drop=0.01)
    tx = _stamps(200.0, 20.0, rng, jitter=0.05, drop=0.01)
    res = StreamResampler(DT, BLOCK, reorder_window=0.05)
    blocks = _feed(res, _interleave(tf, tx, rng, shuffle_within=0.02))
    # a drop widens the local spacing: the bound for the widest spacing that occurred
    _check_blocks(blocks, np.diff(tf).max() ** 2 / 8 * (OMEGA**2 + 4.5) * 1.01,
                  np.diff(tx).max() ** 2 / 8 * (0.2 * OMEGA**2 + 0.49) * 1.01)
    c = res.counters
    assert (c.late, c.gaps, c.restarts) == (0, 0, 0)
    starts = [b.start_index for b in blocks]
    assert np.all(np.diff(starts) == BLOCK)


def test_late_duplicate_and_non_finite_messages_are_counted_and_dropped():
    rng = np.random.default_rng(2)
    tf = _stamps(100.0, 5.0, rng)
    tx = _stamps(100.0, 5.0, rng)
    msgs = _interleave(tf, tx, rng)
    msgs.insert(301, msgs[300])                                    # duplicate
    msgs.insert(400, ("displacement", tx[180] - 0.3, 0.0))         # 0.3 s late
    msgs.insert(450, ("force", tf[5], 0.0))                        # a stray stamp from 2 s ago
    msgs.insert(500, ("force", 2.555, float("nan")))               # NaN value
    msgs.insert(600, ("displacement", float("inf"), 1.0))          # garbage stamp
    res = StreamResampler(DT, BLOCK, max_gap=0.03)
    blocks = _feed(res, msgs)
    c = res.counters
    assert (c.duplicates, c.late, c.non_finite) == (1, 2, 2)
    assert (c.gaps, c.restarts) == (0, 0)
    _check_blocks(blocks, (1 / 100) ** 2 / 8 * (OMEGA**2 + 4.5) * 1.01,
                  (1 / 100) ** 2 / 8 * (0.2 * OMEGA**2 + 0.49) * 1.01)


def test_a_gap_ends_the_block_and_the_next_starts_after_it():
    rng = np.random.default_rng(3)
    tf = _stamps(200.0, 10.0, rng)
    tx = _stamps(200.0, 10.0, rng)
    tx = tx[(tx < 4.0) | (tx > 5.0)]  # the displacement sensor drops out for 1 s
    res = StreamResampler(DT, BLOCK)
    blocks = _feed(res, _interleave(tf, tx, rng)) + res.flush()
    c = res.counters
    assert c.gaps == 1 and c.gap_seconds == pytest.approx(1.0, abs=0.02)
    after = [b for b in blocks if b.after_gap]
    assert len(after) == 1
    i = blocks.index(after[0])
    before = blocks[i - 1]
    assert before.start_time + before.force.size * DT <= 4.0 + 1e-9 < 5.0 <= after[0].start_time
    assert after[0].start_index - (before.start_index + before.force.size) > 90


def test_a_clock_reset_restarts_the_grid():
    rng = np.random.default_rng(4)
    first = _interleave(_stamps(200.0, 5.0, rng, offset=100.0),
                        _stamps(200.0, 5.0, rng, offset=100.0), rng)
    second = _interleave(_stamps(200.0, 5.0, rng), _stamps(200.0, 5.0, rng), rng)
    res = StreamResampler(DT, BLOCK)
    blocks = _feed(res, first + second)
    assert res.counters.restarts == 1
    restarted = [b for b in blocks if b.after_restart]
    assert len(restarted) == 1
    assert restarted[0].start_index < blocks[0].start_index
    assert restarted[0].start_time < 0.1
    _check_blocks(blocks, (1 / 200) ** 2 / 8 * (OMEGA**2 + 4.5) * 1.01,
                  (1 / 200) ** 2 / 8 * (0.2 * OMEGA**2 + 0.49) * 1.01)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"sample_period": 0.0}, "sample_period"),
    ({"block_samples": 0}, "block_samples"),
    ({"reorder_window": -1.0}, "reorder_window"),
    ({"max_gap": 0.001}, "max_gap"),
    ({"clock_jump": 0.01}, "clock_jump"),
])
def test_refusals_name_the_setting(kwargs, match):
    settings = {"sample_period": DT, "block_samples": BLOCK, **kwargs}
    with pytest.raises(ConfigurationError, match=match):
        StreamResampler(**settings)
    with pytest.raises(ConfigurationError, match="stream"):
        StreamResampler(DT, BLOCK).push("torque", 0.0, 1.0)
