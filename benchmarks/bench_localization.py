"""Benchmark: damage localisation over all candidates, and the cost of the order bootstrap.

Localisation (goal: all 254 candidates of the 7-layer tree in under 1 s): building the
Möbius candidate set (once per set of lines) and ranking every candidate for one measured
response (:func:`fracmon_ros.core.diagnosis.localization.localize`), for the 7-layer tree (25
lines) and
the 1000-vehicle ladder, pairs 1…50 (41 lines).  The baseline it replaces: one bounded scalar fit
per candidate with ``scipy.optimize.minimize_scalar`` on ``tree_compliance`` — timed on a few
candidates and scaled to all of them.

Bootstrap: :func:`fracmon_ros.core.identification.uncertainty.order_confidence` at ``n_boot`` = 100
and 200, per
replicate, against one full multi-start grid fit.

Usage: ``.venv/bin/python benchmarks/bench_localization.py`` — prints a markdown table and writes
``benchmarks/results/localization.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_time, write_results  # noqa: E402

from fracmon_ros.core.diagnosis.localization import candidate_set, localize  # noqa: E402
from fracmon_ros.core.identification.fit import fit_fractional_model  # noqa: E402
from fracmon_ros.core.identification.uncertainty import (  # noqa: E402
    add_line_noise,
    line_noise_std,
    order_confidence,
)
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance  # noqa: E402
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance  # noqa: E402


def _scalar_baseline(spec: TreeSpec, w: np.ndarray, g: np.ndarray, sigma: np.ndarray,
                     names: list[str]) -> float:
    """Seconds per candidate of the straightforward approach (bounded 1-D fit, exact recursion)."""
    start = time.perf_counter()
    for name in names:
        def chi2(u: float, name: str = name) -> float:
            model = tree_compliance(spec.with_damage([f"{name}={np.exp(u)}"]), w)
            d = np.log(model / g)
            return float(np.sum((d.real / sigma) ** 2 + (d.imag / sigma) ** 2))
        minimize_scalar(chi2, bounds=(np.log(1e-4), np.log(1e4)), method="bounded")
    return (time.perf_counter() - start) / len(names)


def main() -> None:
    rows = []
    tree_w = 10 ** np.linspace(-0.8, 1.6, 25)
    tree = TreeSpec(7)
    ladder_w = 10 ** np.linspace(-3.4, 0.6, 41)
    ladder = LadderSpec(1000)
    cases = [("7-layer tree, 254 candidates", tree, tree_w, "spring:3:1=0.3",
              tree_compliance),
             ("1000-vehicle ladder, pairs 1…50 (100 candidates)", ladder, ladder_w,
              "damper:25=0.3", ladder_compliance)]
    for label, spec, w, damage, response in cases:
        sigma = line_noise_std(40.0, w.size)
        g = add_line_noise(response(spec.with_damage([damage]), w), sigma, sigma, 1)
        build = best_time(lambda spec=spec, w=w: candidate_set(spec, w), repeats=5)
        cs = candidate_set(spec, w)
        search = best_time(lambda w=w, g=g, sigma=sigma, cs=cs: localize(
            w, g, sigma, sigma, candidates=cs), repeats=5)
        total = best_time(lambda w=w, g=g, sigma=sigma, spec=spec: localize(
            w, g, sigma, sigma, spec=spec), repeats=5)
        loc = localize(w, g, sigma, sigma, candidates=cs)
        row = {"case": label, "candidates": len(cs.components), "build_s": build,
               "search_s": search, "total_s": total, "best": loc.best.component,
               "best_factor": loc.best.factor, "truth": damage}
        if isinstance(spec, TreeSpec):
            per = _scalar_baseline(spec, w, g, sigma, list(cs.components[:: len(cs.components)
                                                                         // 8])[:8])
            row["scalar_baseline_s"] = per * len(cs.components)
        rows.append(row)
        print(f"done {label}", file=sys.stderr)

    boot = []
    sigma = line_noise_std(40.0, tree_w.size)
    g = add_line_noise(tree_compliance(tree, tree_w), sigma, sigma, 2)
    fit = fit_fractional_model(tree_w, g)
    full_fit = best_time(lambda: fit_fractional_model(tree_w, g), repeats=3)
    for n_boot in (100, 200):
        seconds = best_time(lambda n_boot=n_boot: order_confidence(
            tree_w, g, sigma, sigma, n_boot=n_boot, rng=3, fit=fit), repeats=2)
        grid_only = best_time(lambda n_boot=n_boot: order_confidence(
            tree_w, g, sigma, sigma, n_boot=n_boot, rng=3, fit=fit, continuous=False),
            repeats=2)
        boot.append({"n_boot": n_boot, "seconds": seconds, "per_replicate_s": seconds / n_boot,
                     "grid_only_s": grid_only, "full_fit_s": full_fit})
        print(f"done bootstrap {n_boot}", file=sys.stderr)
    write_results("localization", {"localization": rows, "bootstrap": boot})

    print("| localisation | candidates | build set (s) | rank all (s) | build + rank (s) | "
          "scalar-fit baseline (s) | speed-up | best (truth) |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        base, ratio = "—", "—"
        if "scalar_baseline_s" in r:
            base = f"{r['scalar_baseline_s']:.2f}"
            ratio = f"{r['scalar_baseline_s'] / r['total_s']:.0f}×"
        print(f"| {r['case']} | {r['candidates']} | {r['build_s']:.3f} | {r['search_s']:.3f} | "
              f"{r['total_s']:.3f} | {base} | {ratio} | {r['best']} ×{r['best_factor']:.3f} "
              f"({r['truth']}) |")
    print()
    print("| bootstrap (7-layer tree, 40 dB) | seconds | per replicate (ms) | grid only (s) | "
          "one full grid fit (s) | replicate vs full refit |")
    print("|---|---:|---:|---:|---:|---:|")
    for b in boot:
        print(f"| n_boot = {b['n_boot']} | {b['seconds']:.2f} | {1e3 * b['per_replicate_s']:.1f}"
              f" | {b['grid_only_s']:.2f} | {b['full_fit_s']:.3f} | "
              f"{b['full_fit_s'] / b['per_replicate_s']:.0f}× faster |")


if __name__ == "__main__":
    main()
