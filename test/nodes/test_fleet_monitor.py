"""fleet_monitor and ``fracmon fleet`` with two real formations: two demo graphs
(config/demo.yaml) under /f1 and /f2, damage in /f2 → /fleet/f2 ERROR first, /f1 OK; /f1's nodes
stopped → /f1 STALE; the bag timeline of the committed bag is a PNG."""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import pytest

from fracmon_ros.commands.demos.fleet import format_table
from fracmon_ros.commands.demos.processes import write_overrides

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "demo.yaml"
BAG = ROOT / "test" / "data" / "coverage_small"
FRACMON = [sys.executable, "-m", "fracmon_ros.cli"]
HELPERS = ROOT / "test" / "helpers"
STALE_AFTER = 3.0


def _node(name: str, *ros_args: str) -> list[str]:
    return [sys.executable, "-m", f"fracmon_ros.nodes.{name}", "--ros-args", *ros_args]


def _formation(spawn, ns: str, overrides: Path) -> list:
    return [spawn(_node(name, "--params-file", str(CONFIG), "--params-file", str(overrides),
                        "-r", f"__ns:={ns}"), name=f"{ns}/{name}")
            for name in ("identifier", "network_sim", "sweep_excitation")]


def _get(formations: dict, name: str, key: str) -> str | None:
    return formations.get(name, {}).get(key)


def _wait_summary(viewer, wanted, timeout: float, what: str, procs) -> dict:
    """The first summary (a line of ``fracmon fleet --json``) for which ``wanted`` holds, given
    its formations by name."""
    def check(line: str) -> bool:
        if not line.startswith("{"):
            return False
        return wanted({f["formation"]: f for f in json.loads(line)["formations"]})

    try:
        return json.loads(viewer.wait_for(check, timeout=timeout))
    except AssertionError as exc:
        pytest.fail(f"no summary with {what}: {exc}\n"
                    + "\n".join(p.describe() for p in procs))


def test_two_formations_damage_first_then_stale(spawn, run, tmp_path):
    overrides = write_overrides(tmp_path / "quick.yaml", {
        "identifier": {"auto_band": False, "bootstrap_samples": 0},
        "sweep_excitation": {"min_response_subscribers": 1}})
    monitor = spawn(_node("fleet_monitor", "-p", f"stale_after:={STALE_AFTER}",
                          "-p", "publish_period:=0.5"), name="fleet_monitor")
    f1 = _formation(spawn, "/f1", overrides)
    f2 = _formation(spawn, "/f2", overrides)
    procs = [monitor, *f1, *f2]
    viewer = spawn([*FRACMON, "fleet", "--json"], name="fracmon fleet")

    learned = _wait_summary(
        viewer, lambda fs: all(_get(fs, f, "baseline") == "1/2" for f in ("f1", "f2")),
        150, "both baselines learned", procs)
    assert learned["fleet"]["name"] == "/fleet"
    assert {f["nodes"] for f in learned["formations"]} == {"3"}

    done = run([*FRACMON, "param", "set", "/f2/network_sim", "damage", "spring:1:1=0.1"])
    assert done.returncode == 0, done.stdout + done.stderr
    alarm = _wait_summary(viewer, lambda fs: _get(fs, "f2", "level") == "ERROR", 120,
                          "/f2 in ERROR", procs)
    first, second = alarm["formations"]
    assert (first["formation"], first["level"], first["worst_node"]) == ("f2", "ERROR",
                                                                        "identifier")
    assert int(first["alerts"]) >= 1 and first["message"].startswith("identifier: ")
    assert (second["formation"], second["level"], second["order"]) == ("f1", "OK", "1/2")
    assert alarm["fleet"]["level"] == "ERROR"
    assert alarm["fleet"]["message"] == "2 formations: 1 ERROR, 1 OK"

    table = run([*FRACMON, "fleet", "--once", "--timeout", "20"])
    assert table.returncode == 0, table.stderr
    lines = table.stdout.splitlines()
    assert lines[0].startswith("fleet: ERROR") and lines[1].split()[:2] == ["FORMATION", "LEVEL"]
    assert [ln.split()[0] for ln in lines[2:]] == ["f2", "f1"]

    for proc in f1:
        proc.stop()
    stale = _wait_summary(viewer, lambda fs: _get(fs, "f1", "worst_node") == "", 30,
                          "/f1 silent", procs)
    assert [(f["formation"], f["level"]) for f in stale["formations"]] == [
        ("f2", "ERROR"), ("f1", "STALE")]
    assert stale["formations"][1]["message"].startswith("no status from any node for")
    assert stale["formations"][1]["order"] == "1/2"  # the last known order is kept


