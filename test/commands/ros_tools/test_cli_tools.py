"""``fracmon topic list | info | echo | hz`` and ``fracmon param get | set | list | describe |
dump`` against a live node in another process (``test/helpers/talker_node.py``), plus the
pure helpers behind them."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import HELPERS, PYTHON, Process

from fracmon_ros.ros_cli.introspection import (
    RateWindow,
    format_hz,
    format_json,
    format_yaml,
    message_to_csv,
    message_to_data,
    select_field,
)
from fracmon_ros.ros_cli.param_client import format_value, parse_value

FRACMON = Path(sys.executable).with_name("fracmon")


@pytest.fixture(scope="module")
def talker(ros_env: dict[str, str]):
    proc = Process([PYTHON, HELPERS / "talker_node.py", "--rate", "20"], ros_env, name="talker")
    try:
        proc.wait_for(r'"ready"', timeout=30)
        yield proc
    finally:
        proc.stop()


def _fracmon(spawn, *args: object) -> Process:
    return spawn([FRACMON, *args], name="fracmon " + " ".join(map(str, args[:2])))


def _finish(proc: Process, timeout: float = 45.0) -> tuple[int, str, str]:
    code = proc.wait(timeout)
    return code, proc.stdout, proc.stderr


def test_topic_commands(talker, spawn) -> None:
    # discovery on a loaded 2-core machine can take longer than the default 1.5 s
    listing = _fracmon(spawn, "topic", "list", "-t", "--spin-time", "6")
    echo3 = _fracmon(spawn, "topic", "echo", "/demo/chatter", "--count", "3", "--timeout", "30")
    block = _fracmon(spawn, "topic", "echo", "demo/block", "--once", "--json", "--full-length",
                     "--timeout", "30")
    hz = _fracmon(spawn, "topic", "hz", "/demo/chatter", "--count", "15", "--json",
                  "--timeout", "30")

    code, out, err = _finish(listing)
    assert code == 0, err
    lines = out.splitlines()
    assert "/demo/chatter [std_msgs/msg/String]" in lines
    assert "/demo/block [fracmon_msgs/msg/SampleBlock]" in lines
    assert {"/rosout [rcl_interfaces/msg/Log]",
            "/parameter_events [rcl_interfaces/msg/ParameterEvent]"} <= set(lines)

    code, out, err = _finish(echo3)
    assert code == 0, err
    docs = [d for d in yaml.safe_load_all(out) if d]
    assert len(docs) == 3
    ticks = [int(d["data"].split()[1]) for d in docs]
    assert ticks == list(range(ticks[0], ticks[0] + 3))

    code, out, err = _finish(block)
    assert code == 0, err
    msg = json.loads(out.strip().splitlines()[0])
    assert list(msg) == ["header", "sample_period", "sequence", "first_sample_index", "force",
                         "displacement", "force_name", "force_unit", "displacement_name",
                         "displacement_unit", "source"]
    assert msg["force"] == [float(k) for k in range(300)]
    assert msg["displacement"] == [0.5 * k for k in range(300)]
    assert msg["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "tree7"}

    code, out, err = _finish(hz)
    assert code == 0, err
    final = json.loads(out.strip().splitlines()[-1])
    assert final["final"] and final["messages"] == 15 and final["window"] == 15
    assert 4.0 < final["rate"] < 100.0  # talker publishes at 20 Hz; loose on purpose
    assert final["min"] <= 1 / final["rate"] <= final["max"]


def test_ros2cli_layouts(talker, spawn) -> None:
    """node list / node info / topic info -v / echo --field, --csv, --no-arr as ros2cli prints
    them (compared line by line with ros2cli's output for the same talker)."""
    nodes = _fracmon(spawn, "node", "list", "--spin-time", "6")
    info = _fracmon(spawn, "node", "info", "/demo/talker", "--spin-time", "6")
    verbose = _fracmon(spawn, "topic", "info", "-v", "/demo/chatter", "--spin-time", "6")
    field = _fracmon(spawn, "topic", "echo", "/demo/chatter", "--once", "--field", "data",
                     "--timeout", "30")
    csv = _fracmon(spawn, "topic", "echo", "/demo/block", "--once", "--csv",
                   "--truncate-length", "2", "--timeout", "30")
    no_arr = _fracmon(spawn, "topic", "echo", "/demo/block", "--once", "--no-arr",
                      "--timeout", "30")
    bad_field = _fracmon(spawn, "topic", "echo", "/demo/block", "--once", "--field", "forse",
                         "--timeout", "30")

    code, out, err = _finish(nodes)
    assert code == 0 and "/demo/talker" in out.splitlines(), err
    assert not any(line.startswith("/_") or "/_fracmon" in line for line in out.splitlines())

    code, out, err = _finish(info)
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == "/demo/talker"
    headers = [line for line in lines if line.startswith("  ") and line.endswith(":")
               and not line.startswith("    ")]
    assert headers == ["  Subscribers:", "  Publishers:", "  Service Servers:",
                       "  Service Clients:", "  Action Servers:", "  Action Clients:"]
    publishers = lines[lines.index("  Publishers:") + 1:lines.index("  Service Servers:")]
    assert {"    /demo/chatter: std_msgs/msg/String",
            "    /demo/block: fracmon_msgs/msg/SampleBlock"} <= set(publishers)
    assert "    /demo/talker/get_parameters: rcl_interfaces/srv/GetParameters" in lines

    code, out, err = _finish(verbose)
    assert code == 0, err
    lines = out.splitlines()
    assert lines[:4] == ["Type: std_msgs/msg/String", "", "Publisher count: 1", ""]
    assert lines[4:7] == ["Node name: talker", "Node namespace: /demo",
                          "Topic type: std_msgs/msg/String"]
    assert lines[7].startswith("Topic type hash: RIHS01_")
    assert lines[8] == "Endpoint type: PUBLISHER"
    assert re.fullmatch(r"GID: [0-9a-f]{2}(\.[0-9a-f]{2}){15,}", lines[9]), lines[9]
    assert lines[10:12] == ["QoS profile:", "  Reliability: RELIABLE"]
    assert lines[12].startswith("  History (Depth): ")
    assert lines[13:18] == ["  Durability: VOLATILE", "  Lifespan: Infinite",
                            "  Deadline: Infinite", "  Liveliness: AUTOMATIC",
                            "  Liveliness lease duration: Infinite"]
    assert lines[19].startswith("Subscription count: ")

    code, out, err = _finish(field)
    assert code == 0, err
    assert re.fullmatch(r"tick \d+\n---", out.strip()), out

    code, out, err = _finish(csv)
    assert code == 0, err
    cells = out.strip().split(",")
    # header (sec, nanosec, frame_id truncated), sample_period, sequence, first index, force[:2]
    assert cells[:3] == ["0", "0", "tr..."] and cells[6:9] == ["0.0", "1.0", "..."], out

    code, out, err = _finish(no_arr)
    assert code == 0, err
    doc = yaml.safe_load(out.split("\n---")[0])
    assert doc["force"] == "<sequence type: double, length: 300>"

    code, _, err = _finish(bad_field)
    assert code == 2 and "invalid field 'forse'" in err and "Traceback" not in err


def test_interface_commands(tmp_path) -> None:
    """interface list / show from the install prefix, with no ROS environment at all."""
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    listing = subprocess.run([FRACMON, "interface", "list", "-m"], env=env, capture_output=True,
                             text=True, timeout=60)
    assert listing.returncode == 0, listing.stderr
    lines = listing.stdout.splitlines()
    assert lines[0] == "Messages:"
    assert {"    fracmon_msgs/msg/DamageAlert", "    fracmon_msgs/msg/SampleBlock",
            "    std_msgs/msg/Header"} <= set(lines)
    show = subprocess.run([FRACMON, "interface", "show", "fracmon_msgs/msg/SampleBlock",
                           "--no-comments"], env=env, capture_output=True, text=True, timeout=60)
    assert show.returncode == 0, show.stderr
    # a bare "#" is no comment to rosidl's parser, so ros2 interface show keeps it too
    lines = [line for line in show.stdout.splitlines() if line != "#"]
    assert lines[:5] == ["std_msgs/Header header", "\tbuiltin_interfaces/Time stamp",
                         "\t\tint32 sec", "\t\tuint32 nanosec", "\tstring frame_id"]
    assert not any(line.lstrip().startswith("#") and len(line.strip()) > 1 for line in lines)
    bad = subprocess.run([FRACMON, "interface", "show", "fracmon_msgs/msg/Nothing"], env=env,
                         capture_output=True, text=True, timeout=60)
    assert (bad.returncode, bad.stderr.strip()) == (1, "Could not find the interface "
                                                    f"'{sys.prefix}/share/fracmon_msgs/msg/"
                                                    "Nothing.idl'")  # as ros2 interface show


def test_echo_gives_up_on_absent_topic(spawn) -> None:
    code, _, err = _finish(_fracmon(spawn, "topic", "echo", "/nobody/here", "--timeout", "1"))
    assert code == 1
    assert "fracmon topic echo: topic /nobody/here has no publisher after 1 s" in err


def test_param_commands(talker, spawn) -> None:
    node = "/demo/talker"
    listing = _fracmon(spawn, "param", "list", node)
    every = _fracmon(spawn, "param", "list", "--param-type", "--spin-time", "6")
    get = _fracmon(spawn, "param", "get", "demo/talker", "gain")
    names = _fracmon(spawn, "param", "get", node, "names")
    bare = _fracmon(spawn, "param", "get", node, "window", "--hide-type")
    describe = _fracmon(spawn, "param", "describe", node, "window")
    no_node = _fracmon(spawn, "param", "get", "/demo/nobody", "gain", "--timeout", "1")
    code, out, err = _finish(listing)
    assert code == 0, err
    lines = out.splitlines()
    # ros2 param list: two-space indented names
    assert {"  gain", "  window", "  mode", "  enabled", "  names", "  fixed",
            "  use_sim_time"} <= set(lines) and all(line.startswith("  ") for line in lines)
    # without a node: every node under a "/node:" header (the command's own node hidden)
    code, out, err = _finish(every)
    assert code == 0, err
    lines = out.splitlines()
    start = lines.index("/demo/talker:")
    block = lines[start + 1:start + 1 + len([x for x in lines[start + 1:]
                                             if x.startswith("  ")])]
    assert {"  gain (type: double)", "  window (type: integer)", "  enabled (type: boolean)",
            "  names (type: string array)"} <= set(block)
    assert not any(line.startswith("/_fracmon") for line in lines)
    # ros2 param get: the type word, or the value alone
    assert _finish(get)[:2] == (0, "Double value is: 1.5")
    assert _finish(names)[:2] == (0, "String values are: ['a', 'b']")
    assert _finish(bare)[:2] == (0, "4")
    code, out, err = _finish(describe)
    assert code == 0, err
    assert out.splitlines() == ["Parameter name: window", "  Type: integer",
                                "  Description: blocks per estimate", "  Constraints:",
                                "    Min value: 1", "    Max value: 64", "    Step: 1"]
    code, _, err = _finish(no_node)
    assert (code, err.strip()) == (1, "Node not found")  # as ros2 param get

    # out of the descriptor's range: refused with the node's reason, exit status 0 (ros2's)
    refused = _fracmon(spawn, "param", "set", node, "gain", "42")
    # an integer typed for a double parameter is converted; in range: accepted
    accepted = _fracmon(spawn, "param", "set", node, "gain", "3")
    code, out, err = _finish(refused)
    assert code == 0
    assert err.startswith("Setting parameter failed: ") and "gain" in err and "10" in err
    code, out, err = _finish(accepted)
    assert code == 0 and out.strip() == "Set parameter successful", err

    code, out, err = _finish(_fracmon(spawn, "param", "dump", node))
    assert code == 0, err
    dumped = yaml.safe_load(out)["/demo/talker"]["ros__parameters"]
    assert dumped["gain"] == 3.0 and dumped["window"] == 4 and dumped["names"] == ["a", "b"]
    assert dumped["mode"] == "fast" and dumped["enabled"] is True and dumped["fixed"] == "x"


# -- the pure helpers --------------------------------------------------------------------------

def test_message_to_data_and_formats() -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from fracmon_msgs.msg import SampleBlock

    block = SampleBlock(force=[1.0, math.nan, math.inf], displacement=[0.1] * 5, source="sim")
    data = message_to_data(block, truncate_length=3)
    assert data["displacement"] == [0.1, 0.1, 0.1, "..."]
    assert data["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
    text = format_yaml(data)
    assert "- .nan" in text and "- .inf" in text and "source: sim" in text
    assert json.loads(format_json(data))["force"] == [1.0, "NaN", "Infinity"]
    diag = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="id",
                                                    values=[KeyValue(key="order", value="0.5")])])
    data = message_to_data(diag)
    assert data["status"][0]["level"] == [1]  # a byte field, as bytes -> list of ints
    assert data["status"][0]["values"] == [{"key": "order", "value": "0.5"}]


