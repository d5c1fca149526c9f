"""The walker simulated block by block on a uniform sample grid (what ``walker_sim`` publishes).

:class:`WalkerStream` advances the controlled walker of :func:`.simulate.simulate_walker`
``count`` samples at a time, on the grid ``t_k = k·Δt`` (sample time, from 0), and returns the
sampled trajectory (θ, θ̇, h, ḣ, v, hip torque u) and the steps completed in the block.  The
hybrid integration is the event-accurate one of :mod:`.simulate`, restarted at every block
boundary from the exact final state (walker and controller states), so splitting a run into
blocks changes it only at the integrator's tolerance.

* **Samples.**  Block ``[t0, t1)`` holds the samples at ``t0, t0 + Δt, …, t1 − Δt``; a heel
  strike exactly on a grid point shows the post-impact state there.
* **Steps.**  A step that straddles blocks is accumulated across them: its ``∫|h|``, ``∫|u|``
  are exact (quadrature states); its peak ``|u|`` is exact except for the part in a block where
  a later step peaked higher, where it is the largest sampled ``|u|`` (a lower bound, within the
  curvature of ``u`` over one sample).  The first step runs from t = 0 (or a restart) to the
  first strike.
* **Disturbance.**  At sample time ``disturbance_time`` the walker's ``θ̇2`` jumps by
  ``disturbance_size`` (once; :meth:`WalkerStream.set_disturbance` re-arms it; a time already
  past fires at the start of the next block).  The run is split exactly at that time.
* **Failures.**  A run that falls, reaches the decoupling singularity, or takes no step for
  ``max_step_time`` seconds is restarted from the initial state at the next grid point
  (``restart_on_failure``), the unfinished step discarded; otherwise the stream stops.
* **Run-time changes.**  :meth:`WalkerStream.set_controller` and :meth:`set_slope` apply at the
  current sample time (the next block); a new controller's state starts by its ``init`` rule
  from the current ``h``, ``ḣ``.

Initial states (:func:`initial_walker_state`): ``"orbit"`` — the post-impact state of the
periodic gait under PD with the given gains (:func:`.simulate.find_periodic_gait`; PD^q from
there converges to the same step, 0.4445 m on flat ground); ``"nominal"`` — the dissertation's
test start [−0.25, −0.15, 2.1, 0.46]; ``"disturbance"`` — that state with θ̇2 = 4.2 rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError, NumericalError

from .control import DEFAULT_CONSTRAINT, PDController, VirtualConstraint, WalkerController
from .dynamics import DEFAULT_PARAMS, WalkerParams, impact_map
from .simulate import (
    DISTURBANCE_STATE,
    NOMINAL_STATE,
    StepRecord,
    find_periodic_gait,
    simulate_walker,
)

__all__ = [
    "INITIAL_STATES",
    "StreamBlock",
    "WalkerStream",
    "initial_walker_state",
]

FloatArray = npt.NDArray[np.float64]
INITIAL_STATES: tuple[str, ...] = ("orbit", "nominal", "disturbance")
_FIELDS = ("theta1", "theta2", "dtheta1", "dtheta2", "h", "dh", "v", "u")


def initial_walker_state(
    choice: str, kp: float, kd: float, params: WalkerParams = DEFAULT_PARAMS
) -> tuple[float, float, float, float]:
    """``[θ1, θ2, θ̇1, θ̇2]`` at t = 0 for ``choice`` in :data:`INITIAL_STATES` (module doc).

    Parameters
    ----------
    choice
        ``"orbit"``, ``"nominal"`` or ``"disturbance"``.
    kp, kd
        PD gains of the periodic gait (``"orbit"`` only).
    params
        Walker parameters (the slope of the gait).

    Returns
    -------
    tuple of float
        The post-impact state of the PD gait's fixed point (``"orbit"``), or the
        dissertation's start (disturbed).

    Raises
    ------
    ConfigurationError
        An unknown choice.
    NumericalError
        No periodic gait under PD with these gains and slope.
    """
    if choice == "nominal":
        return NOMINAL_STATE
    if choice == "disturbance":
        return DISTURBANCE_STATE
    if choice != "orbit":
        raise ConfigurationError(f"initial state must be one of {', '.join(INITIAL_STATES)}, "
                                 f"got {choice!r}")
    try:
        fp = find_periodic_gait(PDController(kp=kp, kd=kd), params)
    except RuntimeError as exc:
        raise NumericalError(f"no periodic gait under PD (K_P = {kp:g}, K_D = {kd:g}, slope "
                             f"{params.slope:g}): {exc}") from None
    pre = fp.state_minus
    th, dth = impact_map(np.array(pre[:2]), np.array(pre[2:]), params)
    return (float(th[0]), float(th[1]), float(dth[0]), float(dth[1]))


@dataclass
class StreamBlock:
    """Samples ``first_index … first_index + count − 1`` and the steps that ended in them.

    Attributes
    ----------
    first_index
        Sample index of the first sample.
    sample_period
        ``Δt`` (s).
    t
        Sample times ``k·Δt`` (s).
    theta1, theta2, dtheta1, dtheta2
        Joint angles (rad) and rates (rad/s).
    h, dh
        Constraint output and its rate.
    v
        Outer-loop input (``ḧ = v``).
    u
        Hip torque (N·m).
    steps
        Steps that ended in the block, numbered 0, 1, … since the start of the stream.
    events
        Disturbances applied, failures and restarts, as text with their sample time.
    """

    first_index: int
    sample_period: float
    t: FloatArray
    theta1: FloatArray
    theta2: FloatArray
    dtheta1: FloatArray
    dtheta2: FloatArray
    h: FloatArray
    dh: FloatArray
    v: FloatArray
    u: FloatArray
    steps: list[StepRecord] = field(default_factory=list)
    """Numbered 0, 1, … since the start of the stream (restarts do not reset it)."""
    events: list[str] = field(default_factory=list)
    """Disturbances applied, failures and restarts, as text with their sample time."""

    @property
    def count(self) -> int:
        """Number of samples."""
        return int(self.t.size)


@dataclass
class _StepAcc:
    t_start: float
    int_h: float = 0.0
    int_u: float = 0.0
    peak: float = 0.0


class WalkerStream:
    """Block-by-block simulation of the controlled walker (module docstring).

    Parameters
    ----------
    controller
        PD or PD^q (:func:`.control.make_controller`).
    state0
        ``[θ1, θ2, θ̇1, θ̇2]`` at t = 0 (also the restart state).
    sample_period
        ``Δt`` (s).
    params
        Walker parameters (slope).
    disturbance_time, disturbance_size
        ``θ̇2 += size`` at that sample time (size 0: none).
    restart_on_failure
        Restart from ``state0`` after a fall (else stop).
    max_step_time
        A step longer than this is a failure (s).
    rtol
        Integrator tolerance (rtol = atol), in (0, 1e-3).
    constraint
        The virtual constraint.

    Raises
    ------
    ConfigurationError
        A ``state0`` that is not four finite numbers, a non-positive sample period or
        ``max_step_time``, ``rtol`` out of range, or an invalid disturbance.
    """

    def __init__(
        self,
        controller: WalkerController,
        state0: npt.ArrayLike,
        sample_period: float = 0.01,
        params: WalkerParams = DEFAULT_PARAMS,
        *,
        disturbance_time: float = 0.0,
        disturbance_size: float = 0.0,
        restart_on_failure: bool = True,
        max_step_time: float = 5.0,
        rtol: float = 1e-10,
        constraint: VirtualConstraint = DEFAULT_CONSTRAINT,
    ) -> None:
        s0 = np.asarray(state0, dtype=float)
        if s0.shape != (4,) or not np.all(np.isfinite(s0)):
            raise ConfigurationError(
                f"state0 must be 4 finite numbers [θ1, θ2, θ̇1, θ̇2], got {state0!r}")
        dt = float(sample_period)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigurationError(
                f"sample_period must be a finite positive time, got {sample_period!r}")
        if not (math.isfinite(max_step_time) and max_step_time > 0.0):
            raise ConfigurationError(f"max_step_time must be positive, got {max_step_time!r}")
        if not (0.0 < rtol < 1e-3):
            raise ConfigurationError(f"rtol must lie in (0, 1e-3), got {rtol!r}")
        self.dt = dt
        self.params = params
        self.constraint = constraint
        self.state0 = s0.copy()
        self.restart_on_failure = bool(restart_on_failure)
        self.max_step_time = float(max_step_time)
        self.rtol = float(rtol)
        self.controller = controller
        self.state = s0.copy()
        self.xc = self._init_controller_state(controller, self.state)
        self.next_index = 0
        self.step_count = 0
        self.restarts = 0
        self.stopped = False
        self.status = "ok"
        self._acc = _StepAcc(0.0)
        self._dist_time = math.inf
        self._dist_size = 0.0
        self.set_disturbance(disturbance_time, disturbance_size)

    # -- configuration ---------------------------------------------------------------------
    def _init_controller_state(self, controller: WalkerController, state: FloatArray
                               ) -> FloatArray:
        h = self.constraint.h(state[:2])
        dh = self.constraint.dh(state[:2], state[2:])
        return np.asarray(controller.initial_state(h, dh), dtype=float)

    def set_controller(self, controller: WalkerController) -> None:
        """Use ``controller`` from the current sample time on (state by its ``init`` rule).

        Parameters
        ----------
        controller
            PD or PD^q; its state starts from the current ``h``, ``ḣ``.
        """
        self.controller = controller
        self.xc = self._init_controller_state(controller, self.state)

    def set_slope(self, slope: float) -> None:
        """Change the ground slope from the current sample time on.

        Parameters
        ----------
        slope
            Ground slope ``γ`` (rad).

        Raises
        ------
        ConfigurationError
            A slope :class:`~.dynamics.WalkerParams` refuses.
        """
        p = self.params
        self.params = WalkerParams(l=p.l, lc=p.lc, m=p.m, J=p.J, g=p.g, slope=float(slope))

    def set_disturbance(self, time: float, size: float) -> None:
        """Arm a disturbance ``θ̇2 += size`` at sample time ``time`` (size 0 disarms).

        Parameters
        ----------
        time
            Sample time (s, ≥ 0); one already past fires at the start of the next block.
        size
            Jump of ``θ̇2`` (rad/s).

        Raises
        ------
        ConfigurationError
            A negative or non-finite time, a non-finite size.
        """
        t, s = float(time), float(size)
        if not (math.isfinite(t) and t >= 0.0):
            raise ConfigurationError(f"disturbance_time must be a finite time >= 0, got {time!r}")
        if not math.isfinite(s):
            raise ConfigurationError(f"disturbance_size must be finite, got {size!r}")
        self._dist_time, self._dist_size = (t, s) if s != 0.0 else (math.inf, 0.0)

    @property
    def sample_time(self) -> float:
        """Sample time of the next sample [s]."""
        return self.next_index * self.dt

    @property
    def current_step_time(self) -> float:
        """Time since the current step began [s]."""
        return self.sample_time - self._acc.t_start

    # -- simulation ------------------------------------------------------------------------
    def advance(self, count: int) -> StreamBlock:
        """Simulate the next ``count`` samples (fewer, or none, once the stream stopped).

        Parameters
        ----------
        count
            Number of samples (≥ 1).

        Returns
        -------
        StreamBlock
            The samples, the steps completed and the events (disturbance, failure, restart).

        Raises
        ------
        ConfigurationError
            ``count`` not a positive integer.
        """
        if not isinstance(count, (int, np.integer)) or count < 1:
            raise ConfigurationError(f"count must be a positive integer, got {count!r}")
        first = self.next_index
        end = first + int(count)
        t_block_end = end * self.dt
        rows: list[FloatArray] = []
        steps: list[StepRecord] = []
        events: list[str] = []
        k = first
        while k < end and not self.stopped:
            if self._dist_time <= k * self.dt + 1e-9 * self.dt:
                events.append(self._apply_disturbance(k * self.dt))  # due on this grid point
            split = self._dist_time < t_block_end
            seg_rows, failed_at = self._segment(
                k * self.dt, self._dist_time if split else t_block_end, steps, record=True)
            rows.append(seg_rows)
            k += seg_rows.shape[0]
            if failed_at is not None:
                k = self._after_failure(failed_at, k, events)
                continue
            if split:
                t_d = self._dist_time
                events.append(self._apply_disturbance(t_d))
                k_next = min(int(math.ceil(t_d / self.dt - 1e-9)), end)
                if k_next * self.dt > t_d:
                    # off the grid: integrate, unrecorded, to the next grid point
                    _, failed_at = self._segment(t_d, k_next * self.dt, steps, record=False)
                    if failed_at is not None:
                        k = self._after_failure(failed_at, k_next, events)
                        continue
                k = k_next
        self.next_index = k
        data = np.vstack(rows) if rows else np.zeros((0, 9))
        return StreamBlock(first, self.dt, data[:, 0].copy(),
                           *(data[:, i + 1].copy() for i in range(len(_FIELDS))),
                           steps=steps, events=events)

    def _apply_disturbance(self, t: float) -> str:
        self.state[3] += self._dist_size
        text = (f"disturbance at t = {t:.6g} s: dtheta2 += {self._dist_size:g} rad/s "
                f"(now {self.state[3]:.6g})")
        self._dist_time, self._dist_size = math.inf, 0.0
        return text

    def _after_failure(self, failed_at: float, k: int, events: list[str]) -> int:
        """Restart (or stop) after a failure at ``failed_at``; returns the next grid index."""
        events.append(f"walker {self.status} at t = {failed_at:.6g} s")
        if not self.restart_on_failure:
            self.stopped = True
            return k
        k_next = max(k, int(math.ceil(failed_at / self.dt - 1e-9)))
        self.state = self.state0.copy()
        self.xc = self._init_controller_state(self.controller, self.state)
        self._acc = _StepAcc(k_next * self.dt)
        self.restarts += 1
        self.status = "ok"
        events.append(f"restarted from the initial state at t = {k_next * self.dt:.6g} s")
        return k_next

    def _segment(self, t_start: float, t_end: float, steps: list[StepRecord], *, record: bool
                 ) -> tuple[FloatArray, float | None]:
        """Integrate from ``t_start`` (a grid point when ``record``) to ``t_end``.

        One :func:`.simulate.simulate_walker` call per step (``n_steps = 1``), so every step's
        ``∫|h|``, ``∫|u|`` and peak ``|u|`` are exact; after an (off-grid) strike the run goes,
        unrecorded, to the next grid point and recorded from there.  Returns the samples on the
        grid points in ``[t_start, t_end)`` (when ``record``) and the failure time (None if the
        walker is still walking at ``t_end``).
        """
        rows: list[FloatArray] = []
        t = t_start
        while t_end - t > 1e-12:
            k = int(round(t / self.dt))
            on_grid = abs(t - k * self.dt) <= 1e-9 * self.dt
            rec = record and on_grid
            if rec or not record:
                target = t_end
            else:
                target = min(int(math.ceil(t / self.dt - 1e-9)) * self.dt, t_end)
            run = simulate_walker(
                self.state, self.controller, self.params, self.constraint,
                t_final=target - t, n_steps=1, controller_state0=self.xc, rtol=self.rtol,
                atol=self.rtol, record_dt=self.dt if rec else None,
                max_step_time=self.max_step_time,
            )
            acc = self._acc
            acc.int_h += run.int_abs_h
            acc.int_u += run.int_abs_u
            acc.peak = max(acc.peak, run.peak_abs_u)
            t_stop = t + run.t_end
            self.state = np.array(run.final_state, dtype=float)
            self.xc = np.array(run.final_controller_state, dtype=float)
            failed_at = None
            if run.status != "ok":
                self.status = run.status
                failed_at = t_stop
            elif not run.steps and t_stop - acc.t_start > self.max_step_time:
                self.status = "timeout"
                failed_at = t_stop
            if rec and run.samples is not None:
                rows.append(self._grid_rows(run.samples, k, t_stop))
            if failed_at is not None:
                return _stack(rows), failed_at
            if run.steps:  # ended at a strike (post-impact state)
                s = run.steps[0]
                duration = t_stop - acc.t_start
                steps.append(StepRecord(
                    index=self.step_count, t_start=acc.t_start, t_end=t_stop,
                    duration=duration, length=s.length,
                    speed=s.length / duration if duration > 0 else math.nan,
                    int_abs_h=acc.int_h, int_abs_u=acc.int_u, peak_abs_u=acc.peak,
                    theta_minus=s.theta_minus, dtheta_minus=s.dtheta_minus))
                self.step_count += 1
                self._acc = _StepAcc(t_stop)
                t = t_stop
            else:
                t = target
        return _stack(rows), None

    def _grid_rows(self, samples: dict[str, FloatArray], k0: int, t_stop: float) -> FloatArray:
        """Rows ``[t, θ1, θ2, θ̇1, θ̇2, h, ḣ, v, u]`` on the grid points ``k0·Δt ≤ t < t_stop``."""
        t_loc = samples["t"]
        t0 = k0 * self.dt
        n = int(math.ceil((t_stop - t0) / self.dt - 1e-9))
        if n <= 0 or t_loc.size == 0:
            return np.zeros((0, 9))
        targets = np.arange(n) * self.dt
        tol = 1e-9 * max(self.dt, 1.0)
        cols = np.column_stack([samples[name] for name in _FIELDS])
        idx = np.searchsorted(t_loc, targets + tol, side="right") - 1
        idx = np.clip(idx, 0, t_loc.size - 1)
        exact = np.abs(t_loc[idx] - targets) <= tol
        out = cols[idx].copy()
        if not np.all(exact):  # a grid point the recording skipped: interpolate
            for i in np.flatnonzero(~exact):
                j = min(idx[i] + 1, t_loc.size - 1)
                span = t_loc[j] - t_loc[idx[i]]
                w = 0.0 if span <= 0 else (targets[i] - t_loc[idx[i]]) / span
                out[i] = (1 - w) * cols[idx[i]] + w * cols[j]
        return np.column_stack([t0 + targets, out])


def _stack(rows: list[FloatArray]) -> FloatArray:
    return np.vstack(rows) if rows else np.zeros((0, 9))
