"""Every parameter of every node has a value (``ros2 param dump`` drops all parameters of a node
when one is declared without a value: the recorder's ``topics`` once was), and a dump loads back
through the parameter service, as ``ros2 param load`` does, without a refusal: a parameter fixed
at start-up may be "set" to the value it has, an empty array keeps its type, a float dumped as
``1.0e-10`` (``'1e-10'`` to PyYAML) is taken as the double it is, and rclpy's own read-only
``start_type_description_service`` (in every dump; rclpy alone refuses every set of it) is accepted
unchanged: no refusal at all. A dump is also a valid ``--params-file``: the recorder starts from its
own (``topics: []``, ``start_type_description_service``, ``use_sim_time``). ``fracmon param load``
loads a dump back with a ``Set parameter NAME successful`` line a parameter, and says which one
the node refused (on stderr) when a value fixed at start-up changes."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml
from conftest import HELPERS

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "test" / "data"
NS = "/roundtrip"
RCLPY_READ_ONLY = "start_type_description_service"
FRACMON = [sys.executable, "-m", "fracmon_ros.cli"]


def _node(name: str, *extra: str) -> list[str]:
    return [sys.executable, "-m", f"fracmon_ros.nodes.{name}", "--ros-args",
            "-r", f"__ns:={NS}", *extra]


def test_every_parameter_dumps_and_loads_back(spawn, run, tmp_path: Path):
    formation = ("--params-file", str(DATA / "coverage_small.yaml"))
    nodes = {
        "recorder": _node("recorder", "-p", f"output:={tmp_path / 'bag'}"),
        "network_sim": _node("network_sim", *formation),
        "identifier": _node("identifier", *formation),
        # waits for subscribers that never come: no blocks, no load
        "sweep_excitation": _node("sweep_excitation", *formation, "-p", "min_subscribers:=9"),
        "walker_sim": _node("walker_sim", "--params-file", str(REPO / "config" / "walker.yaml"),
                            "-p", "min_subscribers:=9"),
        "bag_player": _node("bag_player", "-p", f"bag:={DATA / 'coverage_small'}",
                            "-p", "paused:=true"),
        "sensor_bridge": _node("sensor_bridge"),
        "fleet_monitor": _node("fleet_monitor"),
    }
    procs = {name: spawn(argv, name=name) for name, argv in nodes.items()}
    dumps = tmp_path / "dumps"
    dumps.mkdir()
    done = run([sys.executable, str(HELPERS / "param_roundtrip.py"), str(dumps),
                *(f"{NS}/{name}" for name in nodes)], timeout=400)
    assert done.returncode == 0, done.stdout + done.stderr + "".join(
        p.describe() for p in procs.values())
    reports = [json.loads(line) for line in done.stdout.splitlines()]
    assert [r["node"] for r in reports] == [f"{NS}/{name}" for name in nodes]
    for report in reports:
        name = report["node"]
        dump = yaml.safe_load((dumps / (name.strip("/").replace("/", "_") + ".yaml")).read_text())
        values = dump[name]["ros__parameters"]
        assert sorted(values) == report["names"] and len(values) > 3, (name, values)
        unset = [n for n, v in values.items() if v is None]
        assert not unset, f"{name}: parameters without a value: {unset}"
        assert RCLPY_READ_ONLY in values and "use_sim_time" in values, (name, sorted(values))
        assert report["refused"] == {}, (name, report["refused"])
    # fracmon param load, as ros2 param load answers: a line a parameter, refusals on stderr
    dump_file = dumps / "roundtrip_identifier.yaml"
    names = sorted(yaml.safe_load(dump_file.read_text())[f"{NS}/identifier"]["ros__parameters"])
    loaded = run([*FRACMON, "param", "load", f"{NS}/identifier", str(dump_file)], timeout=120)
    assert loaded.returncode == 0 and loaded.stderr == "", loaded.stdout + loaded.stderr
    assert sorted(loaded.stdout.splitlines()) == [f"Set parameter {n} successful" for n in names]
    changed = yaml.safe_load(dump_file.read_text())
    changed[f"{NS}/identifier"]["ros__parameters"]["hops"] = 5  # fixed at start-up (it is 4)
    (tmp_path / "changed.yaml").write_text(yaml.safe_dump(changed), encoding="utf-8")
    refused = run([*FRACMON, "param", "load", f"{NS}/identifier", str(tmp_path / "changed.yaml")],
                  timeout=120)
    assert refused.returncode == 0, refused.stdout + refused.stderr
    assert refused.stderr.splitlines() == [
        "Set parameter hops failed: hops is fixed at start-up; restart the node to change it"]
    recorder = yaml.safe_load((dumps / "roundtrip_recorder.yaml").read_text())
    assert recorder[f"{NS}/recorder"]["ros__parameters"]["topics"] == []
    # the dump as a params file: the recorder starts from it (own bag directory)
    recorder[f"{NS}/recorder"]["ros__parameters"]["output"] = str(tmp_path / "bag2")
    again = tmp_path / "recorder_again.yaml"
    again.write_text(yaml.safe_dump(recorder), encoding="utf-8")
    procs["recorder"].stop()
    second = spawn(_node("recorder", "--params-file", str(again)), name="recorder2")
    second.wait_for("recording to", timeout=60, stream="stderr")
    assert second.popen.poll() is None, second.describe()
