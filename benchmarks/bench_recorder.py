"""Recorder under load: formations recorded without silent loss, and the recorder's capacity.

1. **Formations.**  ``N`` namespaces ``/f0 … /f<N-1>``, each with network_sim, sweep_excitation
   and identifier started from ``config/demo.yaml`` (the demo's rate: 100× real time, blocks of
   500 samples), plus one recorder for the whole graph, for ``--seconds`` of wall time.  Then
   the sweeps stop, and per formation the response blocks the simulator published (its
   ``/diagnostics`` ``blocks`` count) are compared with those in the bag (read back with
   ``mcap``), next to the loss the recorder itself reported (``fracmon.loss`` custom data in
   the bag).  The sweeps start as soon as their simulator listens; with
   ``--wait-for-recorder`` they also wait for the recorder's subscriptions
   (``min_subscribers: 2``, ``min_response_subscribers: 2``, what ``fracmon demo`` does for its
   one formation); ``--both`` runs both.
2. **Capacity.**  A publisher process (``--topics`` SampleBlock topics of ``--samples`` samples,
   reliable, keep-last 100) publishes at increasing rates for a few seconds each; the recorder
   records them and its bag is checked (messages in the bag = messages published, 0 loss).
   Reported: the highest rate (messages/s, MB/s) recorded with 0 loss, against the raw ``mcap``
   writer (``mcap.writer.Writer``, same chunk size, same serialized messages, no ROS at all)
   on this machine in the same run.

3. **Fleet** (``--fleet N``, alone: ``--skip-formations --skip-capacity``).  The topics of
   ``N`` formations as bench_capacity's fleet publishes them (``_fleet_load.py``: per formation
   force and response blocks of 500 samples, ``--fleet-rate`` blocks/s each, an excitation plan,
   an estimate per 18.3 s, an alert topic, 3 nodes' ``/diagnostics`` at 1 Hz), from one
   process, recorded by two recorders side by side: this tree's and the ``--baseline``
   revision's (its ``fracmon_ros`` package extracted by ``git archive`` into a temporary
   directory and run by this venv's interpreter).  Reported per recorder: CPU % of one core over
   ``--fleet-seconds`` after the subscriptions are matched, peak RSS, and, after the load
   stops, the blocks published against those in its bag and the loss it reported.

Uses ``ROS_DOMAIN_ID`` from the environment, else 200 + pid mod 33; discovery on localhost.
Prints a Markdown section, writes ``benchmarks/results/recorder.json`` (``recorder_fleet.json``
for the fleet comparison alone).
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import json
import os
import signal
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


def formations(env: dict[str, str], count: int, seconds: float, out: Path,
               recorder_args: list[str], wait_for_recorder: bool = False) -> dict:
    """Run ``count`` demo formations and one recorder for ``seconds``; count what got lost.
    ``wait_for_recorder``: each sweep_excitation starts only once the recorder is subscribed
    to its force and response topics (as ``fracmon demo`` does for its one formation)."""
    bag = out / "bag"
    extra: list[str] = []
    if wait_for_recorder:
        overrides = out / "wait_for_recorder.yaml"
        overrides.write_text("/**/sweep_excitation:\n  ros__parameters:\n"
                             "    min_subscribers: 2\n    min_response_subscribers: 2\n")
        extra = ["--params-file", str(overrides)]
    procs: list[NodeProcess] = []
    watch = DiagnosticsWatch("bench_recorder_watch")
    rec = NodeProcess("recorder", [*node_command("recorder"), "--ros-args", "-p",
                                   f"output:={bag}", *recorder_args], env, out / "recorder.log")
    watch.spin(2.0)
    for i in range(count):
        for name in ("identifier", "network_sim", "sweep_excitation"):
            procs.append(NodeProcess(f"{name}_{i}", [
                *node_command(name), "--ros-args", "--params-file", str(CONFIG),
                *(extra if name == "sweep_excitation" else []),
                "-r", f"__ns:=/f{i}"], env, out / f"{name}_{i}.log"))
    start = time.monotonic()
    load = []
    while time.monotonic() - start < seconds:
        watch.spin(5.0)
        load.append(os.getloadavg()[0])
        print(f"[recorder] formations: {time.monotonic() - start:.0f} s", file=sys.stderr,
              flush=True)
    for p in procs:
        if p.name.startswith("sweep_excitation"):
            p.interrupt()
    watch.spin(4.0)  # simulators answer what is queued, their diagnostics catch up
    for p in procs:
        p.interrupt()
    for p in procs:
        p.wait(20)
    watch.spin(1.5)
    rec_status = {k: v for k, v in watch.status.items() if "/recorder:" in k}
    rec_level = {k: v for k, v in watch.levels.items() if "/recorder:" in k}
    code = rec.stop(60)
    watch.close()
    try:
        recorded = bag_blocks(bag)
        reported = bag_loss_record(bag)
    except Exception as exc:  # the recorder did not finish its bag: say so in the table
        print(f"[recorder] bag unreadable ({exc}); recorder exit {code}", file=sys.stderr)
        recorded, reported = {}, {}
    rows = []
    for i in range(count):
        topic = f"/f{i}/response"
        published = int(watch.status.get(f"/f{i}/network_sim: simulation", {}).get("blocks", -1))
        seqs = recorded.get(topic, [])
        rows.append({"formation": f"/f{i}", "published": published, "recorded": len(seqs),
                     "recorded_distinct": len(set(seqs)),
                     "max_sequence": max(seqs) if seqs else -1,
                     "reported_lost": int(reported.get(topic, {}).get("lost", -1)),
                     "reported_before_start": int(reported.get(topic, {}).get("before_start",
                                                                              -1))})
    return {"formations": count, "seconds": seconds, "recorder_exit": code,
            "wait_for_recorder": wait_for_recorder,
            "load_average": load, "rows": rows, "recorder_status": rec_status,
            "recorder_level": rec_level, "out": str(out)}


PUBLISHER = ROOT / "test" / "helpers" / "block_publisher.py"


def _wait_line(path: Path, needle: str, timeout: float) -> str | None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for line in path.read_text(errors="replace").splitlines():
            if needle in line:
                return line
        time.sleep(0.1)
    return None


def record_step(env: dict[str, str], out: Path, topics: int, samples: int, rate: float,
                seconds: float) -> dict:
    """One recorder and one block_publisher at ``rate`` rounds/s (0 = flat out)."""
    bag = out / "bag"
    rec = NodeProcess("recorder", [*node_command("recorder"), "--ros-args", "-p",
                                   f"output:={bag}", "-p", "discovery_period:=0.1"], env,
                      out / "recorder.log")
    count = int(rate * seconds) if rate > 0 else int(2000 * seconds / topics)
    pub = NodeProcess("block_publisher", [
        sys.executable, str(PUBLISHER), "--prefix", "/cap", "--topics", str(topics),
        "--count", str(count), "--samples", str(samples), "--rate", str(rate)], env,
        out / "publisher.log")
    ready = _wait_line(out / "publisher.log", '"ready"', 60)
    cpu0 = cpu_seconds(rec.popen.pid) if ready else float("nan")
    line = _wait_line(out / "publisher.log", '"done"', 60 + seconds * 3)
    time.sleep(1.0)  # the recorder takes what is still queued
    cpu = cpu_seconds(rec.popen.pid) - cpu0  # recording only, not start-up
    rec_code = rec.stop(60)
    pub.stop(10)
    if line is None:
        return {"rate": rate, "error": pub.tail()}
    done = json.loads(line)
    published = sum(done["published"].values())
    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as fh:
        summary = make_reader(fh).get_summary()
        recorded = sum(n for cid, n in summary.statistics.channel_message_counts.items()
                       if summary.channels[cid].topic.startswith("/cap/"))
    import yaml

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    loss = json.loads(meta.get("custom_data", {}).get("fracmon.loss", "{}"))
    reported = sum(v["lost"] + v["before_start"] for k, v in loss.items()
                   if k.startswith("/cap/"))
    per_s = published / done["seconds"]
    return {"rate": rate, "topics": topics, "published": published, "recorded": recorded,
            "reported_missing": reported, "seconds": done["seconds"],
            "messages_per_s": per_s, "message_bytes": done["message_bytes"],
            "mb_per_s": per_s * done["message_bytes"] / 1e6,
            "recorder_cpu_s": cpu, "recorder_exit": rec_code}


def raw_writers(topics: int, samples: int, messages: int, out: Path) -> dict:
    """The same serialized block written ``messages`` times by the raw ``mcap`` writer and by
    our :class:`~fracmon_ros.bagio.BagWriter` (no ROS in either)."""
    import numpy as np
    from fracmon_msgs.msg import SampleBlock
    from mcap.writer import CompressionType, Writer
    from rclpy.serialization import serialize_message

    from fracmon_ros.bagio import BagWriter, TypeDefinitions

    msg = SampleBlock(sample_period=0.01, force=np.linspace(0.0, 1.0, samples),
                      force_name="F_in", force_unit="N", source="block_publisher")
    msg.header.frame_id = "load"
    data = serialize_message(msg)
    definition = TypeDefinitions().definition("fracmon_msgs/msg/SampleBlock")
    t0 = time.perf_counter()
    with open(out / "raw.mcap", "wb") as fh:
        writer = Writer(fh, chunk_size=2**20, compression=CompressionType.NONE)
        writer.start("ros2", "bench")
        schema = writer.register_schema("fracmon_msgs/msg/SampleBlock", "ros2msg",
                                        definition.text.encode())
        channels = [writer.register_channel(f"/cap/t{i}", "cdr", schema)
                    for i in range(topics)]
        for k in range(messages):
            now = time.time_ns()
            writer.add_message(channels[k % topics], now, data, now)
        writer.finish()
    raw = time.perf_counter() - t0
    t0 = time.perf_counter()
    bag = BagWriter(out / "ours")
    bag.open()
    recorded = [bag.add_topic(f"/cap/t{i}", definition, typename="fracmon_msgs/msg/SampleBlock")
                for i in range(topics)]
    for k in range(messages):
        bag.write(recorded[k % topics], time.time_ns(), data)
    bag.close()
    ours = time.perf_counter() - t0
    mb = len(data) / 1e6
    return {"messages": messages, "message_bytes": len(data),
            "mcap_messages_per_s": messages / raw, "mcap_mb_per_s": messages / raw * mb,
            "bagwriter_messages_per_s": messages / ours,
            "bagwriter_mb_per_s": messages / ours * mb}


def capacity(env: dict[str, str], out: Path, topics: int, samples: int, rates: list[float],
             seconds: float) -> dict:
    steps = []
    for rate in rates:
        step_dir = out / f"cap_{rate:g}"
        step_dir.mkdir()
        steps.append(record_step(env, step_dir, topics, samples, rate, seconds))
        print(f"[recorder] capacity {rate:g}/s per topic: {steps[-1]}", file=sys.stderr,
              flush=True)
    n = max((s.get("published", 0) for s in steps), default=0) or 10000
    return {"steps": steps, "raw": raw_writers(topics, samples, n, out)}


FLEET_LOAD = Path(__file__).resolve().parent / "_fleet_load.py"
BASELINE_RUNNER = """import sys
root = sys.argv[1]
sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f)]
sys.path.insert(0, root)
sys.argv = ['recorder', *sys.argv[2:]]
import fracmon_ros.blas
from fracmon_ros.nodes.recorder import main
assert main.__code__.co_filename.startswith(root), main.__code__.co_filename
sys.exit(main())
"""
"""Runs the recorder of a ``fracmon_ros`` tree at ``argv[1]`` instead of the installed
(editable) one."""


def baseline_tree(rev: str, out: Path) -> tuple[Path, str]:
    """``fracmon_ros`` of git revision ``rev`` extracted under ``out``; (root, full hash)."""
    import subprocess
    import tarfile

    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", rev], check=True,
                            capture_output=True, text=True).stdout.strip()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "fracmon_ros"],
                             check=True, capture_output=True).stdout
    import io

    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(out, filter="data")
    return out, commit


def _bag_counts(bag: Path) -> dict[str, int]:
    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as fh:
        summary = make_reader(fh).get_summary()
    return {summary.channels[cid].topic: n
            for cid, n in summary.statistics.channel_message_counts.items()}


def fleet(env: dict[str, str], out: Path, formations: int, seconds: float, rate: float,
          baseline: str) -> dict:
    """The fleet's topics recorded by this tree's recorder and the baseline's, side by side."""
    root, commit = baseline_tree(baseline, out / "baseline")
    args = ["-p", "exclude:=/rosout", "-p", "queue_depth:=1000"]
    recorders = {
        "new": NodeProcess("recorder_new", [
            *node_command("recorder"), "--ros-args", "-p", f"output:={out / 'bag_new'}",
            *args, "-r", "__node:=recorder_new"], env, out / "recorder_new.log"),
        "old": NodeProcess("recorder_old", [
            sys.executable, "-c", BASELINE_RUNNER, str(root), "--ros-args", "-p",
            f"output:={out / 'bag_old'}", *args, "-r", "__node:=recorder_old"], env,
            out / "recorder_old.log")}
    load = NodeProcess("fleet_load", [
        sys.executable, str(FLEET_LOAD), "--formations", str(formations), "--block-rate",
        str(rate), "--wait-subscribers", "2", "--timeout", "300"], env, out / "fleet_load.log")
    ready = _wait_line(out / "fleet_load.log", '"ready"', 320)
    if ready is None:
        raise RuntimeError(f"fleet load not matched: {load.tail()}")
    time.sleep(5.0)  # the recorders subscribe to the topics without a block publisher
    pids = {k: r.popen.pid for k, r in recorders.items()}
    cpu0 = {k: cpu_seconds(pid) for k, pid in pids.items()}
    t0, loads, rss = time.monotonic(), [], dict.fromkeys(pids, 0.0)
    while time.monotonic() - t0 < seconds:
        time.sleep(min(5.0, max(0.0, seconds - (time.monotonic() - t0))))
        loads.append(os.getloadavg()[0])
        rss = {k: max(rss[k], rss_mb(pid)) for k, pid in pids.items()}
        print(f"[recorder] fleet: {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)
    wall = time.monotonic() - t0
    cpu = {k: cpu_seconds(pid) - cpu0[k] for k, pid in pids.items()}
    load.interrupt()
    done = _wait_line(out / "fleet_load.log", '"done"', 30)
    load.wait(10)
    time.sleep(2.0)  # the recorders take what is still queued
    codes = {k: r.stop(60) for k, r in recorders.items()}
    published = json.loads(done)["published"] if done else {}
    blocks = {t: n for t, n in published.items() if t.endswith(("/response", "/force"))}
    runs = {}
    for k in recorders:
        bag = out / f"bag_{k}"
        try:
            counts, reported = _bag_counts(bag), bag_loss_record(bag)
        except Exception as exc:  # the recorder did not finish its bag: say so in the table
            print(f"[recorder] {k}: bag unreadable ({exc})", file=sys.stderr)
            counts, reported = {}, {}
        runs[k] = {
            "cpu_s": cpu[k], "cpu_percent": 100 * cpu[k] / wall, "rss_mb": rss[k],
            "exit": codes[k], "topics": len(counts),
            "blocks_published": sum(blocks.values()),
            "blocks_in_bag": sum(counts.get(t, 0) for t in blocks),
            "blocks_reported_missing": sum(int(reported.get(t, {}).get("lost", 0))
                                           + int(reported.get(t, {}).get("before_start", 0))
                                           for t in blocks),
            "diagnostics_in_bag": counts.get("/diagnostics", 0),
            "diagnostics_reported_lost": int(reported.get("/diagnostics", {}).get("lost", -1))}
    return {"formations": formations, "block_rate": rate, "seconds": wall,
            "baseline": commit, "load_average": loads, "recorders": runs, "out": str(out)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formations", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=40.0)
    parser.add_argument("--recorder-arg", action="append", default=[],
                        help="extra recorder --ros-args (e.g. -p queue_depth:=10)")
    parser.add_argument("--topics", type=int, default=10, help="capacity: topics")
    parser.add_argument("--samples", type=int, default=500, help="capacity: samples per block")
    parser.add_argument("--rates", type=float, nargs="*", default=[20, 100, 200, 400, 0],
                        help="capacity: blocks/s per topic, 0 = as fast as the publisher goes")
    parser.add_argument("--step-seconds", type=float, default=3.0)
    parser.add_argument("--skip-capacity", action="store_true")
    parser.add_argument("--skip-formations", action="store_true")
    parser.add_argument("--wait-for-recorder", action="store_true",
                        help="formations: the sweeps wait for the recorder's subscriptions")
    parser.add_argument("--fleet", type=int, default=0, metavar="N",
                        help="fleet: N formations' topics, this recorder against --baseline's")
    parser.add_argument("--fleet-seconds", type=float, default=60.0)
    parser.add_argument("--fleet-rate", type=float, default=1.0,
                        help="fleet: blocks/s per block topic")
    parser.add_argument("--baseline", default="main",
                        help="fleet: git revision of the recorder to compare with")
    parser.add_argument("--both", action="store_true",
                        help="formations: one run without waiting, one with")
    args = parser.parse_args()
    env = graph_env(200 + os.getpid() % 33)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    out = Path(tempfile.mkdtemp(prefix="bench_recorder_"))
    payload: dict = {"benchmark": "bench_recorder", "ros_domain_id": env["ROS_DOMAIN_ID"]}
    if not args.skip_formations:
        extra = [a for arg in args.recorder_arg for a in arg.split()]
        modes = [False, True] if args.both else [args.wait_for_recorder]
        payload["formations"] = []
        for wait in modes:
            run_dir = out / ("formations_wait" if wait else "formations")
            run_dir.mkdir()
            payload["formations"].append(formations(env, args.formations, args.seconds,
                                                    run_dir, extra, wait))
    if not args.skip_capacity:
        cap_dir = out / "capacity"
        cap_dir.mkdir()
        payload["capacity"] = capacity(env, cap_dir, args.topics, args.samples, args.rates,
                                       args.step_seconds)
    if args.fleet:
        fleet_dir = out / "fleet"
        fleet_dir.mkdir()
        payload["fleet"] = fleet(env, fleet_dir, args.fleet, args.fleet_seconds,
                                 args.fleet_rate, args.baseline)
    # the fleet comparison alone goes to a file of its own (recorder.json keeps the others)
    alone = args.fleet and args.skip_formations and args.skip_capacity
    path = write_results("recorder_fleet" if alone else "recorder", payload)
    print_section(payload, path)
    return 0


def _demo_rate() -> float:
    """sweep_excitation's real_time_factor in ``config/demo.yaml``."""
    import yaml

    params = yaml.safe_load(CONFIG.read_text()).get("/**/sweep_excitation", {})
    return float(params.get("ros__parameters", {}).get("real_time_factor", float("nan")))


def print_section(payload: dict, path: Path) -> None:
    """The Markdown section of BENCHMARKS.md."""
    runs = payload.get("formations", [])
    if runs:
        first = runs[0]
        loads = [max(f["load_average"]) for f in runs if f["load_average"]]
        print(f"**Formations**: {first['formations']} namespaces × (network_sim + "
              f"sweep_excitation + identifier, `config/demo.yaml`: {_demo_rate():g}× real time)"
              " and one "
              f"recorder, {first['seconds']:g} s of wall time per run; peak load average "
              f"{max(loads, default=float('nan')):.0f} on {os.cpu_count()} cores.  Response "
              "blocks per formation: published (network_sim's count) against the bag (`mcap`) "
              "and the recorder's own report (`fracmon.loss`: before its first block + lost "
              "while recording).\n")
        print("| run | published | in the bag | missing | reported missing | "
              "formations with missing blocks |")
        print("|---|---:|---:|---:|---:|---:|")
        for form in runs:
            rows = form["rows"]
            published = sum(r["published"] for r in rows)
            recorded = sum(r["recorded"] for r in rows)
            reported = sum(max(0, r["reported_lost"]) + max(0, r["reported_before_start"])
                           for r in rows)
            how = ("sweeps wait for the recorder's subscriptions" if form["wait_for_recorder"]
                   else "sweeps start without the recorder")
            print(f"| {how} | {published} | {recorded} | {published - recorded} "
                  f"({100 * (published - recorded) / max(published, 1):.0f} %) | {reported} | "
                  f"{sum(r['published'] > r['recorded'] for r in rows)} of {len(rows)} |")
        print()
    cap = payload.get("capacity")
    if cap:
        steps = [s for s in cap["steps"] if "error" not in s]
        size = steps[0]["message_bytes"] if steps else 0
        print(f"**Capacity**: one publisher process, {steps[0]['topics'] if steps else 0} "
              f"SampleBlock topics ({size} B per message), reliable keep-last 100, a few "
              "seconds per rate; recorder (rclpy, raw subscriptions, rosbags MCAP writer) "
              "against the writers alone on the same messages.\n")
        print("| rate asked (blocks/s per topic) | messages/s | MB/s | in the bag | missing | "
              "reported missing | recorder CPU per recorded message (µs, idle work included) |")
        print("|---|---:|---:|---:|---:|---:|---:|")
        for s in steps:
            asked = "as fast as possible" if s["rate"] == 0 else f"{s['rate']:g}"
            cpu_us = 1e6 * s["recorder_cpu_s"] / max(s["recorded"], 1)
            print(f"| {asked} | {s['messages_per_s']:.0f} | {s['mb_per_s']:.1f} | "
                  f"{s['recorded']} | {s['published'] - s['recorded']} | "
                  f"{s['reported_missing']} | {cpu_us:.0f} |")
        clean = [s for s in steps if s["published"] == s["recorded"]]
        best = max(clean, key=lambda s: s["messages_per_s"]) if clean else None
        raw = cap["raw"]
        print("\n| writer | messages/s | MB/s |")
        print("|---|---:|---:|")
        if best:
            print(f"| recorder, highest rate with 0 loss | {best['messages_per_s']:.0f} | "
                  f"{best['mb_per_s']:.1f} |")
        print(f"| BagWriter alone (rosbags MCAP, no ROS) | {raw['bagwriter_messages_per_s']:.0f}"
              f" | {raw['bagwriter_mb_per_s']:.1f} |")
        print(f"| raw `mcap` writer | {raw['mcap_messages_per_s']:.0f} | "
              f"{raw['mcap_mb_per_s']:.1f} |")
    fl = payload.get("fleet")
    if fl:
        loads = fl["load_average"]
        print(f"**Fleet**: {fl['formations']} formations' topics (`_fleet_load.py`: "
              f"{2 * fl['formations']} block topics at {fl['block_rate']:g} block/s, "
              f"{3 * fl['formations']} nodes' /diagnostics at 1 Hz), two recorders side by side "
              f"for {fl['seconds']:.0f} s; load average {min(loads):.1f}–{max(loads):.1f} on "
              f"{os.cpu_count()} cores.\n")
        print("| recorder | CPU % of a core | RSS (MB) | topics | blocks published | in the bag "
              "| reported missing | /diagnostics in the bag | /diagnostics reported lost |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
        for k, label in (("old", f"baseline {fl['baseline'][:7]}"), ("new", "this tree")):
            r = fl["recorders"][k]
            print(f"| {label} | {r['cpu_percent']:.1f} | {r['rss_mb']:.0f} | {r['topics']} | "
                  f"{r['blocks_published']} | {r['blocks_in_bag']} | "
                  f"{r['blocks_reported_missing']} | {r['diagnostics_in_bag']} | "
                  f"{r['diagnostics_reported_lost']} |")
    print(f"\n(raw: `{path.relative_to(ROOT)}`)")


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    raise SystemExit(main())
