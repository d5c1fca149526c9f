"""``fracmon localize``: which component is damaged, by how much, and how sure are we.

The network (with its ``--damage``) is the *measured* system; its exact response on the band gets
frequency-domain measurement noise for ``--snr`` (per-line 1-σ from
:func:`~fracmon_ros.core.identification.uncertainty.line_noise_std`: a multisine with flat output
spectrum,
``--samples-per-period`` samples per period, ``--periods`` averaged), and every candidate
component of the *nominal* network is fitted to it
(:func:`~fracmon_ros.core.diagnosis.localization.localize`).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import defaultdict

import numpy as np

from fracmon_ros.core.diagnosis.localization import Localization, localize
from fracmon_ros.core.identification.uncertainty import (
    REFERENCE_SAMPLES_PER_PERIOD,
    add_line_noise,
    line_noise_std,
)

from ...errors import UsageError
from ..common import (
    add_band_arguments,
    add_network_arguments,
    check_seed,
    check_snr,
    frequencies_from_args,
    network_from_args,
)

__all__ = ["register", "add_noise_arguments"]


def add_noise_arguments(parser: argparse.ArgumentParser, snr_default: bool = True) -> None:
    """``--snr``, ``--seed``, ``--samples-per-period``, ``--periods`` (shared with ``roc``)."""
    group = parser.add_argument_group("measurement noise (frequency-domain model)")
    if snr_default:
        group.add_argument("--snr", type=float, default=40.0, metavar="DB",
                           help="time-domain output SNR in dB (default 40)")
    group.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    group.add_argument("--samples-per-period", type=int, default=REFERENCE_SAMPLES_PER_PERIOD,
                       metavar="N", help="samples per excitation period (default "
                       f"{REFERENCE_SAMPLES_PER_PERIOD}: 154.7 s at 100 Hz); the per-line noise "
                       "is 10^(-SNR/20)·sqrt(lines/(N·periods))")
    group.add_argument("--periods", type=int, default=1, help="periods averaged (default 1)")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``localize``."""
    p = sub.add_parser("localize", help="locate a damaged component and estimate its factor",
                       description="Fit every candidate component's factor of the nominal "
                                   "network to a noisy measured response and rank them.")
    add_network_arguments(p)
    add_band_arguments(p)
    add_noise_arguments(p)
    p.add_argument("--top", type=int, default=3, help="candidates to report (default 3)")
    p.add_argument("--pairs", type=int, default=50,
                   help="ladder: candidate pairs 1 … PAIRS (default 50)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_localize)


def run_localize(args: argparse.Namespace) -> int:
    """Simulate the noisy measurement, localise, print."""
    if args.top < 1:
        raise UsageError(f"--top {args.top}: must be ≥ 1")
    if args.pairs < 1:
        raise UsageError(f"--pairs {args.pairs}: must be ≥ 1")
    check_snr(args.snr)
    check_seed(args.seed)
    choice = network_from_args(args)
    w = frequencies_from_args(args)
    sigma = line_noise_std(args.snr, w.size, args.samples_per_period, args.periods)
    g = add_line_noise(choice.model.compliance(w), sigma, sigma, np.random.default_rng(args.seed))
    nominal = choice.model.spec.with_damage([])
    start = time.perf_counter()
    loc = localize(w, g, sigma, sigma, spec=nominal, pairs=args.pairs)
    seconds = time.perf_counter() - start
    truth = [str(d) for d in choice.model.spec.damage]
    if args.json:
        out = {"network": choice.label, "truth": truth, "snr_db": args.snr,
               "line_std": float(sigma[0]), "samples_per_period": args.samples_per_period,
               "periods": args.periods, "seed": args.seed,
               "band": [float(w[0]), float(w[-1])], "lines": int(w.size),
               **loc.as_dict(top=args.top), "seconds": seconds}
        print(json.dumps(out))
        return 0
    _print_table(loc, choice.label, truth, w, args, float(sigma[0]), seconds)
    return 0


def _print_table(loc: Localization, label: str, truth: list[str], w: np.ndarray,
                 args: argparse.Namespace, sigma: float, seconds: float) -> None:
    print(f"network    {label}")
    print(f"band       10^{math.log10(w[0]):.3g} … 10^{math.log10(w[-1]):.3g} rad/s, "
          f"{w.size} lines")
    print(f"noise      {args.snr:g} dB SNR → per-line 1-σ {sigma:.3g} (seed {args.seed})")
    print(f"truth      {', '.join(truth) or 'healthy'}")
    print(f"evidence   χ²_healthy − χ²_best = {loc.evidence:.4g} "
          f"(χ²_best {loc.best.chi2:.4g} on {2 * loc.lines} residuals); {seconds:.2f} s")
    print()
    print(f"{'rank':>4}  {'component':<16} {'factor':>9}  {'1-σ interval':>21}  "
          f"{'likelihood':>10}  {'Δχ²':>9}  critical")
    for i, c in enumerate(loc.top(args.top), 1):
        print(f"{i:>4}  {c.component:<16} {c.factor:9.4g}  "
              f"{c.factor_low:9.4g} … {c.factor_high:<9.4g}  {c.likelihood:10.3g}  "
              f"{c.chi2 - loc.best.chi2:9.3g}  {'yes' if c.critical else 'no'}")
    print()
    by_layer: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for item in loc.identifiability:
        parts = item.component.split(":")
        key = f"layer {parts[1]}" if len(parts) == 3 else "ladder"
        by_layer[key][0] += item.identifiable
        by_layer[key][1] += 1
    print("identifiable components (largest weakening effect ≥ "
          f"{loc.identifiable_sigma:g} σ): " + ", ".join(
              f"{k} {v[0]}/{v[1]}" for k, v in by_layer.items()))
    for note in loc.notes:
        print(f"note: {note}")
