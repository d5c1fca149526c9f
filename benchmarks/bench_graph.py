"""End-to-end ROS graph: throughput with zero loss, simulator speed in ROS vs bare, detection delay.

1. **Throughput.**  sweep_excitation (``real_time_factor: 0``, flow control: at most
   ``max_lead_blocks`` ahead of the simulator) → network_sim → identifier and recorder, 7-layer
   tree, blocks of 500 samples, 40 dB noise.  Reported: sample blocks per second through the
   simulator (response rate seen by a subscriber), through the identifier (until its last block
   is processed: the fits bound it) and the loss: blocks published vs received by the
   identifier and vs recorded in the bag (read back with ``mcap``).
2. **Simulator real-time factor**: sample seconds per wall second of ``NetworkSimulator`` on
   the same blocks (bare core) against the network_sim node's response rate in the graph, and
   the node's own CPU time inside ``step_block``.
3. **Detection delay**: ``fracmon demo --json`` per scenario (sample time and wall time from the
   injection to the alert).

Uses ``ROS_DOMAIN_ID`` from the environment, else 200 + pid mod 33; discovery on localhost.
Prints a Markdown section, writes ``benchmarks/results/graph.json``.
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

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_results  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "demo.yaml"
BIN = Path(sys.executable).parent


def _cmd(name: str, ns: str, *extra: str) -> list[str]:
    script = BIN / name
    exe = [str(script)] if script.exists() else [sys.executable, "-m", f"fracmon_ros.nodes.{name}"]
    return [*exe, "--ros-args", "--params-file", str(CONFIG), "-r", f"__ns:={ns}", *extra]


def bare_simulator(blocks: int, block: int = 500) -> dict:
    from fracmon_ros.core.measurement.excitation import design_multisine
    from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance, tree_network
    from fracmon_ros.core.simulation.simulator import NetworkSimulator

    tree = TreeSpec(7)
    plan = design_multisine(10 ** (np.arange(25) / 10 - 0.8), 0.01, amplitudes="inverse_gain",
                            gain=lambda w: tree_compliance(tree, w))
    sim = NetworkSimulator(tree_network(tree), 0.01)
    forces = [plan.samples(i * block, block) for i in range(blocks)]
    start = time.perf_counter()
    for f in forces:
        sim.step_block(f)
    took = time.perf_counter() - start
    return {"blocks": blocks, "block_size": block, "seconds": took,
            "blocks_per_s": blocks / took, "real_time_factor": blocks * block * 0.01 / took}


def throughput(env: dict, periods: float, lead: int) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from fracmon_msgs.msg import SampleBlock
    from rclpy.signals import SignalHandlerOptions

    from fracmon_ros.ros.topics import BLOCK_QOS, DIAGNOSTICS_QOS

    ns = "/bench"
    duration = periods * 89.42
    tmp = Path(tempfile.mkdtemp(prefix="bench_graph_"))
    bag = tmp / "bag"
    logs = {}
    procs = []

    def start(name, argv):
        logs[name] = open(tmp / f"{name}.log", "w")  # noqa: SIM115
        procs.append((name, subprocess.Popen(argv, env=env, stdout=logs[name],
                                             stderr=subprocess.STDOUT)))

    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench", namespace=ns)
    responses: list[float] = []
    status: dict[str, dict] = {}
    node.create_subscription(SampleBlock, "response",
                             lambda m: responses.append(time.monotonic()), BLOCK_QOS)

    def on_diag(msg):
        for st in msg.status:
            if st.name.startswith(ns + "/"):
                status[st.name.split("/")[-1]] = {kv.key: kv.value for kv in st.values}
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, DIAGNOSTICS_QOS)

    start("recorder", [str(BIN / "recorder"), "--ros-args", "-p", f"output:={bag}",
                       "-r", f"__ns:={ns}"])
    start("identifier", _cmd("identifier", ns))
    start("network_sim", _cmd("network_sim", ns))
    from fracmon_ros.commands.demos.processes import write_overrides

    overrides = write_overrides(tmp / "overrides.yaml", {"sweep_excitation": {
        "real_time_factor": 0.0, "max_lead_blocks": lead, "duration": duration,
        "min_subscribers": 2, "min_response_subscribers": 3}})
    start("sweep_excitation", _cmd("sweep_excitation", ns, "--params-file", str(overrides)))
    total = int(round(duration / 0.01)) // 500 + (1 if int(round(duration / 0.01)) % 500 else 0)

    def spin_until(pred, timeout):
        deadline = time.monotonic() + timeout
        while not pred() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        return pred()

    spin_until(lambda: len(responses) >= total, 300)
    ident = "identifier: fractional order"

    seen = {"blocks": -1, "since": time.monotonic()}

    def ident_done():
        v = status.get(ident, {})
        blocks = int(v.get("blocks", 0)) + int(v.get("rejected_blocks", 0))
        if blocks != seen["blocks"]:
            seen.update(blocks=blocks, since=time.monotonic())
        idle = int(v.get("queued_blocks", 1)) == 0
        # all blocks in, or nothing new for 5 s with an empty queue (blocks were lost)
        return idle and (blocks >= total or time.monotonic() - seen["since"] > 5.0)
    spin_until(ident_done, 600)
    t_ident = time.monotonic() if int(status.get(ident, {}).get("blocks", 0)) >= total \
        else seen["since"]
    time.sleep(1.5)
    spin_until(lambda: False, 1.2)
    sim_status = dict(status.get("network_sim: simulation", {}))
    id_status = dict(status.get(ident, {}))
    sweep_status = dict(status.get("sweep_excitation: excitation", {}))
    for _name, p in procs:
        p.send_signal(2)
    for name, p in procs:
        try:
            p.wait(20)
        except subprocess.TimeoutExpired:
            p.kill()
        logs[name].close()
    node.destroy_node()
    rclpy.try_shutdown()

    from mcap.reader import make_reader
    recorded = {}
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        for cid, count in summary.statistics.channel_message_counts.items():
            recorded[summary.channels[cid].topic] = count
    t0, t1 = responses[0], responses[-1]
    sim_wall = t1 - t0
    ident_wall = t_ident - t0
    return {
        "periods": periods, "sample_seconds": duration, "blocks_published": total,
        "max_lead_blocks": lead,
        "blocks_received_by_observer": len(responses),
        "blocks_received_by_identifier": int(id_status.get("blocks", -1)),
        "identifier_rejected": int(id_status.get("rejected_blocks", -1)),
        "identifier_gaps": int(id_status.get("gaps", -1)),
        "blocks_recorded_force": recorded.get(f"{ns}/excitation/force", 0),
        "blocks_recorded_response": recorded.get(f"{ns}/response", 0),
        "estimates": int(id_status.get("estimates", -1)),
        "estimates_recorded": recorded.get(f"{ns}/order_estimate", 0),
        "fit_cpu_s": float(id_status.get("fit_cpu_s", "nan")),
        "sim_wall_s": sim_wall, "sim_blocks_per_s": (len(responses) - 1) / sim_wall,
        "sim_real_time_factor_in_graph": (len(responses) - 1) * 5.0 / sim_wall,
        "sim_step_real_time_factor_in_node": float(sim_status.get("sim_real_time_factor",
                                                                  "nan")),
        "identifier_wall_s": ident_wall,
        "end_to_end_blocks_per_s": total / ident_wall,
        "end_to_end_real_time_factor": duration / ident_wall,
        "sweep_blocks": int(sweep_status.get("blocks", -1)),
        "logs": str(tmp),
    }


def detection(env: dict, scenarios: list[str], repeats: int) -> list[dict]:
    rows = []
    for scenario in scenarios:
        for _ in range(repeats if scenario == "tree_spring" else 1):
            with tempfile.TemporaryDirectory(prefix="bench_demo_") as out:
                proc = subprocess.run([sys.executable, "-m", "fracmon_ros.cli", "demo", "--json",
                                       "--scenario", scenario, "--out", out],
                                      env=env, capture_output=True, text=True, timeout=300)
            if proc.returncode != 0 and not proc.stdout.strip().startswith("{"):
                rows.append({"scenario": scenario, "error": proc.stderr[-2000:]})
                continue
            s = json.loads(proc.stdout)
            a = s["alerts"][0] if s["alerts"] else {}
            rows.append({"scenario": scenario, "outcome": s["outcome"],
                         "kind": a.get("kind"), "order": a.get("order"),
                         "baseline_order": s["baseline_order"],
                         "detection_delay_s": s["detection_delay_s"],
                         "detection_delay_periods": s["detection_delay_periods"],
                         "detection_wall_delay_s": s["detection_wall_delay_s"],
                         "period_s": s["period_s"], "wall_time_s": s["wall_time_s"]})
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=float, default=30.0,
                        help="excitation periods pushed through the graph (default 30)")
    parser.add_argument("--lead", type=int, default=20, help="max_lead_blocks (default 20)")
    parser.add_argument("--repeats", type=int, default=3, help="default-demo repeats")
    parser.add_argument("--scenarios", nargs="*",
                        default=["tree_spring", "tree_damper", "ladder_spring", "no_damage"])
    args = parser.parse_args()
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(200 + os.getpid() % 33))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or \
        "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    load_before = os.getloadavg()[0]
    bare = bare_simulator(int(args.periods * 89.42 / 5))
    tp = throughput(env, args.periods, args.lead)
    det = detection(env, args.scenarios, args.repeats)
    payload = {"benchmark": "bench_graph", "ros_domain_id": env["ROS_DOMAIN_ID"],
               "loadavg_before": load_before, "loadavg_after": os.getloadavg()[0],
               "bare_simulator": bare, "throughput": tp, "detection": det}
    path = write_results("graph", payload)
    lost_id = tp["blocks_published"] - tp["blocks_received_by_identifier"]
    lost_bag = tp["blocks_published"] - tp["blocks_recorded_response"]
    print(f"7-layer tree, blocks of 500 samples (5 s of sample time), {args.periods:g} "
          f"excitation periods = {tp['blocks_published']} blocks, flow control "
          f"{args.lead} blocks ahead.\n")
    print("| stage | blocks/s | real-time factor |")
    print("|---|---:|---:|")
    print(f"| bare NetworkSimulator.step_block | {bare['blocks_per_s']:.0f} | "
          f"{bare['real_time_factor']:.0f} |")
    print(f"| network_sim node in the graph (response rate) | {tp['sim_blocks_per_s']:.0f} | "
          f"{tp['sim_real_time_factor_in_graph']:.0f} |")
    print(f"| end to end, through the identifier (fits: {tp['estimates']}) | "
          f"{tp['end_to_end_blocks_per_s']:.0f} | {tp['end_to_end_real_time_factor']:.0f} |")
    print(f"\nLoss: identifier {lost_id} of {tp['blocks_published']} blocks (rejected "
          f"{tp['identifier_rejected']}, gaps {tp['identifier_gaps']}); bag "
          f"{lost_bag} of {tp['blocks_published']} response blocks, "
          f"{tp['blocks_published'] - tp['blocks_recorded_force']} force blocks.  "
          f"network_sim's own CPU in step_block: real-time factor "
          f"{tp['sim_step_real_time_factor_in_node']:.0f}.  Fits: {tp['fit_cpu_s']:.1f} s CPU "
          f"for {tp['estimates']} estimates.\n")
    print("| scenario | outcome | kind | order | delay (sample s) | delay (periods) | "
          "delay (wall s) | demo wall s |")
    print("|---|---|---|---:|---:|---:|---:|---:|")

    def num(v, fmt):
        return "–" if v is None else format(v, fmt)
    for r in det:
        if "error" in r:
            print(f"| {r['scenario']} | error | | | | | | |")
            continue
        print(f"| {r['scenario']} | {r['outcome']} | {r['kind'] or 'none'} | "
              f"{num(r['order'], '.3f')} | {num(r['detection_delay_s'], '.1f')} | "
              f"{num(r['detection_delay_periods'], '.2f')} | "
              f"{num(r['detection_wall_delay_s'], '.2f')} | {r['wall_time_s']:.1f} |")
    print(f"\n(raw: `{path.relative_to(ROOT)}`)")
    ok = lost_id == 0 and lost_bag == 0
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
