"""Event-accurate hybrid simulation of the controlled walker, per-step records, periodic gait.

Leyden, *System Monitoring by Tracking Fractional Order* (dissertation, 2018),
ch. 6; docs/science.md#walker.

Between heel strikes the closed loop is the ODE (see :mod:`.dynamics` and
:mod:`.control`)

    θ̈ = D⁻¹(B u − C θ̇ − G),   u = (v − L_f²h)/L_g L_f h,
    ẋ = A x + B_c h                     (PD^q controller states, none for PD),
    İ_h = |h|,   İ_u = |u|              (quadrature states, reset every step),

integrated by :func:`scipy.integrate.solve_ivp` (DOP853 by default, rtol = atol =
1e-10) with a right-hand side in scalar ``math`` arithmetic (the 2×2 inverse of
``D`` written out): for a system this small numpy's per-call overhead would
dominate every evaluation.  The strike is a terminal event on the gated switching function
``max(θ1 − 2(θ2 − γ), γ − θ2)`` crossing + → −.  It is continuous, positive
while ``θ2 < γ`` (so the trailing foot passing under the ground early in the
step, and the post-impact state, where ``θ1⁺ − 2(θ2⁺ − γ) = 0`` exactly, are
not strikes) and equal to the strike function ``θ1 − 2(θ2 − γ)`` of
:mod:`.dynamics` near its zeros with ``θ2 > γ``.  It can also cross zero where
``θ2`` reaches ``γ`` with the swing leg still behind; that root is recognised
(``θ1 − 2(θ2 − γ) < 0`` there), stepped over by 1e-7 s without events, and
the step goes on.
``solve_ivp`` locates the root on the solver's dense output by Brent's method
to machine precision, so the strike time is as accurate as the trajectory:
at the default tolerances it agrees with a rtol = 1e-13 reference to better
than 1e-9 s (tested).  Other terminal events end the run: ``L_g L_f h`` falling
below ``min_decoupling`` times its value at θ = 0 (``"singular"``: the
linearising torque blows up), ``|θ2 − γ|`` reaching ``theta2_limit``
(``"fell"``), a step longer than ``max_step_time`` (``"timeout"``).

At each strike: :func:`.dynamics.impact_map`, then the controller's
``impact_reset`` convention.  Per step the record keeps the step time, step
length (distance between the feet, :func:`.dynamics.step_length`), speed
(length / time), ``∫|h| dt`` and ``∫|u| dt`` (quadrature states) and
``peak |u|`` (dense output sampled at the solver's steps and three points
inside each, refined by a bounded scalar search around the largest sample).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar, root

from fracmon_ros.core.errors import ConfigurationError

from .control import DEFAULT_CONSTRAINT, PDController, VirtualConstraint, WalkerController
from .dynamics import DEFAULT_PARAMS, WalkerParams, impact_map, step_length

__all__ = [
    "DISTURBANCE_STATE",
    "NOMINAL_STATE",
    "GaitFixedPoint",
    "StepRecord",
    "WalkerRun",
    "find_periodic_gait",
    "make_closed_loop",
    "poincare_map",
    "simulate_walker",
]

FloatArray = npt.NDArray[np.float64]

#: Start state ``[θ1, θ2, θ̇1, θ̇2]`` of the dissertation's test case (ch. 6).
NOMINAL_STATE: tuple[float, float, float, float] = (-0.25, -0.15, 2.1, 0.46)
#: The same state disturbed to ``θ̇2 = 4.2 rad/s`` (ch. 6).
DISTURBANCE_STATE: tuple[float, float, float, float] = (-0.25, -0.15, 2.1, 4.2)


@dataclass(frozen=True)
class StepRecord:
    """One step, from the previous strike (or t = 0) to this strike (times in s).

    Attributes
    ----------
    index
        Counts steps from 1 within a :func:`simulate_walker` run (a
        :class:`~.stream.WalkerStream` numbers them from 0 since its start).
    t_start, t_end, duration
        When the step began and ended, and its time (s).
    length
        Distance between the feet at the strike (m, :func:`.dynamics.step_length`).
    speed
        ``length / duration`` (m/s).
    int_abs_h, int_abs_u
        ``∫|h| dt`` and ``∫|u| dt`` over the step (quadrature states).
    peak_abs_u
        ``max |u|`` over the step (N·m).
    theta_minus, dtheta_minus
        The pre-impact configuration (rad) and rates (rad/s).
    """

    index: int
    t_start: float
    t_end: float
    duration: float
    length: float
    speed: float
    int_abs_h: float
    int_abs_u: float
    peak_abs_u: float
    theta_minus: tuple[float, float]
    dtheta_minus: tuple[float, float]


@dataclass
class WalkerRun:
    """Result of :func:`simulate_walker`.

    Attributes
    ----------
    steps
        Completed steps.
    status
        ``"ok"`` (reached ``n_steps`` or ``t_final``), ``"fell"``, ``"singular"`` or
        ``"timeout"``.
    t_end
        Time the run ended (s).
    int_abs_h, int_abs_u, peak_abs_u
        ``∫|h|``, ``∫|u|`` and ``max|u|`` over ``[0, t_end]`` (completed steps plus the
        unfinished one).
    final_state
        Walker state ``[θ1, θ2, θ̇1, θ̇2]`` at ``t_end`` (post-impact if the run ended at a
        strike).
    final_controller_state
        Controller states at ``t_end``.
    samples
        Sampled trajectory (``t``, ``theta1``, ``theta2``, ``dtheta1``, ``dtheta2``, ``h``,
        ``dh``, ``v``, ``u``) if ``record_dt`` was given; a strike appears twice (pre- and
        post-impact values at the same t).
    """

    steps: list[StepRecord]
    status: str
    t_end: float
    int_abs_h: float
    int_abs_u: float
    peak_abs_u: float
    final_state: tuple[float, float, float, float]
    final_controller_state: tuple[float, ...]
    samples: dict[str, FloatArray] | None = field(default=None, repr=False)

    @property
    def n_steps(self) -> int:
        """Number of completed steps."""
        return len(self.steps)

    def to_dict(self, include_samples: bool = False) -> dict[str, object]:
        """Plain JSON-serialisable dict.

        Parameters
        ----------
        include_samples
            Include the sampled trajectory (when recorded), as lists.

        Returns
        -------
        dict
            Status, end time, step count, integrals, final states and the steps.
        """
        out: dict[str, object] = {
            "status": self.status,
            "t_end": self.t_end,
            "n_steps": self.n_steps,
            "int_abs_h": self.int_abs_h,
            "int_abs_u": self.int_abs_u,
            "peak_abs_u": self.peak_abs_u,
            "final_state": list(self.final_state),
            "final_controller_state": list(self.final_controller_state),
            "steps": [
                {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(s).items()}
                for s in self.steps
            ],
        }
        if include_samples and self.samples is not None:
            out["samples"] = {k: v.tolist() for k, v in self.samples.items()}
        return out


@dataclass(frozen=True)
class ClosedLoop:
    """Right-hand side and output map of the closed loop (built by :func:`make_closed_loop`).

    ``rhs(t, y)`` with ``y = [θ1, θ2, θ̇1, θ̇2, x_1 … x_n, I_h, I_u]``;
    ``outputs(y) -> (h, ḣ, v, u, L_g L_f h)``.
    """

    rhs: Callable[[float, Sequence[float]], list[float]]
    outputs: Callable[[Sequence[float]], tuple[float, float, float, float, float]]
    n_ctrl: int
    lglfh_ref: float


def make_closed_loop(
    controller: WalkerController,
    params: WalkerParams = DEFAULT_PARAMS,
    constraint: VirtualConstraint = DEFAULT_CONSTRAINT,
) -> ClosedLoop:
    """Build the scalar-arithmetic closed-loop right-hand side (module docstring).

    Parameters
    ----------
    controller
        PD or PD^q (its gains and, for PD^q, the state-space realisation ``A, B, C, D``).
    params
        Walker parameters.
    constraint
        The virtual constraint ``h = θ1 − z(θ2)``.

    Returns
    -------
    ClosedLoop
        ``rhs(t, y)``, ``outputs(y)``, the number of controller states and ``L_g L_f h`` at
        θ = 0.

    Notes
    -----
    ``θ̈ = D⁻¹(B u − C θ̇ − G)`` with ``u = (v − L_f²h)/L_g L_f h`` and
    ``v = −(K_D y + K_P h)`` (``y = ḣ`` for PD, ``C x + D h`` for PD^q); dissertation ch. 6.
    """
    l, lc, m, J, g = params.l, params.lc, params.m, params.J, params.g  # noqa: E741
    a = l - lc
    d11 = J + m * a * a
    d12_0, d12_1 = -J - m * a * a, m * a * l  # d12 = d12_0 + d12_1 cos θ1
    d22_0, d22_1 = 2.0 * J + m * lc * lc + m * (l * l + a * a), -2.0 * m * l * a
    kk = m * l * a
    g1 = m * g * a
    g2 = m * g * (l + lc)
    zc = list(constraint.coeffs)
    zc1 = [k * zc[k] for k in range(1, len(zc))]
    zc2 = [k * (k - 1) * zc[k] for k in range(2, len(zc))]
    kp, kd = float(controller.kp), float(controller.kd)
    n = controller.n_states
    if n:
        A = controller.A.tolist()  # type: ignore[union-attr]
        Bc = controller.B.tolist()  # type: ignore[union-attr]
        Cc = controller.C.tolist()  # type: ignore[union-attr]
        Dc = float(controller.D)  # type: ignore[union-attr]
    else:
        A, Bc, Cc, Dc = [], [], [], 0.0
    sin, cos = math.sin, math.cos

    def _core(y: Sequence[float]) -> tuple[float, ...]:
        th1, th2, w1, w2 = y[0], y[1], y[2], y[3]
        s1, c1 = sin(th1), cos(th1)
        d12 = d12_0 + d12_1 * c1
        d22 = d22_0 + d22_1 * c1
        k = kk * s1
        s12 = sin(th1 - th2)
        f1 = k * w2 * w2 - g1 * s12
        f2 = k * (w1 * w1 - 2.0 * w1 * w2) + g2 * sin(th2) + g1 * s12
        inv_det = 1.0 / (d11 * d22 - d12 * d12)
        dr1 = (d22 * f1 - d12 * f2) * inv_det
        dr2 = (d11 * f2 - d12 * f1) * inv_det
        gb1 = d22 * inv_det
        gb2 = -d12 * inv_det
        z = 0.0
        for c in reversed(zc):
            z = z * th2 + c
        dz = 0.0
        for c in reversed(zc1):
            dz = dz * th2 + c
        ddz = 0.0
        for c in reversed(zc2):
            ddz = ddz * th2 + c
        h = th1 - z
        dh = w1 - dz * w2
        lf2h = dr1 - dz * dr2 - ddz * w2 * w2
        lglfh = gb1 - dz * gb2
        if n:
            yq = Dc * h
            for i in range(n):
                yq += Cc[i] * y[4 + i]
        else:
            yq = dh
        v = -(kd * yq + kp * h)
        u = (v - lf2h) / lglfh
        return h, dh, v, u, lglfh, dr1 + gb1 * u, dr2 + gb2 * u

    def rhs(t: float, y: Sequence[float]) -> list[float]:
        h, _, _, u, _, a1, a2 = _core(y)
        out = [y[2], y[3], a1, a2]
        for i in range(n):
            acc = Bc[i] * h
            row = A[i]
            for j in range(n):
                acc += row[j] * y[4 + j]
            out.append(acc)
        out.append(abs(h))
        out.append(abs(u))
        return out

    def outputs(y: Sequence[float]) -> tuple[float, float, float, float, float]:
        h, dh, v, u, lglfh, _, _ = _core(y)
        return h, dh, v, u, lglfh

    zero = [0.0] * (6 + n)
    lglfh_ref = outputs(zero)[4]
    return ClosedLoop(rhs=rhs, outputs=outputs, n_ctrl=n, lglfh_ref=lglfh_ref)


def _check_state(state: npt.ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(state, dtype=float)
    if arr.shape != (4,) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(
            f"{name} must be 4 finite numbers [θ1, θ2, θ̇1, θ̇2], got {state!r}")
    return arr


def _sample_segment(
    sol: object, t0: float, t1: float, y0: FloatArray, y1: FloatArray, dt: float, loop: ClosedLoop
) -> FloatArray:
    """Samples (t, state, h, ḣ, v, u) at multiples of ``dt`` inside the segment, and its ends."""
    k0 = math.ceil(t0 / dt - 1e-9)
    grid = np.arange(k0, math.floor(t1 / dt + 1e-9) + 1) * dt
    grid = np.concatenate([[t0], grid[(grid > t0) & (grid < t1)], [t1]])
    ys = sol.sol(grid)  # type: ignore[attr-defined]
    ys[:, 0], ys[:, -1] = y0, y1
    outs = np.array([loop.outputs(ys[:, i])[:4] for i in range(grid.size)])
    return np.column_stack([grid, ys[:4].T, outs])


def _segment_peak_u(sol: object, t0: float, t1: float, loop: ClosedLoop) -> float:
    """Peak |u| on one integration segment from the dense output."""
    ts = np.asarray(sol.t, dtype=float)  # type: ignore[attr-defined]
    dense = sol.sol  # type: ignore[attr-defined]
    if ts.size < 2 or t1 <= t0:
        return abs(loop.outputs(np.asarray(sol.y)[:, 0])[3])  # type: ignore[attr-defined]
    fr = np.array([0.25, 0.5, 0.75])
    inner = (ts[:-1, None] + np.diff(ts)[:, None] * fr[None, :]).ravel()
    grid = np.concatenate([ts, inner])
    grid.sort()
    ys = dense(grid)
    ys[:, 0] = np.asarray(sol.y)[:, 0]  # type: ignore[attr-defined]
    ys[:, -1] = np.asarray(sol.y)[:, -1]  # type: ignore[attr-defined]
    absu = np.array([abs(loop.outputs(ys[:, i])[3]) for i in range(grid.size)])
    i = int(np.argmax(absu))
    best = float(absu[i])
    if 0 < i < grid.size - 1:
        res = minimize_scalar(
            lambda t: -abs(loop.outputs(dense(t))[3]),
            bounds=(grid[i - 1], grid[i + 1]),
            method="bounded",
            options={"xatol": 1e-10},
        )
        best = max(best, -float(res.fun))
    return best


def simulate_walker(
    state0: npt.ArrayLike,
    controller: WalkerController | None = None,
    params: WalkerParams = DEFAULT_PARAMS,
    constraint: VirtualConstraint = DEFAULT_CONSTRAINT,
    *,
    n_steps: int | None = None,
    t_final: float | None = None,
    controller_state0: npt.ArrayLike | None = None,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-10,
    record_dt: float | None = None,
    max_step_time: float = 5.0,
    min_decoupling: float = 0.2,
    theta2_limit: float = 1.2,
) -> WalkerRun:
    """Simulate the controlled walker from ``state0`` through heel strikes.

    Parameters
    ----------
    state0
        ``[θ1, θ2, θ̇1, θ̇2]`` at t = 0.
    controller
        :class:`.control.PDController` (default, K_P = 400, K_D = 60) or
        :class:`.control.FractionalPDController`.
    params
        Walker parameters, including the ground slope.
    constraint
        The virtual constraint.
    n_steps
        Stop at this strike (after the impact map).  At least one of ``n_steps`` and
        ``t_final`` is required; the run stops at whichever comes first.
    t_final
        Stop at this time (s).
    controller_state0
        Controller states at t = 0 (default: the controller's ``init`` convention).
    method, rtol, atol
        :func:`scipy.integrate.solve_ivp` settings.
    record_dt
        If given, sample the trajectory every ``record_dt`` seconds (plus every strike) into
        :attr:`WalkerRun.samples`.
    max_step_time
        A step longer than this ends the run (``"timeout"``).
    min_decoupling
        End the run (``"singular"``) when ``L_g L_f h`` falls below this fraction of its
        value at θ = 0.
    theta2_limit
        End the run (``"fell"``) when ``|θ2 − γ|`` reaches this (rad).

    Returns
    -------
    WalkerRun
        The steps, how the run ended, the integrals and peaks, the final states and the
        samples.

    Raises
    ------
    ConfigurationError
        An invalid state, stopping rule or limit.
    RuntimeError
        The integration diverged or failed.

    Notes
    -----
    The closed loop and the strike event of the module docstring (dissertation ch. 6); each
    step is integrated by :func:`_integrate_step` until a strike or another terminal
    condition, a strike is followed by :func:`.dynamics.impact_map` and the controller's
    ``impact_reset``.
    """
    x0 = _check_state(state0, "state0")
    controller = PDController() if controller is None else controller
    _check_run(n_steps, t_final, record_dt, max_step_time, min_decoupling, theta2_limit)
    loop = make_closed_loop(controller, params, constraint)
    n = loop.n_ctrl
    xc = _initial_controller_state(controller, constraint, x0, controller_state0, n)
    lg_min = min_decoupling * loop.lglfh_ref
    settings = _StepSettings(loop, _terminal_events(loop, params.slope, lg_min, theta2_limit),
                             params.slope, lg_min, method, rtol, atol, max_step_time, t_final,
                             record_dt)

    steps: list[StepRecord] = []
    sample_chunks: list[FloatArray] = []
    t = 0.0
    y = np.concatenate([x0, xc, [0.0, 0.0]])
    total_h = total_u = peak_u = 0.0
    status = "ok"
    while True:
        t_step = t
        t, y, step_peak, status, strike = _integrate_step(settings, t, y, sample_chunks)
        seg_h, seg_u = float(y[-2]), float(y[-1])
        total_h += seg_h
        total_u += seg_u
        peak_u = max(peak_u, step_peak)
        if not strike:
            break
        steps.append(_step_record(len(steps) + 1, t_step, t, y, seg_h, seg_u, step_peak, params))
        y = _after_strike(y, n, controller, constraint, params)
        if (n_steps is not None and len(steps) >= n_steps) or (
            t_final is not None and t >= t_final
        ):
            status = "ok"
            break

    return WalkerRun(
        steps=steps,
        status=status,
        t_end=t,
        int_abs_h=total_h,
        int_abs_u=total_u,
        peak_abs_u=peak_u,
        final_state=(float(y[0]), float(y[1]), float(y[2]), float(y[3])),
        final_controller_state=tuple(float(v) for v in y[4 : 4 + n]),
        samples=None if record_dt is None else _samples(sample_chunks),
    )


def _check_run(n_steps: int | None, t_final: float | None, record_dt: float | None,
               max_step_time: float, min_decoupling: float, theta2_limit: float) -> None:
    """The stopping rules and limits of :func:`simulate_walker`, or ConfigurationError."""
    if n_steps is None and t_final is None:
        raise ConfigurationError("give n_steps or t_final (or both)")
    if n_steps is not None and (not isinstance(n_steps, (int, np.integer)) or n_steps < 1):
        raise ConfigurationError(f"n_steps must be a positive integer, got {n_steps!r}")
    if t_final is not None and not (math.isfinite(t_final) and t_final > 0.0):
        raise ConfigurationError(f"t_final must be a finite positive time, got {t_final!r}")
    if record_dt is not None and not (math.isfinite(record_dt) and record_dt > 0.0):
        raise ConfigurationError(
            f"record_dt must be a finite positive time step, got {record_dt!r}")
    if not (math.isfinite(max_step_time) and max_step_time > 0.0):
        raise ConfigurationError(
            f"max_step_time must be a finite positive time, got {max_step_time!r}")
    if not (0.0 < min_decoupling < 1.0):
        raise ConfigurationError(f"min_decoupling must lie in (0, 1), got {min_decoupling!r}")
    if not (0.0 < theta2_limit < math.pi / 2):
        raise ConfigurationError(f"theta2_limit must lie in (0, π/2), got {theta2_limit!r}")


def _initial_controller_state(controller: WalkerController, constraint: VirtualConstraint,
                              x0: FloatArray, given: npt.ArrayLike | None,
                              n: int) -> FloatArray:
    """The controller states at t = 0: ``given``, or the controller's ``init`` convention."""
    if given is None:
        xc = np.asarray(
            controller.initial_state(constraint.h(x0[:2]), constraint.dh(x0[:2], x0[2:])),
            dtype=float,
        )
    else:
        xc = np.asarray(given, dtype=float).reshape(-1)
    if xc.shape != (n,) or not np.all(np.isfinite(xc)):
        raise ConfigurationError(
            f"controller_state0 must be {n} finite numbers for {controller!r}, "
            f"got {given!r}"
        )
    return xc


def _terminal_events(loop: ClosedLoop, gamma: float, lg_min: float,
                     theta2_limit: float) -> tuple[Callable[[float, Sequence[float]], float], ...]:
    """The terminal events (strike, singular, fall) of the module docstring, in that order."""

    def ev_strike(t: float, y: Sequence[float]) -> float:
        return max(y[0] - 2.0 * (y[1] - gamma), gamma - y[1])

    def ev_singular(t: float, y: Sequence[float]) -> float:
        return loop.outputs(y)[4] - lg_min

    def ev_fall(t: float, y: Sequence[float]) -> float:
        return abs(y[1] - gamma) - theta2_limit

    for ev, direction in ((ev_strike, -1.0), (ev_singular, -1.0), (ev_fall, 1.0)):
        ev.terminal = True  # type: ignore[attr-defined]
        ev.direction = direction  # type: ignore[attr-defined]
    return ev_strike, ev_singular, ev_fall


@dataclass(frozen=True)
class _StepSettings:
    """What every step of one run is integrated with."""

    loop: ClosedLoop
    events: tuple[Callable[[float, Sequence[float]], float], ...]
    gamma: float
    lg_min: float
    method: str
    rtol: float
    atol: float
    max_step_time: float
    t_final: float | None
    record_dt: float | None


def _integrate_step(
    s: _StepSettings, t: float, y: FloatArray, sample_chunks: list[FloatArray]
) -> tuple[float, FloatArray, float, str, bool]:
    """One step from ``(t, y)``: sub-segments until a real strike or another terminal condition.

    Returns ``(t, y, peak |u| of the step, status, strike)``; ``status`` is the run's
    (``"ok"``, ``"timeout"``, ``"singular"``, ``"fell"``) when the step ended without a strike.
    The segments' samples are appended to ``sample_chunks`` when ``record_dt`` is set.
    """
    loop = s.loop
    t_step, step_peak = t, 0.0
    while True:
        if loop.outputs(y)[4] <= s.lg_min:
            return t, y, step_peak, "singular", False
        t_stop = t_step + s.max_step_time
        if s.t_final is not None:
            t_stop = min(t_stop, s.t_final)
        if t >= t_stop:
            status = "ok" if s.t_final is not None and t >= s.t_final else "timeout"
            return t, y, step_peak, status, False
        try:
            with np.errstate(all="ignore"):
                sol = solve_ivp(loop.rhs, (t, t_stop), y, method=s.method, rtol=s.rtol,
                                atol=s.atol, events=s.events, dense_output=True)
        except (ValueError, OverflowError, ZeroDivisionError) as exc:
            raise RuntimeError(
                f"integration diverged after t = {t:.6g} with method {s.method!r} ({exc}); "
                "for q close to 1 the "
                "Padé pole -s0(1+q)/(1-q) is stiff: use a stiff method such as 'LSODA'"
            ) from exc
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t = {sol.t[-1]:.6g}: {sol.message}")
        t1 = float(sol.t[-1])
        y1 = np.asarray(sol.y[:, -1], dtype=float)
        step_peak = max(step_peak, _segment_peak_u(sol, t, t1, loop))
        if s.record_dt is not None:
            sample_chunks.append(_sample_segment(sol, t, t1, y, y1, s.record_dt, loop))
        fired = [i for i, te in enumerate(sol.t_events) if te.size]
        spurious = fired == [0] and y1[0] - 2.0 * (y1[1] - s.gamma) < -1e-9
        t, y = t1, y1
        if spurious:
            # The guard crossed zero (θ2 reached γ, swing leg behind): not a strike.
            # Step past the root without events so it is not found again, then go on.
            nudge = solve_ivp(loop.rhs, (t, min(t + 1e-7, t_stop)), y, method=s.method,
                              rtol=s.rtol, atol=s.atol)
            t, y = float(nudge.t[-1]), np.asarray(nudge.y[:, -1], dtype=float)
            continue
        if not fired:
            status = "ok" if s.t_final is not None and t >= s.t_final else "timeout"
            return t, y, step_peak, status, False
        if 1 in fired:
            return t, y, step_peak, "singular", False
        if 2 in fired:
            return t, y, step_peak, "fell", False
        return t, y, step_peak, "ok", True


def _step_record(index: int, t_start: float, t_end: float, y: FloatArray, int_h: float,
                 int_u: float, peak_u: float, params: WalkerParams) -> StepRecord:
    """The record of a step that ended in a strike at the pre-impact state ``y``."""
    th_m, dth_m = y[0:2].copy(), y[2:4].copy()
    length = step_length(th_m, params)
    return StepRecord(
        index=index,
        t_start=t_start,
        t_end=t_end,
        duration=t_end - t_start,
        length=length,
        speed=length / (t_end - t_start),
        int_abs_h=int_h,
        int_abs_u=int_u,
        peak_abs_u=peak_u,
        theta_minus=(float(th_m[0]), float(th_m[1])),
        dtheta_minus=(float(dth_m[0]), float(dth_m[1])),
    )


def _after_strike(y: FloatArray, n: int, controller: WalkerController,
                  constraint: VirtualConstraint, params: WalkerParams) -> FloatArray:
    """The state after the impact: :func:`.dynamics.impact_map`, the controller's
    ``impact_reset``, the quadrature states reset."""
    th_m, dth_m = y[0:2].copy(), y[2:4].copy()
    h_minus = constraint.h(th_m)
    th_p, dth_p = impact_map(th_m, dth_m, params)
    h_plus = constraint.h(th_p)
    xc_p = controller.impact_reset(y[4 : 4 + n], h_minus, h_plus, constraint.dh(th_p, dth_p))
    return np.concatenate([th_p, dth_p, xc_p, [0.0, 0.0]])


_SAMPLE_NAMES = ("t", "theta1", "theta2", "dtheta1", "dtheta2", "h", "dh", "v", "u")


def _samples(chunks: list[FloatArray]) -> dict[str, FloatArray]:
    """The recorded segments as :attr:`WalkerRun.samples`."""
    arr = np.vstack(chunks) if chunks else np.zeros((0, 9))
    return {name: arr[:, i].copy() for i, name in enumerate(_SAMPLE_NAMES)}


@dataclass(frozen=True)
class GaitFixedPoint:
    """Fixed point of the pre-impact Poincaré map (:func:`find_periodic_gait`).

    Attributes
    ----------
    section_state
        ``(θ2⁻, θ̇1⁻, θ̇2⁻)`` with ``θ1⁻ = 2(θ2⁻ − γ)``.
    state_minus
        The full pre-impact state ``[θ1⁻, θ2⁻, θ̇1⁻, θ̇2⁻]``.
    step_time, step_length, speed
        Of the periodic step (s, m, m/s).
    residual
        ``max |P(x) − x|`` at the solution.
    eigenvalues
        Of the map's Jacobian (central finite differences): the Floquet multipliers; stable if
        all have modulus < 1.
    """

    section_state: tuple[float, float, float]
    state_minus: tuple[float, float, float, float]
    step_time: float
    step_length: float
    speed: float
    residual: float
    eigenvalues: tuple[complex, ...]

    @property
    def stable(self) -> bool:
        """All Floquet multipliers inside the unit circle."""
        return all(abs(e) < 1.0 for e in self.eigenvalues)


def _section_to_state(section: npt.ArrayLike, slope: float) -> FloatArray:
    th2, w1, w2 = np.asarray(section, dtype=float)
    return np.array([2.0 * (th2 - slope), th2, w1, w2])


def poincare_map(
    section_state: npt.ArrayLike,
    controller: WalkerController | None = None,
    params: WalkerParams = DEFAULT_PARAMS,
    constraint: VirtualConstraint = DEFAULT_CONSTRAINT,
    **sim_kwargs: object,
) -> tuple[FloatArray, StepRecord]:
    """Strike-to-strike map ``(θ2⁻, θ̇1⁻, θ̇2⁻) → (θ2⁻, θ̇1⁻, θ̇2⁻)`` of the next step.

    Applies the impact map at the given pre-impact state (``θ1⁻ = 2(θ2⁻ − γ)``),
    integrates one step and returns the next pre-impact section state and the
    step record.  Stateless controllers only (PD).

    Parameters
    ----------
    section_state
        ``(θ2⁻, θ̇1⁻, θ̇2⁻)``.
    controller, params, constraint
        As for :func:`simulate_walker`.
    **sim_kwargs
        Further :func:`simulate_walker` options.

    Returns
    -------
    numpy.ndarray, StepRecord
        The next section state and the step.

    Raises
    ------
    ConfigurationError
        A controller with states, or an invalid section state.
    RuntimeError
        No strike from this state.
    """
    controller = PDController() if controller is None else controller
    if controller.n_states:
        raise ConfigurationError(
            f"poincare_map needs a stateless controller (PD), got {controller!r}")
    sec = np.asarray(section_state, dtype=float)
    if sec.shape != (3,) or not np.all(np.isfinite(sec)):
        raise ConfigurationError(
            f"section_state must be 3 finite numbers (θ2⁻, θ̇1⁻, θ̇2⁻), got {section_state!r}"
        )
    pre = _section_to_state(sec, params.slope)
    th_p, dth_p = impact_map(pre[:2], pre[2:], params)
    run = simulate_walker(
        np.concatenate([th_p, dth_p]), controller, params, constraint, n_steps=1, **sim_kwargs
    )  # type: ignore[arg-type]
    if run.n_steps != 1:
        raise RuntimeError(
            f"no strike from section state {sec.tolist()}: "
            f"run ended '{run.status}' at t = {run.t_end:.4g}"
        )
    st = run.steps[0]
    return np.array([st.theta_minus[1], st.dtheta_minus[0], st.dtheta_minus[1]]), st


def find_periodic_gait(
    controller: WalkerController | None = None,
    params: WalkerParams = DEFAULT_PARAMS,
    constraint: VirtualConstraint = DEFAULT_CONSTRAINT,
    *,
    guess: npt.ArrayLike | None = None,
    warmup_state: npt.ArrayLike = NOMINAL_STATE,
    warmup_steps: int = 10,
    xtol: float = 1e-11,
    fd_step: float = 1e-6,
) -> GaitFixedPoint:
    """Periodic gait as a root of ``P(x) − x`` of the pre-impact Poincaré map.

    The initial guess is ``guess`` or, by default, the last pre-impact state of a
    ``warmup_steps``-step run from ``warmup_state`` (the dissertation's test start,
    undisturbed); :func:`scipy.optimize.root` (``hybr``) then solves
    ``P(x) − x = 0``.  The Jacobian eigenvalues (Floquet multipliers) are from
    central differences with step ``fd_step``.

    Parameters
    ----------
    controller, params, constraint
        As for :func:`simulate_walker` (PD only: :func:`poincare_map`).
    guess
        Initial ``(θ2⁻, θ̇1⁻, θ̇2⁻)``; None: from the warm-up run.
    warmup_state, warmup_steps
        Start and length of the warm-up run.
    xtol
        Tolerance of :func:`scipy.optimize.root`.
    fd_step
        Step of the central differences of the Jacobian.

    Returns
    -------
    GaitFixedPoint
        The fixed point, its step, residual and Floquet multipliers.

    Raises
    ------
    ConfigurationError
        An invalid guess.
    RuntimeError
        The warm-up took no step, or the solve did not converge.
    """
    controller = PDController() if controller is None else controller
    if guess is None:
        run = simulate_walker(warmup_state, controller, params, constraint, n_steps=warmup_steps)
        if run.n_steps < 1:
            raise RuntimeError(f"warm-up run took no step (status '{run.status}'); give a guess")
        last = run.steps[-1]
        x0 = np.array([last.theta_minus[1], last.dtheta_minus[0], last.dtheta_minus[1]])
    else:
        x0 = np.asarray(guess, dtype=float)
        if x0.shape != (3,):
            raise ConfigurationError(f"guess must be (θ2⁻, θ̇1⁻, θ̇2⁻), got {guess!r}")

    def residual(x: FloatArray) -> FloatArray:
        return poincare_map(x, controller, params, constraint)[0] - x

    sol = root(residual, x0, method="hybr", options={"xtol": xtol})
    xs = np.asarray(sol.x, dtype=float)
    nxt, st = poincare_map(xs, controller, params, constraint)
    res = float(np.max(np.abs(nxt - xs)))
    if not sol.success and res > 1e-8:
        raise RuntimeError(
            f"fixed-point solve did not converge: {sol.message} (residual {res:.3g})"
        )
    jac = np.empty((3, 3))
    for j in range(3):
        dx = np.zeros(3)
        dx[j] = fd_step
        jac[:, j] = (
            poincare_map(xs + dx, controller, params, constraint)[0]
            - poincare_map(xs - dx, controller, params, constraint)[0]
        ) / (2 * fd_step)
    eig = np.linalg.eigvals(jac)
    pre = _section_to_state(xs, params.slope)
    return GaitFixedPoint(
        section_state=(float(xs[0]), float(xs[1]), float(xs[2])),
        state_minus=(float(pre[0]), float(pre[1]), float(pre[2]), float(pre[3])),
        step_time=st.duration,
        step_length=st.length,
        speed=st.speed,
        residual=res,
        eigenvalues=tuple(complex(e) for e in eig),
    )
