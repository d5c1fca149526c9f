"""The graph across hosts: loss and latency against one host, a host unplugged, capacity.

Hosts are Linux network namespaces on one bridge (``fracmon_ros/testing/netns.py``, shared with the
test): Fast DDS over UDPv4 only, discovery by multicast on the subnet.  The namespaces share
this machine's 2 cores and its clock: what is measured is the network path (veths, a bridge,
UDP instead of shared memory), not more hardware.

1. **Loss and latency.**  One formation (``config/demo.yaml``: 25× real time, blocks of 500
   samples, bootstrap intervals) for 8 excitation periods, (a) on one host as a user starts it
   (root namespace, default transports: shared memory), (b) on one host with UDPv4 only,
   (c) on three hosts — sweep_excitation + network_sim, identifier, recorder.  Side by side:
   response blocks published / seen by the identifier / in the bag, the identifier's gaps,
   the blocks' transit time from network_sim to the identifier's host (reception time minus
   the DDS source timestamp, ``benchmarks/_transit.py``), the identifier's block-to-estimate
   latency (p50/p99), CPU of the identifier and the bytes the sim host sent.  A lossy link
   (``tc netem``) is tried and reported as unavailable when the kernel has no netem.
2. **A host unplugged.**  Three hosts; after the baseline the sim host's veth goes down for
   10 s: with the demo's blocks (5 a second: 50 in the outage, within the writer's history of
   100) and with blocks of 100 samples (25 a second: 250, beyond it).  Reported: the seconds
   the identifier was STALE, alerts (false alarms), blocks lost in the bag and by the
   identifier, what the recorder's loss record says.
3. **Capacity.**  ``N`` formations at 1× real time with one recorder, started five at a time;
   measured once every identifier has 3 estimates: 0 loss (bag and identifiers) and bounded
   lag (p99 block-to-estimate latency below one excitation period) — on one host as a user
   starts it (root namespace, localhost discovery, shared memory), on one host with multicast
   discovery (a namespace, UDPv4), and split over two hosts (the recorder on the first).
   CPU per formation (its three processes plus its share of the recorder, % of one core) and
   the extrapolation ``100 × cores / CPU per formation``.

Uses ``ROS_DOMAIN_ID`` from the environment (else 150 + pid mod 40).  Needs root (network
namespaces); without, the section says why and measures only what runs on one host.
``--only PART …`` measures some parts and keeps the others' results.  Prints a Markdown section,
writes
``benchmarks/results/hosts.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import json
import math
import os
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))
from _common import write_results  # noqa: E402
from _graph import bag_blocks, bag_loss_record, cpu_seconds, graph_env  # noqa: E402

from fracmon_ros.commands.demos.processes import (  # noqa: E402
    NodeProcess,
    config_dir,
    node_command,
    stop_nodes,
    write_overrides,
)
from fracmon_ros.testing.netns import Hosts, unavailable  # noqa: E402

CONFIG = config_dir() / "demo.yaml"
PERIOD = 89.42
"""Excitation period of config/demo.yaml (s of sample time)."""
NODES = ("identifier", "network_sim", "sweep_excitation")


# -- where processes run, and what /diagnostics said ------------------------------------------
class Place:
    """Where a run's processes go: the root namespace (``hosts`` None, ``env`` as given) or
    the hosts of a :class:`Hosts` (their UDPv4, subnet-discovery environment)."""

    def __init__(self, env: dict[str, str], hosts: Hosts | None = None) -> None:
        self.hosts = hosts
        self.env = env if hosts is None else Hosts.env(env)

    def argv(self, host: str, argv: Sequence[str]) -> list[str]:
        return list(map(str, argv)) if self.hosts is None else self.hosts.command(host, argv)


class DiagnosticsLog:
    """``/diagnostics`` as ``fracmon topic echo --json`` writes it to a file: per status the
    latest level, message and key-values, and the wall times of its level changes."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.offset = 0
        self.latest: dict[str, dict] = {}
        self.changes: dict[str, list[tuple[float, int]]] = {}

    def update(self) -> None:
        try:
            with open(self.path, "rb") as fh:
                fh.seek(self.offset)
                data = fh.read()
        except OSError:
            return
        end = data.rfind(b"\n") + 1
        self.offset += end
        now = time.monotonic()
        for line in data[:end].splitlines():
            try:
                msg = json.loads(line)
            except json.JSONDecodeError:
                continue
            for st in msg.get("status", []) if isinstance(msg, dict) else []:
                if not isinstance(st, dict) or not isinstance(st.get("values"), list):
                    continue  # (a truncated print)
                level = st["level"][0] if isinstance(st["level"], list) else int(st["level"])
                self.latest[st["name"]] = {"level": level, "message": st["message"],
                                           **{kv["key"]: kv["value"] for kv in st["values"]
                                              if isinstance(kv, dict)}}
                changes = self.changes.setdefault(st["name"], [])
                if not changes or changes[-1][1] != level:
                    changes.append((now, level))

    def value(self, name: str, key: str) -> float:
        try:
            return float(self.latest.get(name, {}).get(key, "nan"))
        except ValueError:
            return float("nan")

    def wait(self, predicate: Callable[[], bool], timeout: float, procs=()) -> bool:
        """Poll until ``predicate()`` (True) or ``timeout`` s (False); stops early when one of
        ``procs`` died."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.update()
            if predicate():
                return True
            if any(not p.alive() for p in procs):
                return False
            time.sleep(0.5)
        return False


class Graph:
    """Formations ``/f…`` (or one named one), one recorder, a ``/diagnostics`` log and
    optionally a transit probe, placed by a :class:`Place`; logs under ``out``."""

    started: list[NodeProcess] = []
    """Every process of every graph (:meth:`kill_all` when the benchmark stops early)."""

    def __init__(self, place: Place, out: Path, rec_host: str, overrides: Path,
                 probe: tuple[str, str] | None = None) -> None:
        self.place, self.out, self.overrides = place, out, overrides
        out.mkdir(parents=True, exist_ok=True)
        self.procs: list[NodeProcess] = []
        self.formations: list[str] = []
        fracmon = node_command("fracmon")
        echo = self._start("diagnostics/echo", rec_host,
                           [*fracmon, "topic", "echo", "/diagnostics", "--json",
                            "--full-length"])
        self.diag = DiagnosticsLog(echo.log_path)
        self.bag = out / "bag"
        self.recorder = self._start("recorder", rec_host, [
            *node_command("recorder"), "--ros-args", "-p", f"output:={self.bag}", "-p",
            "exclude:=^/rosout$"])
        self.transit_file = out / "transit.json"
        if probe is not None:
            host, ns = probe
            self._start("probe/transit", host, [
                sys.executable, str(HERE / "_transit.py"), str(self.transit_file),
                f"{ns}/response=fracmon_msgs/msg/SampleBlock"])

    def _start(self, name: str, host: str, argv: Sequence[str]) -> NodeProcess:
        proc = NodeProcess(name, self.place.argv(host, argv), self.place.env,
                           self.out / f"{name.replace('/', '_')}.log")
        self.procs.append(proc)
        Graph.started.append(proc)
        return proc

    @staticmethod
    def kill_all() -> None:
        """Kill what is still running of any graph (a run that failed half-way)."""
        for proc in Graph.started:
            if proc.alive():
                proc.popen.kill()
                proc.wait(5.0)

    def add_formation(self, ns: str, sim_host: str, ident_host: str) -> None:
        self.formations.append(ns)
        for name in NODES:
            self._start(f"{ns.strip('/')}/{name}", ident_host if name == "identifier"
                        else sim_host, [*node_command(name), "--ros-args", "--params-file",
                                        str(CONFIG), "--params-file", str(self.overrides),
                                        "-r", f"__ns:={ns}"])

    def nodes_up(self, formations: Sequence[str]) -> bool:
        return all(f"{ns}/{name}: " in " ".join(self.diag.latest) for ns in formations
                   for name in NODES)

    def status(self, ns: str, node: str) -> str:
        return next((n for n in self.diag.latest if n.startswith(f"{ns}/{node}: ")), "")

    def estimates(self, ns: str) -> float:
        return self.diag.value(self.status(ns, "identifier"), "estimates")

    def cpu(self) -> dict[str, float]:
        return {p.name: cpu_seconds(p.popen.pid) for p in self.procs}

    def stop(self) -> dict[str, int]:
        """Sweeps first; the final ``/diagnostics`` counts are taken 3 s later."""
        for p in self.procs:
            if p.kind == "sweep_excitation":
                p.interrupt()
        self.diag.wait(lambda: False, 3.0)
        return stop_nodes(self.procs, first=("sweep_excitation", "network_sim"))

    def rows(self) -> list[dict]:
        """Per formation: blocks published, seen by the identifier, in the bag, and the
        identifier's counters."""
        recorded = bag_blocks(self.bag)
        reported = bag_loss_record(self.bag)
        out = []
        for ns in self.formations:
            ident, sim = self.status(ns, "identifier"), self.status(ns, "network_sim")
            row = {"formation": ns, "published": self.diag.value(sim, "blocks"),
                   "in_bag": len(set(recorded.get(f"{ns}/response", []))),
                   "bag_reported_lost": reported.get(f"{ns}/response", {}).get("lost"),
                   "bag_reported_lost_samples":
                       reported.get(f"{ns}/response", {}).get("lost_samples")}
            for key in ("blocks", "gaps", "lost_samples", "dropped_blocks", "estimates",
                        "skipped_windows", "latency_p50_s", "latency_p99_s", "latency_max_s",
                        "lag_sample_s", "order"):
                row[key] = self.diag.value(ident, key)
            out.append(row)
        return out


