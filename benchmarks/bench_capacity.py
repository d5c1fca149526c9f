"""Fleet capacity: a process per node against formation hosts, multicast discovery against a
Fast DDS Discovery Server, at 1× real time.

Each point runs in a network namespace of its own (``fracmon_ros/testing/netns.py``: one host, its
``eth0`` on a bridge, multicast routed), so that no other process of the machine shares its
discovery and its UDP counters (``/proc/net/snmp`` of the namespace) count only its traffic.
Data between processes goes by shared memory (Fast DDS's default transports), so the UDP
datagrams are discovery and other metatraffic.

A point is ``LAYOUT:N:DISCOVERY`` — ``node`` (every node its own process) or ``hK`` (K formation
hosts, formation i on host 1 + (i-1) mod K; ``hKe`` the same with the EventsExecutor (which a host
with identifiers refuses since 2026-12-24: its ``e`` rows were ``SystemError`` loops), ``hKs``
with each host's windows spread over half a period by longer discards, as ``fracmon demo``
spread them before (:func:`spread_discards`), ``hKsb`` that with blocks of 1 s instead of 5 s,
:data:`SHORT_BLOCK`, ``hKsd`` spread by staggering the sweeps' starts
(``formations.spread_starts``) over half a period, ``hKsdf`` over a whole one, as the demo
spreads them now; a ``t`` flag, e.g. ``h2sdft``, runs the hosts with a worker thread and a
``/diagnostics`` publisher per node, as before the hosts shared them, an ``n`` flag gives
formation K the noise seed K, a ``c`` flag counts the staggered starts from the host's start
(``start_delay_from: process``), an ``o`` flag has the hosts stagger them themselves
(``spread_starts``) instead of the params file, an ``a`` flag has blocks of a fifth of the period,
:data:`PERIOD_BLOCK`); N
formations ``/f1 … /fN``; ``subnet`` (multicast), ``localhost`` (127.0.0.1 only, at most about
32 processes) or ``server`` (a discovery server in the namespace, every process its client; the
observer and the recorder super clients). The formations are ``config/demo.yaml``'s tree with a
shorter excitation (16 lines 10^-0.3 … 10^1.6 rad/s: an 18.3 s period, so that the first
estimate — after one discarded and one measured period — can come within a minute at 1×) and one
estimate per period (``hops: 1``: about the rate of the demo's four per 89 s period); one
recorder records everything but ``/rosout``; ``fracmon topic echo /diagnostics`` is the
observer.

Measured: start-up (launch → every formation's node on ``/diagnostics``, → every formation's
first estimate), CPU % of one core per formation (all processes but the observer, over the
measured periods), total RSS, UDP datagrams (start-up, and per second while measuring), blocks
lost (published by the simulators − in the bag; the identifiers' gaps and dropped blocks),
identifier latency p50/p99 (block to estimate, wall s; the worst formation's), skipped windows,
and the detection delay after a spring at 10 % in three formations (sample time from the damage
to the first alert in the bag, in excitation periods). ``ok``: every formation estimated,
nothing lost, p99 ≤ 2 s, start-up ≤ 60 s.

    .venv/bin/python benchmarks/bench_capacity.py h2:10:subnet h2:10:server node:10:subnet
    .venv/bin/python benchmarks/bench_capacity.py --render

Results accumulate in ``benchmarks/results/capacity.json`` (a point measured again replaces its
row); the Markdown section is printed from all of them.  ``--base COMMIT`` runs each point with
that commit's ``fracmon_ros`` first (``git archive``, as below), then with this code: the base
rows go to ``benchmarks/results/capacity_base.json``, for the prose's side-by-side figures:

    .venv/bin/python benchmarks/bench_capacity.py --base ba9d0dd h2sdfn:100:server

``--busy FRACTION`` runs each point beside a busy loop taking that fraction of one core (the
margin a slower or shared machine leaves); those runs go to ``capacity_runs.json`` only, marked
so, not to the point's row:

    .venv/bin/python benchmarks/bench_capacity.py --busy 0.6 --base 9560fcd h2sdfnca:100:server

**Start-up only** (``--startup``): each point is measured until every formation's first
estimate, then stopped; the phases (launch → every node on ``/diagnostics`` → every sweep
exciting → the first and the last formation's first estimate) go to
``benchmarks/results/fleet_startup.json``, with ``--base COMMIT`` running the whole graph with
that commit's ``fracmon_ros`` (``git archive`` first on ``PYTHONPATH``, as
``bench_startup.py``) and ``--rounds R`` alternating base and this code R times, so that both
see the same machine load:

    .venv/bin/python benchmarks/bench_capacity.py --startup --base 496db0a --rounds 2 h2:100:server
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import check_code, code_at, write_results  # noqa: E402
from _graph import graph_env, rss_mb  # noqa: E402
from bench_hosts import CONFIG, DiagnosticsLog, Graph, Place  # noqa: E402

from fracmon_ros.commands.demos.discovery import DiscoveryServer  # noqa: E402
from fracmon_ros.commands.demos.formations import spread_starts  # noqa: E402
from fracmon_ros.commands.demos.processes import node_command, write_overrides  # noqa: E402
from fracmon_ros.testing.netns import Hosts, unavailable  # noqa: E402

PERIOD = 18.3
"""Excitation period of the benchmark's multisine (s of sample time = wall s at 1×)."""
DAMAGED = 3
"""Formations that get a spring at 10 % after their first estimates."""
P99_GOAL, STARTUP_GOAL = 2.0, 60.0
HOPS = 1
"""Estimates per period."""
DEMO_BLOCK, SHORT_BLOCK, PERIOD_BLOCK = 500, 100, 366
"""Samples per block (0.01 s each): ``config/demo.yaml``'s (5 s at 1×), the ``b`` layouts'
(1 s), and the ``a`` layouts' (a fifth of the 1830-sample period: every window, one period
after one discarded, ends with a block instead of up to 5 s before its block's end).  Every
sweep starts when its subscribers are there, so the fleet's blocks arrive together,
and a window completes only with a block: 5 s blocks may gather the spread windows of a host
into groups fitted one after another (at N = 50 on 2 hosts an estimate's 0.16 s of CPU took
1.8 s of wall time, the latency), which the ``b`` layouts test."""
SETTLE = 3
"""The identifiers' ``baseline_settle``: one discarded 18.3 s period leaves a third of the
tree's start transient (16 s time constant) in the first window, whose biased estimates made
a baseline every healthy formation alarmed from (``test/core/online/test_baseline_settle.py``);
the rows measured before 2026-12-24 03:30 had none."""
RESULTS = HERE / "results" / "capacity.json"
STARTUP_RESULTS = HERE / "results" / "fleet_startup.json"
RUNS_RESULTS = HERE / "results" / "capacity_runs.json"
"""Every whole run of this code, kept (``capacity.json`` keeps a point's latest run only): the
table of runs that "Fleet capacity" ends with."""
BASE_RESULTS = HERE / "results" / "capacity_base.json"
"""Whole runs of an earlier commit (``--base``), each measured just before this code's run of
the same point: the side-by-side rows the prose of "Fleet capacity" compares with."""


