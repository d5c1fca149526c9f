"""The recorder: every topic of a live graph into a rosbag2 MCAP bag, read back independently.

A helper process (``test/helpers/graph_publisher.py``) publishes std_msgs/String, fracmon_msgs
SampleBlock with float arrays, a best-effort sensor_msgs/Temperature, diagnostic_msgs on
``/diagnostics``, a latched ExcitationPlan published before the recorder exists, a parameter
change and log lines; the ``recorder`` console script runs as a separate process. The bag is read
with ``mcap`` + ``mcap_ros2`` (no rosbags involved) and with rosbags, and must hold every topic
with exactly the published messages. Then: SIGTERM, SIGKILL (what survives) and the offline
pieces (writer flush, recovery, type definitions).
"""

from __future__ import annotations

import json
import signal
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest
import yaml
from conftest import HELPERS, PYTHON
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

sys.path.insert(0, str(HELPERS))
import graph_publisher as expected  # noqa: E402

from fracmon_ros.bagio import BagError, BagWriter, TypeDefinitions, inspect_bag, recover_bag  # noqa: E402
from fracmon_ros.bagio.reader import scan_mcap  # noqa: E402

RECORDER = Path(sys.executable).with_name("recorder")
FRACMON = Path(sys.executable).with_name("fracmon")
MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"
TEST_TOPICS = {"/chatter", "/blocks", "/sensor", "/diagnostics", "/excitation/plan"}


def _start_graph(spawn, count: int, subscribers: int = 1, late: bool = False):
    argv = [PYTHON, HELPERS / "graph_publisher.py", "--count", str(count),
            "--wait-subscribers", str(subscribers)]
    return spawn(argv + (["--late"] if late else []), name="graph_publisher")


def _start_recorder(spawn, bag: Path, name: str = "recorder"):
    return spawn([RECORDER, "--ros-args", "-r", f"__node:={name}", "-p", f"output:={bag}",
                  "-p", "flush_period:=0.2", "-p", "discovery_period:=0.2"], name=name)


def _published_counts(publisher) -> dict[str, int]:
    line = publisher.wait_for(r'"done"', timeout=60)
    return json.loads(line)["counts"]


