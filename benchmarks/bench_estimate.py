"""Benchmark: CPU per estimate of the identifier's core on the demo tree, this code against a
baseline commit's, side by side in one run.

The demo's configuration (``config/demo.yaml``: 7-layer coverage tree, 25-line multisine of
0.01 s samples, one-period windows every quarter period, 40 bootstrap replicates, 40 dB noise,
``classification: model``) goes through :class:`~fracmon_ros.core.online.monitor.OrderMonitor`
exactly as the identifier node calls it (``monitor_config`` of the node's parameters, plan,
damage signatures, ``push`` per block), on simulated blocks: healthy, then ``spring:1:1=0.1``
(so the estimates include the baseline, the detection and its localisation).  Every estimate's
CPU time (``time.process_time`` around the ``push`` that made it) is recorded; the table gives
the median and p90 per estimate.

Side by side: the same blocks (simulated once, by this code) through the code of each
``BASELINES`` commit and this code, each in a child process that imports ``fracmon_ros`` from
that commit's tree (``git archive`` on ``PYTHONPATH``, :func:`_common.code_at`), alternating
runs of the codes (``--rounds``) so that they see the same machine load.  The estimates of each
baseline are compared with this code's: dominant orders and their intervals exactly, alerts at
the same estimates, mean-order interval bounds and standard errors within the replay tests'
tolerance (3e-5 absolute), the fit's J relatively (replay tolerance 1e-9).

Usage: ``.venv/bin/python benchmarks/bench_estimate.py [--rounds 3] [--profile]`` — prints a
markdown table and writes ``benchmarks/results/estimate.json``; ``--profile`` prints the
cProfile of one run of today's code instead.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import check_code, code_at, machine, write_results  # noqa: E402

import fracmon_ros.core.online.monitor as monitor_module  # noqa: E402
from fracmon_ros.core.diagnosis.detection import model_signatures  # noqa: E402
from fracmon_ros.core.measurement.excitation import add_measurement_noise  # noqa: E402
from fracmon_ros.core.online.block_guard import Block  # noqa: E402
from fracmon_ros.core.simulation.simulator import NetworkSimulator  # noqa: E402
from fracmon_ros.nodes import identifier, network_sim, sweep_excitation  # noqa: E402
from fracmon_ros.nodes._common import network_model  # noqa: E402

BASELINES = {"eaf362a": "before the bootstrap refitted its replicates all at once",
             "4e7cae9": "before the fits' SLSQP ran without minimize's wrappers"}
"""Baseline commits and what they are."""

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / "config" / "demo.yaml"
DAMAGE = "spring:1:1=0.1"
CI_TOL = 3e-5  # test/nodes/test_replay_bag.py TOL["mean_order_ci"]
J_TOL = 1e-9  # TOL["cost_j"], relative


def node_params(specs, node: str) -> SimpleNamespace:
    """A node's parameters from ``config/demo.yaml`` over its declared defaults."""
    values = {p.name: p.default for p in specs}
    data = yaml.safe_load(PARAMS_FILE.read_text(encoding="utf-8")) or {}
    for key in ("/**", f"/**/{node}"):
        values.update((data.get(key) or {}).get("ros__parameters", {}) or {})
    return SimpleNamespace(**values)


def simulate(periods_healthy: float = 2.5, periods_damaged: float = 2.5) -> dict:
    """The demo's force and noisy response (healthy, then DAMAGE at a block boundary)."""
    sp = node_params(sweep_excitation.PARAMS, "sweep_excitation")
    ns = node_params(network_sim.PARAMS, "network_sim")
    model = network_model(ns)
    plan = sweep_excitation.design_plan(sp, model)
    n, block, dt = plan.samples_per_period, int(sp.block_size), float(sp.sample_period)
    change = int(periods_healthy * n) // block * block
    total = change + int(periods_damaged * n) // block * block
    force = plan.samples(0, total)
    sim = NetworkSimulator(model.network(), dt)
    rng = np.random.default_rng(int(ns.seed))
    disp = np.empty(total)
    for i in range(0, total, block):
        if i == change:
            sim.set_network(model.network([DAMAGE]))
        disp[i:i + block] = add_measurement_noise(sim.step_block(force[i:i + block]),
                                                  float(ns.noise_snr_db), rng)
    return {"force": force, "disp": disp, "block": block, "dt": dt}


