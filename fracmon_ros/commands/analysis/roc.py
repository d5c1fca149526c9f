"""``fracmon roc``: detection probability and false-alarm rate against SNR and damage severity.

Writes ``roc.png`` (figure), ``roc.md`` (Markdown tables) and ``roc.json`` to ``--out DIR``; see
:mod:`fracmon_ros.core.diagnosis.roc` for the set-up.  The default (5 SNRs × 2 components × 8
factors,
100 trials of two estimates each) takes one to two minutes on one core.  The SNR is a time-domain
SNR with the processing gain of ``--samples-per-period`` samples; ``--samples-per-period`` equal
to twice the number of lines gives the per-line SNR convention (no processing gain).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from fracmon_ros.core.diagnosis.roc import DEFAULT_FACTORS, DEFAULT_SNRS, roc_table
from fracmon_ros.core.networks.damage import parse_damage

from ...errors import UsageError
from ..common import (
    add_band_arguments,
    add_network_arguments,
    check_output_dir,
    check_seed,
    check_snr,
    frequencies_from_args,
    network_from_args,
)
from .localize import add_noise_arguments

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``roc``."""
    p = sub.add_parser("roc", help="detection and false-alarm rates vs SNR and damage severity",
                       description="Monte-Carlo detection probability and false-alarm rate of "
                                   "the order-shift test "
                                   "(fracmon_ros.core.identification.uncertainty) for "
                                   "single-component damage, written as figure and tables.")
    add_network_arguments(p)
    add_band_arguments(p)
    add_noise_arguments(p, snr_default=False)
    p.add_argument("--snr", type=float, nargs="+", default=list(DEFAULT_SNRS), metavar="DB",
                   help="SNRs in dB (default 20 30 40 50 60)")
    p.add_argument("--factors", type=float, nargs="+", default=list(DEFAULT_FACTORS),
                   help="damage factors (default 0.99 0.98 0.95 0.9 0.7 0.5 0.3 0.1)")
    p.add_argument("--components", nargs="+", default=None,
                   help="damaged components (default spring:1:1 damper:1:1 on the tree, "
                        "spring:1 damper:1 on the ladder)")
    p.add_argument("--trials", type=int, default=100,
                   help="trials per cell, each two estimates (default 100)")
    p.add_argument("--n-boot", type=int, default=100,
                   help="bootstrap replicates of the baseline (default 100)")
    p.add_argument("--false-alarm", type=float, default=1e-4,
                   help="design false-alarm probability per estimate (default 1e-4)")
    p.add_argument("--baseline-miss", type=float, default=0.01,
                   help="probability that the baseline is worse than designed for (default 0.01)")
    p.add_argument("--baseline-periods", type=int, default=4,
                   help="periods averaged for the baseline (default 4)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="directory for roc.png, roc.md, roc.json")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run_roc)


def run_roc(args: argparse.Namespace) -> int:
    """Compute the table; write the files; print Markdown (or JSON)."""
    if args.damage:
        raise UsageError("--damage is not used by roc: give the damaged components with "
                         "--components and the factors with --factors")
    if args.trials < 1:
        raise UsageError(f"--trials {args.trials}: must be ≥ 1")
    if args.n_boot < 10:
        raise UsageError(f"--n-boot {args.n_boot}: must be ≥ 10")
    check_snr(args.snr)
    check_seed(args.seed)
    if args.out:
        check_output_dir(args.out)  # before minutes of work, not after
    choice = network_from_args(args)
    w = frequencies_from_args(args)
    first = choice.model.input_address
    comps = args.components or [f"spring:{first}", f"damper:{first}"]
    for c in comps:
        choice.model.spec.with_damage([parse_damage(f"{c}=0.5")])  # validates the address
    start = time.perf_counter()
    table = roc_table(choice.model.spec, w, snr_db=args.snr, factors=args.factors, components=comps,
                      trials=args.trials, false_alarm=args.false_alarm,
                      baseline_miss=args.baseline_miss, n_boot=args.n_boot,
                      baseline_periods=args.baseline_periods,
                      samples_per_period=args.samples_per_period, periods=args.periods,
                      rng=args.seed,
                      progress=None if args.quiet else lambda m: print(m, file=sys.stderr))
    table.settings["seconds"] = time.perf_counter() - start
    table.settings["network_label"] = choice.label
    markdown = table.to_markdown()
    if args.out:
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # changed since the check
            raise UsageError(f"--out {out}: {exc.strerror or exc}") from None
        from fracmon_ros.figures.roc import plot_roc  # matplotlib only when drawing (start-up)

        plot_roc(table, out / "roc.png")
        (out / "roc.md").write_text(markdown + "\n")
        (out / "roc.json").write_text(json.dumps(table.as_dict(), indent=2))
    if args.json:
        print(json.dumps(table.as_dict()))
    else:
        print(markdown)
        if args.out:
            print(f"wrote {Path(args.out) / 'roc.png'}, roc.md, roc.json")
    return 0