def _overrides(out: Path, rtf: float, subscribers: int, response_subscribers: int,
               **sweep) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    return write_overrides(out / "overrides.yaml", {"sweep_excitation": {
        "real_time_factor": rtf, "min_subscribers": subscribers,
        "min_response_subscribers": response_subscribers, **sweep}})


def _percentiles(values: Sequence[float]) -> dict[str, float]:
    if not values:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan"), "n": 0}
    a = np.asarray(values)
    return {"p50": float(np.median(a)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max()), "n": int(a.size)}


# -- 1. loss and latency ----------------------------------------------------------------------
def one_formation(place: Place, out: Path, hosts: tuple[str, str, str], periods: float = 8.0,
                  netem: str | None = None) -> dict:
    """The demo formation for ``periods`` excitation periods, sim/ident/rec on ``hosts``."""
    sim_host, ident_host, rec_host = hosts
    ns = "/hx"
    if netem:
        if place.hosts is None:
            return {"unavailable": "netem needs a host of its own"}
        shaped = place.hosts.netem(sim_host, netem)
        if shaped is not None:
            return {"unavailable": shaped}
    overrides = _overrides(out, 25.0, 2, 3, duration=periods * PERIOD)
    graph = Graph(place, out, rec_host, overrides, probe=(ident_host, ns))
    before = place.hosts.counters(sim_host) if place.hosts is not None else None
    graph.add_formation(ns, sim_host, ident_host)
    start = time.monotonic()
    cpu0 = graph.cpu()
    sweep = graph.status
    finished = graph.diag.wait(lambda: graph.diag.latest.get(sweep(ns, "sweep_excitation"), {})
                               .get("message") == "excitation finished", 120 + periods * 4,
                               graph.procs)
    took = time.monotonic() - start
    # a busy identifier may still be working through its queue: not a loss, but reported
    caught_up = graph.diag.wait(lambda: graph.diag.value(sweep(ns, "identifier"), "blocks")
                                >= graph.diag.value(sweep(ns, "network_sim"), "blocks"), 60.0)
    behind_s = time.monotonic() - start - took
    cpu = {k: (v - cpu0[k]) / took for k, v in graph.cpu().items()}
    sent = (place.hosts.counters(sim_host)["tx_bytes"] - before["tx_bytes"]
            if before is not None else None)
    codes = graph.stop()
    row = graph.rows()[0]
    transit = json.loads(graph.transit_file.read_text()) if graph.transit_file.exists() else {}
    return {**row, "finished": finished, "exit_codes": codes, "caught_up": caught_up,
            "identifier_behind_s": behind_s,
            "transit_s": _percentiles(transit.get(f"{ns}/response", [])),
            "identifier_cpu_percent": 100 * cpu.get("hx/identifier", float("nan")),
            "sim_host_sent_mb": None if sent is None else sent / 1e6}


