"""``fracmon demo --formations 3 --json`` end to end with the shipped fleet file and one
formation broken on purpose: the spring-damaged tree alerts, the healthy one stays silent, the
one whose identifier cannot start is reported failed (exit status 1: not every formation as
expected), the fleet_monitor summarises them, and the one bag holds every formation's topics
(read with the ``mcap`` reader)."""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import yaml

from fracmon_ros.commands.demos.processes import config_dir, params_for

FRACMON = [sys.executable, "-m", "fracmon_ros.cli"]

FORMATION_FIELDS = {
    "namespace", "settings_of", "network", "expect", "outcome", "failure_details",
    "baseline_order", "damage", "inject_after_periods", "injected_at", "alerts",
    "detection_delay_s", "detection_delay_periods", "detection_wall_delay_s", "period_s",
    "identifier_lag_at_injection_s", "identifier_max_latency_s", "identifier_skipped_windows",
    "identifier_dropped_blocks", "baseline_time", "last_estimate_time", "estimates",
    "final_order", "order_spectrum_png"}


def _bag_topics(bag: Path) -> Counter:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (path,) = bag.glob("*.mcap")
    counts: Counter = Counter()
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic.endswith("damage_alert"):
                counts[f"{channel.topic}:{decoded.kind_name}"] += 1
    return counts


def test_three_formations_one_broken(run, tmp_path):
    """A process per node (``--hosts 0``): a node that exits fails its formation."""
    fleet = tmp_path / "fleet.yaml"
    fleet.write_text((config_dir() / "fleet.yaml").read_text(encoding="utf-8")
                     + "\n/f3/identifier:\n  ros__parameters:\n    hops: 0\n", encoding="utf-8")
    proc = run([*FRACMON, "demo", "--formations", "3", "--hosts", "0", "--params-file",
                str(fleet), "--json", "--out", str(tmp_path / "runs")], timeout=240, cwd=tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    out = json.loads(proc.stdout)
    f1, f2, f3 = out["formations"]
    assert [f["namespace"] for f in out["formations"]] == ["/f1", "/f2", "/f3"]
    for f in out["formations"]:
        assert set(f) == FORMATION_FIELDS, set(f) ^ FORMATION_FIELDS
    assert out["formations_ok"] == 2 and out["outcome"].startswith("/f3 failed"), out["outcome"]

    assert f1["outcome"] == "ok", f1
    assert f1["expect"] == "stiffness_loss" and f1["damage"] == ["spring:1:1=0.1"]
    assert abs(f1["baseline_order"] - 0.5) < 1e-9
    assert f1["alerts"][0]["kind"] == "stiffness_loss"
    assert f1["injected_at"] is not None and f1["detection_delay_s"] > 0
    assert abs(f1["alerts"][-1]["order"] - 2 / 3) < 1e-9

    assert f2["outcome"] == "ok" and f2["expect"] == "none", f2
    assert f2["alerts"] == [] and f2["injected_at"] is None
    # watched three periods past the baseline (windows skipped under load do not matter)
    assert f2["last_estimate_time"] - f2["baseline_time"] >= 3 * f2["period_s"]

    assert f3["outcome"] == "failed: f3/identifier exited (status 2)", f3
    assert "hops" in f3["failure_details"] and f3["baseline_order"] is None

    # one recorder for all: every running formation's stream, estimates and alerts
    counts = _bag_topics(Path(out["bag"]))
    for ns, f in (("/f1", f1), ("/f2", f2)):
        for topic in ("excitation/plan", "excitation/force", "response", "order_estimate"):
            assert counts[f"{ns}/{topic}"] > 0, (ns, topic, counts)
        assert counts[f"{ns}/order_estimate"] >= f["estimates"] - 1
    assert counts["/f1/damage_alert:stiffness_loss"] >= 1 and "/f2/damage_alert" not in counts
    assert "/f3/response" not in counts  # its excitation waited for the missing identifier
    assert counts["/diagnostics"] > 0 and counts["/diagnostics_agg"] > 0

    # the fleet_monitor's last summary: the damaged formation ERROR, the healthy one OK
    monitor = out["fleet_monitor"]
    assert monitor["level"] == "ERROR", monitor
    assert monitor["formations"]["f1"] == "ERROR" and monitor["formations"]["f2"] == "OK"
    png = Path(out["fleet_timeline_png"]).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000

    # the nodes were started with what was planned for them
    data = yaml.safe_load(Path(out["node_params_file"]).read_text(encoding="utf-8"))
    assert params_for(data, "network_sim", "/f2")["seed"] == 2
    assert params_for(data, "identifier", "/f3")["hops"] == 0
    assert params_for(data, "sweep_excitation", "/f1")["min_subscribers"] == 2
    assert set(out["exit_codes"]) == {"recorder", "fleet_monitor"} | {
        f"f{k}/{n}" for k in (1, 2, 3) for n in ("identifier", "network_sim", "sweep_excitation")}
    assert out["exit_codes"]["f3/identifier"] == 2
    assert all(code == 0 for name, code in out["exit_codes"].items() if name != "f3/identifier")


def test_attach_to_a_running_formation(spawn, run, tmp_path):
    """``--attach`` starts nothing: the schedule of /f1 (its first spring at 10 %) runs against
    the nodes started here as fleet.launch.xml would (no recorder), and is judged as usual."""
    from fracmon_ros.commands.demos.processes import node_command, write_overrides

    fleet = config_dir() / "fleet.yaml"
    # no recorder to wait for; twice the shipped rate (a period in 1.8 s of wall time)
    alone = write_overrides(tmp_path / "alone.yaml", {"sweep_excitation": {
        "min_subscribers": 1, "min_response_subscribers": 1, "real_time_factor": 50.0}})
    for name in ("identifier", "network_sim", "sweep_excitation"):
        spawn([*node_command(name), "--ros-args", "--params-file", str(fleet), "--params-file",
               str(alone), "-r", "__ns:=/f1"], name=name)
    proc = run([*FRACMON, "demo", "--formations", "1", "--attach", "--json", "--out",
                str(tmp_path / "runs")], timeout=180, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = json.loads(proc.stdout)
    (f1,) = out["formations"]
    assert f1["outcome"] == "ok" and f1["alerts"][0]["kind"] == "stiffness_loss", f1
    assert f1["injected_at"] is not None and f1["detection_delay_s"] > 0
    assert out["exit_codes"] == {} and out["bag"] is None and out["node_params_file"] is None
