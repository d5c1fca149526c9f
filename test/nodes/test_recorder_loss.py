"""The recorder never loses data silently: gaps are counted per topic and reported on
``/diagnostics`` and in the bag (``custom_data`` ``fracmon.loss``), read back with ``mcap`` and
``rosbags``; offline, the CDR header reader and the loss accounting.

Graph tests run real processes: ``test/helpers/block_publisher.py`` (sample blocks with
deliberate gaps, or a many-topic load) and the ``recorder`` console script.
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

from fracmon_ros.bagio.loss import LossTracker, block_header

RECORDER = Path(sys.executable).with_name("recorder")


def _record(spawn, tmp_path: Path, publisher_args: list[str], settle: float = 1.6):
    """Run block_publisher with a recorder; returns (published counts, bag path)."""
    bag = tmp_path / "bag"
    recorder = spawn([RECORDER, "--ros-args", "-p", f"output:={bag}", "-p",
                      "discovery_period:=0.1", "-p", "flush_period:=0.2"], name="recorder")
    publisher = spawn([PYTHON, HELPERS / "block_publisher.py", *publisher_args],
                      name="block_publisher")
    done = json.loads(publisher.wait_for(r'"done"', timeout=90))
    # the publisher keeps its history: let the recorder take it and publish a status
    recorder.wait_for(r"recording /", stream="stderr", timeout=5)
    time.sleep(settle)
    recorder.send(signal.SIGINT)
    assert recorder.wait(60) == 0, recorder.describe()
    publisher.send(signal.SIGINT)
    return done, bag, recorder


def _bag_contents(bag: Path) -> tuple[dict[str, list[int]], list, dict]:
    """(topic -> block sequences, the recorder's DiagnosticStatus list, rosbag2 metadata from the
    MCAP file) with the mcap reader only."""
    sequences: dict[str, list[int]] = defaultdict(list)
    statuses = []
    with next(bag.glob("*.mcap")).open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=True):
            if channel.topic == "/diagnostics":
                statuses += [st for st in msg.status if st.name == "/recorder: recording"]
            elif hasattr(msg, "sequence"):
                sequences[channel.topic].append(int(msg.sequence))
        (record,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
    embedded = yaml.safe_load(record.metadata["serialized_metadata"])
    return dict(sequences), statuses, embedded


def _level(status) -> int:
    """DiagnosticStatus.level as an int (readers give bytes or int)."""
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def _yaml_loss(bag: Path) -> dict[str, dict[str, int]]:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return json.loads(meta["custom_data"]["fracmon.loss"])


@pytest.mark.graph
def test_sequence_gap_is_reported(spawn, tmp_path: Path) -> None:
    """t0 misses sequences 10–14, t1 starts at 7 (published before anyone listened), t2 is
    complete: the counts say so on /diagnostics (WARN) and in both metadata copies."""
    done, bag, recorder = _record(spawn, tmp_path, [
        "--prefix", "/gap", "--topics", "3", "--count", "30", "--samples", "16", "--rate", "50",
        "--skip", "10:5", "--start", "7"])
    assert done["published"] == {"/gap/t0": 30, "/gap/t1": 30, "/gap/t2": 30}
    sequences, statuses, embedded = _bag_contents(bag)
    assert sequences["/gap/t0"] == list(range(10)) + list(range(15, 35))
    assert sequences["/gap/t1"] == list(range(7, 37))
    assert sequences["/gap/t2"] == list(range(30))

    loss = _yaml_loss(bag)
    assert json.loads(embedded["custom_data"]["fracmon.loss"]) == loss
    assert (loss["/gap/t0"]["received"], loss["/gap/t0"]["lost"],
            loss["/gap/t0"]["lost_samples"], loss["/gap/t0"]["before_start"]) == (30, 5, 80, 0)
    assert (loss["/gap/t1"]["lost"], loss["/gap/t1"]["before_start"],
            loss["/gap/t1"]["before_start_samples"]) == (0, 7, 112)
    assert (loss["/gap/t2"]["received"], loss["/gap/t2"]["lost"],
            loss["/gap/t2"]["before_start"]) == (30, 0, 0)

    last = statuses[-1]
    assert _level(last) == 1, last  # WARN
    assert "5 messages lost on 1 topics" in last.message
    assert "7 blocks published before the first one received" in last.message
    values = {kv.key: kv.value for kv in last.values}
    assert values["/gap/t0: lost"] == "5" and values["/gap/t0: lost_samples"] == "80"
    assert values["/gap/t2: lost"] == "0" and values["/gap/t2: received"] == "30"
    assert values["dds_sample_lost_events"] == "supported"
    recorder.wait_for(r"/gap/t0: 5 messages lost while recording; 80 samples missing",
                      stream="stderr", timeout=1)

    # rosbags (which does not expose custom_data) still reads the bag with the entry in it
    with Reader(bag) as reader:
        counts = defaultdict(int)
        for conn, _, _ in reader.messages():
            counts[conn.topic] += 1
    assert counts["/gap/t0"] == 30 and counts["/gap/t1"] == 30 and counts["/gap/t2"] == 30


@pytest.mark.graph
def test_many_topics_at_a_high_rate_lose_nothing_silently(spawn, tmp_path: Path) -> None:
    """20 topics of 500-sample blocks as fast as the publisher goes, the recorder stopped as
    soon as the publisher is done: every block published is in the bag or counted as lost, and
    the recorder's closing log names the topics that lost something (and only those)."""
    done, bag, recorder = _record(spawn, tmp_path, [
        "--prefix", "/load", "--topics", "20", "--count", "400", "--samples", "500",
        "--rate", "0"], settle=0.0)
    sequences, _, _ = _bag_contents(bag)
    loss = _yaml_loss(bag)
    log = recorder.stderr
    for topic, published in done["published"].items():
        got = sequences.get(topic, [])
        # no duplicate (log time = reception time: a repaired sample may come later)
        assert len(got) == len(set(got)), topic
        entry = loss[topic]
        assert entry["received"] == len(got)
        assert len(got) + entry["lost"] + entry["before_start"] == published, (topic, entry)
        missing = entry["lost"] + entry["before_start"]
        assert (f"  {topic}: {len(got)} — " in log) == bool(missing), (topic, entry)
    # (the run may end within the first second of /diagnostics: its status is checked by the
    # gap test above, not here)


