"""``walker_sim``: the two-link PD^q walker (dissertation ch. 6), simulated in sample time.

Two modes (parameter ``mode``, fixed at start-up): ``walk`` (default) simulates the walker;
``controller_probe`` drives the walker's controller alone with a multisine on ``h`` so that the
``identifier`` node recovers the controller order ``q`` (below).

The node is a thin shell around :class:`fracmon_ros.core.walker.sim.WalkerSim` (both modes; the
messages: :mod:`fracmon_ros.ros.walker_topics`).  ``mode: walk`` simulates a
:class:`fracmon_ros.core.walker.stream.WalkerStream`:
every timer tick simulates ``block_size`` samples of ``sample_period`` (sample time runs
``real_time_factor`` times faster than wall time; 0 = as fast as the simulation goes) and
publishes, relative to the node's namespace:

=================  ===============================  ==========================================
``joint_states``   ``sensor_msgs/JointState``       every ``joint_state_every``-th sample:
                                                    names ``theta1``, ``theta2``; position,
                                                    velocity; effort = [hip torque u, 0]
                                                    (torque acts on θ1 only)
``gait_metrics``   ``fracmon_msgs/GaitMetrics``     one per step, stamped at the heel strike
``response``       ``fracmon_msgs/SampleBlock``     one per block: force = ``−v`` (the virtual
                                                    input of the controller, ``ḧ = v``; see
                                                    ``response_force``), displacement = ``h``
                                                    (constraint error)
``/diagnostics``   ``diagnostic_msgs/DiagnosticArray``  ``<ns>/walker_sim: walker``, 1 Hz
=================  ===============================  ==========================================

``output: sensors`` (both modes) publishes the response's two channels as a rig's sensors would
instead of ``response`` blocks — the force channel on ``force`` (WrenchStamped) and ``h`` on
``displacement`` (JointState joint ``drive``), at ``sensor_rate`` with ``sensor_jitter`` and
``sensor_drop`` (:mod:`fracmon_ros.nodes._sensor_output`), for ``sensor_bridge``.

Every stamp is **sample time** (s since the start of the run; a block's stamp is that of its
first sample), so a run is the same at any ``real_time_factor`` and a recorded bag replays
identically.

Why ``−v`` and not the hip torque in the sample blocks: from ``h`` to ``−v`` the controller is
the linear relation ``K_P + K_D R_n(s)`` (``R_n`` the Padé approximant of ``s^q``), so
``displacement/force = 1/(K_P + K_D R_n(s))`` — the compliance-like model the identifier fits,
with the derivative order ``q`` (:mod:`fracmon_ros.core.walker.controller_order`).  The hip
torque ``u = (v − L_f²h)/L_g L_f h`` depends on the walker's state, which makes ``h → u``
nonlinear; ``response_force: torque`` publishes it instead.  ``response_force: derivative``
publishes the controller's ``D^q h`` estimate ``y = (−v − K_P h)/K_D`` (the control law solved
for its derivative term; ``ḣ`` for PD).  The walking gait alone is a poor excitation (one step
frequency): the controller order is identified by driving the controller with a multisine —
``mode: controller_probe`` — not from these blocks.

``mode: controller_probe`` (:mod:`fracmon_ros.core.walker.probe`; no walker is simulated, no
``joint_states`` or ``gait_metrics``): the node designs a multisine on ``h``
(:func:`fracmon_ros.core.measurement.excitation.design_multisine`, ``probe_lines`` log-spaced
targets over
``s0·10^probe_band_low … s0·10^probe_band_high``, the shortest period with distinct lines,
RMS ``probe_rms`` rad, sample period ``sample_period``), publishes it once on
``excitation/plan`` (``fracmon_msgs/ExcitationPlan``, reliable, transient-local, depth 1 — the
message and QoS of ``sweep_excitation``; plan start time 0, ``frame_id`` ``walker``, a random
plan id per run) and then, one per block, ``response`` sample blocks in sample time:

* displacement = ``h``, the multisine samples (rad);
* force, by ``response_force``: ``derivative`` (what the default ``auto`` means here) =
  ``y = C x + D h``, the output of the controller's Padé realisation of ``D^q`` (order
  ``pade_order`` about ``s0``) driven by ``h``, in periodic steady state (rad/s^q;
  ``force_name`` ``D^q h``): the identifier then sees ``X/F = 1/R_n(jω) ≈ s^−q``, whose
  share-dominant order is ``q``;
  ``minus_v`` = ``−v = K_P h + K_D y`` (rad/s², ``force_name`` ``-v``), the h → v relation
  ``1/(K_P + K_D R_n)`` (share-dominant order 0 while ``K_P`` dominates); ``torque`` is
  refused (there is no walker, hence no hip torque).

Each block is stamped with the sample time of its first sample
(``first_sample_index · sample_period``), ``sequence`` counts blocks from 0, ``source``
``walker_sim``.  ``min_subscribers`` counts ``response`` subscribers (e.g. the identifier) in
this mode.  Controller parameters changed at run time take effect at the next block (the new
controller's periodic steady state from there on); disturbance and slope do not apply.
``config/walker_probe.yaml`` runs it with an ``identifier`` set up for it (order grid 1/60,
no hold correction, no transient to discard, sign-table classification, no localisation).

Parameters (``ros2 param describe`` shows ranges; invalid values are refused with the reason):
``mode``; the controller ``q`` (1 = PD), ``kp``, ``kd``, ``pade_order``, ``s0``, ``init``,
``reset``; the probe's ``probe_band_low``, ``probe_band_high``, ``probe_lines``, ``probe_rms``;
``initial_state`` (``orbit`` = on PD's periodic gait, ``nominal``, ``disturbance``); a
disturbance ``disturbance_size`` added to θ̇2 at sample time ``disturbance_time`` (size 0 =
none; setting either re-arms it); ``slope``; ``sample_period``, ``block_size``,
``real_time_factor``, ``duration``, ``min_subscribers`` (wait for e.g. a recorder before the
first sample); ``restart_on_failure``; ``response_force``.  Controller, disturbance, slope,
real-time factor, ``joint_state_every`` and ``duration`` may be changed at run time; they take
effect at the next block.
"""

