"""The monitor on every kind of excitation: stepped sine, log chirp, and none planned (H1).

Each case runs the healthy 7-layer tree, learns the baseline (dominant order 1/2), weakens the
first spring to 10 % on a block boundary and checks the alert (stiffness loss, order 2/3) and
its delay — the same outcome as the multisine plan of test_identifier_offline.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TREE

from fracmon_ros.core.measurement.excitation import LogChirp, SteppedSine
from fracmon_ros.core.measurement.random_excitation import BandLimitedNoise
from fracmon_ros.core.networks.tree import tree_compliance, tree_network
from fracmon_ros.core.online.monitor import MonitorConfig, OrderMonitor
from fracmon_ros.core.online.windows import BroadbandWindows, SweepWindows
from fracmon_ros.testing.scenario import run_scenario

pytestmark = pytest.mark.slow  # each case simulates and fits 40–80 min of sample time (2 s)

DT = 0.01
BLOCK = 1000
LINES = 10 ** (np.arange(13) / 5 - 0.8)  # 0.16 … 40 rad/s, 0.2 decade apart


def _run(monitor: OrderMonitor, force: np.ndarray, inject: int, snr_db: float = 60.0):
    """The tree on ``force``, spring:1:1 = 0.1 from sample ``inject``."""
    out = run_scenario(monitor, force, DT, tree_network(TREE),
                       tree_network(TREE.with_damage(["spring:1:1=0.1"])), inject, BLOCK,
                       snr_db, seed=11)
    return out.estimates, out.alerts


def _check(estimates, alerts, inject: int, within: float):
    before = [e for e in estimates if e.window_end_index < inject]
    assert len(before) >= 3
    assert [e.fit.dominant_order for e in before] == pytest.approx([0.5] * len(before))
    assert alerts, f"no alert; orders {[e.fit.dominant_order for e in estimates]}"
    alert = alerts[0]
    assert alert.kind_name == "stiffness_loss"
    assert 0 < alert.detection_sample_time - inject * DT <= within
    assert estimates[-1].fit.dominant_order == pytest.approx(2 / 3)
    return alert.detection_sample_time - inject * DT


def _config(**kw) -> MonitorConfig:
    return MonitorConfig.of(bootstrap_samples=0, auto_band=False, **kw)


def test_stepped_sine_plan():
    gain = np.abs(tree_compliance(TREE, LINES))
    plan = SteppedSine(LINES, 0.05 / gain, np.full(LINES.size, 2.0), np.full(LINES.size, 2.0),
                       DT)
    sweep = plan.sweep_samples
    monitor = OrderMonitor(_config(discard_periods=0.0))
    assert monitor.set_plan(plan, 1)
    assert isinstance(monitor.source, SweepWindows)
    inject = (4 * sweep // BLOCK) * BLOCK
    estimates, alerts = _run(monitor, plan.samples(0, 7 * sweep), inject)
    assert all(e.window_end_index + 1 - e.window_start_index == sweep for e in estimates)
    # detected on the second whole sweep after the change (debounce 2)
    _check(estimates, alerts, inject, within=3 * sweep * DT)


def test_log_chirp_plan():
    plan = LogChirp(LINES[0], LINES[-1], 400.0, 1.0, DT)
    n = plan.samples_per_period
    monitor = OrderMonitor(_config(chirp_bands_per_decade=5))
    assert monitor.set_plan(plan, 1)
    inject = (5 * n // BLOCK) * BLOCK
    estimates, alerts = _run(monitor, plan.samples(0, 8 * n), inject)
    # 5 bands per decade whose band lies inside the sweep: 10^-0.6 … 10^1.6
    assert estimates[0].frf.frequencies.size == 12
    _check(estimates, alerts, inject, within=3 * n * DT)


def test_no_plan_broadband_noise():
    force = BandLimitedNoise(LINES[0], LINES[-1], 1.0, DT, seed=2).samples(0, 260_000)
    monitor = OrderMonitor(_config(unplanned_band=(LINES[0], LINES[-1])))
    monitor.set_unplanned(DT)
    source = monitor.source
    assert isinstance(source, BroadbandWindows)
    inject = 130_000
    estimates, alerts = _run(monitor, force, inject, snr_db=40.0)
    # the first window's lines (coherent, excited, 10 per decade inside the band) throughout
    assert source.band[0] >= LINES[0] and source.band[1] <= LINES[-1]
    assert all(e.frf.frequencies.size == source.lines.sum() >= 20 for e in estimates)
    # a window (655 s) mostly after the change is needed: detection within 1.5 windows
    delay = _check(estimates, alerts, inject, within=1.5 * source.window_samples * DT)
    assert delay > 0.25 * source.window_samples * DT
