"""One formation across three hosts (Linux network namespaces on one bridge, made by the test),
and one of them dropping off the network for 10 s.

Hosts (``fracmon_ros/testing/netns.py``): ``sim`` runs sweep_excitation and network_sim,
``ident`` the identifier, ``rec`` the recorder and the test's own eyes (``fracmon topic echo`` of
``/diagnostics`` and of the alerts, which see the identifier over the network as any remote
operator would).  They find each other by DDS multicast discovery over the bridge
(``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``); Fast DDS runs UDPv4 only, and the sim host's veth
byte counters show that the response blocks did cross the network (shared memory would have
carried them past it).

After the healthy baseline the sim host is unplugged for 10 s.  The excitation runs on, 25
blocks a second, so the writer's history (``BLOCK_QOS``: 100 blocks) cannot hold the outage
and blocks are really lost.  Expected: the identifier goes STALE, then resumes from the blocks
after the gap without a false alarm (no alert; never WARN or ERROR; no estimate from a window
across the gap), and the recorder notes the gap (its ``fracmon.loss`` record of the response
topic counts exactly the blocks the bag is missing, and ``/diagnostics`` says WARN).
"""

from __future__ import annotations

import json
import sys
import time
from itertools import pairwise
from pathlib import Path

import pytest
from conftest import netns_hosts
from test_graph_integration import node_cmd

from fracmon_ros.bagio.loss import block_header
from fracmon_ros.commands.demos.processes import node_command, write_overrides
from fracmon_ros.testing import netns

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "helpers"))
from diagnostics_echo import Diagnostics  # noqa: E402

NS = "/hx"
IDENT = f"{NS}/identifier: fractional order"
RECORDER = f"{NS}/recorder: recording"
BLOCK = 100
"""Samples per block (1 s of sample time): 25 blocks per wall second at 25× real time."""
OUTAGE = 10.0
OK, WARN, ERROR, STALE = 0, 1, 2, 3


@pytest.fixture
def hosts():
    yield from netns_hosts(["sim", "ident", "rec"])


def _bag(path: Path) -> tuple[list[tuple[int, int, int]], list, dict, int | None]:
    """The bag's response block headers, order estimates, loss record of the response and
    number of alerts (None: the alert topic was not recorded)."""
    from fracmon_msgs.msg import OrderEstimate
    from rclpy.serialization import deserialize_message

    from fracmon_ros.bagio.reader import BagReader

    with BagReader(path) as bag:
        blocks = [block_header(data) for _, _, data in bag.messages({f"{NS}/response"})]
        estimates = [deserialize_message(data, OrderEstimate)
                     for _, _, data in bag.messages({f"{NS}/order_estimate"})]
        loss = json.loads(bag.summary.custom_data["fracmon.loss"])[f"{NS}/response"]
        alerts = {t.name: t.count for t in bag.topics}.get(f"{NS}/damage_alert")
    return blocks, estimates, loss, alerts


