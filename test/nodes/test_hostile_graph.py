"""A hostile graph, real processes: a second publisher on ``response`` ahead in sample
index, and a recorder whose disk fills up.

* The identifier follows one source per input (the first publisher heard, or the one named by
  ``response_source``): the intruder's blocks are counted and ignored (no "producer restart",
  nothing rejected as going backwards), ``/diagnostics`` says WARN naming both nodes; the
  recorder counts both publishers apart and warns.
* ``sensor_bridge`` follows the force publisher named by ``force_source`` and ignores another.
* A recorder on a 1 MiB tmpfs: it stops at the first failed write, ERROR on ``/diagnostics``
  with the reason, exits 1 with one line, and leaves a bag that the ``mcap`` reader reads back,
  whose metadata says from which message and sample index on nothing was written.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import test_graph_integration as graph
from test_graph_integration import HELPERS, node_cmd

pytestmark = pytest.mark.graph
observer = graph.observer
quick_overrides = graph.quick_overrides
NAME = "identifier: fractional order"
RECORDER = Path(sys.executable).with_name("recorder")
AHEAD = 2_000_000
"""Samples the intruder's stream is ahead of the real one."""


def _source(spawn, ns: str, name: str, *extra: str):
    src = spawn([sys.executable, str(HELPERS / "garbage_source.py"), "--namespace", ns,
                 "--attack", "none", "--name", name, "--rtf", "100", *extra], name=name)
    src.wait_for(r'"ready"', 60)
    return src


def _wait_following(obs, ns: str, real, procs) -> None:
    """Until the identifier follows ``real`` on both inputs: "first heard" is first at the
    identifier, and on a loaded machine the identifier can discover a publisher more than a
    second after the publisher matched it (CI once had the intruder's plan and blocks arrive
    first)."""
    want = f"{ns}/{real.name}"
    obs.spin_until(lambda: all(obs.values(NAME).get(f"{ns}/{topic}: source") == want
                               for topic in ("response", "excitation/plan")),
                   60, f"the identifier following {want}", procs)


def _check_followed(obs, ns: str, real, intruder, procs) -> dict[str, str]:
    """Every block of ``real`` used, every block of ``intruder`` counted and ignored."""
    sent = json.loads(real.wait_for(r'"done"', 120))["done"]
    ignored = json.loads(intruder.wait_for(r'"done"', 120))["done"]

    def settled() -> bool:
        v = obs.values(NAME)
        return (int(v.get(f"{ns}/response: ignored_messages", 0)) == ignored
                and int(v.get("blocks", 0)) == sent)
    try:
        obs.spin_until(settled, 90, f"{ignored} blocks ignored, {sent} used", procs)
    except AssertionError as exc:
        raise AssertionError(f"{obs.values(NAME)}\n{exc}") from None
    v = obs.values(NAME)
    assert v[f"{ns}/response: publishers"] == "2"
    assert v[f"{ns}/response: source"] == f"{ns}/{real.name}"
    assert int(v["producer_restarts"]) == 0 and int(v["rejected_backwards"]) == 0, v
    assert int(v["rejected_blocks"]) == 0, v
    st = obs.status[f"{ns}/{NAME}"]
    assert st.level[0] >= 1 and f"{ns}/{intruder.name}" in st.message, st.message
    obs.spin_until(lambda: len(obs.estimates) >= 1, 60, "an estimate", procs)
    assert all(e.dominant_order == pytest.approx(0.5) for e in obs.estimates)
    return v


def test_identifier_follows_the_first_source_and_recorder_counts_both(
        spawn, observer, quick_overrides, tmp_path: Path) -> None:
    ns = "/h23_first"
    obs = observer(ns)
    bag = tmp_path / "bag"
    ident = spawn(node_cmd("identifier", ns, quick_overrides), name="identifier")
    ident.wait_for("waiting for the excitation plan", 60, stream="stderr")  # subscribed
    recorder = spawn([RECORDER, "--ros-args", "-p", f"output:={bag}", "-p",
                      f"topics:=[{ns}/response]", "-p", "discovery_period:=0.2"],
                     name="recorder")
    recorder.wait_for("recording to", 60, stream="stderr")
    both = ("--subscribers", "2")  # the identifier and the recorder
    real = _source(spawn, ns, "garbage_source", "--periods", "4", "--rtf", "50", *both)
    recorder.wait_for(f"recording {ns}/response", 60, stream="stderr")
    _wait_following(obs, ns, real, [ident, real])
    intruder = _source(spawn, ns, "intruder", "--periods", "3", "--offset", str(AHEAD), *both)
    _check_followed(obs, ns, real, intruder, [ident, real, intruder])
    recorder.wait_for(r"2 publishers of sample blocks", 30, stream="stderr")
    recorder.send(signal.SIGINT)
    assert recorder.wait(30) == 0, recorder.describe()
    from fracmon_ros.bagio import inspect_bag

    loss = json.loads(inspect_bag(bag).custom_data["fracmon.loss"])[f"{ns}/response"]
    assert loss["publishers"] == 2
    per = loss["per_publisher"]
    assert set(per) == {f"{ns}/garbage_source", f"{ns}/intruder"}, per
    assert per[f"{ns}/intruder"]["before_start_samples"] >= AHEAD  # its own count, apart
    assert per[f"{ns}/garbage_source"]["lost_messages"] == 0