def _flags(layout: str) -> str:
    """The letters after ``hK`` (``"sdf"`` of ``h2sdf``); none for ``node``."""
    return "" if layout == "node" else layout.lstrip("h0123456789")


def _layout(layout: str) -> tuple[int, str, bool]:
    """``node`` or ``hK[e][s]`` → host processes (0: a process per node), executor, spread."""
    if layout == "node":
        return 0, "single", False
    flags = _flags(layout)
    return (int(layout[1:len(layout) - len(flags)]), "events" if "e" in flags else "single",
            "s" in flags)


def _starts(layout: str) -> bool:
    """Whether ``layout`` spreads its windows by delaying the sweeps (the ``d`` flag,
    ``spread_starts``) rather than by the identifiers' discards (``spread_discards``)."""
    return "d" in _flags(layout)


def _spread(layout: str) -> float:
    """The ``d`` layouts' spread in periods: a whole one (one hop, as the demo spreads them)
    with the ``f`` flag, else half a period (as the demo did until 2026-12-24 03:30)."""
    return 1.0 if "f" in _flags(layout) else 0.5


def _block(layout: str) -> int:
    """Samples per block of ``layout``: :data:`SHORT_BLOCK` with the ``b`` flag,
    :data:`PERIOD_BLOCK` with the ``a`` flag."""
    flags = _flags(layout)
    return SHORT_BLOCK if "b" in flags else PERIOD_BLOCK if "a" in flags else DEMO_BLOCK


def _common_clock(layout: str) -> bool:
    """The ``c`` flag: the staggered sweeps count their delays from their host's start
    (``start_delay_from: process``), not from their subscribers being there, so the spread runs
    while the host creates its nodes."""
    return "c" in _flags(layout)


def _own_stagger(layout: str) -> bool:
    """The ``o`` flag: the hosts stagger their sweeps themselves (their ``spread_starts``, as
    every host since 2026-12-24 does, e.g. in ``fleet.launch.xml``: over one hop, at most
    a period, from the host's start), not from the params file's delays (the ``d``/``f``/``c``
    flags say what that spread is)."""
    return "o" in _flags(layout)


