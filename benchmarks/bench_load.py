"""The graph under load: detection on a saturated machine, and many formations at once.

1. **Demo under load.**  ``fracmon demo --json`` (tree_spring, ``config/demo.yaml``) on an idle
   machine, then with both cores saturated by two busy-loop processes, then four demos at once
   (separate ``ROS_DOMAIN_ID``s), side by side: detection delay (excitation periods of sample
   time, wall seconds after the injection), the identifier's largest block-to-estimate latency,
   the stale windows it skipped, the wall time of the run.
2. **Formations.**  ``N`` namespaces ``/f0 … /f<N-1>`` (network_sim, sweep_excitation,
   identifier from ``config/demo.yaml``) and one recorder, at 1× and 10× real time, for a few
   excitation periods: response blocks lost (the identifiers' gaps, lost samples and dropped
   blocks; the bag against what the simulators published), identifier latency p50/p99 (the
   worst formation), CPU (% of one core) and RSS per process kind.  The largest N with 0 loss
   and bounded lag (p99 block-to-estimate latency below one excitation period of wall time: every
   estimate is of the current period) is stated.

Uses ``ROS_DOMAIN_ID`` from the environment (else 150 + pid mod 40) and localhost discovery;
``--quick`` runs a reduced set.  Prints a Markdown section, writes
``benchmarks/results/load.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_results  # noqa: E402
from _graph import (  # noqa: E402
    DiagnosticsWatch,
    bag_blocks,
    bag_loss_record,
    cpu_seconds,
    graph_env,
    rss_mb,
)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from fracmon_ros.commands.demos.processes import NodeProcess, config_dir, node_command  # noqa: E402

CONFIG = config_dir() / "demo.yaml"
PERIOD = 89.42
"""Excitation period of config/demo.yaml (s of sample time)."""


# -- 1. the demo -------------------------------------------------------------------------------
def demo_runs(count: int, out: Path, busy: int = 0) -> list[dict]:
    """``count`` demos started at once (domains apart), ``busy`` CPU-bound processes beside."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(busy)]
    base = int(graph_env(150 + os.getpid() % 40)["ROS_DOMAIN_ID"])
    try:
        procs = [subprocess.Popen(
            [*node_command("fracmon"), "demo", "--json", "--out", str(out / f"demo{i}")],
            env=graph_env(0, (base + 1 + i) % 200 + 1), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True) for i in range(count)]
        results = []
        for p in procs:
            stdout, stderr = p.communicate(timeout=300)
            try:
                summary = json.loads(stdout)
            except json.JSONDecodeError:
                summary = {"outcome": f"failed (rc {p.returncode}): {stderr[-300:]}"}
            summary["rc"] = p.returncode
            results.append(summary)
        return results
    finally:
        for h in hogs:
            h.kill()
            h.wait()