def test_many_formations_garbage_and_silence(spawn):
    """40 synthetic formations (helpers/fleet_statuses.py): the ERROR and WARN ones first, the
    rest OK in name order; garbage and an overtaken array change nothing but the monitor's own
    count; two formations that stop reporting go STALE, second only to the ERROR."""
    source = spawn([sys.executable, str(HELPERS / "fleet_statuses.py"), "--formations", "40",
                    "--silent", "s7", "s31"], name="fleet_statuses")
    source.wait_for("ready", timeout=30)
    monitor = spawn(_node("fleet_monitor", "-p", f"stale_after:={STALE_AFTER}",
                          "-p", "publish_period:=0.5"), name="fleet_monitor")
    viewer = spawn([*FRACMON, "fleet", "--json"], name="fracmon fleet")
    procs = [source, monitor]
    live = _wait_summary(viewer, lambda fs: len(fs) == 40 and _get(fs, "s40", "nodes") == "3",
                         60, "all 40 formations", procs)
    order = [(f["formation"], f["level"]) for f in live["formations"]]
    assert order[:2] == [("s2", "ERROR"), ("s3", "WARN")]
    assert order[2:] == [(f"s{i}", "OK") for i in range(1, 41) if i not in (2, 3)]
    assert live["fleet"]["message"] == "40 formations: 1 ERROR, 1 WARN, 38 OK"
    assert live["formations"][0]["message"] == "identifier: damage"
    source.popen.send_signal(signal.SIGUSR1)  # s7 and s31 fall silent
    stale = _wait_summary(viewer, lambda fs: _get(fs, "s31", "level") == "STALE", 30,
                          "the silent formations STALE", procs)
    order = [(f["formation"], f["level"]) for f in stale["formations"]]
    assert order[:4] == [("s2", "ERROR"), ("s7", "STALE"), ("s31", "STALE"), ("s3", "WARN")]
    assert all(level == "OK" for _, level in order[4:]) and len(order) == 40
    assert ("s1", "OK") in order  # the overtaken ERROR array did not replace the newer OK
    monitor.stop()
    assert monitor.popen.returncode == 0, monitor.describe()


def test_no_fleet_monitor_times_out(run):
    done = run([*FRACMON, "fleet", "--once", "--timeout", "2"])
    assert done.returncode == 1 and "is a fleet_monitor running?" in done.stderr


def test_bag_timeline(run, tmp_path):
    out = tmp_path / "timeline.png"
    done = run([*FRACMON, "fleet", "--bag", str(BAG), "--out", str(out)])
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0] == (
        "coverage: 10 estimates (last order 0.6667), 1 alert(s), 2 alert message(s)")
    png = out.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_bag_without_formation_topics(run, tmp_path):
    done = run([*FRACMON, "fleet", "--bag", str(tmp_path / "missing"), "--out",
                str(tmp_path / "t.png")])
    assert done.returncode == 2 and done.stderr.startswith("fracmon fleet: error:")
    for wrong in (["--out", "t.png"], ["--bag", str(BAG), "--once"]):
        done = run([*FRACMON, "fleet", *wrong], cwd=tmp_path)
        assert done.returncode == 2 and "fracmon fleet: error: --" in done.stderr, done.stderr


def test_table_layout():
    text = format_table({"level": "OK", "message": "1 formation: 1 OK"},
                        [{"formation": "f1", "level": "OK", "order": "1/2", "message": "m"}])
    head, columns, row = text.splitlines()
    assert head == "fleet: OK — 1 formation: 1 OK"
    assert columns.split("  ")[:4] == ["FORMATION", "LEVEL", "ORDER", "BASELINE"]
    assert row.index("OK") == columns.index("LEVEL") and row.index("1/2") == columns.index(
        "ORDER") and row.index("m") == columns.index("MESSAGE")


def test_timeline_shares_its_time_axis_unless_the_spans_differ():
    from fracmon_ros.core.fleet.summary import FormationTimeline
    from fracmon_ros.figures.fleet import share_time_axis

    def timeline(*times: float) -> FormationTimeline:
        tl = FormationTimeline()
        for t in times:
            tl.add_estimate(t, 0.5, 0.49, 0.51)
        return tl

    trees = {"f1": timeline(200.0, 1800.0), "f2": timeline(200.0, 1500.0)}
    assert share_time_axis(trees)
    assert share_time_axis({**trees, "f3": FormationTimeline()})  # an empty one does not count
    assert not share_time_axis({**trees, "f4": timeline(6000.0, 17000.0)})  # a ladder beside
