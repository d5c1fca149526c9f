"""Benchmark: the fractional fit against the fit it replaced, and against Levy / Vinagre.

``fit_fractional_model`` (convex equation-error starts, SQP on J, pruning; see
:mod:`fracmon_ros.core.identification.fit`) side by side, in the same run, with

* **before**: the fit as it was at commit ``BASELINE_COMMIT`` (single-order starts and SQP only),
  loaded from git history into a scratch module — the same data, grid and machine;
* **Levy** and **Vinagre** (:mod:`fracmon_ros.core.identification.baselines`): the linear
  equation-error methods on the 1/6 grid, scored by the same J (eq. 4.2).

Cases: exact data of ``1/(s^½ + 1)`` on 41 lines over 10^-2…10^2 and 10^-3…10^3 (``(jω)^½``
computed as a power and in polar form — the same numbers up to the last bit), the same with 1 %
complex noise (three seeds, with J of the true model on the noisy data), ``2/(s^1.5 + 0.78 s^½ +
1)`` with 1 % noise on 61 lines, and the dissertation's tree and ladder cases.  Resolutions 1/6
(to 13/6) and 0.01 (to 2.2).  Goal: < 1 s per fit at resolution 0.01, J never above the
baseline's.

Usage: ``.venv/bin/python benchmarks/bench_identification.py`` — prints a markdown table and
writes ``benchmarks/results/identification.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_time, module_at, write_results  # noqa: E402

from fracmon_ros.core.identification.baselines import levy_fit, vinagre_fit  # noqa: E402
from fracmon_ros.core.identification.fit import cost_j, fit_fractional_model  # noqa: E402
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance  # noqa: E402
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance  # noqa: E402

BASELINE_COMMIT = "692836b"
"""The last commit with the fit that had no convex starts and no pruning."""

def baseline_fit():
    """``fit_fractional_model`` as of BASELINE_COMMIT."""
    return module_at(BASELINE_COMMIT, "fracmon_ros/core/identification/fit.py",
                     "fit_baseline").fit_fractional_model


def complex_noise(seed: int, n: int) -> np.ndarray:
    """Unit-variance circular complex Gaussian noise."""
    rng = np.random.default_rng(seed)
    return (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / np.sqrt(2)


def cases() -> list[dict]:
    out = []
    for lo, hi in ((-2, 2), (-3, 3)):
        w = np.logspace(lo, hi, 41)
        power = 1 / ((1j * w) ** 0.5 + 1)
        polar = 1 / (w**0.5 * np.exp(1j * np.pi / 4) + 1)
        out.append({"case": f"1/(s^½+1) exact 10^{lo}…10^{hi}", "w": w, "g": power, "true": power})
        out.append({"case": f"1/(s^½+1) exact 10^{lo}…10^{hi}, polar", "w": w, "g": polar,
                    "true": polar})
    w = np.logspace(-2, 2, 41)
    true = 1 / ((1j * w) ** 0.5 + 1)
    for seed in range(3):
        noise = complex_noise(seed, w.size)
        out.append({"case": f"1/(s^½+1) 1 % noise 10^-2…10^2, seed {seed}", "w": w,
                    "g": true * (1 + 0.01 * noise), "true": true})
    w61 = np.logspace(-2, 2, 61)
    s = 1j * w61
    true61 = 2 / (s**1.5 + 0.78 * s**0.5 + 1)
    noise = complex_noise(7, w61.size)
    out.append({"case": "2/(s^1.5+0.78s^½+1) 1 % noise, 61 lines", "w": w61,
                "g": true61 * (1 + 0.01 * noise), "true": true61})
    tree_w = 10 ** np.linspace(-0.8, 1.6, 25)
    for dmg in ((), ("spring:1:1=0.1",), ("damper:1:1=0.1",)):
        out.append({"case": f"tree 7 {' '.join(dmg) or 'healthy'}", "w": tree_w,
                    "g": tree_compliance(TreeSpec(7, damage=dmg), tree_w), "true": None})
    ladder_w = 10 ** np.linspace(-3.4, 0.6, 41)
    for dmg in ((), ("spring:1=0.1",)):
        out.append({"case": f"ladder 1000 {' '.join(dmg) or 'healthy'}", "w": ladder_w,
                    "g": ladder_compliance(LadderSpec(1000, damage=dmg), ladder_w), "true": None})
    return out


def main() -> None:
    before = baseline_fit()
    rows = []
    for case in cases():
        w, g = case["w"], case["g"]
        j_true = cost_j(case["true"], g) if case["true"] is not None else None
        levy = levy_fit(w, g).J
        vinagre = vinagre_fit(w, g).J
        for res, top in (("1/6", "13/6"), ("0.01", "2.2")):
            row = {"case": case["case"], "resolution": res, "lines": int(w.size),
                   "J_true": j_true, "J_levy": levy, "J_vinagre": vinagre}
            for label, fit in (("new", fit_fractional_model), ("before", before)):
                result = fit(w, g, resolution=res, max_order=top)
                def call(fit=fit, w=w, g=g, res=res, top=top):
                    return fit(w, g, resolution=res, max_order=top)
                seconds = best_time(call, repeats=2)
                cpu = best_time(call, repeats=2, clock=time.process_time)
                row[label] = {"seconds": seconds, "cpu_seconds": cpu, "J": result.J,
                              "J_unpruned": result.extra.get("J_unpruned", result.J),
                              "terms": int(np.count_nonzero(result.coefficients)),
                              "dominant": result.dominant_order}
            rows.append(row)
            print(f"done {case['case']} {res}", file=sys.stderr)
    write_results("identification", {"baseline_commit": BASELINE_COMMIT, "rows": rows})
    print("| case | resolution | new CPU s (wall) | new J (unpruned) | terms | before CPU s (wall) "
          "| before J | terms | speed-up | J true model | J Levy (1/6) | J Vinagre (1/6) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        n, b = r["new"], r["before"]
        true = "" if r["J_true"] is None else f"{r['J_true']:.4g}"
        print(f"| {r['case']} | {r['resolution']} | {n['cpu_seconds']:.3f} ({n['seconds']:.3f}) | "
              f"{n['J']:.4g} ({n['J_unpruned']:.4g}) | {n['terms']} | "
              f"{b['cpu_seconds']:.3f} ({b['seconds']:.3f}) | "
              f"{b['J']:.4g} | {b['terms']} | {b['cpu_seconds'] / n['cpu_seconds']:.1f}× | "
              f"{true} | {r['J_levy']:.4g} | {r['J_vinagre']:.4g} |")
    fine = [r["new"] for r in rows if r["resolution"] == "0.01"]
    print(f"\nSlowest fit at resolution 0.01: {max(f['cpu_seconds'] for f in fine):.3f} s CPU, "
          f"{max(f['seconds'] for f in fine):.3f} s wall; total CPU new "
          f"{sum(r['new']['cpu_seconds'] for r in rows):.2f} s, before "
          f"{sum(r['before']['cpu_seconds'] for r in rows):.2f} s.  'before' is the fit of "
          f"commit {BASELINE_COMMIT} (single-order starts, SQP, no pruning); J in parentheses is "
          "the new fit's best J before dropping negligible terms (at most 1 % lower).  Levy and "
          "Vinagre fit signed coefficients on the 1/6 grid (a larger model set than a_k ≥ 0, "
          "hence their low J on the trees) by an unweighted or ω-weighted equation error, which "
          "fails on wide noisy bands.")


if __name__ == "__main__":
    main()