# -- 2. formations ----------------------------------------------------------------------------
def formations(count: int, rtf: float, periods: float, out: Path) -> dict:
    """``count`` formations at ``rtf``× real time and one recorder, for ``periods``
    excitation periods of sample time after the first estimate could be made (2 periods)."""
    env = graph_env(150 + os.getpid() % 40)
    out.mkdir(parents=True, exist_ok=True)
    overrides = out / "rate.yaml"
    overrides.write_text("/**/sweep_excitation:\n  ros__parameters:\n"
                         f"    real_time_factor: {rtf}\n    min_subscribers: 2\n"
                         "    min_response_subscribers: 2\n")
    watch = DiagnosticsWatch("bench_load_watch")
    bag = out / "bag"
    rec = NodeProcess("recorder", [*node_command("recorder"), "--ros-args", "-p",
                                   f"output:={bag}", "-p", "exclude:=^/rosout$"], env,
                      out / "recorder.log")
    watch.spin(2.0)
    procs = {}
    for i in range(count):
        for name in ("identifier", "network_sim", "sweep_excitation"):
            procs[(name, i)] = NodeProcess(f"{name}_{i}", [
                *node_command(name), "--ros-args", "--params-file", str(CONFIG),
                "--params-file", str(overrides), "-r", f"__ns:=/f{i}"], env,
                out / f"{name}_{i}.log")
    seconds = (2 + periods) * PERIOD / rtf + 5
    start = time.monotonic()
    cpu0 = {k: cpu_seconds(p.popen.pid) for k, p in procs.items()}
    cpu0[("recorder", 0)] = cpu_seconds(rec.popen.pid)
    rss: dict[tuple[str, int], float] = {}
    while time.monotonic() - start < seconds:
        watch.spin(min(5.0, seconds - (time.monotonic() - start)))
        for k, p in [*procs.items(), (("recorder", 0), rec)]:
            rss[k] = max(rss.get(k, 0.0), rss_mb(p.popen.pid))
        print(f"[load] {count} formations at {rtf:g}x: {time.monotonic() - start:.0f}/"
              f"{seconds:.0f} s", file=sys.stderr, flush=True)
    took = time.monotonic() - start
    cpu = {k: (cpu_seconds(p.popen.pid) - cpu0[k]) / took for k, p in procs.items()}
    cpu[("recorder", 0)] = (cpu_seconds(rec.popen.pid) - cpu0[("recorder", 0)]) / took
    for (name, _), p in procs.items():
        if name == "sweep_excitation":
            p.interrupt()
    watch.spin(3.0)
    for p in procs.values():
        p.stop(20)
    watch.spin(1.0)
    rec.stop(60)
    watch.close()
    recorded = bag_blocks(bag)
    reported = bag_loss_record(bag)
    rows = []
    for i in range(count):
        ident = watch.status.get(f"/f{i}/identifier: fractional order", {})
        sim = watch.status.get(f"/f{i}/network_sim: simulation", {})
        published = int(sim.get("blocks", -1))
        in_bag = len(set(recorded.get(f"/f{i}/response", [])))

        def num(key: str, d=ident) -> float:
            try:
                return float(d.get(key, "nan"))
            except ValueError:
                return float("nan")
        rows.append({
            "formation": f"/f{i}", "published": published, "in_bag": in_bag,
            "bag_reported_lost": reported.get(f"/f{i}/response", {}).get("lost"),
            "identifier_blocks": num("blocks"), "gaps": num("gaps"),
            "lost_samples": num("lost_samples"), "dropped_blocks": num("dropped_blocks"),
            "estimates": num("estimates"), "skipped_windows": num("skipped_windows"),
            "latency_p50_s": num("latency_p50_s"), "latency_p99_s": num("latency_p99_s"),
            "latency_max_s": num("latency_max_s")})
    kinds: dict[str, dict[str, float]] = {}
    for (name, _), value in cpu.items():
        k = kinds.setdefault(name, {"cpu_percent": 0.0, "rss_mb": 0.0, "n": 0})
        k["cpu_percent"] += 100 * value
        k["rss_mb"] = max(k["rss_mb"], rss.get((name, _), float("nan")))
        k["n"] += 1
    for k in kinds.values():
        k["cpu_percent"] /= k.pop("n")
    return {"formations": count, "rtf": rtf, "seconds": took, "rows": rows, "per_kind": kinds,
            "load_average": os.getloadavg()[0]}