def _unshared(layout: str) -> bool:
    """The ``t`` flag: the hosts as before 2026-12-24 05:10 — a worker thread and a
    ``/diagnostics`` publisher per hosted node (``worker_threads`` 0, ``shared_diagnostics``
    false) instead of a lane per kind and the host's one array."""
    return "t" in _flags(layout)


def _seeded(layout: str) -> bool:
    """The ``n`` flag: formation K's simulator has noise seed K (as ``config/fleet.yaml``'s
    copies do), not ``config/demo.yaml``'s seed 1 for all: independent windows, whose estimate
    costs are not in step."""
    return "n" in _flags(layout)


def _host_args(layout: str) -> list[str]:
    """The host parameters of ``layout`` beyond formations and executor: the host's own
    stagger (``spread_starts``, since 2026-12-24) off unless the ``o`` flag says so, so that
    each layout's starts are the params file's (:func:`_overrides`), the same for a base
    commit's hosts, which lack it."""
    own = [] if _own_stagger(layout) else ["-p", "spread_starts:=false"]
    if not _unshared(layout):
        return own
    return [*own, "-p", "worker_threads:=0", "-p", "shared_diagnostics:=false"]


def _label(r: dict) -> str:
    """``2 hosts (EventsExecutor, windows spread)``, ``process per node``."""
    if r["layout"] == "node":
        return "process per node"
    _, executor, spread = _layout(r["layout"])
    notes = (["EventsExecutor"] * (executor == "events") + ["windows spread"] * spread
             + ["1 s blocks"] * (_block(r["layout"]) == SHORT_BLOCK)
             + ["blocks of a fifth of a period"] * (_block(r["layout"]) == PERIOD_BLOCK)
             + ["sweeps staggered"] * _starts(r["layout"])
             + ["over a whole period"] * (_spread(r["layout"]) == 1.0)
             + ["from the host's start"] * _common_clock(r["layout"])
             + ["by the hosts themselves"] * _own_stagger(r["layout"])
             + ["a thread and an array per node"] * _unshared(r["layout"])
             + ["a noise seed per formation"] * _seeded(r["layout"]))
    return f"{r['hosts']} hosts" + (f" ({', '.join(notes)})" if notes else "")


def spread_discards(hosted: list[list[str]], hops: int, discard: float) -> dict[str, float]:
    """What ``fracmon demo`` did before it staggered the sweeps (``spread_starts``), kept as
    the ``s`` layouts' spread to compare with: formation j (from 0) of a host's n discards
    ``j·s/n`` periods more, ``s`` = one hop but at most half a period; namespace →
    ``discard_periods``.  Its windows' ends are spread, but not the blocks that complete them."""
    return {ns: round(discard + j * min(1.0 / hops, 0.5) / len(host), 6)
            for host in hosted for j, ns in enumerate(host)}


def _overrides(out: Path, spread: list[list[str]] | None = None,
               block: int = DEMO_BLOCK, starts: bool = False,
               most: float = 1.0, seeds: list[str] | None = None,
               common_clock: bool = False) -> Path:
    """The benchmark's settings over ``config/demo.yaml``'s, blocks of ``block`` samples; with
    ``spread`` (the formations of each host), each host's windows spread as the demo spreads
    them (at one estimate per period, over half a period: :func:`spread_discards`, or with
    ``starts`` the sweeps' ``spread_starts``, counted from the host's start with
    ``common_clock``); with ``seeds`` (namespaces ``/fK``), formation K's noise seed K."""
    import yaml

    out.mkdir(parents=True, exist_ok=True)
    path = write_overrides(out / "overrides.yaml", {
        "sweep_excitation": {"real_time_factor": 1.0, "block_size": block, "min_subscribers": 2,
                             "min_response_subscribers": 2, "band_low": -0.3,
                             "band_high": 1.6, "n_lines": 16},
        "identifier": {"hops": HOPS, "baseline_settle": SETTLE}})
    if not (spread or seeds):
        return path
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    if spread and starts:
        origin = "process" if common_clock else "subscribers"
        for ns, delay in spread_starts(spread, hops=HOPS, period=PERIOD, most=most).items():
            data[f"{ns}/sweep_excitation"] = {"ros__parameters": {
                "start_delay": delay, "start_delay_from": origin}}
    elif spread:
        discard = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))["/**/identifier"][
            "ros__parameters"]["discard_periods"]
        for ns, periods in spread_discards(spread, hops=HOPS, discard=discard).items():
            data[f"{ns}/identifier"] = {"ros__parameters": {"discard_periods": periods}}
    for ns in seeds or []:
        data[f"{ns}/network_sim"] = {"ros__parameters": {"seed": int(ns.lstrip("/f"))}}
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