def blocks(data: dict) -> tuple[list, object]:
    """The response blocks of :func:`simulate`'s samples, and the demo's plan."""
    sp = node_params(sweep_excitation.PARAMS, "sweep_excitation")
    plan = sweep_excitation.design_plan(sp, network_model(
        node_params(network_sim.PARAMS, "network_sim")))
    force, disp, block, dt = data["force"], data["disp"], int(data["block"]), float(data["dt"])
    return [Block(i, dt, force[i:i + block], disp[i:i + block], i * dt, i // block, "bench")
            for i in range(0, force.size, block)], plan


def run(data: list, plan) -> list[tuple[float, object]]:
    """(CPU seconds, estimate) of every estimate of one pass of the monitor over ``data``."""
    p = node_params(identifier.PARAMS, "identifier")
    monitor = monitor_module.OrderMonitor(identifier.monitor_config(p))
    monitor.set_plan(plan, 1, 0.0)
    model = network_model(p)
    cfg = monitor.config
    # the fit's options: grouped (cfg.fit) since a78d0c6, flat fields in the baselines
    options = (cfg.fit.options() if hasattr(cfg, "fit") else
               {"resolution": cfg.resolution, "max_order": cfg.max_order,
                "tie_ratio": cfg.tie_ratio})
    monitor.set_signatures(model_signatures(model.compliance, plan.frequencies,
                                            model.input_address, **options))
    out = []
    for b in data:
        t0 = time.process_time()
        result = monitor.push(b)
        dt = time.process_time() - t0
        out += [(dt / len(result.estimates), e) for e in result.estimates]
    return out


def summary(estimate) -> dict:
    """What the comparison looks at of one estimate (JSON-ready)."""
    c = estimate.confidence
    return {"dominant_order": c.dominant_order, "dominant_ci": list(c.dominant_ci),
            "mean_ci": list(c.mean_ci), "mean_std": c.mean_std,
            "continuous_std": c.continuous_std, "J": estimate.fit.J,
            "alert": estimate.alert is not None}


def child(data_path: Path) -> None:
    """One pass of the code this process imports: (CPU s, summary) per estimate, as JSON."""
    with np.load(data_path) as npz:
        data, plan = blocks(dict(npz))
    print(json.dumps([[cpu, summary(e)] for cpu, e in run(data, plan)]))


def compare(ours: list, base: list) -> dict:
    """Largest differences of the results between two passes (lists of summaries)."""
    worst = {"mean_ci": 0.0, "mean_std": 0.0, "continuous_std": 0.0, "J_relative": 0.0}
    same = len(ours) == len(base)
    for a, b in zip(ours, base, strict=False):
        same &= a["dominant_order"] == b["dominant_order"] and a["dominant_ci"] == b["dominant_ci"]
        worst["mean_ci"] = max(worst["mean_ci"], *(abs(x - y) for x, y in
                                                   zip(a["mean_ci"], b["mean_ci"], strict=True)))
        for key in ("mean_std", "continuous_std"):
            worst[key] = max(worst[key], abs(a[key] - b[key]))
        worst["J_relative"] = max(worst["J_relative"], abs(a["J"] - b["J"]) / abs(b["J"]))
    worst["same_dominant"] = bool(same)
    worst["same_alerts"] = [a["alert"] for a in ours] == [b["alert"] for b in base]
    return worst


def stats(rounds: list[list[float]]) -> dict:
    """Per estimate the least CPU over the rounds (the same estimate each round; the least is
    the one least disturbed by other processes), then median, p90 and mean over estimates."""
    best = np.min(np.asarray(rounds), axis=0)
    return {"median": float(np.median(best)), "p90": float(np.quantile(best, 0.9)),
            "mean": float(best.mean()), "count": int(best.size),
            "median_all_runs": float(np.median(rounds)), "best": best.tolist()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--child", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        child(args.child)
        return
    data = simulate()
    if args.profile:
        import cProfile
        import pstats
        prof = cProfile.Profile()
        prof.runcall(run, *blocks(data))
        pstats.Stats(prof).sort_stats("cumulative").print_stats(40)
        return
    t0 = time.perf_counter()
    load_start = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench_estimate_") as tmp:
        work = Path(tmp)
        np.savez(work / "data.npz", **data)
        trees = {c: code_at(c, work / c) for c in BASELINES} | {"this code": REPO}
        envs = {name: {**os.environ, "PYTHONPATH": str(tree)} for name, tree in trees.items()}
        for name, tree in trees.items():
            check_code(tree, envs[name], work)
        cpu: dict[str, list[list[float]]] = {name: [] for name in trees}
        last: dict[str, list] = {}
        for _ in range(args.rounds):
            for name in trees:
                out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child",
                                      str(work / "data.npz")], env=envs[name], cwd=work,
                                     capture_output=True, text=True, check=True).stdout
                passes = json.loads(out.strip().splitlines()[-1])
                cpu[name].append([c for c, _ in passes])
                last[name] = [s for _, s in passes]
    diff = {c: compare(last["this code"], last[c]) for c in BASELINES}
    rows = {k: stats(v) for k, v in cpu.items()}
    payload = {"machine": machine(), "loadavg": [load_start, os.getloadavg()[0]],
               "seconds": time.perf_counter() - t0, "rows": rows, "difference": diff}
    write_results("estimate", payload)
    print(f"load average {load_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end, "
          f"{payload['seconds']:.0f} s, {args.rounds} alternating rounds")
    ours = np.asarray(rows["this code"]["best"])
    print("\nCPU per estimate: each estimate's least over the rounds, then over the estimates; "
          "the ratio is the median over estimates of (baseline / this code) for the same "
          "estimate.\n")
    print("| code | estimates | CPU per estimate median (s) | p90 (s) | mean (s) | "
          "median of all runs (s) | ratio to this code |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, r in rows.items():
        label = name if name == "this code" else f"{name} ({BASELINES[name]})"
        ratio = float(np.median(np.asarray(r["best"]) / ours))
        print(f"| {label} | {r['count']} | {r['median']:.3f} | {r['p90']:.3f} | "
              f"{r['mean']:.3f} | {r['median_all_runs']:.3f} | {ratio:.2f}× |")
    for c, d in diff.items():
        print(f"\nThis code against {c}: dominant orders and intervals identical: "
              f"{d['same_dominant']}; alerts at the same estimates: {d['same_alerts']}; largest "
              f"difference of a mean-order interval bound {d['mean_ci']:.1e} (replay tolerance "
              f"{CI_TOL:g}), of its standard error {d['mean_std']:.1e}, of the continuous "
              f"order's {d['continuous_std']:.1e}; of the fit's J {d['J_relative']:.1e} "
              f"relative (replay tolerance {J_TOL:g}).")
    print("\nThe demo's estimates (config/demo.yaml, 40 replicates) through OrderMonitor, "
          "offline: 2.5 periods healthy, then spring:1:1=0.1; CPU per estimate includes the "
          "grid fit, the bootstrap, the order spectrum, the automatic band's search steps and, "
          "at the detection, the localisation.  The bootstrap's replicates are refitted all at "
          "once (core/identification/batch_refit.py): SLSQP's own steps per replicate on the "
          "orders present first, the whole grid only for replicates that violate its KKT "
          "conditions, and the one-term continuous order by batched Levenberg-Marquardt.  "
          "Every SLSQP run (the fit's starts, polish and pruning, and the replicates) is "
          "driven by scipy's own step routine without minimize's per-evaluation wrappers "
          "(batch_refit.slsqp_one / slsqp_many: the same iterations).")


if __name__ == "__main__":
    main()
