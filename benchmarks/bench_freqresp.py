"""Benchmark: exact frequency response by recursion vs sparse and dense nodal solves.

Cases: tree 7 and 14 layers, ladder 1000 and 100 000 vehicles, each with one damaged
component so the recursion has to leave the healthy path; the 1…100-layer band-width curve.
All methods are timed side by side in this run on the same frequencies (25 points,
10^-0.8…10^1.6 for trees; 41 points 10^-3.4…10^0.6 for ladders) and checked to agree.
Goal: recursion ≥ 100× the sparse solve at 14 layers; the 100-layer curve in under a second.

Usage: ``.venv/bin/python benchmarks/bench_freqresp.py`` — prints a markdown table and writes
``benchmarks/results/freqresp.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_time, write_results  # noqa: E402

from fracmon_ros.core.networks.ladder import (  # noqa: E402
    LadderSpec,
    ladder_compliance,
    ladder_compliance_recursive,
    ladder_network,
)
from fracmon_ros.core.networks.limits import half_order_band_widths  # noqa: E402
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance, tree_network  # noqa: E402

DENSE_LIMIT = 5000  # nodes: a dense solve beyond this takes minutes and gigabytes


def main() -> None:
    rows = []
    tree_w = 10 ** np.linspace(-0.8, 1.6, 25)
    ladder_w = 10 ** np.linspace(-3.4, 0.6, 41)
    cases = [
        ("tree 7 layers", TreeSpec(7, damage=("spring:3:1=0.1",)), tree_w, tree_compliance,
         tree_network, None),
        ("tree 14 layers", TreeSpec(14, damage=("spring:3:1=0.1",)), tree_w, tree_compliance,
         tree_network, None),
        ("ladder 1000", LadderSpec(1000, damage=("spring:25=0.1",)), ladder_w, ladder_compliance,
         ladder_network, ladder_compliance_recursive),
        ("ladder 100 000", LadderSpec(100_000, damage=("spring:25=0.1",)), ladder_w,
         ladder_compliance, ladder_network, ladder_compliance_recursive),
    ]
    for name, spec, w, fast, to_network, plain in cases:
        net = to_network(spec)
        g_fast = fast(spec, w)
        t_fast = best_time(lambda spec=spec, w=w, fast=fast: fast(spec, w), min_seconds=0.2)
        g_sparse = net.compliance(w, method="sparse")
        t_sparse = best_time(lambda net=net, w=w: net.compliance(w, method="sparse"), repeats=2)
        row = {"case": name, "nodes": net.n_nodes, "frequencies": w.size,
               "recursion_s": t_fast, "sparse_s": t_sparse,
               "sparse_over_recursion": t_sparse / t_fast,
               "max_rel_diff_sparse": float(np.max(np.abs(g_fast - g_sparse) / np.abs(g_sparse)))}
        if net.n_nodes <= DENSE_LIMIT:
            t_dense = best_time(lambda net=net, w=w: net.compliance(w, method="dense"), repeats=1)
            row["dense_s"] = t_dense
            row["dense_over_recursion"] = t_dense / t_fast
        if plain is not None:
            row["one_by_one_recursion_s"] = best_time(
                lambda spec=spec, w=w, plain=plain: plain(spec, w), repeats=2)
        rows.append(row)

    t_curve = best_time(lambda: half_order_band_widths(100), repeats=3)
    payload = {"rows": rows, "band_width_curve_100_layers_s": t_curve}
    write_results("freqresp", payload)

    print("| case | nodes | recursion | sparse solve | dense solve | sparse / recursion |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        dense = f"{r['dense_s'] * 1e3:.1f} ms" if "dense_s" in r else "— (too large)"
        print(f"| {r['case']} | {r['nodes']} | {r['recursion_s'] * 1e3:.3f} ms | "
              f"{r['sparse_s'] * 1e3:.1f} ms | {dense} | {r['sparse_over_recursion']:.0f}× |")
    for r in rows:
        if "one_by_one_recursion_s" in r:
            print(f"\n{r['case']}: Möbius-power recursion {r['recursion_s'] * 1e3:.2f} ms vs "
                  f"vehicle-by-vehicle recursion {r['one_by_one_recursion_s'] * 1e3:.1f} ms "
                  f"({r['one_by_one_recursion_s'] / r['recursion_s']:.0f}×).")
    print(f"\nBand width of trees with 1…100 layers (one sweep of the recursion, 6 800 "
          f"frequencies): {t_curve * 1e3:.0f} ms (goal < 1 s).")
    print(f"Largest disagreement recursion vs sparse: "
          f"{max(r['max_rel_diff_sparse'] for r in rows):.1e} (relative).")


if __name__ == "__main__":
    main()
