"""Benchmark: walker simulation speed at equal accuracy.

Compares, in simulated seconds per wall-clock second,

* ``fracmon`` — :func:`fracmon_ros.core.walker.simulate_walker`: ``solve_ivp``
  DOP853, closed-loop right-hand side in scalar ``math`` arithmetic (2×2 inverse
  of D written out), strike as a terminal event, and *all* the bookkeeping of the
  real runs (``∫|h|``, ``∫|u|`` quadrature states, dense output, peak-|u|
  refinement, per-step records);
* ``naive`` — a plain ``solve_ivp`` hybrid loop: RK45 (the default method), a
  numpy right-hand side built from the public matrices (``mass_matrix``,
  ``coriolis_matrix``, ``gravity_vector``, ``np.linalg.solve``,
  :func:`~fracmon_ros.core.walker.control.feedback_terms`, the controller's own
  ``v``), the same gated strike event and impact map, and no bookkeeping at all;
* cross-overs that separate the changes: ``naive rhs + DOP853``, and the fast
  right-hand side in the plain loop with RK45 and with DOP853 (the latter is
  ``fracmon`` without its bookkeeping: the quadrature states, which tighten the
  error control — about 1.5× the function calls — dense output and peak search).

Both integrators are the same ``solve_ivp`` underneath: the difference is the
method and the cost of one right-hand-side call, not a different algorithm.

Equal accuracy: the reference is ``simulate_walker`` at rtol = atol = 1e-13.
For every integrator the tolerance ladder rtol = atol = 1e-6 … 1e-13 is walked
from loose to tight, and the *loosest* tolerance at which every strike time is
within ``--target`` (default 1e-9 s, the issue's event accuracy) of the
reference is used for timing.  The strike-time error and the final-state error
at that tolerance are reported next to the speed.

Cases: PD (400, 60) from the disturbance case (10 steps, ≈1.6 s simulated),
PD^0.96 from the disturbance case (10 steps, ≈2.0 s), and the PD steady gait
from a point on its orbit (20 steps, ≈26 s).

Usage::

    .venv/bin/python benchmarks/bench_walker.py [--repeats 3] [--target 1e-9]

Prints a markdown table and writes ``benchmarks/results/walker.json``.
Timing is the best of ``--repeats`` runs (``time.perf_counter``), one core.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fracmon_ros.core.walker import (  # noqa: E402
    DISTURBANCE_STATE,
    FractionalPDController,
    PDController,
    find_periodic_gait,
    simulate_walker,
)
from fracmon_ros.core.walker.control import (  # noqa: E402
    DEFAULT_CONSTRAINT,
    WalkerController,
    feedback_terms,
    linearising_torque,
)
from fracmon_ros.core.walker.dynamics import (  # noqa: E402
    DEFAULT_PARAMS,
    coriolis_matrix,
    gravity_vector,
    impact_map,
    input_matrix,
    mass_matrix,
)
from fracmon_ros.core.walker.simulate import make_closed_loop  # noqa: E402

__all__ = ["main", "naive_simulate", "run_benchmarks"]

RESULTS = Path(__file__).resolve().parent / "results" / "walker.json"
LADDER = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13)
REF_TOL = 1e-13



def _progress(*args: object, **kwargs: object) -> None:
    """Progress lines go to stderr; stdout carries only the Markdown for BENCHMARKS.md."""
    print(*args, file=sys.stderr, **kwargs)

def _numpy_rhs(controller: WalkerController) -> Callable[[float, np.ndarray], np.ndarray]:
    """Closed-loop right-hand side from the public numpy matrices (the 'plain' way)."""
    p, vc = DEFAULT_PARAMS, DEFAULT_CONSTRAINT
    n = controller.n_states
    b_vec = input_matrix()

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        th, dth, x = y[0:2], y[2:4], y[4 : 4 + n]
        h, dh, lf2h, lglfh = feedback_terms(th, dth, p, vc)
        u = linearising_torque(controller.v(h, dh, x), lf2h, lglfh)
        acc = np.linalg.solve(
            mass_matrix(th, p),
            b_vec * u - coriolis_matrix(th, dth, p) @ dth - gravity_vector(th, p),
        )
        return np.concatenate([dth, acc, controller.state_derivative(h, x)])

    return rhs


def naive_simulate(
    state0: Sequence[float],
    controller: WalkerController,
    n_steps: int,
    rtol: float,
    method: str = "RK45",
    rhs_kind: str = "numpy",
) -> tuple[list[float], np.ndarray, float]:
    """Plain solve_ivp hybrid loop; returns (strike times, final state, simulated time)."""
    p, vc = DEFAULT_PARAMS, DEFAULT_CONSTRAINT
    n = controller.n_states
    if rhs_kind == "numpy":
        rhs = _numpy_rhs(controller)
        pad = 0
    else:
        loop = make_closed_loop(controller, p, vc)
        rhs, pad = loop.rhs, 2  # the fast rhs carries the two quadrature states

    def strike(t: float, y: np.ndarray) -> float:
        return max(y[0] - 2.0 * y[1], -y[1])

    strike.terminal = True  # type: ignore[attr-defined]
    strike.direction = -1.0  # type: ignore[attr-defined]
    th0, dth0 = np.asarray(state0[:2], float), np.asarray(state0[2:], float)
    x0 = controller.initial_state(vc.h(th0), vc.dh(th0, dth0))
    y = np.concatenate([th0, dth0, x0, np.zeros(pad)])
    t, times = 0.0, []
    while len(times) < n_steps:
        sol = solve_ivp(rhs, (t, t + 5.0), y, method=method, rtol=rtol, atol=rtol, events=strike)
        t, y = float(sol.t[-1]), sol.y[:, -1]
        if not sol.t_events[0].size:
            raise RuntimeError(f"no strike within 5 s after t = {t}")
        if y[0] - 2.0 * y[1] < -1e-9:  # gate crossing, not a strike: step over it
            nudge = solve_ivp(rhs, (t, t + 1e-7), y, method=method, rtol=rtol, atol=rtol)
            t, y = float(nudge.t[-1]), nudge.y[:, -1]
            continue
        times.append(t)
        h_m = vc.h(y[:2])
        th_p, dth_p = impact_map(y[:2], y[2:4], p)
        x_p = controller.impact_reset(y[4 : 4 + n], h_m, vc.h(th_p), vc.dh(th_p, dth_p))
        y = np.concatenate([th_p, dth_p, x_p, np.zeros(pad)])
    return times, y[:4], t


def _fracmon(
    state0: Sequence[float], controller: WalkerController, n_steps: int, rtol: float
) -> tuple[list[float], np.ndarray, float]:
    run = simulate_walker(state0, controller, n_steps=n_steps, rtol=rtol, atol=rtol)
    if run.status != "ok" or run.n_steps != n_steps:
        raise RuntimeError(f"fracmon run ended '{run.status}' after {run.n_steps} steps")
    return [s.t_end for s in run.steps], np.array(run.final_state), run.t_end


INTEGRATORS: dict[str, Callable[..., tuple[list[float], np.ndarray, float]]] = {
    "fracmon (DOP853, fast rhs, full records)": _fracmon,
    "naive (RK45, numpy rhs)": lambda s, c, n, tol: naive_simulate(s, c, n, tol, "RK45", "numpy"),
    "naive rhs + DOP853": lambda s, c, n, tol: naive_simulate(s, c, n, tol, "DOP853", "numpy"),
    "fast rhs + RK45 (plain loop)": lambda s, c, n, tol: naive_simulate(
        s, c, n, tol, "RK45", "fast"
    ),
    "fast rhs + DOP853 (plain loop)": lambda s, c, n, tol: naive_simulate(
        s, c, n, tol, "DOP853", "fast"
    ),
}


def _best_time(fn: Callable[[], object], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run_benchmarks(repeats: int = 3, target: float = 1e-9) -> dict[str, Any]:
    """Run every case × integrator; return the JSON-ready results."""
    gait = find_periodic_gait(PDController(400.0, 60.0))
    th_p, dth_p = impact_map(np.array(gait.state_minus[:2]), np.array(gait.state_minus[2:]))
    cases = [
        ("PD (400, 60), disturbance, 10 steps", DISTURBANCE_STATE, PDController(400.0, 60.0), 10),
        ("PD^0.96, disturbance, 10 steps", DISTURBANCE_STATE, FractionalPDController(0.96), 10),
        ("PD steady gait, 20 steps", tuple(np.concatenate([th_p, dth_p])), PDController(), 20),
    ]
    rows: list[dict[str, Any]] = []
    for case, state0, ctrl, n in cases:
        ref_times, ref_state, sim_time = _fracmon(state0, ctrl, n, REF_TOL)
        for name, fn in INTEGRATORS.items():
            chosen = None
            for tol in LADDER:
                times, state, _ = fn(state0, ctrl, n, tol)
                t_err = float(np.max(np.abs(np.array(times) - np.array(ref_times))))
                if t_err <= target:
                    chosen = (tol, t_err, float(np.max(np.abs(state - ref_state))))
                    break
            if chosen is None:
                rows.append(
                    {"case": case, "integrator": name, "rtol": None, "note": "target not met"}
                )
                continue
            tol, t_err, x_err = chosen
            wall = _best_time(lambda fn=fn, tol=tol: fn(state0, ctrl, n, tol), repeats)  # noqa: B023
            rows.append(
                {
                    "case": case,
                    "integrator": name,
                    "rtol": tol,
                    "strike_time_error": t_err,
                    "final_state_error": x_err,
                    "simulated_s": sim_time,
                    "wall_s": wall,
                    "sim_s_per_wall_s": sim_time / wall,
                }
            )
            _progress(f"  {case} | {name}: rtol {tol:g}, {sim_time / wall:.1f} sim-s/s", flush=True)
    for case, *_ in cases:
        base = next(
            (r for r in rows if r["case"] == case and r["integrator"].startswith("naive (RK45")),
            None,
        )
        for r in rows:
            if r["case"] == case and base and r.get("wall_s") and base.get("wall_s"):
                r["speedup_vs_naive"] = base["wall_s"] / r["wall_s"]
    return {
        "benchmark": "walker simulation speed at equal strike-time accuracy",
        "target_strike_time_error_s": target,
        "reference": f"simulate_walker DOP853 rtol = atol = {REF_TOL:g}",
        "repeats": repeats,
        "rows": rows,
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
        },
    }


def _markdown(res: dict[str, Any]) -> str:
    lines = [
        f"Walker simulation speed at equal accuracy (every strike time within "
        f"{res['target_strike_time_error_s']:g} s of {res['reference']}; "
        f"best of {res['repeats']}).",
        "",
        "| case | integrator | rtol = atol | strike-time err [s] | final-state err | "
        "sim-s / wall-s | vs naive |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        if r.get("rtol") is None:
            lines.append(f"| {r['case']} | {r['integrator']} | — | {r['note']} | | | |")
            continue
        lines.append(
            f"| {r['case']} | {r['integrator']} | {r['rtol']:g} | {r['strike_time_error']:.1e} | "
            f"{r['final_state_error']:.1e} | {r['sim_s_per_wall_s']:.1f} | "
            f"{r.get('speedup_vs_naive', float('nan')):.1f}× |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--target", type=float, default=1e-9, help="strike-time accuracy [s]")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error(f"--repeats must be >= 1, got {args.repeats}")
    if not args.target > 0:
        ap.error(f"--target must be > 0, got {args.target}")
    res = run_benchmarks(args.repeats, args.target)
    print(_markdown(res))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    _progress(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
