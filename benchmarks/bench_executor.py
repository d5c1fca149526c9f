"""Benchmark: EventsExecutor against SingleThreadedExecutor, side by side in one run.

Each node process spins the executor ``FRACMON_EXECUTOR`` selects (``fracmon_ros/ros/
executors.py``).  For each executor, alternating (``--rounds``) so both see the same load:

* **idle node**: an ``identifier`` with nothing to identify (no plan, no blocks: its 1 Hz
  ``/diagnostics`` only), CPU over ``--seconds`` (20) after ``--warm`` (25 s) from its start;
* **formation at 1×**: ``sweep_excitation`` + ``network_sim`` + ``identifier`` of
  ``config/demo.yaml`` at ``real_time_factor: 1`` (100 samples/s, a 500-sample block every
  5 s; no estimate yet: the first comes after two excitation periods, 179 s), CPU of each
  process over ``--seconds`` after ``--warm``;
* **formation at 25×** (the demo's earlier rate): the same, CPU and the identifier's
  latency (``order_estimate.latency``: wall seconds from the block completing a window to its
  estimate) over the estimates of 30 s after ``--warm``.

CPU is ``utime + stime`` of ``/proc/<pid>/stat``.  Domain ``$ROS_DOMAIN_ID``, localhost
discovery.  Usage: ``.venv/bin/python benchmarks/bench_executor.py`` — prints markdown tables,
writes ``benchmarks/results/executor.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, write_results  # noqa: E402

from fracmon_ros.commands.demos.processes import NodeProcess, node_command  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PARAMS = REPO / "config" / "demo.yaml"
TICK = os.sysconf("SC_CLK_TCK")
KINDS = ("single", "events")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def start(names: list[str], kind: str, ns: str, work: Path, extra: list[str]) -> list:
    env = dict(os.environ, FRACMON_EXECUTOR=kind, OPENBLAS_NUM_THREADS="1",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    return [NodeProcess(n, node_command(n) + ["--ros-args", "--params-file", str(PARAMS),
                                              "-r", f"__ns:={ns}", *extra],
                        env, work / f"{ns.strip('/')}-{n}-{kind}.log") for n in names]


def measure(procs: list, warm: float, seconds: float) -> dict[str, float]:
    time.sleep(warm)
    t0 = {p.name: cpu_seconds(p.popen.pid) for p in procs}
    time.sleep(seconds)
    return {p.name: 100.0 * (cpu_seconds(p.popen.pid) - t0[p.name]) / seconds for p in procs}


def latencies(ns: str, seconds: float) -> list[float]:
    """order_estimate latencies seen by a listener in this process over ``seconds``."""
    import rclpy
    from fracmon_msgs.msg import OrderEstimate

    from fracmon_ros.ros.topics import RESULT_QOS

    out: list[float] = []
    node = rclpy.create_node("bench_executor_listener")
    node.create_subscription(OrderEstimate, f"{ns}/order_estimate",
                             lambda m: out.append(float(m.latency)), RESULT_QOS)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    return out


def stop(procs: list) -> None:
    for p in procs:
        p.stop(10.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--warm", type=float, default=25.0,
                    help="seconds after the start before measuring (imports, the plan's "
                         "damage signatures; on a loaded machine more than 10 s)")
    args = ap.parse_args()
    import rclpy

    rclpy.init()
    work = Path(tempfile.mkdtemp(prefix="bench_executor_"))
    formation = ["sweep_excitation", "network_sim", "identifier"]
    res: dict = {k: {"idle": [], "rt1": [], "rt25": [], "latency": []} for k in KINDS}
    load = [os.getloadavg()[0]]
    t_start = time.perf_counter()
    for _ in range(args.rounds):
        for kind in KINDS:
            procs = start(["identifier"], kind, "/bx_idle", work, [])
            try:
                res[kind]["idle"].append(measure(procs, args.warm, args.seconds)["identifier"])
            finally:
                stop(procs)
            procs = start(formation, kind, "/bx1", work, ["-p", "real_time_factor:=1.0"])
            try:
                res[kind]["rt1"].append(measure(procs, args.warm, args.seconds))
            finally:
                stop(procs)
            procs = start(formation, kind, "/bx25", work, [])
            try:
                time.sleep(args.warm)
                t0 = {p.name: cpu_seconds(p.popen.pid) for p in procs}
                lat = latencies("/bx25", 30.0)
                res[kind]["rt25"].append({p.name: 100.0 * (cpu_seconds(p.popen.pid)
                                                           - t0[p.name]) / 30.0 for p in procs})
                res[kind]["latency"] += lat
            finally:
                stop(procs)
            load.append(os.getloadavg()[0])
    rclpy.shutdown()
    payload = {"machine": machine(), "load_average": load,
               "seconds": time.perf_counter() - t_start, "results": res}
    write_results("executor", payload)
    print(f"load average {min(load):.1f}…{max(load):.1f}, {payload['seconds']:.0f} s")
    print("| executor | idle identifier CPU % | 1×: sweep / sim / identifier CPU % | "
          "1× formation CPU % | 25×: sweep / sim / identifier CPU % | 25× formation CPU % | "
          "latency p50 / p90 (s), estimates |")
    print("|---|---:|---|---:|---|---:|---|")
    for kind in KINDS:
        r = res[kind]

        def row(runs):
            mean = {n: float(np.mean([x[n] for x in runs])) for n in formation}
            parts = " / ".join(f"{mean[n]:.2f}" for n in formation)
            return parts, sum(mean.values())

        p1, t1 = row(r["rt1"])
        p25, t25 = row(r["rt25"])
        lat = np.asarray(r["latency"], float)
        lat_s = (f"{np.median(lat):.3f} / {np.quantile(lat, 0.9):.3f}, {lat.size}"
                 if lat.size else "—")
        print(f"| {kind} | {np.mean(r['idle']):.2f} | {p1} | {t1:.2f} | {p25} | {t25:.2f} | "
              f"{lat_s} |")
    print("\nFRACMON_EXECUTOR selects the executor of every node process (fracmon_ros/ros/"
          "executors.py; default single: this rclpy's EventsExecutor cannot deliver the "
          "MessageInfo the nodes follow one publisher per topic by).  The sweep's timer "
          "ticks every half block (at most "
          "1 s, at least 0.05 s) instead of every 0.05 s, for both rows.  At 1x the "
          "identifier's CPU is its start-up work within the window (the plan's damage "
          "signatures), not the executor.")


if __name__ == "__main__":
    main()
