"""``walker_sim``: the two-link PD^q walker (dissertation ch. 6), simulated in sample time.

Two modes (parameter ``mode``, fixed at start-up): ``walk`` (default) simulates the walker;
``controller_probe`` drives the walker's controller alone with a multisine on ``h`` so that the
``identifier`` node recovers the controller order ``q`` (below).

``mode: walk`` is a thin shell around :class:`fracmon_ros.core.walker.stream.WalkerStream`:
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
import os
import time

import numpy as np
from fracmon_msgs.msg import ExcitationPlan, GaitMetrics, SampleBlock
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from ..core.errors import ConfigurationError, FracmonError
from ..core.simulation.sensors import SensorPair
from ..core.walker import (
    DEFAULT_KD,
    DEFAULT_KP,
    FractionalPDController,
    StepRecord,
    WalkerParams,
    make_controller,
)
from ..core.walker.control import derivative_term
from ..core.walker.probe import ControllerProbe, ProbeBlock, force_label, probe_plan
from ..core.walker.stream import (
    INITIAL_STATES,
    StreamBlock,
    WalkerStream,
    initial_walker_state,
)
from ..ros.diagnostics import ERROR, OK, WARN, DiagnosticsReporter, Status
from ..ros.params import Param, declare
from ..ros.topics import (
    BLOCK_QOS,
    PLAN_QOS,
    PLAN_TOPIC,
    RESPONSE_TOPIC,
    block_msg,
    plan_msg,
    to_time,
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
]

JOINT_TOPIC = "joint_states"
GAIT_TOPIC = "gait_metrics"
JOINT_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
GAIT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
FRAME = "walker"
MODES = ("walk", "controller_probe")
RESPONSE_FORCES = ("auto", "minus_v", "derivative", "torque")
# WalkerStream event texts that report a failure (logged as warnings; the rest as info)
_FAILURE_WORDS = ("fell", "singular", "timeout")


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

_CONTROLLER_PARAMS = ("q", "kp", "kd", "pade_order", "s0")


def _controller_name(q: float) -> str:
    return "PD" if q == 1.0 else "PDq"


def joint_state_msgs(block: StreamBlock, every: int = 1) -> list[JointState]:
    """One ``JointState`` per ``every``-th sample (global index multiple of ``every``)."""
    out = []
    start = (-block.first_index) % every
    for i in range(start, block.count, every):
        msg = JointState()
        msg.header.stamp = to_time(float(block.t[i]))
        msg.header.frame_id = FRAME
        msg.name = ["theta1", "theta2"]
        msg.position = [float(block.theta1[i]), float(block.theta2[i])]
        msg.velocity = [float(block.dtheta1[i]), float(block.dtheta2[i])]
        msg.effort = [float(block.u[i]), 0.0]
        out.append(msg)
    return out


def gait_metrics_msg(step: StepRecord, q: float) -> GaitMetrics:
    """The ``GaitMetrics`` of one step, stamped with the sample time of its heel strike."""
    msg = GaitMetrics()
    msg.header.stamp = to_time(step.t_end)
    msg.header.frame_id = FRAME
    msg.step_index = int(step.index)
    msg.step_time = float(step.duration)
    msg.step_length = float(step.length)
    msg.speed = float(step.speed)
    msg.int_abs_h = float(step.int_abs_h)
    msg.int_abs_u = float(step.int_abs_u)
    msg.peak_abs_u = float(step.peak_abs_u)
    msg.q = float(q)
    msg.controller = _controller_name(q)
    return msg


def resolve_force(mode: str, force: str) -> str:
    """The force channel ``response_force`` means in ``mode`` (``auto`` resolved);
    ConfigurationError for ``torque`` in ``controller_probe`` (no walker, no hip torque) or an
    unknown value."""
    if mode not in MODES:
        raise ConfigurationError(f"mode must be one of {MODES}, got {mode!r}")
    if force not in RESPONSE_FORCES:
        raise ConfigurationError(f"response_force must be one of {RESPONSE_FORCES}, got {force!r}")
    if force == "auto":
        return "minus_v" if mode == "walk" else "derivative"
    if mode == "controller_probe" and force == "torque":
        raise ConfigurationError("response_force = torque needs mode = walk: controller_probe "
                                 "simulates no walker (use derivative or minus_v)")
    return force


def response_msg(block: StreamBlock, sequence: int, force: str = "minus_v",
                 gains: tuple[float, float] | None = None) -> SampleBlock:
    """The block as a ``SampleBlock``: force = ``−v`` (``minus_v`` or ``auto``), hip torque
    (``torque``) or the controller's ``D^q h`` estimate ``(−v − K_P h)/K_D`` (``derivative``,
    needs ``gains = (K_P, K_D)``); displacement = ``h``."""
    values, name, unit = response_force_values(block, force, gains)
    msg = block_msg(block.first_index, block.sample_period, 0.0, values, block.h, sequence,
                    FRAME, "walker_sim")
    msg.force_name, msg.force_unit = name, unit
    msg.displacement_name, msg.displacement_unit = "h", "rad"
    return msg


def response_force_values(block: StreamBlock, force: str = "minus_v",
                          gains: tuple[float, float] | None = None
                          ) -> tuple[np.ndarray, str, str]:
    """The force channel of :func:`response_msg`: values, name and unit."""
    if force in ("minus_v", "auto"):
        values, name, unit = -block.v, "-v", "rad/s^2"
    elif force == "torque":
        values, name, unit = block.u, "u_hip", "N*m"
    elif force == "derivative":
        if gains is None:
            raise ConfigurationError("response_force = derivative needs the gains (K_P, K_D)")
        values, name, unit = derivative_term(block.v, block.h, *gains), "D^q h", "rad/s^q"
    else:
        raise ConfigurationError(f"response_force must be one of {RESPONSE_FORCES}, got {force!r}")
    return values, name, unit


def probe_response_msg(block: ProbeBlock, sequence: int, force: str = "derivative"
                       ) -> SampleBlock:
    """A controller-probe block as a ``SampleBlock`` stamped with the sample time of its first
    sample: force = the controller's ``D^q h`` estimate (``derivative``) or ``−v``
    (``minus_v``), displacement = the probe signal ``h``."""
    msg = block_msg(block.first_index, block.sample_period, 0.0, block.force(force), block.h,
                    sequence, FRAME, "walker_sim")
    msg.force_name, msg.force_unit = force_label(force)
    msg.displacement_name, msg.displacement_unit = "h", "rad"
    return msg


class WalkerSimNode(Node):
    """The ``walker_sim`` node (module docstring)."""

    def __init__(self) -> None:
        super().__init__("walker_sim")
        self.p = declare(self, PARAMS)
        self.mode = str(self.p.mode)
        self.force = resolve_force(self.mode, str(self.p.response_force))
        self.dt = float(self.p.sample_period)
        self.block = int(self.p.block_size)
        self.q = float(self.p.q)
        self.stream: WalkerStream | None = None
        self.probe: ControllerProbe | None = None
        self.plan_id = 0
        log = self.get_logger()
        start = ""
        if self.mode == "walk":
            params = WalkerParams(slope=float(self.p.slope))
            state0 = initial_walker_state(self.p.initial_state, float(self.p.kp),
                                          float(self.p.kd), params)
            start = f"start {self.p.initial_state} {np.round(state0, 4).tolist()}"
            self.stream = WalkerStream(
                self._controller(self.p.as_dict()), state0, self.dt, params,
                disturbance_time=float(self.p.disturbance_time),
                disturbance_size=float(self.p.disturbance_size),
                restart_on_failure=bool(self.p.restart_on_failure), rtol=float(self.p.rtol))
            self.source: WalkerStream | ControllerProbe = self.stream
            self.joint_pub = self.create_publisher(JointState, JOINT_TOPIC, JOINT_QOS)
            self.gait_pub = self.create_publisher(GaitMetrics, GAIT_TOPIC, GAIT_QOS)
        else:
            plan = probe_plan(float(self.p.s0), float(self.p.probe_band_low),
                              float(self.p.probe_band_high), int(self.p.probe_lines), self.dt,
                              float(self.p.probe_rms))
            self.probe = ControllerProbe(self._probe_controller(self.p.as_dict()), plan)
            self.source = self.probe
            self.plan_id = int.from_bytes(os.urandom(4), "little")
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
        self.wait_pub = self.gait_pub if self.stream is not None else data_pubs[0]
        self.other_pubs = data_pubs[1:] if self.stream is None else [self.joint_pub, *data_pubs]
        if self.probe is not None:
            self.plan_pub.publish(plan_msg(self.probe.plan, "multisine", self.plan_id, 0.0,
                                           FRAME))
        self.seq = 0
        self.counts = {"blocks": 0, "joint_states": 0, "steps": 0, "schedule_slips": 0}
        self.last_step: StepRecord | None = None
        self.last_event = ""
        self.last_error = ""
        self.finished = False
        self.started = False
        self.wall_start = time.monotonic()
        self._rtf = float(self.p.real_time_factor)
        self.wall0, self.sample0 = time.monotonic(), 0
        self._pending: dict[str, object] = {}
        self.p.on_change(self._on_params)
        self.diag = DiagnosticsReporter(self, hardware_id=FRAME)
        self.diag.add("walker", self._status)
        self.timer = self.create_timer(self._timer_period(), self._tick)
        controller = (f"{_controller_name(self.q)} q = {self.q:g}, K_P = {self.p.kp:g}, "
                      f"K_D = {self.p.kd:g}, Padé order {self.p.pade_order} about "
                      f"s0 = {self.p.s0:g}")
        if self.probe is not None:
            plan = self.probe.plan
            log.info(
                f"controller_probe: {controller}; multisine on h: {plan.frequencies.size} lines "
                f"{plan.frequencies[0]:.4g}…{plan.frequencies[-1]:.4g} rad/s, period "
                f"{plan.period:.6g} s, RMS {self.p.probe_rms:g} rad, plan id {self.plan_id}; "
                f"force = {force_label(self.force)[0]}; samples of {self.dt:g} s in blocks of "
                f"{self.block}, real-time factor {self._rtf:g}")
        else:
            log.info(
                f"{controller}; {start}; samples of {self.dt:g} s in blocks of {self.block}, "
                f"real-time factor {self._rtf:g}")

    # -- parameters --------------------------------------------------------------------------
    def _controller(self, values: dict[str, object]):
        q = float(values["q"])  # type: ignore[arg-type]
        return make_controller(q, float(values["kp"]), float(values["kd"]),  # type: ignore[arg-type]
                               order=int(values["pade_order"]),  # type: ignore[call-overload]
                               s0=float(values["s0"]),  # type: ignore[arg-type]
                               init=self.p.init, reset=self.p.reset)

    @staticmethod
    def _probe_controller(values: dict[str, object]) -> FractionalPDController:
        """The probed realisation (``q = 1``: PD, no states; init/reset play no part)."""
        return FractionalPDController(
            q=float(values["q"]), kp=float(values["kp"]),  # type: ignore[arg-type]
            kd=float(values["kd"]), order=int(values["pade_order"]),  # type: ignore[arg-type,call-overload]
            s0=float(values["s0"]))  # type: ignore[arg-type]

    def _on_params(self, changed: dict) -> None:
        # applied at the next block boundary (the executor runs ticks and this callback in turn)
        self._pending.update(changed)
        if "real_time_factor" in changed:
            self._rtf = float(changed["real_time_factor"])
            self.wall0, self.sample0 = time.monotonic(), self.source.next_index
            self.timer.cancel()
            self.timer = self.create_timer(self._timer_period(), self._tick)
        if "duration" in changed:
            self.finished = False

    def _apply_pending(self) -> None:
        if not self._pending:
            return
        changed, self._pending = self._pending, {}
        log = self.get_logger()
        t = self.source.sample_time
        if any(name in changed for name in _CONTROLLER_PARAMS):
            values = self.p.as_dict()
            try:
                if self.probe is not None:
                    self.probe.set_controller(self._probe_controller(values))
                elif self.stream is not None:
                    self.stream.set_controller(self._controller(values))
                self.q = float(values["q"])
                log.info(f"t = {t:.3f} s: controller {_controller_name(self.q)} q = {self.q:g}, "
                         f"K_P = {values['kp']:g}, K_D = {values['kd']:g}, Padé order "
                         f"{values['pade_order']} about s0 = {values['s0']:g}")
            except FracmonError as exc:
                self.last_error = str(exc)
                log.error(f"controller not changed: {exc}")
        walker_only = [n for n in ("disturbance_time", "disturbance_size", "slope")
                       if n in changed]
        if self.stream is None:
            if walker_only:
                log.info(f"t = {t:.3f} s: {', '.join(walker_only)} ignored in "
                         "controller_probe mode (no walker)")
            return
        if "disturbance_time" in changed or "disturbance_size" in changed:
            self.stream.set_disturbance(float(self.p.disturbance_time),
                                        float(self.p.disturbance_size))
            log.info(f"t = {t:.3f} s: disturbance armed: dtheta2 += "
                     f"{self.p.disturbance_size:g} rad/s at t = {self.p.disturbance_time:g} s")
        if "slope" in changed:
            self.stream.set_slope(float(self.p.slope))
            log.info(f"t = {t:.3f} s: slope {self.p.slope:g} rad")

    # -- simulation --------------------------------------------------------------------------
    def _timer_period(self) -> float:
        if self._rtf <= 0:
            return 0.001
        return min(0.05, max(0.001, self.block * self.dt / self._rtf))

    def _tick(self) -> None:
        try:
            self._run_blocks()
        except Exception:
            if not self.context.ok():
                return  # shutting down (SIGINT/SIGTERM) while publishing: nothing to report
            raise

    def _stopped(self) -> bool:
        return self.stream is not None and self.stream.stopped

    def _run_blocks(self) -> None:
        if self.finished or self._stopped():
            return
        src = self.source
        if not self.started:
            need = int(self.p.min_subscribers)
            if self.wait_pub.get_subscription_count() < need or any(
                    p.get_subscription_count() < min(need, 1) for p in self.other_pubs):
                return
            self.started = True
            self.wall0, self.sample0 = time.monotonic(), src.next_index
            self.wall_start = self.wall0
        duration = float(self.p.duration)
        end = math.inf if duration <= 0 else int(round(duration / self.dt))
        if self._rtf > 0:
            allowed = self.sample0 + (time.monotonic() - self.wall0) * self._rtf / self.dt
            if allowed - src.next_index > 4 * self.block:
                # behind schedule (the simulation is slower than asked): let sample time slip
                self.counts["schedule_slips"] += 1
                self.wall0, self.sample0 = time.monotonic(), src.next_index
                allowed = src.next_index + self.block
        else:
            allowed = math.inf
        budget = time.monotonic() + 0.05  # keep the executor responsive (parameter service)
        while src.next_index + self.block <= allowed and time.monotonic() < budget:
            if src.next_index >= end:
                self.finished = True
                self.get_logger().info(f"finished at sample time {src.sample_time:.3f} s")
                return
            self._apply_pending()
            count = int(min(self.block, end - src.next_index))
            if self.probe is not None:
                self._publish_probe(self.probe.advance(count))
                continue
            assert self.stream is not None
            self._publish(self.stream.advance(count))
            if self.stream.stopped:
                self.get_logger().error(
                    f"walker {self.stream.status} at t = {self.stream.sample_time:.3f} s; "
                    "stopped (restart_on_failure is false)")
                return

    def _publish_probe(self, block: ProbeBlock) -> None:
        if not block.count:
            return
        if self.sensors is not None:
            self._publish_sensors(block, block.force(self.force))
        else:
            self.response_pub.publish(probe_response_msg(block, self.seq, self.force))
        self.seq += 1
        self.counts["blocks"] += 1

    def _publish_sensors(self, block: StreamBlock | ProbeBlock, force: np.ndarray) -> None:
        """Sensor output: the block's force channel and ``h`` read at the sensors' instants
        (the signals are known on the sample grid: linear interpolation between samples)."""
        assert self.sensors is not None
        self.sensor_pub.publish(self.sensors.read(block.first_index * block.sample_period,
                                                  block.sample_period, force, block.h))

    def _publish(self, block: StreamBlock) -> None:
        log = self.get_logger()
        for text in block.events:
            self.last_event = text
            # one call site per severity: rclpy refuses a severity change at one call site
            # (ValueError), which would end the node at the first fall
            if any(word in text for word in _FAILURE_WORDS):
                log.warning(text)
            else:
                log.info(text)
        if block.count:
            every = int(self.p.joint_state_every)
            for msg in joint_state_msgs(block, every):
                self.joint_pub.publish(msg)
                self.counts["joint_states"] += 1
            assert self.stream is not None
            ctrl = self.stream.controller
            gains = (float(ctrl.kp), float(ctrl.kd))
            if self.sensors is not None:
                self._publish_sensors(block, response_force_values(block, self.force, gains)[0])
            else:
                self.response_pub.publish(response_msg(block, self.seq, self.force, gains))
            self.seq += 1
            self.counts["blocks"] += 1
        for step in block.steps:
            self.gait_pub.publish(gait_metrics_msg(step, self.q))
            self.counts["steps"] += 1
            self.last_step = step

    def _status(self) -> Status:
        if self.probe is not None:
            return self._probe_status()
        assert self.stream is not None
        wall = max(time.monotonic() - self.wall_start, 1e-9)
        values: dict[str, object] = {
            "sample_time": self.stream.sample_time,
            "steps": self.stream.step_count,
            "restarts": self.stream.restarts,
            "controller": _controller_name(self.q),
            "q": self.q,
            "kp": float(self.p.kp),
            "kd": float(self.p.kd),
            "real_time_factor": self._rtf,
            "achieved_real_time_factor": self.stream.sample_time / wall,
            **self.counts,
        }
        if self.last_step is not None:
            values.update({"last_step_length": self.last_step.length,
                           "last_step_time": self.last_step.duration,
                           "last_speed": self.last_step.speed})
        if self.last_event:
            values["last_event"] = self.last_event
        if not self.started:
            return Status(WARN, f"waiting for {self.p.min_subscribers} subscriber(s) to "
                                "gait_metrics", values)
        if self.stream.stopped:
            return Status(ERROR, f"walker {self.stream.status}; stopped", values)
        if self.last_error:
            return Status(WARN, self.last_error, values)
        if self.finished:
            return Status(OK, "finished", values)
        if self.stream.restarts:
            return Status(WARN, f"walking; restarted {self.stream.restarts} time(s) after "
                                "a fall", values)
        return Status(OK, "walking", values)

    def _probe_status(self) -> Status:
        assert self.probe is not None
        wall = max(time.monotonic() - self.wall_start, 1e-9)
        plan = self.probe.plan
        ctrl = self.probe.controller
        values: dict[str, object] = {
            "mode": self.mode,
            "sample_time": self.probe.sample_time,
            "controller": _controller_name(self.q),
            "q": self.q,
            "kp": float(ctrl.kp),
            "kd": float(ctrl.kd),
            "pade_order": int(ctrl.order),
            "s0": float(ctrl.s0),
            "force": force_label(self.force)[0],
            "plan_id": self.plan_id,
            "lines": int(plan.frequencies.size),
            "band_low": float(plan.frequencies[0]),
            "band_high": float(plan.frequencies[-1]),
            "period": float(plan.period),
            "real_time_factor": self._rtf,
            "achieved_real_time_factor": self.probe.sample_time / wall,
            "blocks": self.counts["blocks"],
            "schedule_slips": self.counts["schedule_slips"],
        }
        if not self.started:
            return Status(WARN, f"waiting for {self.p.min_subscribers} subscriber(s) to "
                                "response", values)
        if self.last_error:
            return Status(WARN, self.last_error, values)
        if self.finished:
            return Status(OK, "finished", values)
        return Status(OK, "probing the controller", values)


def main(args=None) -> int:
    """Console entry point ``walker_sim``."""
    return run_node(WalkerSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
