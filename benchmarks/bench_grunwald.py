"""Benchmark: FFT versus direct evaluation of Grünwald–Letnikov operations.

Times, at each N,

* ``gl_derivative`` — ``method="fft"`` (scipy.signal.fftconvolve, O(N log N))
  against ``method="direct"`` (numpy.convolve, O(N²)), for a half-order
  derivative of the root-acceleration test displacement;
* ``solve_fractional_model`` — ``method="fft"`` (divide and conquer,
  O(N log² N)) against ``method="direct"`` (sample-by-sample semi-implicit GL
  stepping, O(N²)), for the half-order tree model ``m ẍ + √(kb) D^½ x = √(kb) D^½ x_11``
  with k = 2, b = 1, m = 1 over 10 s.

Each time is the best of ``--repeats`` runs (``time.perf_counter``); a direct
run that takes longer than ``--single-run-seconds`` is run only once.  Before a
direct run at N the script times it at N/10: if the O(N²) scaling predicts more
than ``--max-direct-seconds``, the direct method is measured at the largest
smaller N that fits, the row says so in its ``note``, and the FFT method is timed
at that same N — nothing is extrapolated.  Both methods' outputs are compared
(max |difference| relative to max |output|).

Usage::

    .venv/bin/python benchmarks/bench_grunwald.py [--sizes 10000 100000] [--repeats 3]

Prints a markdown table and writes ``benchmarks/results/grunwald.json``.
Goal (issue): FFT at least 20× faster than direct at N = 1e5.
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
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_of_runs  # noqa: E402

from fracmon_ros.core.fractional.grunwald import gl_derivative  # noqa: E402
from fracmon_ros.core.fractional.models import (  # noqa: E402
    half_order_tree_model_gain,
    root_acceleration_test_input,
    solve_fractional_model,
)

__all__ = ["main", "run_benchmarks"]

T_END = 10.0
Q = 0.5
GAIN = half_order_tree_model_gain(2.0, 1.0)
MASS = 1.0
GOAL_RATIO = 20.0
RESULTS = Path(__file__).resolve().parent / "results" / "grunwald.json"



def _progress(*args: object, **kwargs: object) -> None:
    """Progress lines go to stderr; stdout carries only the Markdown for BENCHMARKS.md."""
    print(*args, file=sys.stderr, **kwargs)

def _input(n: int) -> tuple[np.ndarray, float]:
    dt = T_END / n
    return root_acceleration_test_input(np.arange(n) * dt).displacement, dt


def _cases() -> dict[str, Callable[[np.ndarray, float, str], np.ndarray]]:
    return {
        "gl_derivative": lambda u, dt, m: gl_derivative(u, Q, dt, method=m),  # type: ignore[arg-type]
        "solve_fractional_model": lambda u, dt, m: solve_fractional_model(
            u, dt, Q, GAIN, MASS, method=m  # type: ignore[arg-type]
        ),
    }


def run_benchmarks(
    sizes: list[int],
    repeats: int = 3,
    max_direct_seconds: float = 60.0,
    single_run_seconds: float = 5.0,
) -> list[dict[str, Any]]:
    """Run all cases at all sizes and return one record per (case, N) row."""
    rows: list[dict[str, Any]] = []
    for name, fn in _cases().items():
        for n_req in sizes:
            # probe the O(N²) method at N/10 to decide whether N itself fits the budget
            n_probe = max(n_req // 10, 100)
            u_probe, dt_probe = _input(n_probe)
            t0 = time.perf_counter()
            fn(u_probe, dt_probe, "direct")
            probe = time.perf_counter() - t0
            n = n_req
            note = ""
            while n > n_probe and probe * (n / n_probe) ** 2 > max_direct_seconds:
                n //= 2
            if n != n_req:
                note = (
                    f"direct predicted > {max_direct_seconds:g} s at N={n_req} "
                    f"(probe {probe:.3g} s at N={n_probe}); both methods measured at N={n}"
                )
            u, dt = _input(n)
            t_fft, runs_fft, x_fft = best_of_runs(
                partial(fn, u, dt, "fft"), repeats, single_run_seconds
            )
            t_dir, runs_dir, x_dir = best_of_runs(
                partial(fn, u, dt, "direct"), repeats, single_run_seconds
            )
            rel = float(np.max(np.abs(x_fft - x_dir)) / np.max(np.abs(x_dir)))
            rows.append(
                {
                    "case": name,
                    "n_requested": n_req,
                    "n": n,
                    "direct_s": t_dir,
                    "direct_runs": runs_dir,
                    "fft_s": t_fft,
                    "fft_runs": runs_fft,
                    "ratio": t_dir / t_fft,
                    "max_rel_diff": rel,
                    "note": note,
                }
            )
            _progress(
                f"  {name:24s} N={n:>7d}  direct {t_dir:9.4f} s  fft {t_fft:8.4f} s  "
                f"ratio {t_dir / t_fft:8.1f}  rel.diff {rel:.1e}",
                flush=True,
            )
    return rows


def _markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| case | N | direct s | fft s | ratio | max rel diff | note |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['n']} | {r['direct_s']:.4g} | {r['fft_s']:.4g} | "
            f"{r['ratio']:.1f} | {r['max_rel_diff']:.1e} | {r['note']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns 0 if the 20× goal holds at every N = 1e5 row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-direct-seconds", type=float, default=60.0)
    parser.add_argument("--single-run-seconds", type=float, default=5.0)
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")

    load_before = os.getloadavg()
    rows = run_benchmarks(
        args.sizes, args.repeats, args.max_direct_seconds, args.single_run_seconds
    )
    load_after = os.getloadavg()
    table = _markdown(rows)
    print()
    print(table)

    goal_rows = [r for r in rows if r["n"] >= 100_000]
    goal_met = bool(goal_rows) and all(r["ratio"] >= GOAL_RATIO for r in goal_rows)
    print()
    if goal_rows:
        print(f"goal FFT >= {GOAL_RATIO:g}x faster at N = 1e5: {'met' if goal_met else 'NOT met'}")
    else:
        print("goal FFT >= 20x at N = 1e5: not measured (no row at N >= 1e5)")

    record = {
        "benchmark": "bench_grunwald",
        "model": {"q": Q, "gain": GAIN, "mass": MASS, "t_end": T_END, "input": "x_11 root"},
        "timer": "time.perf_counter, best of repeats",
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "cpu_count": os.cpu_count(),
            "loadavg_before": load_before,
            "loadavg_after": load_after,
        },
        "goal": {"ratio_at_1e5": GOAL_RATIO, "met": goal_met if goal_rows else None},
        "rows": rows,
        "markdown": table,
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(record, indent=2) + "\n")
    _progress(f"wrote {args.output}")
    return 0 if (goal_met or not goal_rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