# -- 2. a host unplugged ----------------------------------------------------------------------
def outage(hosts: Hosts, env: dict, out: Path, block: int, seconds: float = 10.0) -> dict:
    """Three hosts; after the baseline the sim host is off the network for ``seconds``."""
    ns = "/hx"
    overrides = _overrides(out, 25.0, 2, 2, block_size=block)
    graph = Graph(Place(env, hosts), out, "rec", overrides)
    graph.add_formation(ns, "sim", "ident")
    ident = f"{ns}/identifier: fractional order"
    ok = graph.diag.wait(lambda: "baseline_order" in graph.diag.latest.get(ident, {}), 120,
                         graph.procs)
    before = int(graph.estimates(ns)) if ok else 0
    hosts.unplug("sim")
    unplugged = time.monotonic()
    try:
        graph.diag.wait(lambda: False, seconds)
    finally:
        hosts.plug("sim")
    plugged = time.monotonic()
    resumed = graph.diag.wait(lambda: graph.estimates(ns) >= before + 4, 60, graph.procs)
    codes = graph.stop()
    row = graph.rows()[0]
    changes = graph.diag.changes.get(ident, [])
    stale = [(t, lvl) for t, lvl in changes if t >= unplugged]
    stale_s = 0.0
    for (t, lvl), (t_next, _) in zip(stale, [*stale[1:], (time.monotonic(), -1)],
                                     strict=True):
        if lvl == 3:
            stale_s += t_next - t
    alerts = sum(1 for _ in _bag_messages(graph.bag, f"{ns}/damage_alert"))
    levels_after = sorted({lvl for t, lvl in changes if t >= plugged})
    return {**row, "block_size": block, "outage_s": plugged - unplugged,
            "baseline": ok, "resumed": resumed, "stale_s": stale_s,
            "levels_after_outage": levels_after, "alerts": alerts, "exit_codes": codes}