from __future__ import annotations

import math
import time

from fracmon_msgs.msg import ExcitationPlan, GaitMetrics, SampleBlock
from sensor_msgs.msg import JointState

from ..core.simulation.sensors import SensorPair
from ..core.walker import DEFAULT_KD, DEFAULT_KP
from ..core.walker.probe import ProbeBlock
from ..core.walker.sim import (
    ERROR,
    MODES,
    OK,
    RESPONSE_FORCES,
    Pacer,
    WalkerSim,
    resolve_force,
)
from ..core.walker.stream import INITIAL_STATES, StreamBlock
from ..ros.diagnostics import DiagnosticsReporter, Status
from ..ros.node import FracmonNode
from ..ros.params import Param, declare
from ..ros.topics import BLOCK_QOS, PLAN_QOS, PLAN_TOPIC, RESPONSE_TOPIC, plan_msg
from ..ros.walker_topics import (
    FRAME,
    GAIT_QOS,
    GAIT_TOPIC,
    JOINT_QOS,
    JOINT_TOPIC,
    gait_metrics_msg,
    joint_state_msgs,
    probe_response_msg,
    response_msg,
)
from ._common import run_node
from ._sensor_output import SENSOR_OUTPUT_PARAMS, SensorPublisher

__all__ = [
    "GAIT_TOPIC",
    "JOINT_TOPIC",
    "MODES",
    "PARAMS",
    "WalkerSimNode",
    "gait_metrics_msg",
    "joint_state_msgs",
    "main",
    "probe_response_msg",
    "resolve_force",
    "response_msg",
    "GAIT_QOS",
    "JOINT_QOS",
]


def _check_q(value: float) -> str | None:
    if not (math.isfinite(value) and 0.0 < value <= 1.0):
        return f"q = {value} must lie in (0, 1] (1 = PD)"
    return None


def _check_positive(name: str):
    def check(value: float) -> str | None:
        if not (math.isfinite(value) and value > 0.0):
            return f"{name} = {value} must be > 0"
        return None

    return check


def _check_slope(value: float) -> str | None:
    if not (math.isfinite(value) and abs(value) < 0.5):
        return f"slope = {value} must satisfy |slope| < 0.5 rad"
    return None


