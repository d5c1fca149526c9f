"""``network_sim``: simulates a tree or ladder network driven by the excitation's force blocks.

Subscribes ``excitation/force`` (SampleBlock, force only) and ``excitation/plan``; integrates each
block exactly (:class:`~fracmon_ros.core.simulation.simulator.NetworkSimulator`, first-order hold by
default) and publishes ``response`` (SampleBlock with the same stamp and sample indices, force and
measured displacement, with measurement noise at ``noise_snr_db`` when > 0).

Damage is set at run time through the ``damage`` parameter (standard parameter service; a list
of ``spring:1:1=0.1``-style strings or one comma-separated string; empty = healthy).  The change
is applied at the next block boundary, keeping the physical state, and logged with its sample
time; ``/diagnostics`` (``<ns>/network_sim: simulation``) carries ``damage`` and
``damage_applied_at`` (sample time, s).

**Sensor output** (``output: sensors``): instead of ``response`` blocks the node publishes what a
real rig's sensors would — ``geometry_msgs/WrenchStamped`` on ``force`` (``wrench.force.x``) and
``sensor_msgs/JointState`` (joint ``drive``) or ``geometry_msgs/PointStamped`` (``point.x``) on
``displacement`` — at ``sensor_rate`` Hz with ``sensor_jitter`` (fraction of the period) and
``sensor_drop`` (probability) (:class:`~fracmon_ros.core.simulation.sensors.SensorReadout`), for
``sensor_bridge`` to turn back into blocks.

Force blocks pass the identifier's block checks
(:class:`~fracmon_ros.core.online.block_guard.BlockGuard`, force only, following the blocks'
sample period): blocks with NaN/inf forces, a non-positive sample period, duplicates or time
going backwards are skipped and counted; a gap is simulated through (the state carries on) and
counted; a new sample period restarts the simulation at rest.
"""

from __future__ import annotations

import math
import sys
import time
from types import SimpleNamespace
from typing import Any

import numpy as np
from fracmon_msgs.msg import ExcitationPlan, SampleBlock
from rcl_interfaces.msg import ParameterType

from fracmon_ros.core.errors import ConfigurationError, FracmonError
from fracmon_ros.core.measurement.excitation import add_measurement_noise
from fracmon_ros.core.networks.damage import parse_damages
from fracmon_ros.core.online.block_guard import BlockGuard, GuardLimits
from fracmon_ros.core.simulation.sensors import SensorReadout
from fracmon_ros.core.simulation.simulator import NetworkSimulator

from ..ros.diagnostics import ERROR, OK, WARN, DiagnosticsReporter, Status
from ..ros.node import FracmonNode
from ..ros.params import Param, declare
from ..ros.topics import (
    BLOCK_QOS,
    BLOCK_SUB_QOS,
    FORCE_TOPIC,
    PLAN_QOS,
    PLAN_TOPIC,
    RESPONSE_TOPIC,
    block_from_msg,
    block_msg,
    plan_from_msg,
)
from ._common import NETWORK_PARAMS, damage_list, network_model, run_node
from ._sensor_output import SENSOR_OUTPUT_PARAMS, SensorPublisher
from ._worker import Worker

__all__ = ["NetworkSimNode", "main", "PARAMS"]


_PROBE_DT = 0.01
"""Sample period (s) at which a damage value is checked before the first force block
(config/demo.yaml's); afterwards the blocks' own period is used."""

_GUARD_LIMITS = GuardLimits(max_block_samples=sys.maxsize, absolute_limit=math.inf,
                            plausibility_ratio=math.inf)
"""No size or amplitude limit: the simulator simulates whatever force it is given
(sweep_excitation sends blocks of up to 10⁷ samples); the plausibility of the amplitudes is the
identifier's check, on the response."""


def _check_snr(value) -> str | None:
    return None if value >= 0 else f"noise_snr_db = {value} must be ≥ 0 (0 = no noise)"


