"""Benchmark: analytic-gradient SQP vs finite-difference SQP for the fractional fit.

Both runs use the same algorithm, starts and stopping rules (``fit_fractional_model`` with
``gradient="analytic"`` or ``"numeric"``); only the gradient differs, so the ratio is the price of
finite differences.  Cases: the three 7-layer tree reference cases at resolution 1/6 and the
1000-vehicle ladder (healthy and first spring at 10 %) at resolution 1/6 and 0.01 (221 orders).
Goal: resolution 0.01 in under 1 s per fit, same J.

Usage: ``.venv/bin/python benchmarks/bench_identification.py`` — prints a markdown table and
writes ``benchmarks/results/identification.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_time, write_results  # noqa: E402

from fracmon_ros.core.identification.fit import fit_fractional_model  # noqa: E402
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance  # noqa: E402
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance  # noqa: E402


def main() -> None:
    tree_w = 10 ** np.linspace(-0.8, 1.6, 25)
    ladder_w = 10 ** np.linspace(-3.4, 0.6, 41)
    cases = []
    for dmg in ((), ("spring:1:1=0.1",), ("damper:1:1=0.1",)):
        cases.append((f"tree 7 {' '.join(dmg) or 'healthy'}", tree_w,
                      tree_compliance(TreeSpec(7, damage=dmg), tree_w), "1/6", "13/6"))
    for dmg in ((), ("spring:1=0.1",)):
        g = ladder_compliance(LadderSpec(1000, damage=dmg), ladder_w)
        label = f"ladder 1000 {' '.join(dmg) or 'healthy'}"
        cases.append((label, ladder_w, g, "1/6", "13/6"))
        cases.append((label, ladder_w, g, "0.01", "2.2"))
    rows = []
    for name, w, g, res, top in cases:
        out = {}
        for grad in ("analytic", "numeric"):
            fit = fit_fractional_model(w, g, resolution=res, max_order=top, gradient=grad)
            seconds = best_time(lambda w=w, g=g, res=res, top=top, grad=grad: fit_fractional_model(
                w, g, resolution=res, max_order=top, gradient=grad), repeats=2 if grad ==
                "analytic" else 1)
            out[grad] = {"seconds": seconds, "J": fit.J, "dominant": fit.dominant_order}
        rows.append({"case": name, "resolution": res, **out,
                     "speedup": out["numeric"]["seconds"] / out["analytic"]["seconds"]})
        print(f"done {name} {res}", file=sys.stderr)
    write_results("identification", {"rows": rows})
    print("| case | resolution | analytic s | J | finite-diff s | J | speed-up |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for r in rows:
        a, n = r["analytic"], r["numeric"]
        print(f"| {r['case']} | {r['resolution']} | {a['seconds']:.3f} | {a['J']:.4f} | "
              f"{n['seconds']:.3f} | {n['J']:.4f} | {r['speedup']:.1f}× |")


if __name__ == "__main__":
    main()
