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

Side by side: the same blocks through the code of ``BASELINE_COMMIT`` — its
``fracmon_ros/core/identification/uncertainty.py`` (the bootstrap) loaded from ``git show``
into the monitor module in place of today's — alternating runs of the two (``--rounds``) so
that both see the same machine load.  The estimates of both are compared: dominant orders and
their intervals exactly, mean-order interval bounds and standard errors within the replay
tests' tolerance (3e-5 absolute).

Usage: ``.venv/bin/python benchmarks/bench_estimate.py [--rounds 2] [--profile]`` — prints a
markdown table and writes ``benchmarks/results/estimate.json``; ``--profile`` prints the
cProfile of one run of today's code instead.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, module_at, write_results  # noqa: E402

import fracmon_ros.core.online.monitor as monitor_module  # noqa: E402
from fracmon_ros.core.diagnosis.detection import model_signatures  # noqa: E402
from fracmon_ros.core.measurement.excitation import add_measurement_noise  # noqa: E402
from fracmon_ros.core.online.block_guard import Block  # noqa: E402
from fracmon_ros.core.simulation.simulator import NetworkSimulator  # noqa: E402
from fracmon_ros.nodes import identifier, network_sim, sweep_excitation  # noqa: E402
from fracmon_ros.nodes._common import network_model  # noqa: E402

BASELINE_COMMIT = "eaf362a"
"""The code before the bootstrap refitted its replicates all at once."""

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / "config" / "demo.yaml"
DAMAGE = "spring:1:1=0.1"
CI_TOL = 3e-5  # test/nodes/test_replay_bag.py TOL["mean_order_ci"]


def node_params(specs, node: str) -> SimpleNamespace:
    """A node's parameters from ``config/demo.yaml`` over its declared defaults."""
    values = {p.name: p.default for p in specs}
    data = yaml.safe_load(PARAMS_FILE.read_text(encoding="utf-8")) or {}
    for key in ("/**", f"/**/{node}"):
        values.update((data.get(key) or {}).get("ros__parameters", {}) or {})
    return SimpleNamespace(**values)