PARAMS = (
    Param("mode", "walk", "walk (simulate the walker) or controller_probe (drive the controller "
          "alone with a multisine on h; publish excitation/plan and response blocks for the "
          "identifier; no walker).", choices=MODES),
    Param("q", 0.96, "Order of the derivative in the PD^q controller; 1 = PD.", low=0.0,
          high=1.0, check=_check_q, dynamic=True),
    Param("kp", DEFAULT_KP, "Proportional gain K_P (1/s^2).", low=0.0, high=1e5, dynamic=True),
    Param("kd", DEFAULT_KD, "Derivative gain K_D (1/s^q).", low=0.0, high=1e5,
          check=_check_positive("kd"), dynamic=True),
    Param("pade_order", 1, "Order of the Padé approximant of s^q (controller states).", low=1,
          high=8, dynamic=True),
    Param("s0", 1.0, "Expansion point of the Padé approximant (rad/s).", low=1e-3, high=1e3,
          dynamic=True),
    Param("init", "zero_v", "Controller state at t = 0: zero_v (v(0) = 0), pd_v (v(0) = PD "
          "value) or zero_state.", choices=("zero_v", "pd_v", "zero_state")),
    Param("reset", "continuous_v", "Controller state at a heel strike: continuous_v, "
          "continuous_state or reinit.", choices=("continuous_v", "continuous_state", "reinit")),
    Param("initial_state", "orbit", "Start: orbit (post-impact state of PD's periodic gait), "
          "nominal ([-0.25, -0.15, 2.1, 0.46]) or disturbance (dtheta2 = 4.2 rad/s).",
          choices=INITIAL_STATES),
    Param("disturbance_time", 0.0, "Sample time of the disturbance (s).", low=0.0, high=1e9,
          dynamic=True),
    Param("disturbance_size", 0.0, "Added to dtheta2 at disturbance_time (rad/s); 0 = none.",
          low=-50.0, high=50.0, dynamic=True),
    Param("slope", 0.0, "Ground slope (rad), positive downhill; 0 = flat.", low=-0.49,
          high=0.49, check=_check_slope, dynamic=True),
    Param("sample_period", 0.01, "Sample period of the published data (s).", low=1e-4,
          high=1.0),
    Param("block_size", 50, "Samples per response block (and per simulation chunk).", low=1,
          high=100000),
    Param("real_time_factor", 4.0, "Sample seconds per wall second; 0 = as fast as the "
          "simulation runs.", low=0.0, high=1e4, dynamic=True),
    Param("duration", 0.0, "Stop after this much sample time (s); 0 = run until stopped.",
          low=0.0, high=1e9, dynamic=True),
    Param("joint_state_every", 1, "Publish joint_states every n-th sample.", low=1, high=100000,
          dynamic=True),
    Param("min_subscribers", 0, "Start simulating once gait_metrics (controller_probe: "
          "response) has this many subscribers (e.g. a recorder, the identifier) and "
          "joint_states and response at least one each, so nothing is lost; 0 = at once.",
          low=0, high=1000),
    Param("restart_on_failure", True, "Restart from the initial state when the walker falls "
          "(else stop)."),
    Param("response_force", "auto", "Force channel of the response blocks: minus_v (the "
          "controller's virtual input -v), derivative (its D^q h estimate), torque (hip torque "
          "u; walk only) or auto (walk: minus_v, controller_probe: derivative).",
          choices=RESPONSE_FORCES),
    Param("probe_band_low", -0.5, "controller_probe: lowest multisine target s0*10^this "
          "(decades about s0).", low=-6.0, high=6.0),
    Param("probe_band_high", 0.5, "controller_probe: highest multisine target s0*10^this "
          "(decades about s0).", low=-6.0, high=6.0),
    Param("probe_lines", 11, "controller_probe: number of multisine lines.", low=2, high=1000),
    Param("probe_rms", 0.01, "controller_probe: RMS of the multisine h (rad).", low=1e-12,
          high=10.0),
    Param("rtol", 1e-10, "Integrator tolerance (rtol = atol).", low=1e-13, high=1e-4),
    *SENSOR_OUTPUT_PARAMS,
)



