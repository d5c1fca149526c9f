"""A fleet over four hosts through a Fast DDS Discovery Server: one host unplugged for 10 s,
then its formation host killed and started again (what ``respawn`` does in fleet.launch.xml).

Hosts (``fracmon_ros/testing/netns.py``, UDPv4 only): ``a`` runs the discovery server, the recorder,
the test's eyes (``fracmon topic echo /diagnostics``) and a formation host; ``b``, ``c`` and
``d`` a formation host each; :data:`PER_HOST` formations per host, every process a client of
the server (``ROS_DISCOVERY_SERVER``).  Expected: the formations of a, b and c never notice (no
gap, no lost sample, never STALE); d's identifiers run on (their simulator is in their
process), the recorder on a loses d's blocks of the outage that outlast the writers' history
and counts them exactly (as every block it misses); no false alarm anywhere; after the kill,
d's formations estimate again.

The formations' settings are the test's, chosen to make a formation cheap (the product's
defaults are in config/): 1x real time, a 3.95 s multisine (8 lines, 1.6-40 rad/s), blocks of 1 s
(one block per formation per wall second), one estimate per period without bootstrap, a baseline
of 2 estimates, and a recorder of the response and alert topics only.  One formation of d
(:data:`FAST`) sends small blocks, so that the outage may outlast its writer's history (100
blocks); the others' history covers the outage (10 blocks), which the recorder receives again
when the cable is back.  With these settings 25 formations per host (100) passed in 65-79 s on
a 2-core machine otherwise idle or running other graph tests, 91 s once in the full suite
(2026-12-24: the formation hosts closing in creation order within their budget, the paced
executor draining each ready subscription, this test parsing each echoed line once), and on a
morning the same machine did the same work 10-30 % slower, 91.7 s alone (to every baseline
33.9 s, the outage until the recorder has d again 16.1 s, d killed until each of its formations
estimates again 27.4 s, four hosts closing at once 9.5 s, the recorder and the bag 4.2 s) and
92-95 s in the full suite; before,
the same 100 took 134 s and a host overran its 3 s close budget (exit 3), the test's own
parsing of the echo took 60 % of a core, and FAST's simulator, paced to one block per executor
round, ran at 0.45x real time.  The capacity figures for
N = 100 on one host are in BENCHMARKS.md ("Fleet capacity")."""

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
from fracmon_ros.ros.lifetime import CLOSE_TIMEOUT_ENV
from fracmon_ros.testing import netns

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "helpers"))
from diagnostics_echo import Diagnostics  # noqa: E402

HOSTS = ("a", "b", "c", "d")
PER_HOST = 25
BLOCK = 100
"""Samples per block (0.01 s each): one block per formation per wall second at 1x real time."""
FAST = f"/f{3 * PER_HOST + 1}"
"""d's first formation, whose blocks are :data:`FAST_BLOCK` samples: 25 per wall second, 250 in
the outage if d kept its pace, more than its writer's history (100 blocks) holds.  d does not
keep its pace unplugged (its host publishes far slower while the cable is out: 0 to 158 of this
formation's blocks lost in runs on a loaded machine), so the loss is counted exactly whatever it
is, but not required to be above 0."""
FAST_BLOCK = 4
OUTAGE = 10.0
HOST_CLOSE = 30.0
"""The hosts' close budget in this test (``FRACMON_CLOSE_TIMEOUT``), seconds."""
OK, WARN, ERROR, STALE = 0, 1, 2, 3
RECORDED = r"^(?!/f\d+/(response|damage_alert)$)"
"""The recorder's ``exclude``: every topic but the formations' responses and alerts."""


@pytest.fixture
def hosts():
    yield from netns_hosts(HOSTS)


def _formations(host: str) -> list[str]:
    k = HOSTS.index(host)
    return [f"/f{k * PER_HOST + i}" for i in range(1, PER_HOST + 1)]


def _block(ns: str) -> int:
    return FAST_BLOCK if ns == FAST else BLOCK