def _bag_messages(bag: Path, topic: str):
    from fracmon_ros.bagio.reader import BagReader

    with BagReader(bag) as reader:
        yield from reader.messages({topic})


# -- 3. capacity ------------------------------------------------------------------------------
def capacity(place: Place, out: Path, count: int, host_of: Callable[[int], str],
             rec_host: str, batch: int = 5, estimates: int = 3) -> dict:
    """``count`` formations at 1×, formation ``i`` on ``host_of(i)``, the recorder on
    ``rec_host``; measured until every identifier has ``estimates`` estimates."""
    overrides = _overrides(out, 1.0, 2, 2)
    graph = Graph(place, out, rec_host, overrides)
    names = [f"/f{i}" for i in range(count)]
    started = time.monotonic()
    up = True
    for first in range(0, count, batch):
        group = names[first:first + batch]
        for i, ns in enumerate(group, start=first):
            graph.add_formation(ns, host_of(i), host_of(i))
        up = graph.diag.wait(lambda g=group: graph.nodes_up(g), 90, graph.procs) and up
    startup = time.monotonic() - started

    def exciting() -> bool:
        return all(graph.diag.latest.get(graph.status(ns, "sweep_excitation"), {})
                   .get("message") == "exciting" for ns in names)
    all_exciting = graph.diag.wait(exciting, 120, graph.procs)
    t0, cpu0 = time.monotonic(), graph.cpu()
    done = graph.diag.wait(lambda: all(graph.estimates(ns) >= estimates for ns in names),
                           (2 + estimates / 4) * PERIOD + 60, graph.procs)
    took = time.monotonic() - t0
    cpu = {k: (v - cpu0[k]) / took for k, v in graph.cpu().items()}
    load = os.getloadavg()[0]
    graph.stop()
    rows = graph.rows()
    per_kind = {kind: 100 * float(np.nanmean([v for k, v in cpu.items()
                                               if k.endswith("/" + kind)]))
                for kind in NODES}
    per_kind["recorder"] = 100 * cpu["recorder"]
    per_kind["observer"] = 100 * cpu["diagnostics/echo"]
    per_formation = sum(per_kind[k] for k in NODES) + per_kind["recorder"] / count
    published = sum(max(0.0, r["published"]) for r in rows if r["published"] == r["published"])
    bag_lost = sum(max(0.0, r["published"] - r["in_bag"]) for r in rows
                   if r["published"] == r["published"])
    ident_lost = sum((r["lost_samples"] // 500 if r["lost_samples"] == r["lost_samples"] else 0)
                     + (r["dropped_blocks"] if r["dropped_blocks"] == r["dropped_blocks"]
                        else 0) for r in rows)
    p99 = [r["latency_p99_s"] for r in rows if r["latency_p99_s"] == r["latency_p99_s"]]
    worst = max(p99) if len(p99) == count else float("nan")
    ok = bool(done and published > 0 and bag_lost == 0 and ident_lost == 0
              and worst < PERIOD)
    return {"N": count, "nodes_up": up, "all_exciting": all_exciting, "done": done,
            "startup_s": startup, "measured_s": took, "published": published,
            "bag_lost": bag_lost, "identifier_lost_blocks": ident_lost,
            "latency_p99_s": worst,
            "skipped_windows": float(np.nansum([r["skipped_windows"] for r in rows])),
            "per_kind_cpu_percent": per_kind, "cpu_per_formation_percent": per_formation,
            "load_average": load, "ok": ok, "rows": rows}


def bisect(run: Callable[[int], dict], first: int, good: int, bad: int,
           budget: int) -> list[dict]:
    """Runs from ``first`` on, halving the interval between the largest count known to pass
    (``good``, 0: none) and the smallest known to fail (``bad``), for ``budget`` runs."""
    runs: list[dict] = []
    n = first
    while len(runs) < budget and bad - good > 1:
        result = run(n)
        runs.append(result)
        if result["ok"]:
            good = n
        else:
            bad = n
        n = (good + bad) // 2 if good else max(1, n // 2)
    return runs


# -- main -------------------------------------------------------------------------------------
def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs=2, default=(10, 24),
                        metavar=("LOW", "HIGH"), help="capacity bisection range: the first "
                        "run is at its middle")
    parser.add_argument("--runs", type=int, default=2, help="capacity runs per layout")
    parser.add_argument("--first", type=int, default=None, help="the first capacity count "
                        "(default: the middle of --counts)")
    parser.add_argument("--only", nargs="*", choices=PARTS, default=None, help="measure only "
                        "these parts, keeping the others of benchmarks/results/hosts.json")
    parser.add_argument("--repeats", type=int, default=2, help="runs of each one-formation "
                        "layout (interleaved)")
    parser.add_argument("--render", action="store_true", help="print the section of "
                        "benchmarks/results/hosts.json again, measuring nothing")
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, lambda signum, _frame: sys.exit(128 + signum))
    try:
        return _main(args)
    finally:
        Graph.kill_all()


