"""Every node stops cleanly: exit status 0 and no traceback or error on one SIGINT, on SIGTERM,
and on two SIGINTs in a row (``ros2 launch`` sends one, a Ctrl-C in the terminal another to the
process group); nothing is published after the context is shut down; the recorder's bag is
complete (its summary written, metadata.yaml counting every message in the file).

Each case runs one busy graph: a formation (excitation, simulator, identifier, recorder) under
``/stop`` that has published estimates, the walker, ``bag_player`` looping the committed bag and
an idle ``sensor_bridge``; then the signal goes to all of them at once, as launch sends it."""

from __future__ import annotations

import re
import signal
import sys
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "test" / "data"
CONFIG = REPO / "config"
NS = "/stop"
BAD = re.compile(r"Traceback|\[ERROR\]|KeyboardInterrupt|context is invalid|"
                 r"Failed to publish|Exception")


def _node(name: str) -> list[str]:
    return [sys.executable, "-m", f"fracmon_ros.nodes.{name}", "--ros-args"]


def _start(spawn, bag: Path) -> dict:
    formation = ["--params-file", str(DATA / "coverage_small.yaml"), "-r", f"__ns:={NS}"]
    return {
        "recorder": spawn(_node("recorder") + ["-p", f"output:={bag}", "-r", f"__ns:={NS}",
                                               "-p", f"topics:=[{NS}/response, "
                                               f"{NS}/excitation/force, {NS}/order_estimate]"],
                          name="recorder"),
        "network_sim": spawn(_node("network_sim") + formation, name="network_sim"),
        "identifier": spawn(_node("identifier") + formation, name="identifier"),
        "sweep_excitation": spawn(_node("sweep_excitation") + formation + [
            "-p", "min_subscribers:=2", "-p", "min_response_subscribers:=2"],
            name="sweep_excitation"),
        "walker_sim": spawn(_node("walker_sim") + [
            "--params-file", str(CONFIG / "walker.yaml"), "-r", "__ns:=/stop_walker"],
            name="walker_sim"),
        "bag_player": spawn(_node("bag_player") + [
            "-p", f"bag:={DATA / 'coverage_small'}", "-p", "loop:=true",
            "-r", "__ns:=/stop_player"], name="bag_player"),
        # waiting for sensor messages (none come): its timers and diagnostics still run
        "sensor_bridge": spawn(_node("sensor_bridge") + ["-r", "__ns:=/stop_bridge"],
                               name="sensor_bridge"),
        # summarising the formations above (and subscribed to their alerts)
        "fleet_monitor": spawn(_node("fleet_monitor"), name="fleet_monitor"),
    }


def _bag_is_complete(bag: Path) -> dict[str, int]:
    """topic → messages; fails unless the mcap file has its summary and metadata.yaml lists
    exactly what the file holds."""
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 1, files
    counts: dict[str, int] = {}
    with files[0].open("rb") as handle:
        reader = make_reader(handle)
        assert reader.get_summary() is not None, f"{files[0]}: no summary (not closed)"
        for _schema, channel, _message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    meta = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
    listed = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["rosbag2_bagfile_information"]["topics_with_message_count"]}
    assert {t: n for t, n in listed.items() if n} == counts
    return counts


@pytest.mark.parametrize("signals", [(signal.SIGINT,), (signal.SIGTERM,),
                                     (signal.SIGINT, signal.SIGINT)],
                         ids=["sigint", "sigterm", "sigint-twice"])
def test_every_node_stops_cleanly(spawn, tmp_path: Path, signals):
    bag = tmp_path / "bag"
    nodes = _start(spawn, bag)
    nodes["identifier"].wait_for("dominant order", timeout=120, stream="stderr")
    time.sleep(1.0)  # the next window is being fitted, blocks and steps are flowing
    for name, proc in nodes.items():
        assert proc.popen.poll() is None, f"{name} ended early:\n{proc.describe()}"
    for i, sig in enumerate(signals):
        if i:
            time.sleep(0.05)
        for proc in nodes.values():
            proc.send(sig)
    for name, proc in nodes.items():
        code = proc.wait(30.0)
        output = proc.stdout + proc.stderr
        assert code == 0, f"{name} exited {code}:\n{proc.describe()}"
        bad = [line for line in output.splitlines() if BAD.search(line)]
        assert not bad, f"{name}:\n" + "\n".join(bad) + "\n" + proc.describe()
    counts = _bag_is_complete(bag)
    assert counts.get(f"{NS}/response", 0) > 0 and counts.get(f"{NS}/order_estimate", 0) > 0
