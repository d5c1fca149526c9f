"""The bag player: a bag replayed into a subscriber process arrives complete, in order, with the
original bytes (so the original sample stamps) and roughly the recorded spacing scaled by the
rate; broken bags are refused with a clear one-line error naming the file and the defect.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest
from conftest import HELPERS, PYTHON
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime as T

from fracmon_ros.bagio import BagError, BagWriter, PlaybackClock, TypeDefinitions, inspect_bag

PLAYER = Path(sys.executable).with_name("bag_player")
FRACMON = Path(sys.executable).with_name("fracmon")
N = 20
SPACING_NS = 50_000_000  # 20 Hz per topic in the bag


def _qos(reliability: QosReliability, durability: QosDurability) -> Qos:
    inf = T(9223372036, 854775807)
    return Qos(QosHistory.UNKNOWN, 0, reliability, durability, inf, inf, QosLiveliness.AUTOMATIC,
               inf, False)


def _make_bag(path: Path) -> dict[str, list[bytes]]:
    """A bag like the recorder writes: SampleBlocks, strings, a best-effort topic and a latched
    plan; returns the payloads per topic."""
    from fracmon_msgs.msg import ExcitationPlan, SampleBlock
    from sensor_msgs.msg import Temperature
    from std_msgs.msg import String

    reliable = _qos(QosReliability.RELIABLE, QosDurability.VOLATILE)
    types = TypeDefinitions()
    bag = BagWriter(path)
    bag.open()
    specs = {
        "/excitation/plan": ("fracmon_msgs/msg/ExcitationPlan",
                             _qos(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)),
        "/response": ("fracmon_msgs/msg/SampleBlock", reliable),
        "/chatter": ("std_msgs/msg/String", reliable),
        "/sensor": ("sensor_msgs/msg/Temperature",
                    _qos(QosReliability.BEST_EFFORT, QosDurability.VOLATILE)),
    }
    topics = {name: bag.add_topic(name, types.definition(t), typename=t, offered_qos=[q])
              for name, (t, q) in specs.items()}
    payloads: dict[str, list[bytes]] = {name: [] for name in specs}
    t0 = 1_700_000_000_000_000_000

    def put(name: str, t: int, msg: object) -> None:
        # as the recorder stores it: DDS pads the serialized payload with zeros to a multiple
        # of 4 bytes (serialize_message does not), so raw subscriptions receive it padded
        data = serialize_message(msg)
        data += bytes(-len(data) % 4)
        bag.write(topics[name], t, data)
        payloads[name].append(data)

    put("/excitation/plan", t0, ExcitationPlan(frequencies=[0.5, 1.0], plan_id=3))
    for i in range(N):
        t = t0 + 1_000_000 + i * SPACING_NS
        block = SampleBlock(sequence=i, sample_period=0.01, first_sample_index=8 * i,
                            force=[math.cos(i + k) for k in range(8)],
                            displacement=[1e-3 * (i + k) for k in range(8)])
        block.header.stamp.sec, block.header.stamp.nanosec = 100 + i, 80_000_000
        put("/response", t, block)
        put("/chatter", t + 10_000_000, String(data=f"msg {i}"))
        put("/sensor", t + 20_000_000, Temperature(temperature=float(i)))
    bag.close()
    return payloads


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, list[bytes]]]:
    path = tmp_path_factory.mktemp("player") / "bag"
    return path, _make_bag(path)


def _collector(spawn, out: Path, counts: dict[str, int]):
    specs = [
        f"/excitation/plan=fracmon_msgs/msg/ExcitationPlan:latched:{counts['/excitation/plan']}",
        f"/response=fracmon_msgs/msg/SampleBlock:{counts['/response']}",
        f"/chatter=std_msgs/msg/String:{counts['/chatter']}",
        f"/sensor=sensor_msgs/msg/Temperature:best_effort:{counts['/sensor']}",
    ]
    proc = spawn([PYTHON, HELPERS / "collector.py", out, *specs, "--timeout", "40"],
                 name="collector")
    proc.wait_for(r'"ready"', timeout=30)
    return proc


def test_replay_into_subscriber(spawn, small_bag, tmp_path: Path) -> None:
    bag, payloads = small_bag
    counts = {name: len(p) for name, p in payloads.items()}
    collector = _collector(spawn, tmp_path / "got.json", counts)
    player = spawn([PLAYER, "--ros-args", "-p", f"bag:={bag}", "-p", "rate:=2.0",
                    "-p", "start_delay:=0.3",
                    "-p", "wait_for_topics:=[/response,/chatter,/sensor,/excitation/plan]"],
                   name="bag_player")
    assert player.wait(60) == 0, player.describe()
    assert collector.wait(60) == 0, collector.describe()
    got = json.loads((tmp_path / "got.json").read_text())
    per_topic: dict[str, list[tuple[bytes, float]]] = {}
    for topic, payload, t in got["messages"]:
        per_topic.setdefault(topic, []).append((bytes.fromhex(payload), t))
    # complete, no duplicates, in order, byte for byte
    for topic, expected in payloads.items():
        assert [p for p, _ in per_topic[topic]] == expected, topic
    # the original sample stamps travel untouched in the payload
    from fracmon_msgs.msg import SampleBlock

    first = deserialize_message(per_topic["/response"][0][0], SampleBlock)
    assert (first.header.stamp.sec, first.header.stamp.nanosec, first.sequence) == (
        100, 80_000_000, 0)
    # spacing scaled by the rate: 19 intervals of 50 ms at rate 2 -> about 0.475 s
    times = [t for _, t in per_topic["/chatter"]]
    span = times[-1] - times[0]
    assert 0.2 < span < 3.0, span
    assert "played 61 messages" in player.stderr


def test_play_command_filters_topics_fast(spawn, run, small_bag, tmp_path: Path) -> None:
    """``fracmon bag play --topics ... --rate 0``: only those topics, all of them, in order."""
    bag, payloads = small_bag
    out = tmp_path / "got.json"
    collector = spawn([PYTHON, HELPERS / "collector.py", out,
                       f"/response=fracmon_msgs/msg/SampleBlock:{N}", "--timeout", "40"],
                      name="collector")
    collector.wait_for(r'"ready"', timeout=30)
    result = run([FRACMON, "bag", "play", bag, "--rate", "0", "--topics", "/response",
                  "--wait-for", "/response", "--delay", "0.3"], timeout=60)
    assert result.returncode == 0, result.stderr
    assert f"playing {N} messages on 1 topics" in result.stderr
    assert collector.wait(60) == 0, collector.describe()
    got = json.loads(out.read_text())["messages"]
    assert [bytes.fromhex(p) for _, p, _ in got] == payloads["/response"]


def test_broken_bags_are_refused_clearly(run, small_bag, tmp_path: Path) -> None:
    bag, _ = small_bag
    # truncated: the .mcap cut in half
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "metadata.yaml").write_text((bag / "metadata.yaml").read_text())
    data = (bag / "bag.mcap").read_bytes()
    (cut / "bag.mcap").write_bytes(data[: len(data) // 2])
    player = run([PLAYER, "--ros-args", "-p", f"bag:={cut}"], timeout=30)
    info = run([FRACMON, "bag", "info", cut], timeout=30)
    for result, prog in ((player, "bag_player"), (info, "fracmon bag")):
        assert result.returncode != 0
        line = result.stderr.strip()
        assert "\n" not in line and "Traceback" not in line, line
        assert line.startswith(f"{prog}: error: {cut / 'bag.mcap'}: truncated MCAP file: "
                               "file ends inside a"), line
    assert player.returncode == 1 and info.returncode == 2

    # other defects, each named
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "metadata.yaml").write_text((bag / "metadata.yaml").read_text())
    (garbage / "bag.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match=r"garbage/bag.mcap: not an MCAP file"):
        inspect_bag(garbage)
    (garbage / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed")
    with pytest.raises(BagError, match=r"garbage/metadata.yaml: not valid YAML"):
        inspect_bag(garbage)
    (garbage / "metadata.yaml").write_text((bag / "metadata.yaml").read_text())
    (garbage / "bag.mcap").unlink()
    with pytest.raises(BagError, match=r"metadata.yaml lists bag.mcap, which is missing"):
        inspect_bag(garbage)
    with pytest.raises(BagError, match="no such bag"):
        inspect_bag(tmp_path / "nothing")
    missing = run([PLAYER, "--ros-args", "-p", f"bag:={tmp_path / 'nothing'}"], timeout=30)
    assert missing.returncode == 1 and "no such bag" in missing.stderr


def test_info_json(run, small_bag) -> None:
    bag, payloads = small_bag
    result = run([FRACMON, "bag", "info", bag, "--json"], timeout=30)
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert info["storage"] == "mcap" and info["problems"] == []
    assert info["message_count"] == sum(len(p) for p in payloads.values())
    topics = {t["name"]: t for t in info["topics"]}
    assert {n: t["count"] for n, t in topics.items()} == {n: len(p) for n, p in payloads.items()}
    assert topics["/response"]["type"] == "fracmon_msgs/msg/SampleBlock"
    assert topics["/response"]["definition"] == {"present": True, "encoding": "ros2msg",
                                                 "hash_ok": True,
                                                 "length": topics["/response"]["definition"][
                                                     "length"]}
    assert topics["/excitation/plan"]["qos"][0]["durability"] == "transient_local"
    assert math.isclose(info["duration_s"], 0.001 + (N - 1) * 0.05 + 0.02, rel_tol=1e-9)
    text = run([FRACMON, "bag", "info", bag, "--definitions"], timeout=30).stdout
    assert "Topic information: Topic: /excitation/plan" in text
    assert "=== fracmon_msgs/msg/SampleBlock" in text and "float64[] force" in text


# -- offline: replay timing --------------------------------------------------------------------

def test_playback_clock() -> None:
    clock = PlaybackClock(2.0, bag_start_ns=1_000, wall_now_ns=50)
    assert clock.due(1_000) == 50 and clock.due(3_000) == 1_050
    clock.pause(550)  # reached bag time 2000
    assert clock.due(3_000) == math.inf and clock.position(10_000) == 2_000
    clock.resume(10_000)
    assert clock.due(3_000) == 10_500
    clock.set_rate(1.0, 10_500)  # at bag 3000
    assert clock.due(4_000) == 11_500
    clock.set_rate(0.0, 11_500)
    assert clock.due(10**12) == -math.inf
    clock.advance_to(4_500)
    clock.set_rate(1.0, 20_000)
    assert clock.due(5_000) == 20_500
    with pytest.raises(ValueError, match="rate"):
        PlaybackClock(-1.0, 0, 0)