def test_identifier_follows_the_named_source(spawn, observer, quick_overrides) -> None:
    """The intruder speaks first; ``response_source`` names the real producer."""
    ns = "/h23_named"
    obs = observer(ns)
    ident = spawn(node_cmd("identifier", ns, quick_overrides, "-p",
                           f"response_source:={ns}/garbage_source", "-p",
                           f"plan_source:={ns}/garbage_source"), name="identifier")
    ident.wait_for("waiting for the excitation plan", 60, stream="stderr")  # subscribed
    intruder = _source(spawn, ns, "intruder", "--periods", "4", "--offset", str(AHEAD))
    real = _source(spawn, ns, "garbage_source", "--periods", "3")
    _check_followed(obs, ns, real, intruder, [ident, real, intruder])


# -- the recorder on a full disk ---------------------------------------------------------------

@pytest.fixture
def small_disk(tmp_path: Path):
    """A 4 MiB tmpfs (needs root; skipped with the reason otherwise), unmounted afterwards.

    Not smaller: rosbags closes a chunk by itself at 1 MiB, and on a loaded machine the
    recorder's 0.1 s flush can come late enough for that; a disk that cannot hold one such
    chunk would leave nothing on it to check."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs ({done.stderr.strip()}; needs root)")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_recorder_on_a_full_disk(spawn, observer, small_disk: Path) -> None:
    from mcap.reader import make_reader

    from fracmon_ros.bagio import inspect_bag
    from fracmon_ros.bagio.loss import block_header

    bag = small_disk / "bag"
    topic, samples = "/full/t0", 1024  # 8 KiB blocks: the disk is full within two seconds
    obs = observer("/full")
    recorder = spawn([RECORDER, "--ros-args", "-r", "__ns:=/full", "-p", f"output:={bag}", "-p",
                      f"topics:=[{topic}]", "-p", "flush_period:=0.1", "-p",
                      "discovery_period:=0.2"], name="recorder")
    # the observer hears the recorder before the disk fills (it lives two seconds after that)
    obs.spin_until(lambda: obs.level("recorder: recording") is not None, 60,
                   "the recorder on /diagnostics", [recorder])
    publisher = spawn([sys.executable, str(HELPERS / "block_publisher.py"), "--prefix", "/full",
                       "--count", "3000", "--samples", str(samples), "--rate", "300"],
                      name="publisher")
    # /diagnostics says ERROR with the reason (then the recorder exits: the status must reach
    # the observer all the same)
    try:
        obs.spin_until(lambda: obs.level("recorder: recording") == 2, 60,
                       "ERROR on /diagnostics", [publisher])
    except AssertionError as exc:
        raise AssertionError(f"{exc}\n{recorder.describe()}") from None
    assert "No space left on device" in obs.status["/full/recorder: recording"].message
    assert recorder.wait(60) == 1, recorder.describe()
    errors = [x for x in recorder.lines("stderr") if x.startswith("recorder: error:")]
    assert len(errors) == 1 and "No space left on device" in errors[0], recorder.describe()
    assert "Traceback" not in recorder.stderr

    # the bag: readable by the mcap reader alone, and by fracmon
    with (bag / "bag.mcap").open("rb") as handle:
        data = [m.data for _, _, m in make_reader(handle).iter_messages()]
    assert len(data) > 10
    summary = inspect_bag(bag)
    assert summary.topic(topic).count == len(data)
    failure = json.loads(summary.custom_data["fracmon.write_failure"])
    assert failure["reason"] == "No space left on device"
    assert failure["messages_on_disk"] == {topic: len(data)}
    (indices,) = failure["not_written_from"][topic]["sample_index"].values()
    assert failure["not_written_from"][topic]["message"] == len(data)
    # blocks 0 … n-1 on disk, in order; nothing written from sample n·1024 on
    assert [block_header(d)[1] for d in data] == [k * samples for k in range(len(data))]
    assert indices == len(data) * samples
    assert any("write failed" in p for p in summary.problems)


# -- sensor_bridge: one source per sensor input --------------------------------------------------

_WRENCH = """
import sys, time, rclpy
from geometry_msgs.msg import WrenchStamped
rclpy.init()
node = rclpy.create_node(sys.argv[1], namespace=sys.argv[2])
pub = node.create_publisher(WrenchStamped, "force", 100)
print("ready", flush=True)
k = 0
while rclpy.ok():
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = k // 100, (k % 100) * 10_000_000
    msg.header.frame_id = "ft"
    msg.wrench.force.x = float(k % 7)
    pub.publish(msg)
    k += 1
    rclpy.spin_once(node, timeout_sec=0.01)
"""


def test_sensor_bridge_follows_one_force_publisher(spawn, observer) -> None:
    ns = "/h23_bridge"
    obs = observer(ns)
    bridge = spawn([str(Path(sys.executable).with_name("sensor_bridge")), "--ros-args", "-r",
                    f"__ns:={ns}", "-p", f"force_source:={ns}/ft_b"], name="sensor_bridge")
    a = spawn([sys.executable, "-c", _WRENCH, "ft_a", ns], name="ft_a")
    b = spawn([sys.executable, "-c", _WRENCH, "ft_b", ns], name="ft_b")
    a.wait_for("ready", 60)
    b.wait_for("ready", 60)
    key = f"{ns}/force"

    def both_seen() -> bool:
        v = obs.values("sensor_bridge: sensor bridge")
        return v.get(f"{key}: publishers") == "2" and int(v.get(f"{key}: ignored_messages",
                                                                0)) > 20
    obs.spin_until(both_seen, 60, "two force publishers, one ignored", [bridge, a, b])
    v = obs.values("sensor_bridge: sensor bridge")
    assert v[f"{key}: source"] == f"{ns}/ft_b"
    st = obs.status[f"{ns}/sensor_bridge: sensor bridge"]
    assert st.level[0] >= 1 and f"{ns}/ft_a" in st.message, st.message
