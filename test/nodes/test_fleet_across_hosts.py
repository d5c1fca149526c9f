"""A fleet over four hosts through a Fast DDS Discovery Server: one host unplugged for 10 s,
then its formation host killed and started again (what ``respawn`` does in fleet.launch.xml).

Hosts (``fracmon_ros/testing/netns.py``, UDPv4 only): ``a`` runs the discovery server, the recorder,
the test's eyes (``fracmon topic echo /diagnostics``) and a formation host; ``b``, ``c`` and
``d`` a formation host each; two formations per host, every process a client of the server
(``ROS_DISCOVERY_SERVER``).  Expected: the formations of a, b and c never notice (no gap, no
lost sample, never STALE); d's identifiers run on (their simulator is in
their process), the recorder on a loses d's blocks of the outage and counts them exactly (as
every block it misses); no
false alarm anywhere; after the kill, d's formations estimate again.  The numbers for 100
formations are in BENCHMARKS.md ("Fleet capacity")."""

from __future__ import annotations

import json
import signal
import sys
import time
from itertools import pairwise
from pathlib import Path

import pytest
from conftest import netns_hosts

from fracmon_ros.bagio.loss import block_header
from fracmon_ros.commands.demos.discovery import DiscoveryServer
from fracmon_ros.commands.demos.processes import config_dir, node_command, write_overrides
from fracmon_ros.testing import netns

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "helpers"))
from diagnostics_echo import Diagnostics  # noqa: E402

HOSTS = ("a", "b", "c", "d")
PER_HOST = 2
BLOCK = 20
"""Samples per block: 50 blocks per wall second at 10× real time, more in 10 s than a writer's
history (100 blocks) holds, so the outage really loses blocks (on a loaded machine too)."""
OUTAGE = 10.0
OK, WARN, ERROR, STALE = 0, 1, 2, 3


@pytest.fixture
def hosts():
    yield from netns_hosts(HOSTS)


def _formations(host: str) -> list[str]:
    k = HOSTS.index(host)
    return [f"/f{k * PER_HOST + i}" for i in range(1, PER_HOST + 1)]


def _segments(indexes: list[int]) -> list[list[int]]:
    """Sample indexes (in arrival order) split where a restarted simulator counts from 0
    again: a jump back by more than a writer's history (the history retransmitted after an
    outage arrives behind live blocks, at most 100 blocks back)."""
    out: list[list[int]] = [[]]
    for a, b in pairwise([None, *indexes]):
        if a is not None and b < a - 150 * BLOCK:
            out.append([])
        out[-1].append(b)
    return out


def _missing(indexes: list[int]) -> int:
    """Blocks missing in the sample-index sequence (each segment on its own)."""
    return sum((b - a) // BLOCK - 1 for seg in _segments(indexes)
               for a, b in pairwise(sorted(set(seg))) if b != a + BLOCK)


def test_four_hosts_one_unplugged_and_killed(hosts, spawn, ros_env, tmp_path):
    server = DiscoveryServer(address=hosts.addresses["a"], port=11811,
                             prefix=hosts.command("a", [])).start()
    try:
        _run(hosts, spawn, {**netns.Hosts.env(ros_env),
                            "ROS_DISCOVERY_SERVER": server.locator}, tmp_path)
    finally:
        server.stop()


def _host_cmd(host: str, params: list[Path]) -> list[str]:
    files = [arg for p in params for arg in ("--params-file", str(p))]
    return [*node_command("formation_host"), "--ros-args", *files, "-r", f"__node:=host_{host}",
            "-p", f"formations:=[{','.join(_formations(host))}]"]


