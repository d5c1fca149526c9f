"""``fracmon walker-study``: the PD^q q sweep on the walker's disturbance case.

Runs :func:`fracmon_ros.core.walker.run_walker_study` (PD's ten-step window, the q sweep, the
reduced-gain search at the best q), writes ``walker_study.{csv,md,json}`` and the figures to
``--out`` (default ``runs/walker-study-<time>/``) and prints the table, or with ``--json`` one
JSON object: ``rows`` (each ``q``, ``int_abs_h``, ``int_abs_u``, ``peak_u``, ``steps``, …),
``best_q``, ``improvement``, ``improvement_own_steps``, ``reduced_gain``, ``pd``,
``conventions``, ``settings`` and ``outputs`` (the written files).  Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ...core.walker import DEFAULT_KD, DEFAULT_KP, run_walker_study
from ...core.walker.study import format_markdown_table
from ...errors import UsageError
from ..common import check_output_dir

__all__ = [
    "q_values_from_args",
    "register",
    "run_walker_study_command",
    "write_walker_study_outputs",
]

_INIT = ("zero_v", "pd_v", "zero_state")
_RESET = ("continuous_v", "continuous_state", "reinit")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``walker-study``."""
    p = sub.add_parser(
        "walker-study", help="PD^q q sweep on the two-link walker's disturbance case",
        description="Sweep the PD^q order q on the walker's disturbance case "
                    "(state [-0.25, -0.15, 2.1, 0.46] with dθ2 = 4.2 rad/s) over the time PD "
                    "needs for ten steps, search reduced gains at the best q, write the table "
                    "and figures (Leyden 2018, ch. 6).")
    sweep = p.add_argument_group("sweep")
    sweep.add_argument("--q-min", type=float, default=0.90, help="smallest q (default 0.90)")
    sweep.add_argument("--q-max", type=float, default=1.00, help="largest q (default 1.00)")
    sweep.add_argument("--q-step", type=float, default=0.01, help="q spacing (default 0.01)")
    sweep.add_argument("--steps", type=int, default=10,
                       help="steps PD takes to set the comparison window (default 10)")
    sweep.add_argument("--slope", type=float, default=0.0,
                       help="ground slope, rad (default 0 = flat)")
    ctrl = p.add_argument_group("controller")
    ctrl.add_argument("--kp", type=float, default=DEFAULT_KP,
                      help=f"proportional gain K_P (default {DEFAULT_KP:g})")
    ctrl.add_argument("--kd", type=float, default=DEFAULT_KD,
                      help=f"derivative gain K_D (default {DEFAULT_KD:g})")
    ctrl.add_argument("--pade-order", type=int, default=1,
                      help="order of the Padé approximant of s^q (default 1)")
    ctrl.add_argument("--s0", type=float, default=1.0,
                      help="expansion point of the approximant, rad/s (default 1)")
    ctrl.add_argument("--init", choices=_INIT, default="zero_v",
                      help="controller state at t = 0 (default zero_v: v(0) = 0)")
    ctrl.add_argument("--reset", choices=_RESET, default="continuous_v",
                      help="controller state at a heel strike (default continuous_v)")
    red = p.add_argument_group("reduced gains")
    red.add_argument("--tolerance", type=float, default=0.05,
                     help="match PD's ∫|h| within this fraction (default 0.05)")
    red.add_argument("--kd-step", type=float, default=0.02,
                     help="K_D reductions searched: 0, step, 2 step, … (default 0.02)")
    red.add_argument("--no-reduced-gains", action="store_true",
                     help="skip the reduced-gain search")
    out = p.add_argument_group("output")
    out.add_argument("--out", default=None,
                     help="output directory (default runs/walker-study-<time>/)")
    out.add_argument("--no-figures", action="store_true", help="write the tables only")
    out.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_walker_study_command)


def q_values_from_args(args: argparse.Namespace) -> list[float]:
    """``q_min, q_min + step, …, q_max`` (rounded to 1e-10); errors name the option to fix."""
    lo, hi, step = args.q_min, args.q_max, args.q_step
    for name, value in (("--q-min", lo), ("--q-max", hi)):
        if not (math.isfinite(value) and 0.0 < value <= 1.0):
            raise UsageError(f"{name} {value:g}: q must lie in (0, 1]")
    if hi < lo:
        raise UsageError(f"--q-max {hi:g} is below --q-min {lo:g}")
    if hi == lo:
        return [round(lo, 10)]
    if not (math.isfinite(step) and step > 0.0):
        raise UsageError(f"--q-step {step:g}: must be positive")
    count = (hi - lo) / step
    if abs(count - round(count)) > 1e-6:
        raise UsageError(f"--q-step {step:g} does not divide {lo:g}…{hi:g} ({count:.4g} steps); "
                         "choose a step that does")
    return [round(lo + i * step, 10) for i in range(int(round(count)) + 1)]


