"""Benchmark: exact block simulation versus ``scipy.integrate.solve_ivp`` (RK45).

The problem, the same for every solver: the massless 7-layer tree (k = 2, b = 1, 127 states)
and the massless 1000-vehicle ladder (k = 100, b = 1, 1000 states), driven at the input node by
a Schroeder multisine sampled at 500 Hz (77 355 samples per 154.7 s period, 25 lines nearest
to 10^−0.8 … 10^1.6 rad/s) and **linearly interpolated between the samples** (first-order
hold); output the input-node displacement at every sample, from rest.

* ``exact`` — :class:`~fracmon_ros.core.simulation.simulator.NetworkSimulator` with ``hold="foh"``,
one
  ``step_block`` over the span (set-up — state space and modal decomposition — timed apart);
* ``RK45`` — ``solve_ivp(method="RK45", rtol=1e-8, atol=1e-12)`` as ode45 in the dissertation,
  right-hand side ``A z + B f(t)`` with ``f`` by ``numpy.interp`` (``A`` sparse for the ladder),
  ``t_eval`` at the samples;
* reference — ``solve_ivp(method="DOP853", rtol=1e-12, atol=1e-15)`` restarted on every sample
  interval, where the force is linear and the solution smooth.

Errors are ``max |y − y_ref| / max |y_ref|``; samples per second are samples over wall time
(``time.perf_counter``, best of ``--repeats``; a solve_ivp run longer than
``--single-run-seconds`` is not repeated).  Both networks are simulated over the same
``--span`` (default 20 s) by all solvers.  The cost of one full 77 355-sample period on the tree
is measured for the exact solver and RK45 alone (no reference).

Secondary comparison (``--no-smooth`` skips it): the multisine as a smooth function ``f(t)``.
RK45 integrates ``f(t)`` itself, the exact solver sees only samples, so its error is the
triangle-hold interpolation error (∝ Δt², ≈ (ωΔt)²/12 per line); the sample rate is doubled
from 500 Hz until that error is at most RK45's, and wall times for the same span are compared.
This compares different information (a formula versus samples) and is reported, not judged.

OpenBLAS threads are set to 1 (``OPENBLAS_NUM_THREADS``, unless already set) for all solvers:
on these 2 shared cores multi-threaded BLAS made the small dense products 3–20× slower and
erratic.

Usage::

    .venv/bin/python benchmarks/bench_simulation.py [--span 20] [--repeats 7]

Prints a markdown table and writes ``benchmarks/results/simulation.json``.
Goal (issue): ≥ 50× the samples per second of RK45 at equal or better accuracy, judged on the
sampled-force rows (the problem the monitoring pipeline has: force samples, FOH between them).
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.sparse as sp  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_of_runs  # noqa: E402

from fracmon_ros.core.networks.ladder import LadderSpec, ladder_network  # noqa: E402
from fracmon_ros.core.networks.network import Network  # noqa: E402
from fracmon_ros.core.networks.tree import TreeSpec, tree_network  # noqa: E402
from fracmon_ros.core.simulation.simulator import NetworkSimulator  # noqa: E402
from fracmon_ros.core.simulation.state_space import network_state_space  # noqa: E402

__all__ = ["main", "run_benchmarks", "multisine"]

PERIOD = 154.7
SAMPLES_PER_PERIOD = 77_355
DT = PERIOD / SAMPLES_PER_PERIOD
GOAL_RATIO = 50.0
RK45_RTOL = 1e-8
RK45_ATOL = 1e-12
REF_RTOL = 1e-12
REF_ATOL = 1e-15
RESULTS = Path(__file__).resolve().parent / "results" / "simulation.json"



def _progress(*args: object, **kwargs: object) -> None:
    """Progress lines go to stderr; stdout carries only the Markdown for BENCHMARKS.md."""
    print(*args, file=sys.stderr, **kwargs)

def _multisine_lines() -> tuple[np.ndarray, np.ndarray, float]:
    """Line frequencies (rad/s), Schroeder phases and the normalising peak of one period."""
    w0 = 2 * np.pi / PERIOD
    harmonics = np.unique(np.maximum(1, np.round(np.logspace(-0.8, 1.6, 25) / w0)))
    k = np.arange(1, harmonics.size + 1)
    phases = -np.pi * k * (k - 1) / harmonics.size
    lines = harmonics * w0
    t = np.arange(SAMPLES_PER_PERIOD) * DT
    peak = float(np.abs(np.sin(np.outer(t, lines) + phases).sum(axis=1)).max())
    return lines, phases, peak


LINES, PHASES, PEAK = _multisine_lines()


def multisine_at(t: np.ndarray) -> np.ndarray:
    """Schroeder-phased multisine (peak 1 over a period), 25 harmonics of 2π/154.7 s nearest
    10^−0.8 … 10^1.6 rad/s, evaluated at the times ``t``."""
    t = np.asarray(t, dtype=float)
    out = np.empty(t.shape)
    for i in range(0, t.size, 65536):
        seg = t[i : i + 65536]
        out[i : i + 65536] = np.sin(np.outer(seg, LINES) + PHASES).sum(axis=1) / PEAK
    return out


def multisine(n: int, dt: float = DT) -> np.ndarray:
    """``n`` samples of :func:`multisine_at` at period ``dt``."""
    return multisine_at(np.arange(n) * dt)


def _multisine_scalar(t: float) -> float:
    return float(np.sin(LINES * t + PHASES).sum() / PEAK)


def _networks() -> dict[str, Network]:
    return {
        "tree7": tree_network(TreeSpec(7, k=2.0, b=1.0)),
        "ladder1000": ladder_network(LadderSpec(1000, k=100.0, b=1.0)),
    }


def _ode(net: Network) -> tuple[Any, np.ndarray]:
    """``(A, B)`` of ``ż = A z + B f`` (A sparse when at most 2 % of it is non-zero)."""
    ss = network_state_space(net)
    A = ss.A
    if np.count_nonzero(A) <= 0.02 * A.size:
        return sp.csr_matrix(A), ss.B[:, 0]
    return A, ss.B[:, 0]


def _rk45(net: Network, force: np.ndarray, dt: float) -> np.ndarray:
    A, B = _ode(net)
    t = np.arange(force.size) * dt

    def rhs(tq: float, z: np.ndarray) -> np.ndarray:
        return A @ z + B * np.interp(tq, t, force)

    sol = solve_ivp(rhs, (0.0, t[-1]), np.zeros(B.size), method="RK45", rtol=RK45_RTOL,
                    atol=RK45_ATOL, t_eval=t)
    if not sol.success:
        raise RuntimeError(f"RK45 failed: {sol.message}")
    return sol.y[0]


def _reference(net: Network, force: np.ndarray, dt: float) -> np.ndarray:
    """DOP853 restarted on every sample interval, where the force is linear."""
    A, B = _ode(net)
    z = np.zeros(B.size)
    y = np.empty(force.size)
    y[0] = z[0]
    for i in range(force.size - 1):
        f0, slope = force[i], (force[i + 1] - force[i]) / dt

        def rhs(tq: float, zq: np.ndarray, f0: float = f0, slope: float = slope) -> np.ndarray:
            return A @ zq + B * (f0 + slope * tq)

        sol = solve_ivp(rhs, (0.0, dt), z, method="DOP853", rtol=REF_RTOL, atol=REF_ATOL)
        z = sol.y[:, -1]
        y[i + 1] = z[0]
    return y


def _exact(net: Network, force: np.ndarray, dt: float) -> tuple[float, np.ndarray,
                                                                  NetworkSimulator]:
    t0 = time.perf_counter()
    sim = NetworkSimulator(net, dt, hold="foh")
    setup = time.perf_counter() - t0
    return setup, sim.step_block(force), sim


def _rel(y: np.ndarray, ref: np.ndarray) -> float:
    return float(np.abs(y - ref).max() / np.abs(ref).max())


def run_benchmarks(span: float, repeats: int, single_run_seconds: float,
                   full_period: bool = True) -> list[dict[str, Any]]:
    """One record per (network, span) row."""
    rows: list[dict[str, Any]] = []
    n = int(round(span / DT)) + 1
    force = multisine(n)
    for name, net in _networks().items():
        t0 = time.perf_counter()
        ref = _reference(net, force, DT)
        t_ref = time.perf_counter() - t0
        setup, _, sim = _exact(net, force, DT)

        def run_exact(sim: NetworkSimulator = sim) -> np.ndarray:
            sim.reset()
            return sim.step_block(force)

        t_ex, runs_ex, y_ex = best_of_runs(run_exact, repeats, single_run_seconds)
        t_rk, runs_rk, y_rk = best_of_runs(lambda net=net: _rk45(net, force, DT), repeats,
                                         single_run_seconds)
        row = {
            "case": name, "states": sim.state_space.n_states, "span_s": (n - 1) * DT,
            "samples": n, "dt": DT,
            "exact_s": t_ex, "exact_runs": runs_ex, "exact_setup_s": setup,
            "exact_samples_per_s": n / t_ex, "exact_rel_error": _rel(y_ex, ref),
            "rk45_s": t_rk, "rk45_runs": runs_rk, "rk45_samples_per_s": n / t_rk,
            "rk45_rel_error": _rel(y_rk, ref),
            "reference_s": t_ref,
            "ratio": t_rk / t_ex, "ratio_with_setup": t_rk / (t_ex + setup),
        }
        row["equal_or_better_accuracy"] = row["exact_rel_error"] <= row["rk45_rel_error"]
        rows.append(row)
        _progress(f"  {name:10s} {n} samples: exact {t_ex * 1e3:8.2f} ms (+{setup * 1e3:.0f} ms "
              f"set-up) err {row['exact_rel_error']:.1e} | RK45 {t_rk:7.3f} s err "
              f"{row['rk45_rel_error']:.1e} | ratio {row['ratio']:.0f}", flush=True)

    if full_period:
        net = _networks()["tree7"]
        force = multisine(SAMPLES_PER_PERIOD)
        setup, _, sim = _exact(net, force, DT)

        def run_period() -> np.ndarray:
            sim.reset()
            return sim.step_block(force)

        t_ex, runs_ex, y_ex = best_of_runs(run_period, max(repeats, 20), single_run_seconds)
        t_rk, runs_rk, y_rk = best_of_runs(lambda: _rk45(net, force, DT), 1, 0.0)
        rows.append({
            "case": "tree7 one period", "states": sim.state_space.n_states,
            "span_s": (SAMPLES_PER_PERIOD - 1) * DT, "samples": SAMPLES_PER_PERIOD, "dt": DT,
            "exact_s": t_ex, "exact_runs": runs_ex, "exact_setup_s": setup,
            "exact_samples_per_s": SAMPLES_PER_PERIOD / t_ex, "exact_rel_error": None,
            "rk45_s": t_rk, "rk45_runs": runs_rk, "rk45_samples_per_s": SAMPLES_PER_PERIOD / t_rk,
            "rk45_rel_error": None, "rk45_vs_exact_rel_diff": _rel(y_rk, y_ex),
            "reference_s": None, "ratio": t_rk / t_ex, "ratio_with_setup": t_rk / (t_ex + setup),
            "equal_or_better_accuracy": None,
        })
        _progress(f"  tree7 one period ({SAMPLES_PER_PERIOD} samples): exact {t_ex * 1e3:.2f} ms, "
              f"RK45 {t_rk:.2f} s, |RK45 − exact| {_rel(y_rk, y_ex):.1e}", flush=True)
    return rows


def _first_state(sol: Any, t: np.ndarray) -> np.ndarray:
    """``sol.sol(t)[0]`` evaluated in chunks (the full state at a million points is GBs)."""
    out = np.empty(t.size)
    step = max(1, 4_000_000 // sol.sol(t[:1]).shape[0])
    for i in range(0, t.size, step):
        out[i : i + step] = sol.sol(t[i : i + step])[0]
    return out


def run_smooth(span: float, repeats: int, single_run_seconds: float,
               max_doublings: int = 8) -> list[dict[str, Any]]:
    """Secondary comparison: the multisine as a smooth function of time.

    RK45 gets ``f(t)`` itself; the exact solver only its samples, so its error is the
    triangle-hold interpolation error, ∝ Δt².  The sample rate is doubled from 500 Hz until the
    exact solver's error is at most RK45's; the row compares wall times for the same span (RK45
    output at 500 Hz).  Reference: DOP853, rtol 1e-12, atol 1e-15, on ``f(t)``.
    """
    rows: list[dict[str, Any]] = []
    t500 = np.arange(int(round(span / DT)) + 1) * DT
    for name, net in _networks().items():
        A, B = _ode(net)

        def rhs(tq: float, z: np.ndarray, A: Any = A, B: np.ndarray = B) -> np.ndarray:
            return A @ z + B * _multisine_scalar(tq)

        t0 = time.perf_counter()
        ref = solve_ivp(rhs, (0.0, t500[-1]), np.zeros(B.size), method="DOP853", rtol=REF_RTOL,
                        atol=REF_ATOL, dense_output=True)
        t_ref = time.perf_counter() - t0

        def run_rk45(rhs: Callable = rhs, B: np.ndarray = B) -> np.ndarray:
            sol = solve_ivp(rhs, (0.0, t500[-1]), np.zeros(B.size), method="RK45",
                            rtol=RK45_RTOL, atol=RK45_ATOL, t_eval=t500)
            return sol.y[0]

        t_rk, runs_rk, y_rk = best_of_runs(run_rk45, repeats, single_run_seconds)
        ref500 = _first_state(ref, t500)
        err_rk = _rel(y_rk, ref500)
        tried: list[dict[str, float]] = []
        for k in range(max_doublings + 1):
            dt = DT / 2**k
            t = np.arange(int(round(span / dt)) + 1) * dt
            u = multisine_at(t)
            y_ref = _first_state(ref, t)
            sim = NetworkSimulator(net, dt, hold="foh")

            def run_exact(sim: NetworkSimulator = sim, u: np.ndarray = u) -> np.ndarray:
                sim.reset()
                return sim.step_block(u)

            t_ex, runs_ex, y_ex = best_of_runs(run_exact, repeats, single_run_seconds)
            err = _rel(y_ex, y_ref)
            tried.append({"fs_hz": 1 / dt, "samples": t.size, "exact_s": t_ex, "error": err})
            if err <= err_rk:
                break
        best = tried[-1]
        row = {
            "case": f"{name} smooth f(t)", "states": sim.state_space.n_states, "span_s": t500[-1],
            "rk45_s": t_rk, "rk45_runs": runs_rk, "rk45_rel_error": err_rk,
            "reference_s": t_ref, "exact_at_500hz_rel_error": tried[0]["error"],
            "exact_fs_hz": best["fs_hz"], "exact_samples": best["samples"],
            "exact_s": best["exact_s"], "exact_rel_error": best["error"],
            "equal_or_better_accuracy": best["error"] <= err_rk,
            "ratio_same_span": t_rk / best["exact_s"], "sample_rates_tried": tried,
        }
        rows.append(row)
        _progress(f"  {name:10s} smooth f(t): RK45 {t_rk:.3f} s err {err_rk:.1e} | exact at "
              f"{best['fs_hz']:.0f} Hz {best['exact_s'] * 1e3:.1f} ms err {best['error']:.1e} "
              f"(500 Hz: {tried[0]['error']:.1e}) | ratio {row['ratio_same_span']:.0f}",
              flush=True)
    return rows


def _smooth_markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| case | span | RK45 s (error) | exact error at 500 Hz | exact: rate for equal "
        "accuracy, ms (error) | speed-up, same span |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['span_s']:.1f} s | {r['rk45_s']:.3f} ({r['rk45_rel_error']:.1e})"
            f" | {r['exact_at_500hz_rel_error']:.1e} | {r['exact_fs_hz'] / 1e3:.1f} kHz, "
            f"{r['exact_s'] * 1e3:.1f} ({r['exact_rel_error']:.1e}) | "
            f"{r['ratio_same_span']:.0f}× |"
        )
    return "\n".join(lines)


def _fmt(x: float | None, spec: str) -> str:
    return "—" if x is None else format(x, spec)


def _markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| case | states | samples (span) | exact: block ms (set-up ms) | exact samples/s "
        "| exact error | RK45 s | RK45 samples/s | RK45 error | speed-up (with set-up) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['states']} | {r['samples']} ({r['span_s']:.1f} s) | "
            f"{r['exact_s'] * 1e3:.2f} ({r['exact_setup_s'] * 1e3:.0f}) | "
            f"{r['exact_samples_per_s']:.3g} | {_fmt(r['exact_rel_error'], '.1e')} | "
            f"{r['rk45_s']:.3f} | {r['rk45_samples_per_s']:.3g} | "
            f"{_fmt(r['rk45_rel_error'], '.1e')} | {r['ratio']:.0f}× "
            f"({r['ratio_with_setup']:.0f}×) |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns 0 if the 50× goal holds at equal or better accuracy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--span", type=float, default=20.0, help="simulated seconds per network")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--single-run-seconds", type=float, default=5.0)
    parser.add_argument("--no-full-period", action="store_true",
                        help="skip the 77 355-sample period on the tree (RK45 takes seconds)")
    parser.add_argument("--no-smooth", action="store_true",
                        help="skip the secondary smooth-force comparison")
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    if not args.span > 0:
        parser.error("--span must be positive")

    load_before = os.getloadavg()
    rows = run_benchmarks(args.span, args.repeats, args.single_run_seconds,
                          not args.no_full_period)
    smooth = [] if args.no_smooth else run_smooth(args.span, args.repeats,
                                                  args.single_run_seconds)
    load_after = os.getloadavg()
    table = _markdown(rows)
    print()
    print(table)
    if smooth:
        print()
        print("Secondary: force as a smooth function of time (RK45 gets f(t), the exact solver "
              "its samples):")
        print()
        print(_smooth_markdown(smooth))
    goal_rows = [r for r in rows if r["equal_or_better_accuracy"] is not None]
    goal_met = all(r["ratio"] >= GOAL_RATIO and r["equal_or_better_accuracy"] for r in goal_rows)
    print()
    print(f"goal >= {GOAL_RATIO:g}x RK45 samples/s at equal or better accuracy: "
          f"{'met' if goal_met else 'NOT met'}")

    record = {
        "benchmark": "bench_simulation",
        "problem": {
            "force": "Schroeder multisine, 25 lines near 10^-0.8..10^1.6 rad/s, period "
                     f"{PERIOD} s, linear between samples", "dt": DT,
            "exact": "NetworkSimulator(hold='foh')",
            "rk45": {"rtol": RK45_RTOL, "atol": RK45_ATOL},
            "reference": {"method": "DOP853 per sample interval", "rtol": REF_RTOL,
                          "atol": REF_ATOL},
            "error": "max |y - y_ref| / max |y_ref|",
        },
        "timer": "time.perf_counter, best of repeats",
        "machine": {
            "platform": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "cpu_count": os.cpu_count(),
            "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
            "loadavg_before": load_before, "loadavg_after": load_after,
        },
        "goal": {"ratio": GOAL_RATIO, "met": goal_met},
        "rows": rows,
        "smooth_force_rows": smooth,
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(record, indent=2) + "\n")
    _progress(f"wrote {args.output}")
    return 0 if goal_met else 1


if __name__ == "__main__":
    raise SystemExit(main())