def _run(hosts, spawn, env, tmp_path) -> None:
    # a short excitation (18.3 s, 1.8 s of wall time at 10x) and one estimate per period
    overrides = write_overrides(tmp_path / "fleet.yaml", {
        "identifier": {"stale_timeout": 10.0, "auto_band": False, "bootstrap_samples": 0,
                       "hops": 1},
        "sweep_excitation": {"block_size": BLOCK, "real_time_factor": 10.0, "band_low": -0.3,
                             "band_high": 1.6, "n_lines": 16,
                             # their own simulator and identifier; the recorder joins
                             "min_subscribers": 1, "min_response_subscribers": 1}})
    params = [config_dir() / "demo.yaml", overrides]
    fracmon = node_command("fracmon")
    # the eyes and the recorder see the whole graph: super clients of the server
    seeing = {**env, "ROS_SUPER_CLIENT": "TRUE"}
    diag = Diagnostics(spawn(hosts.command("a", [*fracmon, "topic", "echo", "/diagnostics",
                                                 "--json", "--full-length"]), env=seeing,
                             name="diagnostics"))
    bag = tmp_path / "bag"
    recorder = spawn(hosts.command("a", [*node_command("recorder"), "--ros-args", "-p",
                                         f"output:={bag}", "-p", "exclude:=^/rosout$"]),
                     env=seeing, name="recorder")
    procs = {h: spawn(hosts.command(h, _host_cmd(h, params)), env=env, name=f"host_{h}")
             for h in HOSTS}
    every = [ns for h in HOSTS for ns in _formations(h)]

    def ident(ns: str) -> str:
        return f"{ns}/identifier: fractional order"

    for ns in every:
        diag.wait(ident(ns), lambda s: "baseline_order" in s and s["level"] == OK,
                  f"{ns}'s baseline", 120)
    diag.wait("/recorder: recording", lambda s: all(
        int(s.get(f"{ns}/response: received", 0)) > 0 for ns in every),
        "the recorder recording every formation", 180)
    sent = hosts.counters("d")["tx_bytes"]
    hosts.unplug("d")
    try:
        time.sleep(OUTAGE)
    finally:
        hosts.plug("d")
    diag.wait("/recorder: recording", lambda s: s["level"] == WARN, "the recorder's loss", 30)
    sent = hosts.counters("d")["tx_bytes"] - sent
    procs["d"].popen.kill()  # the host dies; started again as launch's respawn does
    procs["d"].wait(10)
    killed = len(diag.proc.lines())
    before = {ns: int(diag.statuses(ident(ns))[-1]["blocks"]) for ns in _formations("d")}
    procs["d"] = spawn(hosts.command("d", _host_cmd("d", params)), env=env, name="host_d again")
    deadline = time.monotonic() + 180  # start-up and two periods, on a loaded machine
    for ns in _formations("d"):  # an estimate of the new identifier (it counts from 0)
        while not any(int(s.get("estimates", 0)) >= 1 and int(s["blocks"]) < before[ns]
                      for line in diag.proc.lines()[killed:]
                      for s in Diagnostics.parse(line, ident(ns))):
            assert time.monotonic() < deadline, f"{ns} did not come back: " + "\n".join(
                json.dumps(s) for line in diag.proc.lines()[killed:][-200:]
                for s in Diagnostics.parse(line, ident(ns)))[-3000:]
            time.sleep(0.5)
    for h in HOSTS:
        procs[h].send(signal.SIGINT)
    for h in HOSTS:
        assert procs[h].wait(30) == 0, procs[h].describe()
    recorder.stop(30)
    assert recorder.popen.returncode == 0, recorder.describe()

    from fracmon_ros.bagio.reader import BagReader

    with BagReader(bag) as reader:
        blocks: dict[str, list[int]] = {}
        for topic, _, data in reader.messages({f"{ns}/response" for ns in every}):
            blocks.setdefault(topic.name, []).append(block_header(data)[1])
        loss = json.loads(reader.summary.custom_data["fracmon.loss"])
        alerts = sum(t.count for t in reader.topics if t.name.endswith("/damage_alert"))
    # no false alarm anywhere, no identifier ever WARN or ERROR
    assert alerts == 0
    for ns in every:
        levels = {s["level"] for s in diag.statuses(ident(ns)) if "baseline_order" in s}
        assert levels <= {OK, STALE}, (ns, levels)
    for h in ("a", "b", "c"):  # the others never noticed
        for ns in _formations(h):
            last = diag.statuses(ident(ns))[-1]
            assert int(last["gaps"]) == 0 and int(last["lost_samples"]) == 0, (ns, last)
            assert STALE not in {s["level"] for s in diag.statuses(ident(ns))
                                 if "baseline_order" in s}, ns
            # the bag: whatever the recorder missed (a recorder starved of CPU on a loaded
            # machine can fall 100 blocks behind), its record says exactly
            missing = _missing(blocks[f"{ns}/response"])
            assert loss[f"{ns}/response"]["lost"] == missing, (ns, missing, loss)
    for ns in _formations("d"):  # the recorder lost d's outage, and says exactly how much
        missing, entry = _missing(blocks[f"{ns}/response"]), loss[f"{ns}/response"]
        # its sequence gaps are exactly the bag's gaps; the middleware's own count may be higher
        # (``lost`` takes the larger): blocks lost as the host was killed end a segment, where
        # no later index shows the gap
        assert entry["lost_messages"] == missing and entry["lost"] >= missing, (ns, missing, entry)
    # whether 10 s unplugged outlast the writers' history (then blocks are lost) depends on how
    # far the sweeps got on a loaded machine; either way the count above is exact
    # d's data left through its veth (UDPv4 only: no shared memory past the bridge)
    assert sent > 0