def test_echo_options_as_ros2_topic_echo() -> None:
    """--no-arr, --no-str, --csv and --field give what rosidl_runtime_py's converters give."""
    from fracmon_msgs.msg import SampleBlock

    block = SampleBlock(force=[1.0, 2.5], displacement=[0.5] * 300, source="sim", sequence=3)
    block.header.stamp.sec = 7
    data = message_to_data(block, no_arr=True, no_str=True)
    assert data["force"] == "<sequence type: double, length: 2>"
    assert data["displacement"] == "<sequence type: double, length: 300>"
    assert data["source"] == "<string length: <3>>"
    assert data["header"] == {"stamp": {"sec": 7, "nanosec": 0}, "frame_id": "<string length: <0>>"}
    assert message_to_csv(block, truncate_length=3) == (
        "7,0,,0.0,3,0,1.0,2.5,0.5,0.5,0.5,...,,,,,sim")
    assert message_to_csv(block, no_arr=True).split(",")[6:8] == [
        "<sequence type: double", " length: 2>"]
    assert select_field(block, "header.stamp.sec") == 7
    assert select_field(block, "header.stamp") is block.header.stamp
    with pytest.raises(ValueError, match="has no field 'stmp'"):
        select_field(block, "header.stmp")


def test_rate_window() -> None:
    window = RateWindow(window=5)
    assert window.stats() is None
    window.extend([0.0, 0.1, 0.2, 0.3, 0.5, 0.6])  # the first drops out of the window
    stats = window.stats()
    assert stats.window == 5
    assert math.isclose(stats.rate, 1 / 0.125)
    assert math.isclose(stats.min_interval, 0.1) and math.isclose(stats.max_interval, 0.2)
    assert math.isclose(stats.std_interval, math.sqrt(3 * 0.025**2 + 0.075**2) / 2)
    assert format_hz(stats).startswith("average rate: 8.000\n\tmin: 0.100s max: 0.200s")
    with pytest.raises(ValueError):
        RateWindow(window=1)


def test_parse_and_format_values() -> None:
    from rcl_interfaces.msg import ParameterType as P

    assert parse_value("3", P.PARAMETER_DOUBLE) == 3.0
    assert isinstance(parse_value("3", P.PARAMETER_DOUBLE), float)
    assert parse_value("3", P.PARAMETER_INTEGER) == 3
    assert parse_value("true", P.PARAMETER_BOOL) is True
    assert parse_value("123", P.PARAMETER_STRING) == "123"
    assert parse_value("spring:1:1=0.1", P.PARAMETER_STRING) == "spring:1:1=0.1"
    assert parse_value("spring:1:1=0.1") == "spring:1:1=0.1"
    assert parse_value("[1, 2]", P.PARAMETER_DOUBLE_ARRAY) == [1.0, 2.0]
    assert parse_value("[a, 5]", P.PARAMETER_STRING_ARRAY) == ["a", "5"]
    assert parse_value("x", P.PARAMETER_STRING_ARRAY) == ["x"]
    assert format_value(2.5) == "2.5" and format_value(True) == "true"
    assert format_value([1.0, 2.0]) == "[1.0, 2.0]" and format_value(None) == "(not set)"
    assert format_value("text") == "text"
