"""A damage scenario offline: the graph's simulator and identifier on arrays, block by block.

What ``network_sim`` + ``identifier`` do online — simulate the network on the force blocks, add
measurement noise, push each block into the :class:`~.monitor.OrderMonitor` — for a force record
and one change of the network at a block boundary, so tests and benchmarks can compare
excitations, networks and settings without processes (the monitor is the same code path).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.diagnosis.alerts import Alert
from fracmon_ros.core.measurement.excitation import add_measurement_noise
from fracmon_ros.core.networks.network import Network
from fracmon_ros.core.online.block_guard import Block
from fracmon_ros.core.online.monitor import OrderMonitor
from fracmon_ros.core.online.results import EstimateResult
from fracmon_ros.core.simulation.simulator import NetworkSimulator

__all__ = ["ScenarioResult", "run_scenario"]


@dataclass
class ScenarioResult:
    """Estimates and alerts of a scenario, the change's sample time, and the monitor's CPU time."""

    estimates: list[EstimateResult] = field(default_factory=list)
    alerts: list[Alert] = field(default_factory=list)
    change_time: float = float("nan")
    monitor_seconds: float = 0.0

    @property
    def first_alert_delay(self) -> float:
        """Sample seconds from the change to the first alert's detection (NaN: none)."""
        return (self.alerts[0].detection_sample_time - self.change_time if self.alerts
                else float("nan"))

    def before_change(self) -> list[EstimateResult]:
        """Estimates whose window ended before the change."""
        return [e for e in self.estimates if e.sample_time < self.change_time]


def run_scenario(monitor: OrderMonitor, force: npt.ArrayLike, sample_period: float,
                 healthy: Network, changed: Network, change_index: int, block: int = 1000,
                 snr_db: float = 0.0, seed: int = 0) -> ScenarioResult:
    """Simulate ``healthy`` on ``force`` (FOH), switching to ``changed`` at sample
    ``change_index`` (keeping the state), with displacement noise at ``snr_db`` (0: none), and
    push the blocks into ``monitor`` (whose plan, or no-plan mode, is set by the caller)."""
    f = np.asarray(force, dtype=float)
    sim = NetworkSimulator(healthy, sample_period)
    rng = np.random.default_rng(seed)
    out = ScenarioResult(change_time=change_index * sample_period)
    for i in range(0, f.size, block):
        if i <= change_index < i + block:
            head = f[i:change_index]
            x_head = sim.step_block(head) if head.size else np.zeros(0)
            sim.set_network(changed)
            x = np.concatenate((x_head, sim.step_block(f[change_index:i + block])))
        else:
            x = sim.step_block(f[i:i + block])
        if snr_db > 0:
            x = add_measurement_noise(x, snr_db, rng)
        t0 = time.process_time()
        result = monitor.push(Block(i, sample_period, f[i:i + block], x, i * sample_period,
                                    i // block, "scenario"))
        out.monitor_seconds += time.process_time() - t0
        out.estimates += result.estimates
        out.alerts += result.alerts
    return out
