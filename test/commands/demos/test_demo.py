"""``fracmon demo --json``: the default scenario alerts in time, no_damage stays silent, and
the bag it leaves opens with the independent ``mcap`` reader."""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import pytest

FRACMON = [sys.executable, "-m", "fracmon_ros.cli"]


def _demo(run, tmp_path: Path, *extra: str) -> dict:
    proc = run([*FRACMON, "demo", "--json", "--out", str(tmp_path / "runs"), *extra],
               timeout=150, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(proc.stdout)


def _read_bag(bag: Path) -> Counter:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    files = list(bag.glob("*.mcap"))
    assert len(files) == 1 and (bag / "metadata.yaml").exists()
    counts: Counter = Counter()
    with open(files[0], "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic.endswith("damage_alert"):
                counts["kind:" + decoded.kind_name] += 1
    return counts


def test_demo_default_scenario(run, tmp_path):
    out = _demo(run, tmp_path)
    assert out["outcome"] == "ok"
    assert out["baseline_order"] == pytest.approx(0.5)
    assert out["alerts"], out
    first = out["alerts"][0]
    assert first["kind"] == "stiffness_loss" and not first["update"]
    assert min(abs(first["order"] - q) for q in (0.5, 2 / 3)) < 1e-9
    assert "spring:1:1" in first["suspected_components"]
    update = [a for a in out["alerts"] if a["update"]]
    assert update and update[0]["order"] == pytest.approx(2 / 3)
    assert update[0]["suspected_components"][0] == "spring:1:1"
    assert update[0]["estimated_factors"][0] == pytest.approx(0.1, rel=0.1)
    assert out["injected_at"] is not None and first["sample_time"] > out["injected_at"]
    assert 0 < out["detection_delay_s"] <= 2 * out["period_s"]
    assert out["wall_time_s"] < 60
    assert all(code == 0 for code in out["exit_codes"].values()), out["exit_codes"]
    png = Path(out["order_spectrum_png"]).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    counts = _read_bag(Path(out["bag"]))
    for topic in ("/coverage/excitation/plan", "/coverage/excitation/force",
                  "/coverage/response", "/coverage/order_estimate", "/coverage/damage_alert",
                  "/diagnostics"):
        assert counts[topic] > 0, (topic, counts)
    assert counts["kind:stiffness_loss"] >= 1
    assert counts["/coverage/order_estimate"] >= out["estimates"] - 1


def test_demo_no_damage(run, tmp_path):
    out = _demo(run, tmp_path, "--scenario", "no_damage")
    assert out["outcome"] == "ok"
    assert out["alerts"] == []
    assert out["injected_at"] is None and out["detection_delay_s"] is None
    # watched three periods past the baseline (however many stale windows a busy identifier
    # skipped on the way)
    assert out["last_estimate_time"] - out["baseline_time"] >= 3 * out["period_s"]
    counts = _read_bag(Path(out["bag"]))
    assert counts["/coverage/response"] > 0 and "/coverage/damage_alert" not in counts


def test_demo_help_and_bad_params_file(run, tmp_path):
    proc = run([*FRACMON, "demo", "--help"], timeout=30)
    assert proc.returncode == 0 and "--scenario" in proc.stdout
    proc = run([*FRACMON, "demo", "--params-file", str(tmp_path / "missing.yaml"), "--out",
                str(tmp_path)], timeout=30)
    assert proc.returncode == 2 and "not found" in proc.stderr
