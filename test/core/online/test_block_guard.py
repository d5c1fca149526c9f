"""BlockGuard on force-only blocks that follow their sample period (the simulator's use); the
identifier's use (force and displacement, the plan's period) is tested through OrderMonitor in
test_identifier_offline.py."""

import math
import sys

import numpy as np

from fracmon_ros.core.online.block_guard import Block, BlockGuard, GuardLimits
from fracmon_ros.core.online.monitor import MonitorConfig, OrderMonitor

N = 10


def _force(first: int, dt: float = 0.01, n: int = N, value: float = 1.0) -> Block:
    return Block(first, dt, np.full(n, value), np.zeros(0), first * dt, -1, "")


def _guard() -> BlockGuard:
    limits = GuardLimits(max_block_samples=sys.maxsize, absolute_limit=math.inf,
                         plausibility_ratio=math.inf)
    return BlockGuard(limits, channels=("force",), follow_period=True)


def test_first_block_starts_the_stream_at_its_period():
    guard = _guard()
    verdict = guard.admit(_force(30))
    assert verdict.rejected is None and verdict.start and verdict.period_changed
    assert guard.sample_period == 0.01 and guard.expected_index == 30 + N
    verdict = guard.admit(_force(30 + N))
    assert not (verdict.start or verdict.period_changed or verdict.gap or verdict.restart)


def test_bad_blocks_are_rejected_and_counted():
    guard = _guard()
    assert guard.admit(_force(0, n=0)).rejected == "length"
    bad = _force(0)
    bad.force[3] = np.nan
    assert guard.admit(bad).rejected == "non_finite"
    assert guard.admit(_force(0, dt=-1.0)).rejected == "sample_period"
    assert guard.counters["rejected"] == 3 and guard.sample_period is None


def test_gap_is_reported_and_simulated_through():
    guard = _guard()
    guard.admit(_force(0))
    verdict = guard.admit(_force(3 * N))
    assert verdict.rejected is None and verdict.gap == 2 * N and not verdict.start
    assert guard.counters["gaps"] == 1 and guard.counters["lost_samples"] == 2 * N


def test_a_run_of_backwards_blocks_is_a_sample_clock_restart():
    guard = _guard()
    for k in range(20):
        guard.admit(_force(k * N))
    runs = GuardLimits().clock_restart_blocks
    verdicts = [guard.admit(_force(k * N)) for k in range(runs)]
    assert [v.rejected for v in verdicts[:-1]] == ["duplicate"] * (runs - 1)
    last = verdicts[-1]
    assert last.rejected is None and last.clock_restart and last.start
    assert guard.expected_index == runs * N


def test_a_new_sample_period_restarts_the_stream():
    guard = _guard()
    guard.admit(_force(0))
    guard.admit(_force(N))
    verdict = guard.admit(_force(0, dt=0.02))
    assert verdict.rejected is None and verdict.period_changed and verdict.start
    assert guard.sample_period == 0.02


def test_no_amplitude_limit_when_switched_off():
    guard = _guard()
    for k in range(20):
        assert guard.admit(_force(k * N, value=1e300 if k == 15 else 1.0)).rejected is None


def test_the_monitor_checks_blocks_with_its_config_limits():
    """The monitor's block checks use its configuration's limits, also after a reconfigure
    (the node's parameters reach the guard)."""
    monitor = OrderMonitor(MonitorConfig.of(max_block_samples=N - 1))
    block = Block(0, 0.01, np.ones(N), np.ones(N), 0.0, 0, "sim")
    assert monitor.ingest(block).rejected == "too_long"
    monitor.reconfigure(MonitorConfig.of(max_block_samples=N))
    assert monitor.guard.limits.max_block_samples == N
    assert monitor.ingest(block).rejected != "too_long"
    assert monitor.counters["rejected_too_long"] == 1