class WalkerSimNode(FracmonNode):
    """The ``walker_sim`` node (module docstring): parameters, publishers, the timer."""

    def __init__(self) -> None:
        super().__init__("walker_sim")
        self.p = declare(self, PARAMS)
        self.sim = WalkerSim(self.p.as_dict())
        if self.sim.stream is not None:
            self.joint_pub = self.create_publisher(JointState, JOINT_TOPIC, JOINT_QOS)
            self.gait_pub = self.create_publisher(GaitMetrics, GAIT_TOPIC, GAIT_QOS)
        else:
            self.plan_pub = self.create_publisher(ExcitationPlan, PLAN_TOPIC, PLAN_QOS)
        self.response_pub = self.create_publisher(SampleBlock, RESPONSE_TOPIC, BLOCK_QOS)
        self.sensors: SensorPair | None = None
        data_pubs = [self.response_pub]
        if self.p.output == "sensors":  # h and the force channel as a rig's sensors would
            self.sensors = SensorPair(float(self.p.sensor_rate), float(self.p.sensor_jitter),
                                      float(self.p.sensor_drop))
            self.sensor_pub = SensorPublisher(self, self.p.displacement_type, f"{FRAME}/h")
            data_pubs = [self.sensor_pub.force_pub, self.sensor_pub.disp_pub]
        # min_subscribers counts wait_pub's subscribers; the other data topics must each be
        # matched too (a recorder discovers topics one by one, so gait_metrics alone can race)
        walking = self.sim.stream is not None
        self.wait_pub = self.gait_pub if walking else data_pubs[0]
        self.other_pubs = [self.joint_pub, *data_pubs] if walking else data_pubs[1:]
        if self.sim.plan is not None:
            self.plan_pub.publish(plan_msg(self.sim.plan, "multisine", self.sim.plan_id, 0.0,
                                           FRAME))
        self.seq = 0
        self.finished = False
        self.started = False
        self.wall_start = time.monotonic()
        self.pacer = Pacer(float(self.p.real_time_factor), self.sim.block, self.sim.dt)
        self.pacer.restart(time.monotonic(), 0)
        self._pending: dict[str, object] = {}
        self.p.on_change(self._on_params)
        self.diag = DiagnosticsReporter(self, hardware_id=FRAME)
        self.diag.add("walker", self._status)
        self.timer = self.create_timer(self.pacer.timer_period(), self._tick)
        self.get_logger().info(self.sim.describe(self.p.as_dict(), self.pacer.rate))

    # -- parameters --------------------------------------------------------------------------
    def _on_params(self, changed: dict) -> None:
        # applied at the next block boundary (the executor runs ticks and this callback in turn)
        self._pending.update(changed)
        if "real_time_factor" in changed:
            self.pacer.restart(time.monotonic(), self.sim.source.next_index,
                               float(changed["real_time_factor"]))
            self.timer.cancel()
            self.timer = self.create_timer(self.pacer.timer_period(), self._tick)
        if "duration" in changed:
            self.finished = False

    def _apply_pending(self) -> None:
        if not self._pending:
            return
        changed, self._pending = self._pending, {}
        log = self.get_logger()
        # one call site per severity: rclpy refuses a severity change at one call site
        for level, text in self.sim.apply(changed, self.p.as_dict()):
            if level == ERROR:
                log.error(text)
            else:
                log.info(text)

    # -- simulation --------------------------------------------------------------------------
    def _tick(self) -> None:
        try:
            self._run_blocks()
        except Exception:
            if not self.context.ok():
                return  # shutting down (SIGINT/SIGTERM) while publishing: nothing to report
            raise

    def _subscribed(self) -> bool:
        need = int(self.p.min_subscribers)
        return self.wait_pub.get_subscription_count() >= need and all(
            p.get_subscription_count() >= min(need, 1) for p in self.other_pubs)

    def _run_blocks(self) -> None:
        sim, src = self.sim, self.sim.source
        if self.finished or sim.stopped:
            return
        if not self.started:
            if not self._subscribed():
                return
            self.started = True
            self.wall_start = time.monotonic()
            self.pacer.restart(self.wall_start, src.next_index)
        duration = float(self.p.duration)
        end = math.inf if duration <= 0 else int(round(duration / sim.dt))
        allowed = self.pacer.allowed(time.monotonic(), src.next_index)
        budget = time.monotonic() + 0.05  # keep the executor responsive (parameter service)
        while src.next_index + sim.block <= allowed and time.monotonic() < budget:
            if src.next_index >= end:
                self.finished = True
                self.get_logger().info(f"finished at sample time {src.sample_time:.3f} s")
                return
            self._apply_pending()
            self._publish(sim.advance(int(min(sim.block, end - src.next_index))))
            if sim.stopped:
                self.get_logger().error(
                    f"walker {sim.stream.status} at t = {sim.stream.sample_time:.3f} s; "
                    "stopped (restart_on_failure is false)")
                return

    def _publish(self, block: StreamBlock | ProbeBlock) -> None:
        log = self.get_logger()
        for text in getattr(block, "events", ()):
            # one call site per severity: rclpy refuses a severity change at one call site
            # (ValueError), which would end the node at the first fall
            if self.sim.event_level(text) == OK:
                log.info(text)
            else:
                log.warning(text)
        if block.count:
            if isinstance(block, StreamBlock):
                for msg in joint_state_msgs(block, int(self.p.joint_state_every)):
                    self.joint_pub.publish(msg)
                    self.sim.counts.joint_states += 1
            if self.sensors is not None:
                # the signals are known on the sample grid: read at the sensors' instants
                self.sensor_pub.publish(self.sensors.read(
                    block.first_index * block.sample_period, block.sample_period,
                    self.sim.force_samples(block)[0], block.h))
            elif isinstance(block, ProbeBlock):
                self.response_pub.publish(probe_response_msg(block, self.seq, self.sim.force))
            else:
                ctrl = self.sim.stream.controller
                self.response_pub.publish(response_msg(block, self.seq, self.sim.force,
                                                       (float(ctrl.kp), float(ctrl.kd))))
            self.seq += 1
        for step in getattr(block, "steps", ()):
            self.gait_pub.publish(gait_metrics_msg(step, self.sim.q))

    def _status(self) -> Status:
        level, message, values = self.sim.status(
            self.p.as_dict(), started=self.started, finished=self.finished,
            wall_seconds=time.monotonic() - self.wall_start, rate=self.pacer.rate,
            slips=self.pacer.slips)
        return Status(level, message, values)


def main(args=None) -> int:
    """Console entry point ``walker_sim``."""
    return run_node(WalkerSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