def _summary(run: dict) -> dict:
    rows = run["rows"]

    def worst(key: str) -> float:
        values = [r[key] for r in rows if r[key] == r[key]]
        return max(values) if values else float("nan")
    bag_lost = sum(max(0, r["published"] - r["in_bag"]) for r in rows)
    ident_lost = sum(int(r["lost_samples"]) // 500 if r["lost_samples"] == r["lost_samples"]
                     else 0 for r in rows)
    dropped = sum(int(r["dropped_blocks"]) if r["dropped_blocks"] == r["dropped_blocks"] else 0
                  for r in rows)
    published = sum(max(0, r["published"]) for r in rows)
    period_wall = PERIOD / run["rtf"]
    p99 = worst("latency_p99_s")
    return {"N": run["formations"], "rtf": run["rtf"], "published": published,
            "bag_lost": bag_lost, "identifier_lost_blocks": ident_lost + dropped,
            "latency_p50_s": worst("latency_p50_s"), "latency_p99_s": p99,
            "skipped_windows": sum(int(r["skipped_windows"]) for r in rows
                                   if r["skipped_windows"] == r["skipped_windows"]),
            "estimates": sum(int(r["estimates"]) for r in rows if r["estimates"] == r["estimates"]),
            "bounded": p99 == p99 and p99 < period_wall,
            "per_kind": run["per_kind"], "load_average": run["load_average"]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 1, 5 at 10x only; no 4-demo run")
    parser.add_argument("--counts", type=int, nargs="*", default=None)
    parser.add_argument("--rates", type=float, nargs="*", default=None)
    args = parser.parse_args()
    counts = args.counts or ([1, 5] if args.quick else [1, 5, 10, 20])
    rates = args.rates or ([10.0] if args.quick else [1.0, 10.0])
    with tempfile.TemporaryDirectory(prefix="bench_load_") as tmp:
        out = Path(tmp)
        print("[load] demo, idle", file=sys.stderr, flush=True)
        idle = demo_runs(1, out / "idle")
        print("[load] demo, both cores busy", file=sys.stderr, flush=True)
        busy = demo_runs(1, out / "busy", busy=2)
        four = [] if args.quick else demo_runs(4, out / "four")
        runs = []
        for rtf in rates:
            for n in counts:
                runs.append(_summary(formations(n, rtf, 0.6 if rtf < 5 else 4.0,
                                                out / f"f{n}_{rtf:g}")))
    payload = {"demo": {"idle": idle, "busy": busy, "four_at_once": four}, "formations": runs}
    path = write_results("load", payload)
    print_section(payload, path)
    return 0


def _demo_row(label: str, s: dict) -> str:
    def f(key: str, fmt: str) -> str:
        v = s.get(key)
        return format(v, fmt) if isinstance(v, (int, float)) else "—"
    return (f"| {label} | {s.get('outcome')} | {f('detection_delay_periods', '.2f')} | "
            f"{f('detection_wall_delay_s', '.1f')} | {f('identifier_max_latency_s', '.2f')} | "
            f"{f('identifier_skipped_windows', '.0f')} | {f('wall_time_s', '.1f')} |")


def print_section(payload: dict, path: Path) -> None:
    d = payload["demo"]
    print("Demo (`fracmon demo --json`, tree_spring) idle, beside two busy-loop processes (both "
          "cores saturated), and four demos at once on separate domains:\n")
    print("| run | outcome | delay (periods) | delay (wall s) | max identifier latency (s) | "
          "stale windows skipped | wall time (s) |")
    print("|---|---|---|---|---|---|---|")
    for s in d["idle"]:
        print(_demo_row("idle", s))
    for s in d["busy"]:
        print(_demo_row("2 busy loops", s))
    for i, s in enumerate(d["four_at_once"]):
        print(_demo_row(f"4 at once, #{i + 1}", s))
    print("\nFormations (network_sim + sweep_excitation + identifier each, one recorder; "
          "`config/demo.yaml`):\n")
    print("| N | rate | blocks published | lost in bag | lost by identifiers | latency p50 / "
          "p99 (s, worst formation) | skipped windows / estimates | CPU % per identifier / "
          "simulator / sweep / recorder | RSS MB identifier / recorder | bounded |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    best = {}
    for r in payload["formations"]:
        def c(name: str, key: str = "cpu_percent", k: dict = r["per_kind"]) -> str:
            return f"{k.get(name, {}).get(key, float('nan')):.0f}"
        ok = r["bag_lost"] == 0 and r["identifier_lost_blocks"] == 0 and r["bounded"]
        if ok:
            best[r["rtf"]] = max(best.get(r["rtf"], 0), r["N"])
        print(f"| {r['N']} | {r['rtf']:g}× | {r['published']} | {r['bag_lost']} | "
              f"{r['identifier_lost_blocks']} | {r['latency_p50_s']:.2f} / "
              f"{r['latency_p99_s']:.2f} | {r['skipped_windows']} / {r['estimates']} | "
              f"{c('identifier')} / {c('network_sim')} / {c('sweep_excitation')} / "
              f"{c('recorder')} | {c('identifier', 'rss_mb')} / {c('recorder', 'rss_mb')} | "
              f"{'yes' if ok else 'no'} |")
    for rtf, n in sorted(best.items()):
        print(f"\nLargest N with 0 loss and bounded lag at {rtf:g}×: **{n}**.")
    print(f"\nRaw results: `{path.relative_to(ROOT)}`.")


if __name__ == "__main__":
    raise SystemExit(main())