PARTS = ("loss", "outage", "one_host", "one_host_subnet", "two_hosts")
"""``--only`` choices: the one-formation layouts, the outage, the capacity layouts."""


def _main(args: argparse.Namespace) -> int:
    results = HERE / "results" / "hosts.json"
    if args.render:
        print_section(json.loads(results.read_text()), results)
        return 0
    env = graph_env(150 + os.getpid() % 40)
    reason = unavailable()
    parts = set(args.only or PARTS)
    payload: dict = {}
    if args.only and results.exists():  # the parts not measured now are kept
        payload = json.loads(results.read_text())
        payload.pop("machine", None)
    payload.update({"netns": reason or "available", "cores": os.cpu_count()})

    def log(text: str) -> None:
        print(f"[hosts] {text}", file=sys.stderr, flush=True)
        write_results("hosts", payload)  # what is measured so far survives an interruption

    three = ("sim", "ident", "rec")
    netns_parts = {"outage", "one_host_subnet", "two_hosts"}
    with tempfile.TemporaryDirectory(prefix="bench_hosts_") as tmp:
        out = Path(tmp)
        if "loss" in parts:
            cases: dict[str, list] = {}
            payload["loss_latency"] = cases
            for k in range(args.repeats):  # interleaved: the machine's load changes meanwhile
                log(f"one host, default transports (#{k + 1})")
                cases.setdefault("one host (shared memory)", []).append(
                    one_formation(Place(env), out / f"shm{k}", ("h",) * 3))
                if reason is not None:
                    continue
                log(f"one host, UDPv4 (#{k + 1})")
                with Hosts(["h"]) as h:
                    cases.setdefault("one host (UDPv4)", []).append(
                        one_formation(Place(env, h), out / f"udp{k}", ("h",) * 3))
                log(f"three hosts (#{k + 1})")
                with Hosts(three) as h:
                    cases.setdefault("three hosts (UDPv4, bridge)", []).append(
                        one_formation(Place(env, h), out / f"three{k}", three))
            if reason is None:
                with Hosts(three) as h:
                    cases["three hosts, netem 5 ms 1 %"] = [one_formation(
                        Place(env, h), out / "netem", three, netem="delay 5ms loss 1%")]
        if reason is not None:
            parts -= netns_parts
        if "outage" in parts:
            payload["outage"] = []
            for block in (500, 100):
                log(f"outage, blocks of {block}")
                with Hosts(three) as h:
                    payload["outage"].append(outage(h, env, out / f"outage{block}", block))
        low, high = args.counts
        first = args.first or (low + high + 1) // 2
        for part, hosts_of in (("one_host", None), ("one_host_subnet", ["h"]),
                               ("two_hosts", ["h1", "h2"])):
            if part not in parts:
                continue
            runs: list[dict] = []
            payload[f"capacity_{part}"] = runs

            def run(n: int, part=part, hosts_of=hosts_of, runs=runs) -> dict:
                log(f"capacity: {n} formations, {part}")
                if hosts_of is None:
                    result = capacity(Place(env), out / f"{part}{n}", n, lambda i: "h", "h")
                else:
                    with Hosts(hosts_of) as h:
                        result = capacity(Place(env, h), out / f"{part}{n}", n,
                                          lambda i: hosts_of[i % len(hosts_of)], hosts_of[0])
                runs.append(result)
                return result
            # bench_load measured LOW formations at 1x with 0 loss (all started at once)
            bisect(run, first, low, high + 1, args.runs)
    path = write_results("hosts", payload)
    print_section(payload, path)
    return 0