def blocks(periods_healthy: float = 2.5, periods_damaged: float = 2.5) -> tuple[list, object]:
    """The demo's response blocks (healthy, then DAMAGE at a block boundary) and its plan."""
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
    out = []
    for i in range(0, total, block):
        if i == change:
            sim.set_network(model.network([DAMAGE]))
        x = add_measurement_noise(sim.step_block(force[i:i + block]), float(ns.noise_snr_db),
                                  rng)
        out.append(Block(i, dt, force[i:i + block], x, i * dt, i // block, "bench"))
    return out, plan


def run(data: list, plan) -> list[tuple[float, object]]:
    """(CPU seconds, estimate) of every estimate of one pass of the monitor over ``data``."""
    p = node_params(identifier.PARAMS, "identifier")
    monitor = monitor_module.OrderMonitor(identifier.monitor_config(p))
    monitor.set_plan(plan, 1, 0.0)
    model = network_model(p)
    cfg = monitor.config
    monitor.set_signatures(model_signatures(model.compliance, plan.frequencies,
                                            model.input_address, resolution=cfg.resolution,
                                            max_order=cfg.max_order, tie_ratio=cfg.tie_ratio))
    out = []
    for b in data:
        t0 = time.process_time()
        result = monitor.push(b)
        dt = time.process_time() - t0
        out += [(dt / len(result.estimates), e) for e in result.estimates]
    return out


def baseline_uncertainty():
    """``uncertainty.py`` as of BASELINE_COMMIT."""
    return module_at(BASELINE_COMMIT, "fracmon_ros/core/identification/uncertainty.py",
                     "uncertainty_baseline")


def compare(ours: list, base: list) -> dict:
    """Largest differences of the confidence results between two passes."""
    worst = {"mean_ci": 0.0, "mean_std": 0.0, "continuous_std": 0.0}
    same_dominant = len(ours) == len(base)
    for (_, a), (_, b) in zip(ours, base, strict=False):
        ca, cb = a.confidence, b.confidence
        same_dominant &= (ca.dominant_order == cb.dominant_order
                          and ca.dominant_ci == cb.dominant_ci)
        worst["mean_ci"] = max(worst["mean_ci"],
                               *(abs(x - y) for x, y in zip(ca.mean_ci, cb.mean_ci, strict=True)))
        worst["mean_std"] = max(worst["mean_std"], abs(ca.mean_std - cb.mean_std))
        worst["continuous_std"] = max(worst["continuous_std"],
                                      abs(ca.continuous_std - cb.continuous_std))
    worst["same_dominant"] = bool(same_dominant)
    worst["same_alerts"] = [e.alert is not None for _, e in ours] == [
        e.alert is not None for _, e in base]
    return worst


def stats(cpu: list[float]) -> dict:
    a = np.asarray(cpu)
    return {"median": float(np.median(a)), "p90": float(np.quantile(a, 0.9)),
            "mean": float(a.mean()), "count": int(a.size)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    data, plan = blocks()
    if args.profile:
        import cProfile
        import pstats
        prof = cProfile.Profile()
        prof.runcall(run, data, plan)
        pstats.Stats(prof).sort_stats("cumulative").print_stats(40)
        return
    ours_mod = monitor_module.order_confidence
    old = baseline_uncertainty().order_confidence

    def base_mod(*args, **kwargs):  # the baseline's result as today's class (same fields)
        return monitor_module.OrderConfidence(**vars(old(*args, **kwargs)))

    t0 = time.perf_counter()
    cpu = {"this code": [], BASELINE_COMMIT: []}
    last = {}
    for _ in range(args.rounds):
        for name, func in ((BASELINE_COMMIT, base_mod), ("this code", ours_mod)):
            monitor_module.order_confidence = func
            out = run(data, plan)
            cpu[name] += [c for c, _ in out]
            last[name] = out
    monitor_module.order_confidence = ours_mod
    diff = compare(last["this code"], last[BASELINE_COMMIT])
    rows = {k: stats(v) for k, v in cpu.items()}
    payload = {"machine": machine(), "loadavg": open("/proc/loadavg").read().split()[:3],
               "seconds": time.perf_counter() - t0, "rows": rows, "difference": diff}
    write_results("estimate", payload)
    print(f"load average {' '.join(payload['loadavg'])}, {payload['seconds']:.0f} s")
    print("| code | estimates | CPU per estimate median (s) | p90 (s) | mean (s) |")
    print("|---|---:|---:|---:|---:|")
    for name, r in rows.items():
        print(f"| {name} | {r['count']} | {r['median']:.3f} | {r['p90']:.3f} | "
              f"{r['mean']:.3f} |")
    print(f"\nSame results: dominant orders and intervals identical: {diff['same_dominant']}; "
          f"alerts at the same estimates: {diff['same_alerts']}; largest difference of a "
          f"mean-order interval bound {diff['mean_ci']:.1e} (replay tolerance {CI_TOL:g}), of "
          f"its standard error {diff['mean_std']:.1e}, of the continuous order's "
          f"{diff['continuous_std']:.1e}.")
    print("\nThe demo's estimates (config/demo.yaml, 40 replicates) through OrderMonitor, "
          "offline: 2.5 periods healthy, then spring:1:1=0.1; CPU per estimate includes the "
          "grid fit, the bootstrap, the order spectrum, the automatic band's search steps and, "
          "at the detection, the localisation.  The bootstrap's replicates are refitted all at "
          "once (core/identification/batch_refit.py): SLSQP's own steps per replicate on the "
          "orders present first, the whole grid only for replicates that violate its KKT "
          "conditions, and the one-term continuous order by batched Levenberg-Marquardt.")


if __name__ == "__main__":
    main()