PARAMS = (
    *NETWORK_PARAMS,
    Param("damage", "", "Damaged components, e.g. ['spring:1:1=0.1'] or 'spring:1:1=0.1,"
          "damper:2:1=0.5'; empty = healthy. Applied at the next block boundary.",
          dynamic=True, type=ParameterType.PARAMETER_NOT_SET),
    Param("noise_snr_db", 0.0, "Measurement noise on the displacement: SNR in dB against the "
          "expected steady-state RMS of the displacement; 0 = no noise.", low=0.0, high=300.0,
          dynamic=True),
    Param("seed", 0, "Seed of the measurement noise.", low=0, high=2**31 - 1),
    Param("hold", "foh", "Inter-sample force: foh (linear, no bias) or zoh (constant).",
          choices=("foh", "zoh")),
    *SENSOR_OUTPUT_PARAMS,
)


class NetworkSimNode(FracmonNode):
    def __init__(self, **options: Any) -> None:
        """``options``: rclpy ``Node`` keyword arguments (``namespace``, ``context``,
        ``cli_args``, …), e.g. from a formation host."""
        super().__init__("network_sim", **options)
        self._model = None
        self.p = declare(self, self._with_damage_check(PARAMS))
        self.model = network_model(self.p)
        self.damage = damage_list(self.p.damage)
        self.counters: dict[str, int] = {"blocks": 0, "samples": 0, "rejected": 0, "gaps": 0,
                                         "damage_changes": 0}
        self.damage_applied_at = float("nan")
        self.sim: NetworkSimulator | None = None
        self.dt: float | None = None
        self.guard = BlockGuard(_GUARD_LIMITS, channels=("force",), follow_period=True)
        self.seq = 0
        self.sim_seconds = 0.0  # CPU seconds spent simulating (this node's blocks only)
        self.sample_time = 0.0
        self.reference_rms: float | None = None
        self.running_square = 0.0
        self.running_count = 0
        self.rng = np.random.default_rng(int(self.p.seed))
        self.last_error = ""
        self.worker = Worker("network_sim", self._on_worker_error)
        self._initial_network = self.model.network(self.damage)
        self.readout: SensorReadout | None = None
        if self.p.output == "sensors":
            if self.p.hold != "foh":
                raise ConfigurationError("output = sensors needs hold = foh (the sensors read the "
                                         "force between samples as the simulation holds it)")
            self.sensor_pub = SensorPublisher(self, self.p.displacement_type,
                                              f"{self.model.name}/drive")
        self.pub = self.create_publisher(SampleBlock, RESPONSE_TOPIC, BLOCK_QOS)
        self.create_subscription(SampleBlock, FORCE_TOPIC, self._on_force, BLOCK_SUB_QOS)
        self.create_subscription(ExcitationPlan, PLAN_TOPIC, self._on_plan, PLAN_QOS)
        self.p.on_change(self._on_params)
        self.diag = DiagnosticsReporter(self, hardware_id=self.model.name)
        self.diag.add("simulation", self._status)
        self.get_logger().info(
            f"simulating {self.model.name} (k={self.model.spec.k}, b={self.model.spec.b}), "
            f"damage {self.damage or 'none'}, hold {self.p.hold}")

    def _with_damage_check(self, params):
        out = []
        for spec in params:
            if spec.name == "damage":
                spec = Param(spec.name, spec.default, spec.description, dynamic=True,
                             type=spec.type, check=self._check_damage)
            out.append(spec)
        return out

    def _check_damage(self, value) -> str | None:
        """Why ``value`` cannot be the damage, or None.

        Beyond the syntax and the addresses, the network and the simulator that
        :meth:`_apply_damage` will build are built here (at the current sample period), so a
        value the simulator cannot apply is refused with its reason instead of being accepted
        while the simulation carries on with the old damage.
        """
        if isinstance(value, bool) or not isinstance(value, (str, list, tuple)) or (
                not isinstance(value, str) and not all(isinstance(v, str) for v in value)):
            return (f"damage = {value!r}: expected damaged components with factors, e.g. "
                    "spring:1:1=0.1 (one string, comma-separated, or a list of strings; "
                    "empty = healthy)")
        items = damage_list(value)
        try:
            damages = parse_damages(items)
        except ConfigurationError as exc:
            return str(exc)
        model = self._model_for_check()
        if model is None or not items:
            return None
        reason = model.check_damage(items)
        if reason is not None:
            return reason
        cannot = f"damage {','.join(items)}: the simulator cannot apply it"
        if rigid := [str(d) for d in damages if math.isinf(d.factor)]:
            return (f"{cannot}: a rigid component ({', '.join(rigid)}) has no finite state-space "
                    "model; use a large finite factor such as 1e6")
        numerical = (f"{cannot}: the constants span too many decades for double precision "
                     "({}); use a factor closer to 1")
        try:
            probe = NetworkSimulator(model.network(items), getattr(self, "dt", None) or
                                     _PROBE_DT, hold=self._declared("hold", "foh"))
            radius = probe.spectral_radius
        except np.linalg.LinAlgError as exc:
            return numerical.format(f"linear algebra failed: {exc}")
        except FracmonError as exc:
            if "infs or NaNs" in str(exc):  # scipy's input check: an overflow on the way
                return numerical.format("the model overflows")
            return f"{cannot}: {exc}"  # e.g. a node whose motion is undetermined
        # a passive network's exact discretisation has spectral radius ≤ 1; more means the
        # rounding errors dominate and the simulated displacement would diverge
        if not radius <= 1.0 + 1e-9:  # NaN too
            return numerical.format(f"its discretised model has spectral radius {radius:.6g} "
                                    "> 1")
        self._checked = (tuple(items), probe)  # _apply_damage takes its discretisation
        return None

    _checked: tuple[tuple[str, ...], NetworkSimulator] | None = None
    """The last damage value accepted and the simulator built to check it."""

    def _declared(self, name: str, default):
        """Value of parameter ``name``, or ``default`` while it is not declared yet (checks run
        during declaration, in :data:`PARAMS` order)."""
        return self.get_parameter(name).value if self.has_parameter(name) else default

    def _model_for_check(self):
        """The network model of the declared network parameters (None if they are invalid:
        the node then fails on them at start-up anyway)."""
        try:
            return network_model(SimpleNamespace(**{
                spec.name: self.get_parameter(spec.name).value for spec in NETWORK_PARAMS}))
        except FracmonError:
            return None

    # -- callbacks (executor thread): queue work in order ---------------------------------------
    def _on_params(self, changed: dict) -> None:
        if "damage" in changed:
            items = damage_list(changed["damage"])
            self.worker.submit(lambda: self._apply_damage(items))

    def _on_plan(self, msg: ExcitationPlan) -> None:
        self.worker.submit(lambda: self._set_plan(msg))

    def _on_force(self, msg: SampleBlock) -> None:
        self.worker.submit(lambda: self._process(msg))

    def _on_worker_error(self, exc: BaseException) -> None:
        self.last_error = f"{type(exc).__name__}: {exc}"
        self.get_logger().error(f"simulation step failed: {self.last_error}")

    # -- worker thread --------------------------------------------------------------------------
    def _set_plan(self, msg: ExcitationPlan) -> None:
        try:
            plan = plan_from_msg(msg)
        except FracmonError:
            return
        g = self.model.compliance(np.asarray(plan.frequencies))
        self.reference_rms = float(np.sqrt(np.sum((np.abs(g) * plan.amplitudes) ** 2) / 2))
        if self.plan_id is not None and msg.plan_id != self.plan_id:
            # a new excitation (e.g. sweep_excitation restarted): its sample clock restarts;
            # the network keeps its physical state
            self.guard.restart()
            self.get_logger().info(f"new excitation plan {msg.plan_id}: following its clock")
        self.plan_id = msg.plan_id

    plan_id: int | None = None

    def _apply_damage(self, items: list[str]) -> None:
        if items == self.damage:
            return
        checked, self._checked = self._checked, None
        network = self.model.network(items)
        expected = self.guard.expected_index or 0
        if self.sim is not None:
            # the check's simulator if it is of these items (and of this dt and hold: else
            # set_network discretises again)
            self.sim.set_network(checked[1] if checked and checked[0] == tuple(items)
                                 else network)
            at = self._start_time + expected * (self.dt or 0.0)
        else:
            self._initial_network = network
            at = 0.0
        self.damage = items
        self.damage_applied_at = at
        self.counters["damage_changes"] += 1
        self.get_logger().warning(
            f"damage {items or 'none (healthy)'} applied at sample time "
            f"{self.damage_applied_at:.3f} s (sample index {expected})")
        self.diag.publish_now()

    _start_time = 0.0

    def _reject(self, why: str) -> None:
        self.counters["rejected"] += 1
        self.last_error = why
        self.get_logger().warning(why, throttle_duration_sec=5.0)

    def _process(self, msg: SampleBlock) -> None:
        block = block_from_msg(msg)
        verdict = self.guard.admit(block)
        if verdict.rejected is not None:
            return self._reject(f"force {verdict.message}")
        f, dt, first = block.force, block.sample_period, block.first_index
        if verdict.period_changed:
            if self.sim is not None:
                self.get_logger().warning(f"sample period changed to {dt} s: restarting the "
                                          "simulation at rest")
            self.dt = dt
            network = (self._initial_network if self.sim is None
                       else self.model.network(self.damage))
            if self.p.output == "sensors":
                self.readout = SensorReadout(network, dt, float(self.p.sensor_rate),
                                             float(self.p.sensor_jitter),
                                             float(self.p.sensor_drop), int(self.p.seed))
                self.sim = self.readout.simulator
            else:
                self.sim = NetworkSimulator(network, dt, hold=self.p.hold)
        if verdict.clock_restart:
            self.get_logger().warning(f"sample clock restarted at index {first}: following")
            if self.readout is not None:
                self.readout.restart()
        if verdict.gap:
            self.counters["gaps"] += 1
            self.get_logger().warning(f"gap: {verdict.gap} force samples missing before index "
                                      f"{first}; simulating on", throttle_duration_sec=5.0)
        if verdict.start:
            self._start_time = block.stamp - first * dt
        self.sample_time = self._start_time + (first + f.size) * dt
        # CPU time of this thread (the worker's): the wall time of a block in a busy host is
        # mostly its wait for the GIL
        t = time.thread_time()
        if self.readout is not None:
            messages = self.readout.step_block(self._start_time + first * dt, f, self._noise)
            self.sim_seconds += time.thread_time() - t
            self.sensor_pub.publish(messages)
            self.counters["blocks"] += 1
            self.counters["samples"] += f.size
            return
        x = self._noise(self.sim.step_block(f))
        self.sim_seconds += time.thread_time() - t
        out = block_msg(first, dt, self._start_time, f, x, self.seq, self.model.name,
                        "network_sim")
        self.seq += 1
        self.pub.publish(out)
        self.counters["blocks"] += 1
        self.counters["samples"] += f.size

    def _noise(self, x: np.ndarray) -> np.ndarray:
        """``x`` with measurement noise at ``noise_snr_db`` (unchanged when 0)."""
        snr = float(self.p.noise_snr_db)
        if snr <= 0:
            return x
        ref = self.reference_rms
        if ref is None:
            self.running_square += float(np.sum(x**2))
            self.running_count += x.size
            ref = math.sqrt(self.running_square / self.running_count)
        return add_measurement_noise(x, snr, self.rng, reference_rms=ref)

    # -- diagnostics ----------------------------------------------------------------------------
    def _status(self) -> Status:
        c = dict(self.counters)
        values = {
            "network": self.model.name,
            "damage": ",".join(self.damage) if self.damage else "none",
            "damage_applied_at": self.damage_applied_at,
            "sample_time": self.sample_time,
            "blocks": c["blocks"],
            "samples": c["samples"],
            "rejected_blocks": c["rejected"],
            "gaps": c["gaps"],
            "damage_changes": c["damage_changes"],
            "queued_blocks": self.worker.pending,
            "simulation_cpu_s": self.sim_seconds,
            "sim_real_time_factor": (c["samples"] * (self.dt or 0) / self.sim_seconds
                                     if self.sim_seconds > 0 else 0.0),
            "noise_snr_db": float(self.p.noise_snr_db),
        }
        if self.readout is not None:
            values["sensor_messages"] = self.sensor_pub.sent
            values["sensor_dropped"] = self.readout.sensors.dropped
        if self.last_error and c["rejected"]:
            values["last_rejected"] = self.last_error
        level, text = OK, "simulating" if c["blocks"] else "waiting for force blocks"
        if self.damage:
            level, text = WARN, f"simulating with damage {','.join(self.damage)}"
        if self.last_error.startswith(("Value", "Runtime", "Lin")):
            level, text = ERROR, self.last_error
        return Status(level, text, values)

    def close(self) -> None:
        """Stop the worker (a block still being simulated is cancelled)."""
        if not self.worker.stop():
            self.get_logger().info("stopping: the block being simulated is cancelled")


def main(args=None) -> int:
    return run_node(NetworkSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