def _missing(blocks: list[tuple[int, int]], block: int, restart_ns: int | None = None) -> int:
    """Blocks missing in the sample indexes of ``blocks`` ((reception time, index) pairs): the
    blocks received before ``restart_ns`` (the killed simulator's) and those after (the
    restarted one's, counting from 0 again) each on their own.  Reception times are the
    middleware's, so none of a dead process's blocks is stamped after its death; the retransmitted
    history arrives behind live blocks, hence the sort."""
    segments = [[i for t, i in blocks if restart_ns is None or t < restart_ns],
                [i for t, i in blocks if restart_ns is not None and t >= restart_ns]]
    return sum((b - a) // block - 1 for seg in segments
               for a, b in pairwise(sorted(set(seg))) if b != a + block)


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
    # a short excitation (3.95 s at 1x) and one estimate per period, a baseline of two
    overrides = write_overrides(tmp_path / "fleet.yaml", {
        "identifier": {"stale_timeout": 10.0, "auto_band": False, "bootstrap_samples": 0,
                       "hops": 1, "baseline_estimates": 2},
        "sweep_excitation": {"block_size": BLOCK, "real_time_factor": 1.0, "band_low": 0.2,
                             "band_high": 1.6, "n_lines": 8,
                             # their own simulator and identifier; the recorder joins
                             "min_subscribers": 1, "min_response_subscribers": 1}})
    fast = tmp_path / "fast.yaml"
    fast.write_text(f"{FAST}/sweep_excitation:\n  ros__parameters:\n"
                    f"    block_size: {FAST_BLOCK}\n", encoding="utf-8")
    params = [config_dir() / "demo.yaml", overrides, fast]
    fracmon = node_command("fracmon")
    # the eyes and the recorder see the whole graph: super clients of the server
    seeing = {**env, "ROS_SUPER_CLIENT": "TRUE"}
    diag = Diagnostics(spawn(hosts.command("a", [*fracmon, "topic", "echo", "/diagnostics",
                                                 "--json", "--full-length"]), env=seeing,
                             name="diagnostics"))
    bag = tmp_path / "bag"
    recorder = spawn(hosts.command("a", [*node_command("recorder"), "--ros-args", "-p",
                                         f"output:={bag}", "-p", f"exclude:={RECORDED}"]),
                     env=seeing, name="recorder")
    # how fast a host closes is the benchmarks' concern (its budget, 0.08 s a node, guards
    # launch's SIGTERM): here it must close cleanly, which a loaded machine may take longer for
    # (75 nodes in over 6 s with the rest of the suite on the other core)
    host_env = {**env, CLOSE_TIMEOUT_ENV: str(HOST_CLOSE)}
    procs = {h: spawn(hosts.command(h, _host_cmd(h, params)), env=host_env, name=f"host_{h}")
             for h in HOSTS}
    every = [ns for h in HOSTS for ns in _formations(h)]

    def ident(ns: str) -> str:
        return f"{ns}/identifier: fractional order"

    for ns in every:
        diag.wait(ident(ns), lambda s: "baseline_order" in s and s["level"] == OK,
                  f"{ns}'s baseline", 240)  # start-up and three periods, on a loaded machine
    at_unplug = diag.wait("/recorder: recording", lambda s: all(
        int(s.get(f"{ns}/response: received", 0)) > 0 for ns in every),
        "the recorder recording every formation", 180)
    sent = hosts.counters("d")["tx_bytes"]
    hosts.unplug("d")
    try:
        time.sleep(OUTAGE)
        # what the recorder had of d by the end of the outage (its latest status, published
        # during it: at_unplug may be a second older than the unplug, and blocks that arrived
        # in that second are no sign of d being back)
        frozen = diag.statuses("/recorder: recording")[-1]
    finally:
        hosts.plug("d")
    # d's blocks reach the recorder again (the history kept first, then live ones)
    diag.wait("/recorder: recording", lambda s: all(
        int(s.get(k, 0)) > int(frozen.get(k, at_unplug[k])) for k in (
            f"{ns}/response: received" for ns in _formations("d"))),
        "the recorder receiving d's formations again", 60)
    sent = hosts.counters("d")["tx_bytes"] - sent
    procs["d"].popen.kill()  # the host dies; started again as launch's respawn does
    procs["d"].wait(10)
    restart_ns = time.time_ns()  # the dead host's blocks were received before; the new one's
    # come after its start-up (an import alone takes over a second)
    killed = diag.update()
    before = {ns: int(diag.statuses(ident(ns))[-1]["blocks"]) for ns in _formations("d")}
    procs["d"] = spawn(hosts.command("d", _host_cmd("d", params)), env=host_env,
                       name="host_d again")
    deadline = time.monotonic() + 180  # start-up and two periods, on a loaded machine
    for ns in _formations("d"):  # an estimate of the new identifier (it counts from 0)
        diag.wait(ident(ns), lambda s, ns=ns: int(s.get("estimates", 0)) >= 1
                  and int(s["blocks"]) < before[ns], f"{ns} coming back",
                  max(0.0, deadline - time.monotonic()), since=killed)
    for h in HOSTS:
        procs[h].send(signal.SIGINT)
    for h in HOSTS:
        assert procs[h].wait(HOST_CLOSE + 15) == 0, procs[h].describe()
    recorder.stop(30)
    assert recorder.popen.returncode == 0, recorder.describe()

    from fracmon_ros.bagio.reader import BagReader

    with BagReader(bag) as reader:
        blocks: dict[str, list[tuple[int, int]]] = {}
        for topic, stamp, data in reader.messages({f"{ns}/response" for ns in every}):
            blocks.setdefault(topic.name, []).append((stamp, block_header(data)[1]))
        loss = json.loads(reader.summary.custom_data["fracmon.loss"])
        alerts = sum(t.count for t in reader.topics if t.name.endswith("/damage_alert"))
    # no false alarm anywhere, no identifier ever WARN or ERROR
    assert alerts == 0
    for ns in every:
        bad = {s["message"] for s in diag.statuses(ident(ns))
               if "baseline_order" in s and s["level"] not in (OK, STALE)}
        assert not bad, (ns, bad)
    for h in ("a", "b", "c"):  # the others never noticed
        for ns in _formations(h):
            last = diag.statuses(ident(ns))[-1]
            assert int(last["gaps"]) == 0 and int(last["lost_samples"]) == 0, (ns, last)
            assert STALE not in {s["level"] for s in diag.statuses(ident(ns))
                                 if "baseline_order" in s}, ns
            # the bag: whatever the recorder missed (a recorder starved of CPU on a loaded
            # machine can fall 100 blocks behind), its record says exactly
            missing = _missing(blocks[f"{ns}/response"], BLOCK)
            assert loss[f"{ns}/response"]["lost"] == missing, (ns, missing, loss)
    for ns in _formations("d"):  # the recorder lost d's outage, and says exactly how much
        missing = _missing(blocks[f"{ns}/response"], _block(ns), restart_ns)
        entry = loss[f"{ns}/response"]
        # its sequence gaps are exactly the bag's gaps; the middleware's own count may be higher
        # (``lost`` takes the larger): blocks lost as the host was killed end a segment, where
        # no later index shows the gap
        assert entry["lost_messages"] == missing and entry["lost"] >= missing, (ns, missing, entry)
    # d's data left through its veth (UDPv4 only: no shared memory past the bridge)
    assert sent > 0
