"""What ``walker_sim`` does between its parameters and its messages, without ROS.

:class:`WalkerSim` is the node's state in either mode (``walk``: a
:class:`~.stream.WalkerStream`; ``controller_probe``: a :class:`~.probe.ControllerProbe`): it
is built from the node's parameter values, applies parameter changes at block boundaries (the
lines to log say what changed), advances block by block, counts what it produced and reports
its status.  :class:`Pacer` keeps sample time ``real_time_factor`` times ahead of wall time.
The response channels of the blocks (``response_force``) are :func:`resolve_force` and
:func:`response_force_values`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from fracmon_ros.core.errors import ConfigurationError, FracmonError
from fracmon_ros.core.measurement.excitation import Multisine

from .control import FractionalPDController, derivative_term, make_controller
from .dynamics import WalkerParams
from .probe import ControllerProbe, ProbeBlock, force_label, probe_plan
from .simulate import StepRecord
from .stream import StreamBlock, WalkerStream, initial_walker_state

__all__ = ["CONTROLLER_PARAMS", "MODES", "OK", "WARN", "ERROR", "RESPONSE_FORCES", "Pacer",
           "WalkerSim", "controller_name", "resolve_force", "response_force_values"]

MODES = ("walk", "controller_probe")
RESPONSE_FORCES = ("auto", "minus_v", "derivative", "torque")
CONTROLLER_PARAMS = ("q", "kp", "kd", "pade_order", "s0")
"""The parameters that define the controller (changed together at a block boundary)."""
OK, WARN, ERROR = 0, 1, 2
"""Status levels (those of ``diagnostic_msgs/DiagnosticStatus``)."""

_FAILURE_WORDS = ("fell", "singular", "timeout")
"""Words of :class:`~.stream.WalkerStream` event texts that report a failure."""


def controller_name(q: float) -> str:
    """``PD`` for ``q = 1``, else ``PDq``.

    Parameters
    ----------
    q
        The controller's derivative order.

    Returns
    -------
    str
    """
    return "PD" if q == 1.0 else "PDq"


def resolve_force(mode: str, force: str) -> str:
    """The force channel ``response_force`` means in ``mode``.

    Parameters
    ----------
    mode
        One of :data:`MODES`.
    force
        One of :data:`RESPONSE_FORCES`; ``auto`` is ``minus_v`` when walking, ``derivative``
        when probing.

    Returns
    -------
    str
        ``minus_v``, ``derivative`` or ``torque``.

    Raises
    ------
    ConfigurationError
        An unknown mode or channel, or ``torque`` in ``controller_probe`` (no walker, no hip
        torque).
    """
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


def response_force_values(block: StreamBlock, force: str = "minus_v",
                          gains: tuple[float, float] | None = None
                          ) -> tuple[np.ndarray, str, str]:
    """The force channel of a walking block.

    Parameters
    ----------
    block
        The walker's samples.
    force
        ``minus_v`` (or ``auto``), ``torque`` or ``derivative``.
    gains
        ``(K_P, K_D)``, needed for ``derivative``.

    Returns
    -------
    values, name, unit
        The samples and their name and unit for the message.

    Raises
    ------
    ConfigurationError
        An unknown channel, or ``derivative`` without the gains.

    Notes
    -----
    ``−v`` is the controller's virtual input (``ḧ = v``): from ``h`` to ``−v`` the controller
    is the linear ``K_P + K_D R_n(s)``; ``torque`` is the hip torque ``u = (v − L_f²h)/L_g L_f h``
    (nonlinear in the state); ``derivative`` the control law solved for its derivative term,
    ``y = (−v − K_P h)/K_D`` (:func:`.control.derivative_term`; dissertation ch. 6).
    """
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


def _walk_controller(values: Mapping[str, object]):
    return make_controller(float(values["q"]), float(values["kp"]),  # type: ignore[arg-type]
                           float(values["kd"]),  # type: ignore[arg-type]
                           order=int(values["pade_order"]),  # type: ignore[call-overload]
                           s0=float(values["s0"]),  # type: ignore[arg-type]
                           init=values["init"], reset=values["reset"])  # type: ignore[arg-type]


def _probe_controller(values: Mapping[str, object]) -> FractionalPDController:
    """The probed realisation (``q = 1``: PD, no states; init/reset play no part)."""
    return FractionalPDController(
        q=float(values["q"]), kp=float(values["kp"]),  # type: ignore[arg-type]
        kd=float(values["kd"]), order=int(values["pade_order"]),  # type: ignore[arg-type,call-overload]
        s0=float(values["s0"]))  # type: ignore[arg-type]


@dataclass
class Pacer:
    """Sample time ``real_time_factor`` times ahead of wall time (0: as fast as it goes).

    Parameters
    ----------
    rate
        The real-time factor.
    block, sample_period
        Samples per block and their period (s).
    """

    rate: float
    block: int
    sample_period: float
    wall0: float = 0.0
    sample0: int = 0
    slips: int = 0
    """Times the simulation fell behind the schedule and sample time was let slip."""

    def restart(self, now: float, next_index: int, rate: float | None = None) -> None:
        """Schedule from sample ``next_index`` at wall time ``now`` (optionally at a new rate).

        Parameters
        ----------
        now
            Wall time (s, the caller's monotonic clock).
        next_index
            Index of the next sample to produce.
        rate
            A new real-time factor; None: keep it.
        """
        if rate is not None:
            self.rate = float(rate)
        self.wall0, self.sample0 = now, next_index

    def timer_period(self) -> float:
        """Wall seconds between ticks: one block's worth, within 1 … 50 ms.

        Returns
        -------
        float
            ``block·Δt/rate`` clipped to [0.001, 0.05] s; 0.001 s at rate 0.
        """
        if self.rate <= 0:
            return 0.001
        return min(0.05, max(0.001, self.block * self.sample_period / self.rate))

    def allowed(self, now: float, next_index: int) -> float:
        """The sample index the schedule allows up to at ``now`` (∞ at rate 0).

        Parameters
        ----------
        now
            Wall time (s).
        next_index
            Index of the next sample to produce.

        Returns
        -------
        float
            The index (not rounded); ``inf`` at rate 0.

        Notes
        -----
        ``sample0 + (now − wall0)·rate/Δt``; more than four blocks behind it, the simulation is
        slower than asked: the schedule restarts at ``next_index`` (a slip, counted) and allows
        one block.
        """
        if self.rate <= 0:
            return math.inf
        allowed = self.sample0 + (now - self.wall0) * self.rate / self.sample_period
        if allowed - next_index > 4 * self.block:
            self.slips += 1
            self.restart(now, next_index)
            allowed = next_index + self.block
        return allowed


@dataclass
class _Counts:
    blocks: int = 0
    joint_states: int = 0
    steps: int = 0
    last_step: StepRecord | None = None
    last_event: str = ""


class WalkerSim:
    """``walker_sim``'s state in either mode (module docstring).

    Parameters
    ----------
    values
        The node's parameter values by name (``mode``, ``q``, ``kp``, ``kd``, ``pade_order``,
        ``s0``, ``init``, ``reset``, ``initial_state``, ``slope``, ``disturbance_time``,
        ``disturbance_size``, ``sample_period``, ``block_size``, ``restart_on_failure``,
        ``rtol``, ``response_force`` and the ``probe_*`` values).

    Raises
    ------
    ConfigurationError
        An invalid mode or force channel, or a probe that cannot be designed.
    NumericalError
        No periodic gait to start on (``initial_state: orbit``).
    """

    def __init__(self, values: Mapping[str, object]) -> None:
        self.mode = str(values["mode"])
        self.force = resolve_force(self.mode, str(values["response_force"]))
        self.dt = float(values["sample_period"])  # type: ignore[arg-type]
        self.block = int(values["block_size"])  # type: ignore[call-overload]
        self.q = float(values["q"])  # type: ignore[arg-type]
        self.stream: WalkerStream | None = None
        self.probe: ControllerProbe | None = None
        self.start = ""
        """How the walk starts (for the log)."""
        self.counts = _Counts()
        self.last_error = ""
        self.plan_id = 0
        if self.mode == "walk":
            params = WalkerParams(slope=float(values["slope"]))  # type: ignore[arg-type]
            state0 = initial_walker_state(str(values["initial_state"]),
                                          float(values["kp"]),  # type: ignore[arg-type]
                                          float(values["kd"]), params)  # type: ignore[arg-type]
            self.start = f"start {values['initial_state']} {np.round(state0, 4).tolist()}"
            self.stream = WalkerStream(
                _walk_controller(values), state0, self.dt, params,
                disturbance_time=float(values["disturbance_time"]),  # type: ignore[arg-type]
                disturbance_size=float(values["disturbance_size"]),  # type: ignore[arg-type]
                restart_on_failure=bool(values["restart_on_failure"]),
                rtol=float(values["rtol"]))  # type: ignore[arg-type]
        else:
            plan = probe_plan(float(values["s0"]),  # type: ignore[arg-type]
                              float(values["probe_band_low"]),  # type: ignore[arg-type]
                              float(values["probe_band_high"]),  # type: ignore[arg-type]
                              int(values["probe_lines"]), self.dt,  # type: ignore[call-overload]
                              float(values["probe_rms"]))  # type: ignore[arg-type]
            self.probe = ControllerProbe(_probe_controller(values), plan)
            self.plan_id = int.from_bytes(os.urandom(4), "little")
            """A random plan id per run."""

    @property
    def source(self) -> WalkerStream | ControllerProbe:
        """Whatever hands out the blocks (``next_index``, ``sample_time``, ``advance``)."""
        return self.stream if self.stream is not None else self.probe  # type: ignore[return-value]

    @property
    def plan(self) -> Multisine | None:
        """The probe's multisine (None when walking)."""
        return None if self.probe is None else self.probe.plan

    @property
    def stopped(self) -> bool:
        """The walker fell and is not restarted."""
        return self.stream is not None and self.stream.stopped

    def describe(self, values: Mapping[str, object], rate: float) -> str:
        """The start-up line: controller, start or probe, sampling.

        Parameters
        ----------
        values
            The node's parameter values.
        rate
            The real-time factor.

        Returns
        -------
        str
        """
        controller = (f"{controller_name(self.q)} q = {self.q:g}, K_P = {values['kp']:g}, "
                      f"K_D = {values['kd']:g}, Padé order {values['pade_order']} about "
                      f"s0 = {values['s0']:g}")
        if self.probe is None:
            return (f"{controller}; {self.start}; samples of {self.dt:g} s in blocks of "
                    f"{self.block}, real-time factor {rate:g}")
        plan = self.probe.plan
        return (f"controller_probe: {controller}; multisine on h: {plan.frequencies.size} lines "
                f"{plan.frequencies[0]:.4g}…{plan.frequencies[-1]:.4g} rad/s, period "
                f"{plan.period:.6g} s, RMS {values['probe_rms']:g} rad, plan id "
                f"{self.plan_id}; force = {force_label(self.force)[0]}; samples of {self.dt:g} s "
                f"in blocks of {self.block}, real-time factor {rate:g}")

    def apply(self, changed: Mapping[str, object], values: Mapping[str, object]
              ) -> list[tuple[int, str]]:
        """Apply parameter changes (at a block boundary).

        Parameters
        ----------
        changed
            The parameters changed since the last block.
        values
            All the parameter values now.

        Returns
        -------
        list of (level, text)
            What to log: the new controller (or why it was not changed, ERROR; also kept in
            :attr:`last_error`), the disturbance armed, the slope, or that walker parameters
            are ignored while probing.
        """
        out: list[tuple[int, str]] = []
        t = self.source.sample_time
        if any(name in changed for name in CONTROLLER_PARAMS):
            try:
                if self.probe is not None:
                    self.probe.set_controller(_probe_controller(values))
                elif self.stream is not None:
                    self.stream.set_controller(_walk_controller(values))
                self.q = float(values["q"])  # type: ignore[arg-type]
                out.append((OK, f"t = {t:.3f} s: controller {controller_name(self.q)} q = "
                                f"{self.q:g}, K_P = {values['kp']:g}, K_D = {values['kd']:g}, "
                                f"Padé order {values['pade_order']} about s0 = "
                                f"{values['s0']:g}"))
            except FracmonError as exc:
                self.last_error = str(exc)
                out.append((ERROR, f"controller not changed: {exc}"))
        walker_only = [n for n in ("disturbance_time", "disturbance_size", "slope")
                       if n in changed]
        if self.stream is None:
            if walker_only:
                out.append((OK, f"t = {t:.3f} s: {', '.join(walker_only)} ignored in "
                                "controller_probe mode (no walker)"))
            return out
        if "disturbance_time" in changed or "disturbance_size" in changed:
            self.stream.set_disturbance(float(values["disturbance_time"]),  # type: ignore[arg-type]
                                        float(values["disturbance_size"]))  # type: ignore[arg-type]
            out.append((OK, f"t = {t:.3f} s: disturbance armed: dtheta2 += "
                            f"{values['disturbance_size']:g} rad/s at t = "
                            f"{values['disturbance_time']:g} s"))
        if "slope" in changed:
            self.stream.set_slope(float(values["slope"]))  # type: ignore[arg-type]
            out.append((OK, f"t = {t:.3f} s: slope {values['slope']:g} rad"))
        return out

    def advance(self, count: int) -> StreamBlock | ProbeBlock:
        """The next ``count`` samples; counts the block and its steps, keeps the last event.

        Parameters
        ----------
        count
            Number of samples.

        Returns
        -------
        StreamBlock or ProbeBlock
            The walker's block (with its steps and events) or the probe's.
        """
        if self.probe is not None:
            block: StreamBlock | ProbeBlock = self.probe.advance(count)
        else:
            assert self.stream is not None
            block = self.stream.advance(count)
            for text in block.events:
                self.counts.last_event = text
            self.counts.steps += len(block.steps)
            if block.steps:
                self.counts.last_step = block.steps[-1]
        if block.count:
            self.counts.blocks += 1
        return block

    @staticmethod
    def event_level(text: str) -> int:
        """WARN for an event that reports a failure (fall, singularity, timeout), else OK.

        Parameters
        ----------
        text
            The event's text (:class:`~.stream.WalkerStream`).

        Returns
        -------
        int
            :data:`WARN` or :data:`OK`.
        """
        return WARN if any(word in text for word in _FAILURE_WORDS) else OK

    def force_samples(self, block: StreamBlock | ProbeBlock) -> tuple[np.ndarray, str, str]:
        """The block's force channel: values, name and unit.

        Parameters
        ----------
        block
            A walker or probe block of this simulation.

        Returns
        -------
        values, name, unit
            The samples of the ``response_force`` channel (:func:`response_force_values` with
            the controller's gains when walking; :meth:`~.probe.ProbeBlock.force` when
            probing) and their name and unit.
        """
        if isinstance(block, ProbeBlock):
            return (block.force(self.force), *force_label(self.force))
        assert self.stream is not None
        ctrl = self.stream.controller
        return response_force_values(block, self.force, (float(ctrl.kp), float(ctrl.kd)))

    def status(self, values: Mapping[str, object], *, started: bool, finished: bool,
               wall_seconds: float, rate: float, slips: int
               ) -> tuple[int, str, dict[str, object]]:
        """The ``/diagnostics`` status: level, message and values.

        Parameters
        ----------
        values
            The parameter values now.
        started, finished
            The run has begun (its subscribers are there) / reached ``duration``.
        wall_seconds
            Wall time since the start (for the achieved real-time factor).
        rate, slips
            The asked real-time factor and the schedule slips (:class:`Pacer`).

        Returns
        -------
        level, message, values
            WARN while waiting for subscribers, ERROR once the walker fell for good, WARN for
            the last refused change or after restarts, OK otherwise.
        """
        wall = max(wall_seconds, 1e-9)
        c = self.counts
        if self.probe is not None:
            plan, ctrl = self.probe.plan, self.probe.controller
            out: dict[str, object] = {
                "mode": self.mode, "sample_time": self.probe.sample_time,
                "controller": controller_name(self.q), "q": self.q, "kp": float(ctrl.kp),
                "kd": float(ctrl.kd), "pade_order": int(ctrl.order), "s0": float(ctrl.s0),
                "force": force_label(self.force)[0], "plan_id": self.plan_id,
                "lines": int(plan.frequencies.size), "band_low": float(plan.frequencies[0]),
                "band_high": float(plan.frequencies[-1]), "period": float(plan.period),
                "real_time_factor": rate,
                "achieved_real_time_factor": self.probe.sample_time / wall,
                "blocks": c.blocks, "schedule_slips": slips,
            }
            waiting, running = "response", "probing the controller"
        else:
            stream = self.stream
            assert stream is not None
            out = {
                "sample_time": stream.sample_time, "steps": c.steps,  # GaitMetrics published
                "restarts": stream.restarts, "controller": controller_name(self.q), "q": self.q,
                "kp": float(values["kp"]),  # type: ignore[arg-type]
                "kd": float(values["kd"]),  # type: ignore[arg-type]
                "real_time_factor": rate,
                "achieved_real_time_factor": stream.sample_time / wall,
                "blocks": c.blocks, "joint_states": c.joint_states, "schedule_slips": slips,
            }
            if c.last_step is not None:
                out.update({"last_step_length": c.last_step.length,
                            "last_step_time": c.last_step.duration,
                            "last_speed": c.last_step.speed})
            if c.last_event:
                out["last_event"] = c.last_event
            waiting, running = "gait_metrics", "walking"
        if not started:
            return WARN, f"waiting for {values['min_subscribers']} subscriber(s) to {waiting}", out
        if self.stopped:
            return ERROR, f"walker {self.stream.status}; stopped", out  # type: ignore[union-attr]
        if self.last_error:
            return WARN, self.last_error, out
        if finished:
            return OK, "finished", out
        if self.stream is not None and self.stream.restarts:
            return WARN, (f"walking; restarted {self.stream.restarts} time(s) after a fall"), out
        return OK, running, out