def _check_args(args: argparse.Namespace) -> None:
    if not (math.isfinite(args.kp) and args.kp >= 0.0):
        raise UsageError(f"--kp {args.kp:g}: must be finite and >= 0")
    if not (math.isfinite(args.kd) and args.kd > 0.0):
        raise UsageError(f"--kd {args.kd:g}: must be finite and > 0")
    if args.pade_order < 1:
        raise UsageError(f"--pade-order {args.pade_order}: must be >= 1")
    if not (math.isfinite(args.s0) and args.s0 > 0.0):
        raise UsageError(f"--s0 {args.s0:g}: must be a positive frequency (rad/s)")
    if args.steps < 1:
        raise UsageError(f"--steps {args.steps}: must be >= 1")
    if not (math.isfinite(args.slope) and abs(args.slope) < 0.5):
        raise UsageError(f"--slope {args.slope:g}: must lie in (-0.5, 0.5) rad")
    if not (0.0 < args.kd_step < 0.6):
        raise UsageError(f"--kd-step {args.kd_step:g}: must lie in (0, 0.6)")
    if not (0.0 < args.tolerance < 1.0):
        raise UsageError(f"--tolerance {args.tolerance:g}: must lie in (0, 1)")


def _json_default(obj: object) -> object:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_walker_study_outputs(result: dict[str, object], out_dir: str | Path) -> dict[str, Path]:
    """Write ``walker_study.csv``, ``walker_study.md`` and ``walker_study.json``.

    Returns the written paths by name (the figures:
    :func:`fracmon_ros.figures.walker.write_walker_study_figures`).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    cols = [
        "q",
        "int_abs_h",
        "int_abs_u",
        "peak_u",
        "steps",
        "status",
        "t_end",
        "h_ratio",
        "own_int_abs_h",
        "own_int_abs_u",
        "own_peak_u",
        "own_time",
        "own_steps",
        "own_status",
    ]
    paths["csv"] = out / "walker_study.csv"
    with paths["csv"].open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in result["rows"]:  # type: ignore[attr-defined]
            w.writerow(r)
    paths["md"] = out / "walker_study.md"
    paths["md"].write_text(format_markdown_table(result))
    paths["json"] = out / "walker_study.json"
    paths["json"].write_text(json.dumps(result, indent=2, default=_json_default))
    return paths



def run_walker_study_command(args: argparse.Namespace) -> int:
    """Run the study, write the outputs, print the table or JSON."""
    _check_args(args)
    qs = q_values_from_args(args)
    out_dir = check_output_dir(Path(args.out) if args.out else Path(
        "runs", "walker-study-" + time.strftime("%Y%m%d-%H%M%S")))
    print(f"walker-study: {len(qs)} q values {qs[0]:g}…{qs[-1]:g}, K_P = {args.kp:g}, "
          f"K_D = {args.kd:g}, Padé order {args.pade_order} about s0 = {args.s0:g}"
          + ("" if args.no_reduced_gains else ", then the reduced-gain search"),
          file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    try:
        result = run_walker_study(
            qs, args.kp, args.kd, args.pade_order, args.s0, init=args.init, reset=args.reset,
            n_steps=args.steps, slope=args.slope, tolerance=args.tolerance, kd_step=args.kd_step,
            search_reduced_gains=not args.no_reduced_gains)
    except RuntimeError as exc:  # e.g. PD does not take the steps with these gains
        raise UsageError(str(exc)) from None
    print(f"walker-study: simulated in {time.perf_counter() - t0:.1f} s; writing {out_dir}"
          + ("" if args.no_figures else " (tables and figures)"), file=sys.stderr, flush=True)
    paths = write_walker_study_outputs(result, out_dir)
    if not args.no_figures:
        from fracmon_ros.figures.walker import write_walker_study_figures  # matplotlib (start-up)

        paths.update(write_walker_study_figures(result, out_dir))
    result["outputs"] = {name: str(path) for name, path in paths.items()}
    if args.json:
        print(json.dumps(result, default=_json_default))
    else:
        print(format_markdown_table(result), end="")
        print(f"\nwritten: {', '.join(str(p) for p in paths.values())}")
    return 0