class FleetGraph(Graph):
    """:class:`bench_hosts.Graph` with formations in formation hosts too."""

    def add_hosts(self, formations: list[str], hosts: int, where: str,
                  executor: str = "single", extra: list[str] | None = None) -> None:
        self.formations += formations
        for k in range(1, hosts + 1):
            mine = ",".join(hosted(formations, hosts)[k - 1])
            self._start(f"host{k}", where, [
                *node_command("formation_host"), "--ros-args", "--params-file", str(CONFIG),
                "--params-file", str(self.overrides), "-r", f"__node:=host{k}",
                "-p", f"formations:=[{mine}]", "-p", f"executor:={executor}", *(extra or [])])


def hosted(formations: list[str], hosts: int) -> list[list[str]]:
    """The formations of each host: formation i on host 1 + (i-1) mod ``hosts``."""
    return [formations[k::hosts] for k in range(hosts)]


def _udp(hosts: Hosts, host: str) -> dict[str, int]:
    text = subprocess.run(hosts.command(host, ["cat", "/proc/net/snmp"]), capture_output=True,
                          text=True, check=True).stdout
    head, values = [line.split()[1:] for line in text.splitlines() if line.startswith("Udp:")]
    row = dict(zip(head, map(int, values), strict=True))
    return {"in": row["InDatagrams"], "out": row["OutDatagrams"]}


def _detection_delays(bag: Path, applied: dict[str, float]) -> dict[str, float | None]:
    """Sample seconds from the damage (``damage_applied_at``) to the first alert in the bag."""
    from fracmon_msgs.msg import DamageAlert
    from rclpy.serialization import deserialize_message

    from fracmon_ros.bagio.reader import BagReader

    first: dict[str, float] = {}
    with BagReader(bag) as reader:
        for topic, _, data in reader.messages({f"{ns}/damage_alert" for ns in applied}):
            ns = topic.name.rsplit("/", 1)[0]
            t = float(deserialize_message(data, DamageAlert).detection_sample_time)
            first[ns] = min(first.get(ns, t), t)
    return {ns: (first[ns] - at if ns in first and at == at else None)
            for ns, at in applied.items()}


def _redetect(row: dict, kept: Path) -> None:
    """``row``'s detection delays again, from the bag and ``/diagnostics`` log kept in
    ``kept``."""
    diag = DiagnosticsLog(kept / "diagnostics_echo.log")
    diag.update()
    applied = {ns: diag.value(f"{ns}/network_sim: simulation", "damage_applied_at")
               for ns in row["detection_delay_s"]}
    delays = _detection_delays(kept / "bag", applied)
    row["detection_delay_s"] = delays
    row["detection_delay_periods"] = {k: None if v is None else v / PERIOD
                                      for k, v in delays.items()}


def _first_times(graph: FleetGraph, names: list[str], seen: dict[str, float],
                 t0: float) -> bool:
    """Note when each formation's first estimate was first seen; whether all have one."""
    for ns in names:
        if ns not in seen and graph.estimates(ns) >= 1:
            seen[ns] = time.monotonic() - t0
    return len(seen) == len(names)


def _exciting(graph: FleetGraph, names: list[str]) -> bool:
    return all(graph.diag.latest.get(graph.status(ns, "sweep_excitation"), {}).get("message")
               in ("exciting", "excitation finished") for ns in names)