# -- offline -----------------------------------------------------------------------------------

def _block(seq: int, first: int, n: int, frame: str = "tree7") -> bytes:
    from fracmon_msgs.msg import SampleBlock
    from rclpy.serialization import serialize_message

    msg = SampleBlock(sequence=seq, first_sample_index=first, force=[0.5] * n,
                      displacement=[0.25] * n, source="x")
    msg.header.frame_id = frame
    return serialize_message(msg)


@pytest.mark.parametrize("frame", ["", "a", "tree7", "formation_10"])
@pytest.mark.parametrize("n", [0, 1, 500])
def test_block_header_reads_cdr(frame: str, n: int) -> None:
    data = _block(2**40 + 3, 10**12 + 5, n, frame)
    assert block_header(data) == (2**40 + 3, 10**12 + 5, n)
    with pytest.raises(ValueError, match="truncated SampleBlock"):
        block_header(data[:24])
    with pytest.raises(ValueError, match="not a plain CDR payload"):
        block_header(b"\x00\x07\x00\x00" + data[4:])


def test_tracker_counts_gaps_restarts_and_garbage() -> None:
    tracker = LossTracker()
    tracker.add_topic("/r", "fracmon_msgs/msg/SampleBlock")
    tracker.add_topic("/s", "std_msgs/msg/String")
    for seq in (4, 5, 8, 9):  # 4 before the start, 6–7 lost
        assert tracker.observe("/r", _block(seq, seq * 10, 10), b"A") is None
    for seq in (0, 1):  # a second publisher on the same topic: its own stream
        tracker.observe("/r", _block(seq, seq * 10, 10), b"B")
    tracker.observe("/r", _block(0, 0, 10), b"A")  # publisher A restarted
    assert "truncated" in tracker.observe("/r", b"\x00\x01\x00\x00\x01", b"A")
    for pub_seq in (1, 2, 5):  # other topics: the middleware's sequence numbers
        tracker.observe("/s", b"", b"P", pub_seq)
    tracker.message_lost("/s", 4)
    tracker.message_lost("/r", 6)  # the same drops the sequences show (2 gaps + 4 at the start)
    r, s = tracker.topic("/r"), tracker.topic("/s")
    assert (r.received, r.lost, r.lost_samples, r.before_start, r.before_start_samples,
            r.restarts, r.undecodable, r.dds_lost) == (8, 2, 20, 4, 40, 1, 1, 6)
    assert (s.received, s.lost_messages, s.dds_lost, s.lost) == (3, 2, 4, 4)
    assert set(tracker.missing()) == {"/r", "/s"}
    assert json.loads(tracker.to_json())["/r"]["lost"] == 2


def test_messages_left_at_the_stop_count_as_lost() -> None:
    """What a stopping recorder had no time left to write (TAKE_LIMIT) is lost, and says so."""
    tracker = LossTracker()
    tracker.add_topic("/r", "fracmon_msgs/msg/SampleBlock")
    for seq in range(3):
        tracker.observe("/r", _block(seq, seq * 10, 10), b"A")
    assert not tracker.missing()
    tracker.not_written("/r", 2)
    r = tracker.topic("/r")
    assert (r.received, r.lost_messages, r.left_at_stop, r.lost) == (3, 0, 2, 2)
    report = json.loads(tracker.to_json())["/r"]
    assert (report["lost"], report["left_at_stop"]) == (2, 2) and "/r" in tracker.missing()
