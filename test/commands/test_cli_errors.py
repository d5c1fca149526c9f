"""Wrong inputs to ``fracmon`` sub-commands end in one clear line naming the input (exit status 2
for usage errors, 1 for a refused parameter), before any long work and without leaving files
behind; the parameter commands against live nodes (graph tests) handle values the service
cannot carry, parameters declared without a value, and damage the simulator cannot apply."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest
from conftest import PYTHON, Process

from fracmon_ros.cli import main
from fracmon_ros.core.networks.damage import parse_damage

FRACMON = Path(sys.executable).with_name("fracmon")
ROOT = Path(__file__).resolve().parents[2]
SMALL_BAG = ROOT / "test" / "data" / "coverage_small"


def _one_line_error(capsys, argv: list[str], status: int = 2) -> str:
    """Run ``fracmon argv`` in this process; assert ``status`` and one stderr line; return it."""
    assert main(argv) == status
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    return lines[0]


# -- output paths: checked up front --------------------------------------------------------------

def test_bode_missing_directory(capsys, tmp_path):
    out = tmp_path / "missing" / "x.png"
    line = _one_line_error(capsys, ["bode", "--out", str(out)])
    assert line == f"fracmon bode: error: --out {out}: directory {out.parent} does not exist"
    assert not out.parent.exists()


def test_bode_unwritable_and_directory(capsys, tmp_path):
    line = _one_line_error(capsys, ["bode", "--out", "/proc/x.png"])
    assert line.startswith("fracmon bode: error: --out /proc/x.png: cannot write in /proc")
    line = _one_line_error(capsys, ["bode", "--out", str(tmp_path)])
    assert line.endswith("is a directory; give a file name")


@pytest.mark.parametrize("command", [["roc"], ["paper"], ["walker-study", "--no-figures"]])
def test_output_directory_refused_before_work(capsys, command):
    # roc would otherwise print its progress lines for minutes before failing; one line only
    line = _one_line_error(capsys, [*command, "--out", "/proc/x"])
    assert line.startswith(f"fracmon {command[0]}: error: --out /proc/x: cannot write in /proc")


def test_output_directory_below_a_file(capsys, tmp_path):
    afile = tmp_path / "file"
    afile.write_text("x")
    line = _one_line_error(capsys, ["roc", "--out", str(afile / "sub")])
    assert line.endswith(f"{afile} is not a directory")


def test_paper_unknown_part_creates_nothing(capsys, tmp_path):
    out = tmp_path / "new" / "report"
    line = _one_line_error(capsys, ["paper", "--out", str(out), "--only", "nothing"])
    assert "unknown part 'nothing'" in line
    assert not (tmp_path / "new").exists()


# -- numbers that make no sense ------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["identify", "--band", "-100", "100", "--nf", "3"], "--band -100 100: both ends must lie "
     "within ±12 decades"),
    (["identify", "--band", "-8", "8"], "span at most 12 decades"),
    (["identify", "--nf", "3"], "3 frequencies give 6 real equations for 15 coefficients"),
    (["identify", "--nf", "7"], "use --nf 8 or more"),
    (["identify", "--nf", "100000000"], "--nf 100000000: need 2 … 10000 frequencies"),
    (["identify", "--step", "1e-9"], "at most 10000 frequencies"),
    (["identify", "--step", "nan"], "--step nan: must be positive"),
    (["localize", "--snr", "-1000"], "--snr -1000: must be a finite SNR in dB within -60 … 300"),
    (["localize", "--seed", "-1"], "--seed -1: must be a whole number ≥ 0"),
    (["roc", "--snr", "40", "nan"], "--snr nan: must be a finite SNR"),
    (["roc", "--seed", "-3"], "--seed -3: must be a whole number ≥ 0"),
    (["identify", "--damage", "[spring:1:1=0.1]"], "brackets are not part of the damage syntax"),
])
def test_absurd_numbers_are_one_line(capsys, args, message):
    line = _one_line_error(capsys, args)
    assert line.startswith(f"fracmon {args[0]}: error: ") and message in line, line


def test_enough_frequencies_still_fit(capsys):
    assert main(["identify", "--nf", "8", "--json"]) == 0  # 16 equations ≥ 15 coefficients
    assert '"dominant_order": 0.5' in capsys.readouterr().out


# -- bags -----------------------------------------------------------------------------------------

def test_bag_missing_path(capsys, tmp_path):
    for sub in ("info", "play", "recover"):
        line = _one_line_error(capsys, ["bag", sub, str(tmp_path / "nope")])
        assert line == f"fracmon bag: error: {tmp_path / 'nope'}: no such file or directory"


def test_bag_play_invalid_node_name(capsys):
    line = _one_line_error(capsys, ["bag", "play", str(SMALL_BAG), "--node-name", "bad name"])
    assert line.startswith("fracmon bag: error: --node-name 'bad name': node name must not")


def test_failed_recover_leaves_nothing_and_retry_works(capsys, tmp_path):
    mcap = next(SMALL_BAG.glob("*.mcap"))
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cut.mcap").write_bytes(mcap.read_bytes()[:100])  # no complete message
    before = sorted(p.name for p in tmp_path.iterdir())
    line = _one_line_error(capsys, ["bag", "recover", str(cut)])
    assert "no complete message found to recover" in line and "nothing written" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no cut-recovered/ stub
    # a failure below directories the recovery had to create removes them too
    deep = tmp_path / "a" / "b" / "out"
    _one_line_error(capsys, ["bag", "recover", str(cut), "-o", str(deep)])
    assert not (tmp_path / "a").exists()
    # the retry with a good file at the same place succeeds; the bag is named after its directory
    (cut / "cut.mcap").write_bytes(mcap.read_bytes())
    assert main(["bag", "recover", str(cut)]) == 0
    out = capsys.readouterr().out
    recovered = tmp_path / "cut-recovered"
    assert f"into {recovered}" in out
    assert sorted(p.name for p in recovered.iterdir()) == ["cut-recovered.mcap", "metadata.yaml"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut", "cut-recovered"]
    assert main(["bag", "info", str(recovered)]) == 0
    shutil.rmtree(recovered)


# -- names ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["topic", "echo", "bad topic!", "--timeout", "1"],
     "fracmon topic: error: 'bad topic!' is not a valid topic name: topic name must not contain"),
    (["topic", "info", "/a//b"], "'/a//b' is not a valid topic name: topic name must not contain "
     "repeated '/'"),
    (["param", "get", "bad node!", "x", "--timeout", "1"],
     "fracmon param: error: 'bad node!' is not a valid node name"),
    (["param", "list", "//x", "--timeout", "1"], "'//x' is not a valid node name: namespace must "
     "not contain repeated '/'"),
    (["param", "list", "/x", "--timeout", "-1"], "timeout -1 s: must be a positive number"),
])
def test_invalid_names_are_one_line(capsys, argv, message):
    line = _one_line_error(capsys, argv)
    assert message in line, line


# -- parsing values like ros2 param set ----------------------------------------------------------

def test_parse_value_like_ros2_param_set():
    from rcl_interfaces.msg import ParameterType as P

    from fracmon_ros.ros_cli.param_client import ValueNotSendable, parse_value

    # dynamically typed: the type ros2 param set would send
    assert parse_value("[spring:1:1=0.1]", P.PARAMETER_STRING, True) == ["spring:1:1=0.1"]
    assert parse_value("spring:1:1=0.1,damper:1:1=0", P.PARAMETER_STRING, True) == \
        "spring:1:1=0.1,damper:1:1=0"
    assert parse_value("1e9", P.PARAMETER_DOUBLE, True) == "1e9"  # YAML 1.1: not a float
    assert parse_value("2.5", P.PARAMETER_STRING, True) == 2.5
    assert parse_value("[1, a]", P.PARAMETER_STRING, True) == "[1, a]"  # mixed: the text
    # statically typed string: quotes as in YAML, a list refused with the hint to quote it
    assert parse_value("'[a]'", P.PARAMETER_STRING) == "[a]"
    with pytest.raises(ValueNotSendable, match=r"is a YAML list .* quote it"):
        parse_value("[spring:1:1=0.1]", P.PARAMETER_STRING)
    # what the parameter message cannot carry
    with pytest.raises(ValueNotSendable, match="99999999999999999999 is out of range of a "
                                               "64-bit integer"):
        parse_value("99999999999999999999", P.PARAMETER_INTEGER)
    with pytest.raises(ValueNotSendable, match="out of range of a 64-bit integer"):
        parse_value("[1, 99999999999999999999]", P.PARAMETER_INTEGER_ARRAY)
    with pytest.raises(ValueNotSendable, match="out of range of a double"):
        parse_value("1" + "0" * 400, P.PARAMETER_DOUBLE)
    assert parse_value(str(2**63 - 1), P.PARAMETER_INTEGER) == 2**63 - 1


def test_damage_brackets_explained():
    with pytest.raises(ValueError, match="brackets are not part of the damage syntax"):
        parse_damage("[spring:1:1=0.1")


# -- against live nodes ---------------------------------------------------------------------------

_UNSET_NODE = """
import rclpy
from rclpy.parameter import Parameter
rclpy.init()
node = rclpy.create_node("unset", namespace="/clierr")
node.declare_parameter("topics", Parameter.Type.STRING_ARRAY)
node.declare_parameter("count", 4)
print("ready", flush=True)
rclpy.spin(node)
"""


def _fracmon(spawn, *args: object) -> Process:
    return spawn([FRACMON, *args], name="fracmon " + " ".join(map(str, args[:3])))


def _done(proc: Process, timeout: float = 45.0) -> tuple[int, str, str]:
    return proc.wait(timeout), proc.stdout, proc.stderr


@pytest.mark.graph
def test_param_integer_overflow_and_unset_parameters(spawn):
    node = spawn([PYTHON, "-c", _UNSET_NODE], name="unset")
    node.wait_for("ready", timeout=30)
    overflow = _fracmon(spawn, "param", "set", "/clierr/unset", "count", "99999999999999999999")
    get = _fracmon(spawn, "param", "get", "/clierr/unset", "topics")
    dump = _fracmon(spawn, "param", "dump", "/clierr/unset")
    code, out, err = _done(overflow)
    assert code == 0 and out == ""  # a refused set exits 0, as ros2 param set
    assert err.strip() == ("Setting parameter failed: count: 99999999999999999999 is out "
                           "of range of a 64-bit integer (-9223372036854775808 … "
                           "9223372036854775807)")
    code, out, err = _done(get)
    assert (code, out.strip()) == (0, "Parameter not set."), err
    code, out, err = _done(dump)
    assert code == 0, err
    assert "count: 4" in out and "topics" not in out and "use_sim_time: false" in out


@pytest.mark.graph
def test_network_sim_refuses_damage_it_cannot_simulate(spawn):
    sim = spawn([FRACMON.with_name("network_sim"), "--ros-args", "--params-file",
                 ROOT / "config" / "demo.yaml", "-r", "__ns:=/clierr"], name="network_sim")
    sim.wait_for("simulating tree7", timeout=30, stream="stderr")
    node = "/clierr/network_sim"
    isolated = _fracmon(spawn, "param", "set", node, "damage", "spring:1:1=0,damper:1:1=0")
    rigid = _fracmon(spawn, "param", "set", node, "damage", "spring:1:1=inf")
    unstable = _fracmon(spawn, "param", "set", node, "damage", "spring:1:1=1e16")
    number = _fracmon(spawn, "param", "set", node, "damage", "1.0e+9")
    for proc, reason in (
            (isolated, "damage spring:1:1=0,damper:1:1=0: the simulator cannot apply it: tree7: "
                       "massless node(s) [0] have no damper to the ground"),
            (rigid, "a rigid component (spring:1:1=inf) has no finite state-space model"),
            (unstable, "the constants span too many decades for double precision"),
            (number, "damage = 1000000000.0: expected damaged components with factors")):
        code, out, err = _done(proc)
        lines = err.strip().splitlines()
        assert code == 0 and len(lines) == 1, err  # refused: exit 0, as ros2 param set
        assert lines[0].startswith("Setting parameter failed: ") and reason in lines[0]
    # refused values never reach the parameter: it still says healthy
    code, out, _ = _done(_fracmon(spawn, "param", "get", node, "damage"))
    assert (code, out.strip()) == (0, "String value is:")
    # the README's YAML list is a string list, as with ros2 param set
    code, out, err = _done(_fracmon(spawn, "param", "set", node, "damage", "[spring:1:1=0.1]"))
    assert (code, out.strip()) == (0, "Set parameter successful"), err
    sim.wait_for(r"damage \['spring:1:1=0.1'\] applied", timeout=30, stream="stderr")