def point(spec: str, out: Path, startup_only: bool = False,
          pythonpath: Path | None = None) -> dict:
    layout, count_text, discovery = spec.split(":")
    count = int(count_text)
    hosts_n, executor, spread = _layout(layout)
    names = [f"/f{i}" for i in range(1, count + 1)]
    out.mkdir(parents=True, exist_ok=True)
    env = graph_env(150 + os.getpid() % 40)
    env.pop("ROS_DISCOVERY_SERVER", None)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    with Hosts(["h"]) as hosts:
        place = Place(env, hosts)
        place.env.pop("FASTDDS_BUILTIN_TRANSPORTS", None)  # data by shared memory
        server = None
        if discovery == "localhost":
            place.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        elif discovery == "server":
            server = DiscoveryServer(address=hosts.addresses["h"], port=11811,
                                     log=out / "discovery_server.log",
                                     prefix=hosts.command("h", [])).start()
            place.env["ROS_DISCOVERY_SERVER"] = server.locator
        udp0 = _udp(hosts, "h")
        t0 = time.monotonic()
        # the observer and the recorder see the whole graph: super clients of the server
        place.env["ROS_SUPER_CLIENT"] = "TRUE" if server else "FALSE"
        graph = FleetGraph(place, out, "h", _overrides(
            out, hosted(names, hosts_n) if spread and not _own_stagger(layout) else None,
            _block(layout), _starts(layout),
            _spread(layout), names if _seeded(layout) else None, _common_clock(layout)))
        place.env.pop("ROS_SUPER_CLIENT")
        try:
            if hosts_n:
                graph.add_hosts(names, hosts_n, "h", executor, _host_args(layout))
            else:
                for ns in names:
                    graph.add_formation(ns, "h", "h")
            diag: DiagnosticsLog = graph.diag
            up = diag.wait(lambda: graph.nodes_up(names), 240, graph.procs)
            t_up = time.monotonic() - t0
            seen: dict[str, float] = {}
            exciting = diag.wait(lambda: _first_times(graph, names, seen, t0) or
                                 _exciting(graph, names), 240, graph.procs)
            t_exciting = time.monotonic() - t0
            first = diag.wait(lambda: _first_times(graph, names, seen, t0),
                              240 + 2 * PERIOD, graph.procs)
            t_first = time.monotonic() - t0
            if startup_only:
                load = os.getloadavg()
                graph.stop()
                times = sorted(seen.values())
                return {"point": spec, "nodes_up": up, "startup_nodes_s": t_up,
                        "all_exciting": exciting, "startup_exciting_s": t_exciting,
                        "all_estimated": first, "startup_first_estimate_s": t_first,
                        "first_estimate_earliest_s": times[0] if times else None,
                        "first_estimate_median_s": times[len(times) // 2] if times else None,
                        "formations_estimated": len(seen),
                        "load_average": load, "finished": time.strftime("%Y-%m-%d %H:%M")}
            udp1 = _udp(hosts, "h")
            cpu0, m0 = graph.cpu(), time.monotonic()
            diag.wait(lambda: False, 2 * PERIOD)
            damaged = names[:: max(1, count // DAMAGED)][:DAMAGED]
            diag.wait(lambda: all(np.isfinite(diag.value(graph.status(ns, "identifier"),
                                                         "baseline_order"))
                                  for ns in damaged), 6 * PERIOD, graph.procs)
            injected = {}
            for ns in damaged:
                for _attempt in range(3):  # a loaded host may not answer within 5 s
                    done = subprocess.run(place.argv("h", [
                        *node_command("fracmon"), "param", "set", f"{ns}/network_sim",
                        "damage", "spring:1:1=0.1"]),
                        env={**place.env, "ROS_SUPER_CLIENT": "TRUE"}, capture_output=True,
                        text=True, timeout=60, check=False)
                    if done.returncode == 0:
                        break
                if done.returncode == 0:
                    injected[ns] = time.monotonic()
                else:
                    print(f"bench_capacity: {spec}: param set {ns}: {done.stderr.strip()}",
                          file=sys.stderr)
            damaged = list(injected)

            def alerted(ns: str) -> bool:  # an active alert: its kind on the status
                return "kind" in diag.latest.get(graph.status(ns, "identifier"), {})
            diag.wait(lambda: all(alerted(ns) for ns in damaged), 6 * PERIOD)
            took = time.monotonic() - m0
            cpu = {k: (v - cpu0[k]) / took for k, v in graph.cpu().items()}
            rss = {p.name: rss_mb(p.popen.pid) for p in graph.procs}
            udp2 = _udp(hosts, "h")
            load = os.getloadavg()[0]
            applied = {ns: diag.value(graph.status(ns, "network_sim"), "damage_applied_at")
                       for ns in damaged}
            graph.stop()
            rows = graph.rows()
            delays = _detection_delays(graph.bag, applied)
        finally:
            Graph.kill_all()
            if server is not None:
                server.stop()
    work = {k: v for k, v in cpu.items() if k != "diagnostics/echo"}
    by_kind: dict[str, list[float]] = {}
    for name, value in work.items():
        by_kind.setdefault("host" if name.startswith("host") else name.rsplit("/", 1)[-1],
                           []).append(100 * value)

    def total(key: str) -> float:
        return float(np.nansum([r[key] for r in rows]))
    published = total("published")
    bag_lost = float(np.nansum([max(0.0, r["published"] - r["in_bag"]) for r in rows]))
    ident_lost = total("lost_samples") // 500 + total("dropped_blocks")  # blocks of 500
    p50 = [r["latency_p50_s"] for r in rows]
    p99 = [r["latency_p99_s"] for r in rows]
    worst99 = float(np.nanmax(p99)) if np.isfinite(p99).any() else float("nan")
    estimated = sum(1 for r in rows if r["estimates"] >= 1)
    ok = bool(first and estimated == count and bag_lost == 0 and ident_lost == 0
              and worst99 <= P99_GOAL and t_first <= STARTUP_GOAL)
    return {
        "point": spec, "layout": layout, "hosts": hosts_n, "N": count, "discovery": discovery,
        "processes": len(work), "nodes_up": up, "startup_nodes_s": t_up,
        "all_estimated": first, "startup_first_estimate_s": t_first,
        "formations_estimated": estimated, "measured_s": took,
        "cpu_per_formation_percent": 100 * sum(work.values()) / count,
        "cpu_percent_by_kind": {k: float(np.mean(v)) for k, v in by_kind.items()},
        "rss_total_mb": float(np.nansum([v for k, v in rss.items()
                                         if k != "diagnostics/echo"])),
        "udp_startup_datagrams": (udp1["in"] - udp0["in"]) + (udp1["out"] - udp0["out"]),
        "udp_per_s": ((udp2["in"] - udp1["in"]) + (udp2["out"] - udp1["out"])) / took,
        "published": published, "bag_lost": bag_lost, "identifier_lost_blocks": ident_lost,
        "latency_p50_s": float(np.nanmedian(p50)) if np.isfinite(p50).any() else float("nan"),
        "latency_p99_worst_s": worst99, "skipped_windows": total("skipped_windows"),
        "detection_delay_s": delays,
        "detection_delay_periods": {k: (None if v is None else v / PERIOD)
                                    for k, v in delays.items()},
        "load_average": load, "ok": ok, "finished": time.strftime("%Y-%m-%d %H:%M"),
    }


def _f(value, fmt: str = ".1f") -> str:
    return "—" if value is None or value != value else format(value, fmt)


def print_section(rows: list[dict]) -> None:
    print(f"1× real time, {PERIOD} s excitation period, one estimate per period; each point in "
          "its own network namespace (data by shared memory, so the UDP datagrams are discovery "
          "and metatraffic); points measured one after another, each row with the time it ended "
          "and the load average then (the machine is shared by other sessions: 2 cores).\n")
    print("| layout | N | discovery | processes | nodes up (s) | first estimates (s) | "
          "CPU % / formation | RSS total (MB) | UDP datagrams start-up / per s | "
          "blocks published / lost bag / lost identifiers | latency p50 / p99 worst (s) | "
          "skipped windows | detection (periods) | load | measured | ok |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    key = {"node": 0}
    for r in sorted(rows, key=lambda r: (key.get(r["layout"], r["hosts"]), r["N"],
                                         r["discovery"])):
        layout = _label(r)
        det = ", ".join(_f(v, ".2f") for v in r["detection_delay_periods"].values())
        first = _f(r["startup_first_estimate_s"], ".0f") + (
            "" if r["all_estimated"] else f" ({r['formations_estimated']}/{r['N']} only)")
        print(f"| {layout} | {r['N']} | {r['discovery']} | {r['processes']} | "
              f"{_f(r['startup_nodes_s'], '.0f')} | {first} | "
              f"{_f(r['cpu_per_formation_percent'])} | {_f(r['rss_total_mb'], '.0f')} | "
              f"{r['udp_startup_datagrams']} / {_f(r['udp_per_s'], '.0f')} | "
              f"{_f(r['published'], '.0f')} / {_f(r['bag_lost'], '.0f')} / "
              f"{_f(r['identifier_lost_blocks'], '.0f')} | {_f(r['latency_p50_s'], '.2f')} / "
              f"{_f(r['latency_p99_worst_s'], '.2f')} | {_f(r['skipped_windows'], '.0f')} | "
              f"{det} | {_f(r['load_average'])} | {r.get('finished', '—')} | "
              f"{'yes' if r['ok'] else 'no'} |")
    print()
    _ratios(rows)
    layouts: dict[str, list[dict]] = {}
    for r in rows:
        layouts.setdefault(f"{r['layout']} ({r['discovery']})", []).append(r)
    print(f"Bounded lag: the worst formation's p99 latency below one excitation period of wall "
          f"time ({PERIOD} s: every estimate is of the current period), every formation "
          f"estimating; the goal (p99 ≤ {P99_GOAL:g} s, start-up ≤ {STARTUP_GOAL:g} s) is the "
          f"ok column.\n")
    for _name, rs in sorted(layouts.items()):
        good = [r["N"] for r in rs if _bounded(r)]
        goal = [r["N"] for r in rs if r["ok"]]
        label = f"{_label(rs[0])} ({rs[0]['discovery']})"
        tried = ", ".join(str(r["N"]) for r in sorted(rs, key=lambda r: r["N"]))
        print(f"- {label} (N tried: {tried}): Largest N measured with 0 loss and bounded lag: "
              f"**{max(good) if good else 0}**; the goal met at "
              f"{', '.join(map(str, sorted(goal))) or 'none'}")
    print()


def _bounded(r: dict) -> bool:
    return bool(r["all_estimated"] and r["bag_lost"] == 0 and r["identifier_lost_blocks"] == 0
                and r["latency_p99_worst_s"] < PERIOD)


def _ratios(rows: list[dict]) -> None:
    """Process per node against formation hosts at the same N and discovery, where both ran."""
    by = {(r["layout"], r["N"], r["discovery"]): r for r in rows}
    for (layout, count, disc), node in sorted(by.items()):
        if layout != "node":
            continue
        for other in ("h2", "h4", "h1"):
            host = by.get((other, count, disc))
            if host is None:
                continue
            print(f"At N = {count} ({disc}), {host['hosts']} formation hosts against a process "
                  f"per node: RSS {host['rss_total_mb']:.0f} vs {node['rss_total_mb']:.0f} MB "
                  f"({node['rss_total_mb'] / host['rss_total_mb']:.1f}× less), UDP datagrams at "
                  f"start-up {host['udp_startup_datagrams']} vs "
                  f"{node['udp_startup_datagrams']} "
                  f"({node['udp_startup_datagrams'] / max(1, host['udp_startup_datagrams']):.0f}×"
                  f" fewer), CPU per formation {host['cpu_per_formation_percent']:.1f} vs "
                  f"{node['cpu_per_formation_percent']:.1f} % of a core, every node up after "
                  f"{host['startup_nodes_s']:.0f} vs {node['startup_nodes_s']:.0f} s.\n")
            break
    for (layout, count, disc), server in sorted(by.items()):
        multi = by.get((layout, count, "subnet"))
        if disc == "server" and multi is not None:
            print(f"{layout} at N = {count}: discovery server against multicast: "
                  f"{server['udp_per_s']:.0f} vs {multi['udp_per_s']:.0f} UDP datagrams/s "
                  f"while running, {server['udp_startup_datagrams']} vs "
                  f"{multi['udp_startup_datagrams']} at start-up.\n")


def _base_tree(base: str, tmp: Path) -> Path:
    """``base``'s ``fracmon_ros`` unpacked under ``tmp``, checked to be what children import."""
    tree = code_at(base, tmp / "base")
    check_code(tree, {**os.environ, "PYTHONPATH": str(tree)}, tmp)
    return tree


def _this_code() -> str:
    """``this code (<short HEAD>)``, with ``+`` when the code (not the results) has changes
    not committed."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(HERE.parent), *args], capture_output=True,
                              text=True, check=False).stdout.strip()
    head = git("rev-parse", "--short", "HEAD") or "?"
    changed = git("status", "--porcelain", "--untracked-files=no", "--", "fracmon_ros",
                  "benchmarks/*.py", "config", "launch", "msg_defs")
    return f"this code ({head}{'+' if changed else ''})"


def print_runs(runs: list[dict]) -> None:
    """The table of every kept run (:data:`RUNS_RESULTS`), by point, then in time."""
    if not runs:
        return
    print("Every whole run kept (`benchmarks/results/capacity_runs.json`; the table above has "
          "each point's latest):\n")
    print("| point | code | measured | CPU % / formation | first estimates (s) | "
          "latency p50 / p99 worst (s) | lost bag / identifiers | ok |")
    print("|---|---|---|---|---|---|---|---|")
    for r in sorted(runs, key=lambda r: (r["point"], r.get("finished", ""))):
        code = r.get("code", "—") + (f", beside a busy loop of {r['busy']:.0%} of a core"
                                     if r.get("busy") else "")
        print(f"| {r['point']} | {code} | {r.get('finished', '—')} | "
              f"{_f(r['cpu_per_formation_percent'], '.2f')} | "
              f"{_f(r['startup_first_estimate_s'], '.1f')} | {_f(r['latency_p50_s'], '.2f')} / "
              f"{_f(r['latency_p99_worst_s'], '.2f')} | {_f(r['bag_lost'], '.0f')} / "
              f"{_f(r['identifier_lost_blocks'], '.0f')} | {'yes' if r['ok'] else 'no'} |")
    print()


def startup(points: list[str], base: str | None, rounds: int, out: Path | None) -> int:
    """``--startup``: each point's start-up phases, base and this code alternating."""
    import tempfile

    rows = _rows(STARTUP_RESULTS)
    with tempfile.TemporaryDirectory(prefix="bench_capacity_") as tmp:
        codes: dict[str, Path | None] = {_this_code(): None}
        if base is not None:
            codes = {base: _base_tree(base, Path(tmp)), **codes}
        for r in range(rounds):
            for spec in points:
                for code, tree in codes.items():
                    name = re.sub(r"[^\w.-]+", "_", f"{spec}_{code}_{r}")
                    where = (out or Path(tmp)) / name
                    row = {**point(spec, where, True, tree), "code": code, "round": r}
                    print(json.dumps(row), file=sys.stderr, flush=True)
                    rows.append(row)
                    write_results("fleet_startup", {"rows": rows})
    print_startup(rows)
    return 0


def print_startup(rows: list[dict]) -> None:
    print("| point | code | nodes up (s) | every sweep exciting (s) | first estimates: first / "
          "median / every formation (s) | load | measured |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        last = _f(r["startup_first_estimate_s"], ".0f") + (
            "" if r["all_estimated"] else f" ({r['formations_estimated']} only)")
        print(f"| {r['point']} | {r['code']} | {_f(r['startup_nodes_s'], '.0f')} | "
              f"{_f(r['startup_exciting_s'], '.0f')} | "
              f"{_f(r['first_estimate_earliest_s'], '.0f')} / "
              f"{_f(r['first_estimate_median_s'], '.0f')} / {last} | "
              f"{_f(r['load_average'][0])} | {r['finished']} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("points", nargs="*", help="LAYOUT:N:DISCOVERY, e.g. h2:25:server")
    parser.add_argument("--render", action="store_true", help="print the section only")
    parser.add_argument("--out", type=Path, default=None, help="keep each point's logs and "
                        "bag under OUT/<point> (default: a temporary directory)")
    parser.add_argument("--startup", action="store_true", help="measure start-up only "
                        "(to every formation's first estimate), into fleet_startup.json")
    parser.add_argument("--base", default=None, help="also run the graph with this commit's "
                        "fracmon_ros first (with --startup: alternating with this code); the "
                        "whole runs' base rows go to capacity_base.json")
    parser.add_argument("--rounds", type=int, default=1, help="with --startup: runs per code")
    parser.add_argument("--busy", type=float, default=0.0, metavar="FRACTION",
                        help="run each point beside a busy loop taking this fraction of one "
                             "core (a slower machine's margin); such runs go to the kept runs "
                             "only, not to the point's row")
    parser.add_argument("--redetect", type=Path, default=None, metavar="OUT",
                        help="recompute the detection delays of the points kept under OUT "
                             "(their bags and /diagnostics logs), measuring nothing")
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, lambda signum, _frame: sys.exit(128 + signum))
    rows = _rows(RESULTS)
    if args.points:
        reason = unavailable()
        if reason is not None:
            print(f"bench_capacity: network namespaces unavailable: {reason}", file=sys.stderr)
            return 1
    if args.redetect is not None:
        for row in rows:
            kept = args.redetect / row["point"].replace(":", "_")
            if kept.is_dir():
                _redetect(row, kept)
        write_results("capacity", {"rows": rows})
    if args.startup:
        return startup(args.points, args.base, args.rounds, args.out)
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bench_capacity_") as tmp:
        base_tree = _base_tree(args.base, Path(tmp)) if args.base is not None else None
        beside = {"busy": args.busy} if args.busy > 0 else {}
        for spec in args.points:
            name = spec.replace(":", "_")
            if base_tree is not None:  # side by side: the base first, then this code
                with busy_loop(args.busy):
                    row = {**point(spec, (args.out or Path(tmp)) / f"{name}_base", False,
                                   base_tree), "code": args.base, **beside}
                print(json.dumps(row, default=str), file=sys.stderr, flush=True)
                _append(BASE_RESULTS, row)
            with busy_loop(args.busy):
                row = {**point(spec, (args.out or Path(tmp)) / name), "code": _this_code(),
                       **beside}
            print(json.dumps(row, default=str), file=sys.stderr, flush=True)
            if not beside:
                rows = [r for r in rows if r["point"] != spec] + [row]
                write_results("capacity", {"rows": rows})
            _append(RUNS_RESULTS, row)
    print_section(rows)
    print_runs(_rows(RUNS_RESULTS))
    return 0


BUSY_LOOP = """
import sys, time
share = float(sys.argv[1])
while True:
    t0 = time.monotonic()
    while time.monotonic() - t0 < 0.1 * share:
        pass
    time.sleep(max(0.0, 0.1 - (time.monotonic() - t0)))
"""
"""``--busy``: busy for ``share`` of every 0.1 s, asleep the rest."""


@contextmanager
def busy_loop(share: float) -> Iterator[None]:
    """A process taking ``share`` of one core (:data:`BUSY_LOOP`) while the block runs
    (nothing for ``share`` 0)."""
    if share <= 0:
        yield
        return
    loop = subprocess.Popen([sys.executable, "-c", BUSY_LOOP, str(share)])
    try:
        yield
    finally:
        loop.kill()
        loop.wait()


def _rows(path: Path) -> list[dict]:
    """The rows of the results file ``path`` (none before its first run)."""
    return json.loads(path.read_text())["rows"] if path.exists() else []


def _append(path: Path, row: dict) -> None:
    """``row`` after the rows already in the results file ``path``."""
    write_results(path.stem, {"rows": _rows(path) + [row]})


if __name__ == "__main__":
    sys.exit(main())
