"""The PD^q walker study: q sweep on the disturbance case and the reduced-gain search.

Leyden, *System Monitoring by Tracking Fractional Order* (dissertation, 2018),
ch. 6 (reported: q = 0.93 best, 24 % less ``∫|h|`` than PD; with 32 % less K_P
and 16 % less K_D PD^q matches PD's ``∫|h|`` with less hip torque); docs/science.md#walker.

Procedure (:func:`run_walker_study`):

1. PD (``K_P``, ``K_D``) from the disturbance case (state [−0.25, −0.15, 2.1, 0.46]
   with θ̇2 raised to 4.2 rad/s) for ``n_steps`` = 10 steps; its time ``T_PD`` is
   the comparison window.
2. For every q: PD^q with the same gains over ``[0, T_PD]`` (``∫|h| dt``,
   ``∫|u| dt``, ``max|u|``, completed steps, status), and again over the
   walker's *own* ten steps (the PD^q walker need not keep PD's pace).
   ``q = 1`` is PD itself.
3. ``best_q`` minimises ``∫|h|`` over the window among the runs that did not fail;
   ``improvement = 1 − ∫|h|(best_q) / ∫|h|(PD)``.
4. Reduced gains at ``best_q``: for K_D reductions ``r_d = 0, Δ, 2Δ, …`` the largest
   K_P reduction ``r_p`` (bisection to ``rp_tol``) with ``∫|h| ≤ ∫|h|(PD)`` on the
   window; a candidate qualifies if its ``∫|h|`` is within ``tolerance`` (5 %) of
   PD's, it did not fail, it took as many steps as it did at full gains, and its
   ``∫|u|`` is below PD's.  The qualifying candidate with the lowest ``∫|u|`` is
   reported.

Everything is returned as plain JSON-serialisable dicts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from fracmon_ros.core.errors import ConfigurationError

from .control import DEFAULT_KD, DEFAULT_KP, InitMode, ResetMode, make_controller
from .dynamics import DEFAULT_PARAMS, WalkerParams
from .simulate import DISTURBANCE_STATE, WalkerRun, simulate_walker

__all__ = [
    "CONVENTIONS",
    "DEFAULT_Q_VALUES",
    "format_markdown_table",
    "reduced_gain_search",
    "run_walker_study",
    "study_run",
]

#: q = 0.90 … 1.00 in steps of 0.01.
DEFAULT_Q_VALUES: tuple[float, ...] = tuple(round(0.90 + 0.01 * i, 2) for i in range(11))

CONVENTIONS = (
    "Virtual constraint h = theta1 - z(theta2), z coefficients in ascending powers of theta2 "
    "(z = 0.469 + 3.06 t - 17.9 t^2 - 21.0 t^3 + 170 t^4). Feedback linearisation gives hdd = v; "
    "PD: v = -(K_D hdot + K_P h); PD^q: v = -(K_D y + K_P h), y = C x + D h, the state-space "
    "realisation of the Pade approximant of s^q (order {order}, about s0 = {s0}); q = 1 is PD. "
    "Controller state at t = 0: {init}; at each heel strike: {reset}. Ground slope = {slope} rad "
    "(0 = flat). Integration: solve_ivp {method}, rtol = atol = {rtol:g}, strike located on the "
    "dense output (terminal event). Comparison window: the time PD needs for {n_steps} steps from "
    "the disturbance case; the own_* figures use each walker's own {n_steps} steps."
)

_INIT_TEXT = {
    "zero_v": "v(0) = 0 (minimum-norm x(0))",
    "pd_v": "v(0) equal to the PD value (y(0) = hdot(0))",
    "zero_state": "x(0) = 0",
}
_RESET_TEXT = {
    "continuous_v": "v continuous through the impact (minimum-norm shift of x)",
    "continuous_state": "x continuous (v jumps with h)",
    "reinit": "controller re-initialised by the t = 0 rule",
}


def _run_dict(run: WalkerRun) -> dict[str, object]:
    return {
        "int_abs_h": run.int_abs_h,
        "int_abs_u": run.int_abs_u,
        "peak_u": run.peak_abs_u,
        "steps": run.n_steps,
        "status": run.status,
        "t_end": run.t_end,
    }


def study_run(
    q: float | None,
    kp: float,
    kd: float,
    *,
    t_final: float | None = None,
    n_steps: int | None = None,
    pade_order: int = 1,
    s0: float = 1.0,
    init: InitMode = "zero_v",
    reset: ResetMode = "continuous_v",
    state0: Sequence[float] = DISTURBANCE_STATE,
    params: WalkerParams = DEFAULT_PARAMS,
    method: str = "DOP853",
    rtol: float = 1e-10,
    record_dt: float | None = None,
) -> WalkerRun:
    """One study simulation: PD (``q`` None or 1) or PD^q from ``state0``.

    Parameters
    ----------
    q, kp, kd
        The controller (:func:`.control.make_controller`).
    t_final, n_steps
        Stopping rule of :func:`.simulate.simulate_walker`: a time (s) or a number of steps.
    pade_order, s0, init, reset
        PD^q's Padé order and point (rad/s) and state conventions.
    state0
        Start state ``[θ1, θ2, θ̇1, θ̇2]`` (default: the disturbance case).
    params
        Walker parameters.
    method, rtol
        Integrator and its tolerance (rtol = atol).
    record_dt
        Sample the trajectory every ``record_dt`` s (None: no samples).

    Returns
    -------
    WalkerRun

    Raises
    ------
    ConfigurationError
        A controller setting, state, stopping rule or limit out of range.
    RuntimeError
        The integration diverged or failed (:func:`.simulate.simulate_walker`).
    """
    controller = make_controller(q, kp, kd, order=pade_order, s0=s0, init=init, reset=reset)
    return simulate_walker(
        state0,
        controller,
        params,
        n_steps=n_steps,
        t_final=t_final,
        method=method,
        rtol=rtol,
        atol=rtol,
        record_dt=record_dt,
    )


def reduced_gain_search(
    q: float,
    kp: float,
    kd: float,
    pd_row: dict[str, object],
    t_window: float,
    *,
    tolerance: float = 0.05,
    kd_step: float = 0.02,
    max_reduction: float = 0.6,
    rp_tol: float = 0.005,
    full_gain_steps: int | None = None,
    **run_kwargs: object,
) -> dict[str, object]:
    """Search reduced gains at ``q`` matching PD's ``∫|h|`` with lower ``∫|u|`` (module docstring).

    Parameters
    ----------
    q, kp, kd
        The derivative order and the full gains.
    pd_row
        PD's figures over the window (``int_abs_h``, ``int_abs_u``).
    t_window
        The comparison window (s): PD's time for its steps.
    tolerance
        A candidate's ``∫|h|`` lies within this fraction of PD's, in (0, 1).
    kd_step, max_reduction
        Step of the K_D reductions and the largest reduction of either gain, in (0, 1).
    rp_tol
        Bisection tolerance of the K_P reduction, in (0, 0.1).
    full_gain_steps
        Steps a candidate must take (None: as many as at full gains).
    **run_kwargs
        Passed to :func:`study_run`.

    Returns
    -------
    dict
        ``found``, ``q``, ``tolerance``, ``kp``, ``kd``, ``kp_reduction``, ``kd_reduction``,
        ``int_abs_h``, ``int_abs_u``, ``peak_u``, ``steps``, ``h_ratio``, ``u_ratio`` (the
        qualifying candidate of lowest ``∫|u|``, ratios to PD; None when none qualifies) and
        ``candidates`` (one per K_D reduction, until K_D is too low at full K_P).

    Raises
    ------
    ConfigurationError
        A tolerance, step or reduction out of its range.

    Notes
    -----
    For each ``r_d = 0, Δ, 2Δ, …`` the largest ``r_p`` with ``∫|h|(K_P(1 − r_p), K_D(1 − r_d))
    ≤ ∫|h|(PD)`` on the window, by bisection; a candidate qualifies when ``|h_ratio − 1| ≤
    tolerance`` and ``u_ratio < 1`` (Leyden 2018, ch. 6: 32 % less K_P and 16 % less K_D).
    """
    if not (0.0 < tolerance < 1.0):
        raise ConfigurationError(f"tolerance must lie in (0, 1), got {tolerance!r}")
    if not (0.0 < kd_step < 1.0) or not (0.0 < max_reduction < 1.0):
        raise ConfigurationError(
            f"kd_step and max_reduction must lie in (0, 1), got {kd_step!r}, {max_reduction!r}"
        )
    if not (0.0 < rp_tol < 0.1):
        raise ConfigurationError(f"rp_tol must lie in (0, 0.1), got {rp_tol!r}")
    h_pd = float(pd_row["int_abs_h"])  # type: ignore[arg-type]
    u_pd = float(pd_row["int_abs_u"])  # type: ignore[arg-type]

    def run_at(rp: float, rd: float) -> WalkerRun:
        return study_run(q, kp * (1.0 - rp), kd * (1.0 - rd), t_final=t_window, **run_kwargs)  # type: ignore[arg-type]

    full = run_at(0.0, 0.0)
    steps_needed = full.n_steps if full_gain_steps is None else full_gain_steps

    def ok(run: WalkerRun) -> bool:
        return run.status == "ok" and run.n_steps >= steps_needed

    candidates: list[dict[str, object]] = []
    n_kd = int(math.floor(max_reduction / kd_step + 1e-9)) + 1
    for i in range(n_kd):
        rd = round(i * kd_step, 10)
        base = full if i == 0 else run_at(0.0, rd)
        if not ok(base) or base.int_abs_h > h_pd * (1.0 + tolerance):
            break  # K_D already too low at full K_P: larger reductions only get worse
        lo, lo_run = 0.0, base
        if base.int_abs_h <= h_pd:
            hi = max_reduction
            hi_run = run_at(hi, rd)
            if ok(hi_run) and hi_run.int_abs_h <= h_pd:
                lo, lo_run = hi, hi_run
            else:
                while hi - lo > rp_tol:
                    mid = 0.5 * (lo + hi)
                    r = run_at(mid, rd)
                    if ok(r) and r.int_abs_h <= h_pd:
                        lo, lo_run = mid, r
                    else:
                        hi = mid
        h_ratio = lo_run.int_abs_h / h_pd
        u_ratio = lo_run.int_abs_u / u_pd
        candidates.append(
            {
                "kp_reduction": lo,
                "kd_reduction": rd,
                "kp": kp * (1.0 - lo),
                "kd": kd * (1.0 - rd),
                "int_abs_h": lo_run.int_abs_h,
                "int_abs_u": lo_run.int_abs_u,
                "peak_u": lo_run.peak_abs_u,
                "steps": lo_run.n_steps,
                "h_ratio": h_ratio,
                "u_ratio": u_ratio,
                "qualifies": bool(abs(h_ratio - 1.0) <= tolerance and u_ratio < 1.0),
            }
        )
    good = [c for c in candidates if c["qualifies"]]
    out: dict[str, object] = {
        "found": bool(good),
        "q": q,
        "tolerance": tolerance,
        "candidates": candidates,
    }
    keys = (
        "kp",
        "kd",
        "kp_reduction",
        "kd_reduction",
        "int_abs_h",
        "int_abs_u",
        "peak_u",
        "steps",
        "h_ratio",
        "u_ratio",
    )
    if good:
        best = min(good, key=lambda c: float(c["int_abs_u"]))  # type: ignore[arg-type]
        out.update({k: best[k] for k in keys})
    else:
        out.update({k: None for k in keys})
    return out


def run_walker_study(
    q_values: Sequence[float] = DEFAULT_Q_VALUES,
    kp: float = DEFAULT_KP,
    kd: float = DEFAULT_KD,
    pade_order: int = 1,
    s0: float = 1.0,
    *,
    init: InitMode = "zero_v",
    reset: ResetMode = "continuous_v",
    n_steps: int = 10,
    slope: float = 0.0,
    state0: Sequence[float] = DISTURBANCE_STATE,
    tolerance: float = 0.05,
    kd_step: float = 0.02,
    max_reduction: float = 0.6,
    rp_tol: float = 0.005,
    search_reduced_gains: bool = True,
    method: str = "DOP853",
    rtol: float = 1e-10,
) -> dict[str, object]:
    """Run the walker study (module docstring) and return it as a JSON-serialisable dict.

    Parameters
    ----------
    q_values
        The orders swept, each in (0, 1] (1: PD).
    kp, kd
        Gains of PD and of every PD^q.
    pade_order, s0, init, reset
        PD^q's Padé order and point (rad/s) and state conventions.
    n_steps
        Steps of PD that set the comparison window (≥ 1).
    slope
        Ground slope (rad).
    state0
        Start state (default: the disturbance case).
    tolerance, kd_step, max_reduction, rp_tol
        Of the reduced-gain search (:func:`reduced_gain_search`).
    search_reduced_gains
        Run that search at ``best_q`` (not when it is PD).
    method, rtol
        Integrator and its tolerance.

    Returns
    -------
    dict
        ``rows`` (one per q: ``q``, ``int_abs_h``, ``int_abs_u``, ``peak_u``, ``steps``,
        ``status``, ``t_end``, ``h_ratio`` over PD's window, and the ``own_*`` figures over the
        walker's own ``n_steps`` steps), ``best_q``, ``improvement``,
        ``improvement_own_steps``, ``reduced_gain``, ``pd`` (the PD reference row),
        ``conventions`` (text) and ``settings`` (the arguments).

    Raises
    ------
    ConfigurationError
        No orders, an order outside (0, 1], ``n_steps`` not a positive integer, or a setting
        of the runs or the search out of range.
    RuntimeError
        PD with these gains does not take ``n_steps`` steps from ``state0``.

    Notes
    -----
    ``best_q`` minimises ``∫|h|`` over the window among the runs that did not fail;
    ``improvement = 1 − ∫|h|(best_q) / ∫|h|(PD)`` (Leyden 2018, ch. 6, reports q = 0.93 and
    24 %).
    """
    qs = [float(q) for q in q_values]
    if not qs:
        raise ConfigurationError("q_values must not be empty")
    for q in qs:
        if not (math.isfinite(q) and 0.0 < q <= 1.0):
            raise ConfigurationError(f"q_values must lie in (0, 1], got {q!r}")
    if not isinstance(n_steps, int) or n_steps < 1:
        raise ConfigurationError(f"n_steps must be a positive integer, got {n_steps!r}")
    params = WalkerParams(slope=slope)
    common: dict[str, object] = {
        "pade_order": pade_order,
        "s0": s0,
        "init": init,
        "reset": reset,
        "state0": tuple(state0),
        "params": params,
        "method": method,
        "rtol": rtol,
    }
    pd_run = study_run(None, kp, kd, n_steps=n_steps, **common)  # type: ignore[arg-type]
    if pd_run.status != "ok" or pd_run.n_steps < n_steps:
        raise RuntimeError(
            f"PD with K_P = {kp}, K_D = {kd} does not take {n_steps} steps from {list(state0)} "
            f"(status '{pd_run.status}' after {pd_run.n_steps} steps); choose other gains"
        )
    t_window = pd_run.t_end
    pd_row: dict[str, object] = {"q": 1.0, "kp": kp, "kd": kd, **_run_dict(pd_run)}
    pd_row.update(
        {
            "h_ratio": 1.0,
            "own_int_abs_h": pd_run.int_abs_h,
            "own_int_abs_u": pd_run.int_abs_u,
            "own_peak_u": pd_run.peak_abs_u,
            "own_time": t_window,
            "own_steps": pd_run.n_steps,
            "own_status": pd_run.status,
        }
    )

    rows: list[dict[str, object]] = []
    for q in qs:
        qr = round(q, 10)
        if qr == 1.0:
            rows.append(dict(pd_row))
            continue
        win = study_run(qr, kp, kd, t_final=t_window, **common)  # type: ignore[arg-type]
        own = study_run(qr, kp, kd, n_steps=n_steps, **common)  # type: ignore[arg-type]
        row: dict[str, object] = {"q": qr, **_run_dict(win)}
        row.update(
            {
                "h_ratio": win.int_abs_h / pd_run.int_abs_h,
                "own_int_abs_h": own.int_abs_h,
                "own_int_abs_u": own.int_abs_u,
                "own_peak_u": own.peak_abs_u,
                "own_time": own.t_end,
                "own_steps": own.n_steps,
                "own_status": own.status,
            }
        )
        rows.append(row)

    walking = [r for r in rows if r["status"] == "ok"]
    best = min(walking, key=lambda r: float(r["int_abs_h"]))  # type: ignore[arg-type]
    best_q = float(best["q"])  # type: ignore[arg-type]
    improvement = 1.0 - float(best["int_abs_h"]) / pd_run.int_abs_h  # type: ignore[arg-type]
    improvement_own = (
        1.0 - float(best["own_int_abs_h"]) / pd_run.int_abs_h  # type: ignore[arg-type]
        if best["own_status"] == "ok"
        else None
    )
    if search_reduced_gains and best_q != 1.0:
        reduced = reduced_gain_search(
            best_q,
            kp,
            kd,
            pd_row,
            t_window,
            tolerance=tolerance,
            kd_step=kd_step,
            max_reduction=max_reduction,
            rp_tol=rp_tol,
            full_gain_steps=int(best["steps"]),  # type: ignore[arg-type]
            **common,
        )
        if reduced["found"]:
            own = study_run(
                best_q, float(reduced["kp"]), float(reduced["kd"]), n_steps=n_steps, **common
            )  # type: ignore[arg-type]
            reduced.update(
                {
                    "own_int_abs_h": own.int_abs_h,
                    "own_int_abs_u": own.int_abs_u,
                    "own_time": own.t_end,
                    "own_status": own.status,
                }
            )
    else:
        reduced = {
            "found": False,
            "q": best_q,
            "tolerance": tolerance,
            "candidates": [],
            "reason": "not searched" if not search_reduced_gains else "best q is PD",
        }
    conventions = CONVENTIONS.format(
        order=pade_order,
        s0=s0,
        init=_INIT_TEXT[init],
        reset=_RESET_TEXT[reset],
        slope=slope,
        method=method,
        rtol=rtol,
        n_steps=n_steps,
    )
    settings = {
        "q_values": qs,
        "kp": kp,
        "kd": kd,
        "pade_order": pade_order,
        "s0": s0,
        "init": init,
        "reset": reset,
        "n_steps": n_steps,
        "slope": slope,
        "state0": list(map(float, state0)),
        "tolerance": tolerance,
        "kd_step": kd_step,
        "max_reduction": max_reduction,
        "rp_tol": rp_tol,
        "method": method,
        "rtol": rtol,
        "t_window": t_window,
    }
    return {
        "rows": rows,
        "best_q": best_q,
        "improvement": improvement,
        "improvement_own_steps": improvement_own,
        "reduced_gain": reduced,
        "pd": pd_row,
        "conventions": conventions,
        "settings": settings,
    }


def _fmt(x: object, spec: str) -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return "—"
    return format(x, spec)


def format_markdown_table(result: dict[str, object]) -> str:
    """Markdown summary: the sweep table, best q, improvement and the reduced-gain result.

    Parameters
    ----------
    result
        What :func:`run_walker_study` returned.

    Returns
    -------
    str
        The table, the summary lines and the conventions, ending in a newline.
    """
    pd = result["pd"]
    assert isinstance(pd, dict)
    lines = [
        f"Walker study: PD K_P = {pd['kp']:g}, K_D = {pd['kd']:g}; window = PD's ten-step time "
        f"{float(pd['t_end']):.4f} s.",
        "",
        "Failed runs (status other than ok) show their figures up to the failure.",
        "",
        "| q | ∫\\|h\\| dt | vs PD | ∫\\|u\\| dt | peak \\|u\\| | steps | status "
        "| own 10 steps: ∫\\|h\\| | time [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:  # type: ignore[attr-defined]
        rel = r["h_ratio"] - 1.0 if r["status"] == "ok" else None
        lines.append(
            f"| {r['q']:.2f} | {r['int_abs_h']:.5f} | {_fmt(rel, '+.1%')} | {r['int_abs_u']:.3f} | "
            f"{r['peak_u']:.2f} | {r['steps']} | {r['status']} | "
            f"{_fmt(r['own_int_abs_h'] if r['own_status'] == 'ok' else None, '.5f')} | "
            f"{_fmt(r['own_time'] if r['own_status'] == 'ok' else None, '.3f')} |"
        )
    lines += [
        "",
        f"best q = {result['best_q']:.2f}, improvement = {float(result['improvement']):.1%} "
        "less ∫|h| than PD over PD's window",
    ]
    own = result.get("improvement_own_steps")
    if own is not None:
        lines[-1] += f" ({float(own):.1%} over its own ten steps)."
    rg = result["reduced_gain"]
    assert isinstance(rg, dict)
    if rg.get("found"):
        lines.append(
            f"Reduced gains at q = {rg['q']:.2f}: "
            f"K_P = {rg['kp']:.1f} ({-rg['kp_reduction']:+.1%}), "
            f"K_D = {rg['kd']:.1f} ({-rg['kd_reduction']:+.1%}); ∫|h| = {rg['h_ratio']:.3f}× PD, "
            f"∫|u| = {rg['u_ratio']:.3f}× PD."
        )
    else:
        lines.append(
            f"Reduced gains: none found ({rg.get('reason', 'no candidate within tolerance')})."
        )
    lines += ["", str(result["conventions"])]
    return "\n".join(lines) + "\n"