def test_a_host_dropping_off_the_network(hosts, spawn, ros_env, tmp_path):
    env = netns.Hosts.env(ros_env)
    overrides = write_overrides(tmp_path / "hosts.yaml", {
        "identifier": {"stale_timeout": 2.0, "auto_band": False, "bootstrap_samples": 0},
        "sweep_excitation": {"block_size": BLOCK, "real_time_factor": 25.0,
                             # the simulator and the recorder; the identifier and the recorder
                             "min_subscribers": 2, "min_response_subscribers": 2}})
    fracmon = node_command("fracmon")
    diag = Diagnostics(spawn(hosts.command("rec", [*fracmon, "topic", "echo", "/diagnostics",
                                                   "--json", "--full-length"]), env=env,
                             name="diagnostics"))
    alerts = spawn(hosts.command("rec", [*fracmon, "topic", "echo", f"{NS}/damage_alert",
                                         "--json"]), env=env, name="alerts")
    bag = tmp_path / "bag"
    recorder = spawn(hosts.command("rec", [*node_cmd("recorder", NS, overrides), "-p",
                                           f"output:={bag}", "-p", "exclude:=^/rosout$"]),
                     env=env, name="recorder")
    identifier = spawn(hosts.command("ident", node_cmd("identifier", NS, overrides)), env=env,
                       name="identifier")
    sim = spawn(hosts.command("sim", node_cmd("network_sim", NS, overrides)), env=env,
                name="network_sim")
    sweep = spawn(hosts.command("sim", node_cmd("sweep_excitation", NS, overrides)), env=env,
                  name="sweep_excitation")

    diag.wait(IDENT, lambda s: "baseline_order" in s and s["level"] == OK, "the baseline")
    before = hosts.counters("sim")
    hosts.unplug("sim")
    unplugged = time.monotonic()
    try:
        stale = diag.wait(IDENT, lambda s: s["level"] == STALE and "baseline_order" in s,
                          "STALE while the sim host is off the network", OUTAGE + 20)
        time.sleep(max(0.0, OUTAGE - (time.monotonic() - unplugged)))
    finally:
        hosts.plug("sim")
    resumed = diag.wait(IDENT, lambda s: s["level"] == OK and int(s["estimates"])
                        > int(stale["estimates"]), "an estimate after the outage")
    diag.wait(RECORDER, lambda s: s["level"] == WARN, "the recorder's loss warning")
    sweep.stop()
    sim.stop()
    identifier.stop()
    recorder.stop(30)
    assert recorder.popen.returncode == 0, recorder.describe()
    after = hosts.counters("sim")

    blocks, estimates, loss, recorded_alerts = _bag(bag)
    # the data crossed the veth: the sim host sent more than the response blocks' samples
    # (two float64 channels, to two readers) while the identifier resumed
    sent_blocks = int(resumed["blocks"])
    assert after["tx_bytes"] - before["tx_bytes"] > sent_blocks // 2 * BLOCK * 16
    # blocks were lost, and the recorder says how many: the bag's gap exactly
    # (by sample index: log time is the reception time, and after the outage the live blocks
    # reach the reader before the retransmitted history; DDS delivers them in order)
    indexes = sorted(first for _, first, _ in blocks)
    missing = [(a + BLOCK, b) for a, b in pairwise(indexes) if b != a + BLOCK]
    lost = sum(b - a for a, b in missing)
    assert missing and loss["lost"] == lost // BLOCK and loss["lost_samples"] == lost, (
        missing, loss)
    # (a block or two may get through while the history is retransmitted: the gaps lie within
    # the outage's sample time)
    lo, hi = missing[0][0], missing[-1][1]
    assert hi - lo <= (OUTAGE + 5) * 25 * BLOCK, missing
    # the identifier saw the gap too and never fitted a window across it: the windows are
    # contiguous samples.  Its hole begins where the recorder's does (both stopped receiving
    # at the unplug; a block of slack) but ends where its own reader reconnected: each reader
    # gets the writer's history from its own reconnection (seen: the identifier's hole 2000
    # samples longer than the recorder's, and once 500 shorter)
    lost_by_identifier = int(resumed["lost_samples"])
    assert int(resumed["gaps"]) >= 1 and lost_by_identifier > 0, resumed
    end = lo + lost_by_identifier - BLOCK
    across = [(e.window_start_index, e.window_end_index) for e in estimates
              if e.window_start_index < end and e.window_end_index >= lo + BLOCK]
    assert not across, f"windows across the identifier's gap {lo}…{end}: {across}"
    # no false alarm: after the baseline only OK and STALE, no alert at all
    levels = {s["level"] for s in diag.statuses(IDENT) if "baseline_order" in s}
    assert levels == {OK, STALE}, levels
    assert alerts.lines() == [] and recorded_alerts == 0, (alerts.stdout, recorded_alerts)
    assert all(abs(e.dominant_order - 0.5) < 0.1 for e in estimates)