def _mcap_messages(path: Path) -> dict[str, list]:
    """topic -> decoded messages, with the mcap package only."""
    files = sorted(path.glob("*.mcap"))
    assert len(files) == 1, files
    out: dict[str, list] = defaultdict(list)
    with files[0].open("rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert schema.encoding == "ros2msg" and schema.data
            assert channel.message_encoding == "cdr"
            out[channel.topic].append((message.log_time, decoded))
    return out


def _rosbags_messages(path: Path) -> dict[str, list]:
    store = get_typestore(Stores.ROS2_KILTED)
    for msg in MSG_DIR.glob("*.msg"):
        store.register(get_types_from_msg(msg.read_text(), f"fracmon_msgs/msg/{msg.stem}"))
    out: dict[str, list] = defaultdict(list)
    with Reader(path) as reader:
        for conn, _, raw in reader.messages():
            out[conn.topic].append(store.deserialize_cdr(raw, conn.msgtype))
    return out


def _from_graph(decoded: dict[str, list]) -> dict[str, list]:
    """Without the recorders' own ``/diagnostics`` (they record their loss status too); entries
    are messages or (log time, message) pairs."""
    def own(entry) -> bool:
        msg = entry[1] if isinstance(entry, tuple) else entry
        return all(": recording" in st.name and "recorder" in st.name for st in msg.status)
    return {t: [m for m in msgs if not (t == "/diagnostics" and own(m))]
            for t, msgs in decoded.items()}


def _check_contents(decoded: dict[str, list], counts: dict[str, int]) -> None:
    """Message contents equal what the helper published (both readers give attribute access)."""
    blocks = decoded["/blocks"]
    assert [b.sequence for b in blocks] == list(range(counts["/blocks"]))
    for i, block in enumerate(blocks):
        force, displacement = expected.block_arrays(i)
        assert list(block.force) == force
        assert list(block.displacement) == displacement
        assert (block.header.stamp.sec, block.header.stamp.nanosec) == (i, 160_000_000)
        assert block.header.frame_id == "tree7" and block.force_unit == "N"
    assert [m.data for m in decoded["/chatter"]] == [
        expected.chatter_text(i) for i in range(counts["/chatter"])]
    assert [m.temperature for m in decoded["/sensor"]] == [
        expected.temperature(i) for i in range(counts["/sensor"])]
    assert [d.status[0].message for d in decoded["/diagnostics"]] == [
        expected.diag_message(i) for i in range(counts["/diagnostics"])]
    (plan,) = decoded["/excitation/plan"]
    assert list(plan.frequencies) == expected.PLAN_FREQUENCIES and plan.plan_id == 7


def test_record_everything_sigint(spawn, tmp_path: Path) -> None:
    bag = tmp_path / "run" / "bag"
    publisher = _start_graph(spawn, count=25, late=True)
    recorder = _start_recorder(spawn, bag)
    counts = _published_counts(publisher)
    assert counts["/late"] == 3
    recorder.send(signal.SIGINT)
    assert recorder.wait(30) == 0, recorder.describe()

    # independent reader: mcap + mcap_ros2
    by_mcap = _mcap_messages(bag)
    published = _from_graph(by_mcap)
    for topic, count in counts.items():
        assert len(published[topic]) == count, (topic, recorder.describe())
    _check_contents({t: [m for _, m in msgs] for t, msgs in published.items()}, counts)
    assert {"/rosout", "/parameter_events"} <= set(by_mcap)
    logs = [m.msg for _, m in by_mcap["/rosout"]]
    assert "graph_publisher: publishing" in logs
    events = [m for _, m in by_mcap["/parameter_events"] if m.node == "/graph_publisher"]
    assert any(p.name == "gain" and p.value.double_value == 2.5
               for e in events for p in e.changed_parameters)
    # log time = reception wall time, ordered per topic
    for msgs in by_mcap.values():
        times = [t for t, _ in msgs]
        assert times == sorted(times)
    assert abs(by_mcap["/blocks"][0][0] / 1e9 - time.time()) < 600

    # rosbags decodes the same
    by_rosbags = _rosbags_messages(bag)
    assert {t: len(m) for t, m in by_rosbags.items()} == {t: len(m) for t, m in by_mcap.items()}
    _check_contents(_from_graph(by_rosbags), counts)

    # metadata.yaml: final, lists every topic with its count, QoS as offered
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["version"] == 9
    listed = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {n: t["message_count"] for n, t in listed.items()} == {
        t: len(m) for t, m in by_mcap.items()}
    assert listed["/excitation/plan"]["topic_metadata"]["offered_qos_profiles"][0][
        "durability"] == "transient_local"
    assert listed["/sensor"]["topic_metadata"]["offered_qos_profiles"][0][
        "reliability"] == "best_effort"
    assert not (meta.get("custom_data") or {}).get("fracmon.state")

    # type hashes as announced by the publishers, definitions embedded and consistent
    summary = inspect_bag(bag)
    assert summary.problems == ()
    assert all(t.has_definition and t.definition_hash_ok for t in summary.topics)
    assert "RIHS01_" in summary.topic("/blocks").type_hash

    # the recorder logged its counts per topic
    recorder.wait_for(r"/blocks: 25", stream="stderr", timeout=1)
    recorder.wait_for(r"recorded \d+ messages on \d+ topics", stream="stderr", timeout=1)


def test_sigterm_closes_and_sigkill_keeps_flushed_chunks(spawn, run, tmp_path: Path) -> None:
    """Two recorders on one graph: SIGTERM leaves a complete bag; after SIGKILL the flushed
    chunks survive, ``bag info`` says what happened and ``bag recover`` gets them back."""
    clean, killed = tmp_path / "clean", tmp_path / "killed"
    publisher = _start_graph(spawn, count=12, subscribers=2)
    term = _start_recorder(spawn, clean, name="recorder_term")
    kill = _start_recorder(spawn, killed, name="recorder_kill")
    counts = _published_counts(publisher)

    # the killed recorder's provisional metadata catches up within a few flush periods
    deadline = time.monotonic() + 20
    while True:
        try:
            meta = yaml.safe_load((killed / "metadata.yaml").read_text())
            listed = {t["topic_metadata"]["name"]: t["message_count"]
                      for t in meta["rosbag2_bagfile_information"]["topics_with_message_count"]}
        except (OSError, TypeError, KeyError, yaml.YAMLError):
            listed = {}
        # /diagnostics also holds the recorders' own statuses
        if all(listed.get(t) == counts[t] for t in TEST_TOPICS - {"/diagnostics"}) and \
                listed.get("/diagnostics", 0) >= counts["/diagnostics"]:
            time.sleep(0.6)  # three more flush periods: the helper's last status is flushed
            break
        assert time.monotonic() < deadline, (listed, kill.describe())
        time.sleep(0.2)
    kill.send(signal.SIGKILL)
    kill.wait(10)
    term.send(signal.SIGTERM)
    assert term.wait(30) == 0, term.describe()

    complete = _from_graph(_mcap_messages(clean))
    assert all(len(complete[t]) == counts[t] for t in TEST_TOPICS)
    _check_contents({t: [m for _, m in msgs] for t, msgs in complete.items()}, counts)

    # killed: no footer, clear report, nothing lost before the last flush
    scan = scan_mcap(killed / "killed.mcap")
    assert not scan.complete and scan.chunks >= 1
    info = run([FRACMON, "bag", "info", killed])
    assert info.returncode != 0
    assert "killed.mcap: truncated MCAP file" in info.stderr
    assert "fracmon bag recover" in info.stderr and "\n" not in info.stderr.strip()
    fixed = run([FRACMON, "bag", "recover", killed, "--output", tmp_path / "fixed"])
    assert fixed.returncode == 0, fixed.stderr
    recovered = _from_graph(_mcap_messages(tmp_path / "fixed"))
    assert all(len(recovered[t]) == counts[t] for t in TEST_TOPICS)
    _check_contents({t: [m for _, m in msgs] for t, msgs in recovered.items()}, counts)


def test_bad_output_is_a_clear_error(run, tmp_path: Path) -> None:
    (tmp_path / "exists").mkdir()
    result = run([RECORDER, "--ros-args", "-p", f"output:={tmp_path / 'exists'}"], timeout=30)
    assert result.returncode == 2
    assert "exists already" in result.stderr and str(tmp_path / "exists") in result.stderr
    result = run([RECORDER, "--ros-args", "-p", f"output:={tmp_path / 'x'}", "-p",
                  "exclude:=(["], timeout=30)
    assert result.returncode == 2 and "not a regular expression" in result.stderr


# -- offline: writer, flush, recovery, definitions -------------------------------------------

def _serialized_blocks(n: int) -> list[bytes]:
    from fracmon_msgs.msg import SampleBlock
    from rclpy.serialization import serialize_message

    out = []
    for i in range(n):
        force, displacement = expected.block_arrays(i)
        out.append(serialize_message(SampleBlock(sequence=i, force=force,
                                                 displacement=displacement)))
    return out


def test_writer_flush_then_recover(tmp_path: Path) -> None:
    """Flushed messages are in complete chunks before close; a file cut after them recovers."""
    types = TypeDefinitions()
    bag = BagWriter(tmp_path / "bag")
    bag.open()
    topic = bag.add_topic("/blocks", types.definition("fracmon_msgs/msg/SampleBlock"),
                          typename="fracmon_msgs/msg/SampleBlock")
    data = _serialized_blocks(30)
    for i, payload in enumerate(data[:20]):
        bag.write(topic, 1_000 + i, payload)
    bag.flush()
    flushed = (tmp_path / "bag" / "bag.mcap").stat().st_size
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    assert info["custom_data"]["fracmon.state"] == "recording"
    assert info["topics_with_message_count"][0]["message_count"] == 20
    for i, payload in enumerate(data[20:]):
        bag.write(topic, 2_000 + i, payload)
    assert bag.close() == {"/blocks": 30}
    assert inspect_bag(tmp_path / "bag").topic("/blocks").count == 30

    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cut.mcap").write_bytes((tmp_path / "bag" / "bag.mcap").read_bytes()[:flushed + 7])
    with pytest.raises(BagError, match="no metadata.yaml next to cut.mcap"):
        inspect_bag(cut)
    with pytest.raises(BagError, match=r"cut.mcap: truncated MCAP file: file ends inside a"
                                       r" .* 1 complete chunk"):
        inspect_bag(cut / "cut.mcap")
    report = recover_bag(cut / "cut.mcap", tmp_path / "out")
    assert report.counts == {"/blocks": 20}
    with Reader(tmp_path / "out") as reader:
        assert [bytes(raw) for _, _, raw in reader.messages()] == data[:20]


def test_definitions_match_the_ros_build() -> None:
    """Hashes of the embedded definitions equal the ones the ROS build generated (the .json
    type descriptions installed next to the .msg files)."""
    types = TypeDefinitions()
    for typename in ("fracmon_msgs/msg/SampleBlock", "fracmon_msgs/msg/OrderEstimate",
                     "std_msgs/msg/String", "diagnostic_msgs/msg/DiagnosticArray",
                     "rcl_interfaces/msg/Log", "rcl_interfaces/msg/ParameterEvent"):
        definition = types.definition(typename)
        pkg, _, name = typename.split("/")
        described = json.loads((Path(sys.prefix) / "share" / pkg / "msg" / f"{name}.json")
                               .read_text())
        (built,) = [h["hash_string"] for h in described["type_hashes"]
                    if h["type_name"] == typename]
        assert definition.rihs01 == built, typename
    block = types.definition("fracmon_msgs/SampleBlock")
    assert block.source.endswith("share/fracmon_msgs/msg/SampleBlock.msg")
    assert "float64[] force" in block.text and "MSG: std_msgs/Header" in block.text
    with pytest.raises(BagError, match="no definition for message type nope_msgs/msg/X"):
        types.definition("nope_msgs/msg/X")


def test_topic_selection() -> None:
    from fracmon_ros.bagio import TopicFilter

    every = TopicFilter()
    assert every("/rosout") and every("/coverage/response")
    no_logs = TopicFilter(exclude=r"^/(rosout|parameter_events)$")
    assert not no_logs("/rosout") and no_logs("/rosout_agg") and no_logs("/diagnostics")
    only = TopicFilter(["/a", "/b", ""], exclude="b$")
    assert only("/a") and not only("/b") and not only("/c")
    assert only.missing(["/a", "/x"]) == ["/b"]
    with pytest.raises(ValueError, match=r"exclude = '\(\[' is not a regular expression"):
        TopicFilter(exclude="([")


def test_provisional_metadata_text_is_the_full_dump(tmp_path: Path) -> None:
    """metadata.yaml from the cached topic texts is, character for character, libyaml's dump of
    the whole metadata: no topic, topics with many QoS profiles, odd names, long custom data
    that the emitter folds, a topic added after a flush."""
    from fracmon_ros.bagio.writer import _yaml_text
    from fracmon_ros.ros.runtime import bag_qos
    from fracmon_ros.ros.topics import BLOCK_QOS, DIAGNOSTICS_QOS

    types = TypeDefinitions()
    bag = BagWriter(tmp_path / "bag", custom_data={"fracmon.recorder": "/recorder"})
    bag.open()

    def same(counts: dict[str, int], custom: dict[str, str] | None) -> None:
        full = _yaml_text({"rosbag2_bagfile_information": bag._metadata(counts, custom)})
        assert bag._metadata_text(counts, custom) == full

    same({}, None)
    diag = bag.add_topic("/diagnostics", types.definition("diagnostic_msgs/msg/DiagnosticArray"),
                         typename="diagnostic_msgs/msg/DiagnosticArray",
                         offered_qos=[bag_qos(DIAGNOSTICS_QOS)] * 30)
    block = types.definition("fracmon_msgs/msg/SampleBlock")
    topics = [bag.add_topic(name, block, typename="fracmon_msgs/msg/SampleBlock",
                            offered_qos=[bag_qos(BLOCK_QOS)])
              for name in ("/f0/response", "/a b/'quoted': #x", "/" + "long" * 40)]
    for i, topic in enumerate([diag, *topics]):
        for k in range(i):
            bag.write(topic, 1_700_000_000_000_000_000 + 1000 * i + k, b"\0\1\0\0")
    custom = {"fracmon.loss": json.dumps({f"/f{i}": {"received": i} for i in range(300)}),
              "fracmon.write_failure": "No space left on device, " * 12, "odd": "it's: #x"}
    same(bag.counts, custom)
    bag.flush()
    bag.add_topic("/later", block, typename="fracmon_msgs/msg/SampleBlock")
    same(bag.counts, {**custom, "fracmon.state": "recording"})
    bag.close()
    on_disk = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    assert on_disk["rosbag2_bagfile_information"]["message_count"] == 6
    assert inspect_bag(tmp_path / "bag").topic("/a b/'quoted': #x").count == 2