def _f(value, fmt: str = ".2f") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return format(value, fmt)


def print_section(payload: dict, path: Path) -> None:
    if payload["netns"] != "available":
        print(f"Network namespaces are not available here ({payload['netns']}): only the "
              "one-host figures were measured.\n")
    print("One formation (`config/demo.yaml`, 25× real time, 8 excitation periods), side by "
          "side: on one host as started by a user (shared memory), on one host over UDPv4, on "
          "three hosts (sweep + simulator, identifier, recorder: network namespaces on a "
          "bridge, UDPv4, multicast discovery); the layouts take turns. Transit = reception at "
          "the identifier's host minus the DDS source timestamp (same clock); the identifier's "
          "blocks are counted once it has worked through its queue (done = seconds after the "
          "excitation ended); sent = bytes out of the sim host's veth (one host: its traffic "
          "stays on loopback).\n")
    print("| layout | blocks published / identifier / bag | gaps (identifier) | transit p50 / "
          "p99 / max (ms) | identifier latency p50 / p99 (s) | identifier done (s) | "
          "identifier CPU % | sent (MB) |")
    print("|---|---|---|---|---|---|---|---|")
    for label, r in [(f"{name}" + (f" #{k + 1}" if len(runs) > 1 else ""), r)
                     for name, runs in payload["loss_latency"].items()
                     for k, r in enumerate([runs] if isinstance(runs, dict) else runs)]:
        if "unavailable" in r:
            print(f"| {label} | not measured: {r['unavailable']} | | | | | | |")
            continue
        t = r["transit_s"]
        print(f"| {label} | {_f(r['published'], '.0f')} / {_f(r['blocks'], '.0f')} / "
              f"{r['in_bag']} | {_f(r['gaps'], '.0f')} | {_f(1e3 * t['p50'], '.1f')} / "
              f"{_f(1e3 * t['p99'], '.1f')} / {_f(1e3 * t['max'], '.1f')} | "
              f"{_f(r['latency_p50_s'])} / {_f(r['latency_p99_s'])} | "
              f"{_f(r.get('identifier_behind_s'), '.1f')} | "
              f"{_f(r['identifier_cpu_percent'], '.0f')} | {_f(r['sim_host_sent_mb'], '.1f')} |")
    if payload.get("outage"):
        print("\nThe sim host unplugged (bridge side of its veth down) for 10 s after the "
              "baseline, three hosts, 25× real time; the writers keep the last 100 blocks "
              "(`BLOCK_QOS`) for readers that are behind:\n")
        print("| blocks of | blocks in the outage | STALE (s) | levels after | alerts | lost in "
              "bag (recorder's record) | lost by identifier (blocks) | estimates after |")
        print("|---|---|---|---|---|---|---|---|")
        names = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
        for r in payload["outage"]:
            in_outage = r["outage_s"] * 25.0 / (r["block_size"] * 0.01)
            lost = max(0.0, r["published"] - r["in_bag"])
            print(f"| {r['block_size']} | {in_outage:.0f} | {r['stale_s']:.1f} | "
                  f"{', '.join(names.get(v, str(v)) for v in r['levels_after_outage'])} | "
                  f"{r['alerts']} | {lost:.0f} ({r['bag_reported_lost']}) | "
                  f"{_f(r['lost_samples'] / r['block_size'], '.0f')} | "
                  f"{'yes' if r['resumed'] else 'no'} |")
    for key, title in (
            ("capacity_one_host", "one host as a user starts it (root namespace, localhost "
                                  "discovery, shared memory)"),
            ("capacity_one_host_subnet", "one host with multicast discovery (one namespace, "
                                         "UDPv4)"),
            ("capacity_two_hosts", "two hosts (namespaces on a bridge, UDPv4, multicast "
                                   "discovery; formations alternate, the recorder on the "
                                   "first)")):
        runs = payload.get(key)
        if not runs:
            continue
        print(f"\nCapacity at 1× real time, {title}: formations started five at a time, "
              "measured until every identifier had 3 estimates (never started = sweeps still "
              "waiting for their subscribers when the measurement ended):\n")
        print("| N | processes | start-up (s) | measured (s) | never started | blocks published "
              "| lost in bag | lost by identifiers | p99 latency (s, worst) | CPU % identifier / "
              "sim / sweep / recorder / observer | CPU % per formation | load | ok |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in sorted(runs, key=lambda r: r["N"]):
            k = r["per_kind_cpu_percent"]
            idle = sum(1 for row in r["rows"] if not row["published"] > 0)
            print(f"| {r['N']} | {3 * r['N'] + 2} | {r['startup_s']:.0f} | "
                  f"{r['measured_s']:.0f} | {idle} | {r['published']:.0f} | "
                  f"{r['bag_lost']:.0f} | {r['identifier_lost_blocks']:.0f} | "
                  f"{_f(r['latency_p99_s'])} | {k['identifier']:.1f} / "
                  f"{k['network_sim']:.1f} / {k['sweep_excitation']:.1f} / "
                  f"{k['recorder']:.1f} / {k['observer']:.1f} | "
                  f"{r['cpu_per_formation_percent']:.1f} | {r['load_average']:.1f} | "
                  f"{'yes' if r['ok'] else 'no'} |")
        good = [r for r in runs if r["ok"]]
        if not good:
            print("\nNo count measured passed (0 loss and bounded lag).")
        else:
            best = max(good, key=lambda r: r["N"])
            cores = payload["cores"]
            tried = max(r["N"] for r in runs)
            more = " (the largest count tried: the limit is higher)" if best["N"] == tried else ""
            print(f"\nLargest N measured with 0 loss and bounded lag: **{best['N']}**{more}; at "
                  f"{best['cpu_per_formation_percent']:.1f} % of one core per formation, "
                  f"{cores} cores would carry about "
                  f"{100 * cores / best['cpu_per_formation_percent']:.0f} by CPU alone.")
    if payload.get("capacity_one_host"):
        print("\nWith `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (what `fracmon demo`, the tests "
              "and `bench_load` use), rmw_fastrtps switches multicast off and announces each "
              "participant to the first 32 participant ports of 127.0.0.1 only "
              "(`maxInitialPeersRange` 32): two processes of one domain whose participant ids "
              "are both 32 or more never discover each other. A formation is 3 processes, so "
              "about 10 formations (plus a recorder and an observer) is where sweeps start "
              "waiting forever for their simulator or recorder — why `bench_load`'s 20 "
              "formations never published a block. It is a discovery limit, not a CPU one: "
              "multicast discovery (`SUBNET`) or an XML profile with a larger "
              "`maxInitialPeersRange` lifts it.")
    if payload.get("capacity_two_hosts"):
        print("\nThe two hosts are namespaces of this one machine: they share its "
              f"{payload['cores']} cores, so splitting the formations over them adds no CPU; "
              "the figure shows what the network path costs, and the CPU per formation is "
              "what extrapolates to real hosts (cores / CPU per formation each).")
    print(f"\nRaw results: `{path.relative_to(ROOT)}`.")


if __name__ == "__main__":
    raise SystemExit(main())
