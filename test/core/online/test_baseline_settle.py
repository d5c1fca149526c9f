"""The baseline of a start whose transient outlasts the discarded period (``baseline_settle``).

The coverage tree's slowest mode decays with a 16 s time constant; under the 18.3 s multisine of
the fleet-capacity benchmark (16 lines 10^-0.3 … 10^1.6 rad/s, 0.01 s samples, one estimate
per period after one discarded period) a third of the start's transient is still in the first
window, so the first estimates' mean order is low (0.484 against 0.499 settled, 40 dB noise).
Learned from them, the baseline is shifted from the healthy network, and the shift test alarms
on the healthy tree once the transient is gone; with ``baseline_settle`` the learner drops the
unsettled estimates and the healthy tree raises nothing.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import blocks_of, tree_plan, tree_response

from fracmon_ros.core.measurement.excitation import add_measurement_noise
from fracmon_ros.core.online.config import MonitorConfig
from fracmon_ros.core.online.monitor import OrderMonitor

DT = 0.01
PERIODS = 8


@pytest.fixture(scope="module")
def healthy_blocks():
    plan = tree_plan(10 ** np.linspace(-0.3, 1.6, 16), DT)
    force, disp = tree_response(plan, PERIODS * plan.samples_per_period)
    disp = add_measurement_noise(disp, 40.0, np.random.default_rng(1))
    return plan, blocks_of(force, disp, DT, 500)


def _run(plan, blocks, settle: int):
    monitor = OrderMonitor(MonitorConfig.of(hops=1, bootstrap_samples=40, auto_band=False,
                                            baseline_settle=settle))
    monitor.set_plan(plan, 1, 0.0)
    estimates = [e for b in blocks for e in monitor.push(b).estimates]
    return monitor, estimates


def test_unsettled_start_biases_the_baseline_and_alarms_on_the_healthy_tree(healthy_blocks):
    plan, blocks = healthy_blocks
    assert plan.period == pytest.approx(18.3)
    monitor, estimates = _run(plan, blocks, settle=0)
    means = [e.fit.mean_order for e in estimates]
    assert len(estimates) == PERIODS - 1
    assert means[-1] - means[0] > 0.01  # the transient's bias of the first window
    assert [e.baseline_completed for e in estimates].index(True) == 2
    assert any(e.alert is not None for e in estimates)  # a false alarm on the healthy tree


def test_settling_drops_the_unsettled_estimates_and_nothing_alarms(healthy_blocks):
    plan, blocks = healthy_blocks
    monitor, estimates = _run(plan, blocks, settle=3)
    drops = monitor.counters["baseline_settling_drops"]
    assert 1 <= drops <= 3
    completed = [e.baseline_completed for e in estimates].index(True)
    assert completed == 2 + drops
    assert all(e.alert is None for e in estimates)
    # the baseline is the settled network's: within 0.002 of the last estimate's mean order
    assert monitor.baseline.mean_order == pytest.approx(estimates[-1].fit.mean_order, abs=2e-3)


def test_no_settling_without_intervals(healthy_blocks):
    """Without bootstrap intervals there is no shift test to tell an unsettled estimate."""
    plan, blocks = healthy_blocks
    monitor = OrderMonitor(MonitorConfig.of(hops=1, bootstrap_samples=0, auto_band=False,
                                            baseline_settle=3))
    monitor.set_plan(plan, 1, 0.0)
    estimates = [e for b in blocks[:len(blocks) // 2] for e in monitor.push(b).estimates]
    assert [e.baseline_completed for e in estimates].index(True) == 2
    assert monitor.counters["baseline_settling_drops"] == 0
