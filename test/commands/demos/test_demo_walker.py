"""``fracmon demo --scenario walker --json``: the kicked walker recovers its step length, the
processes stop cleanly, and the bag it leaves opens with the independent ``mcap`` reader."""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import pytest

FRACMON = [sys.executable, "-m", "fracmon_ros.cli"]


def test_demo_walker_recovers_and_records(run, tmp_path):
    proc = run([*FRACMON, "demo", "--scenario", "walker", "--json", "--out",
                str(tmp_path / "runs"), "--timeout", "90"], timeout=150, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = json.loads(proc.stdout)
    assert out["scenario"] == "walker" and out["outcome"] == "ok", out
    assert out["disturbance"] == {"time": 10.0, "size": 3.4}
    assert out["recovered_after_steps"] is not None and out["recovered_after_steps"] <= 5
    assert out["recovery_sample_time"] > out["disturbance"]["time"]
    assert out["step_length_before"] == pytest.approx(0.4445, abs=1e-3)
    assert out["controller"] == "PDq" and out["q"] == pytest.approx(0.96)
    assert all(code == 0 for code in out["exit_codes"].values()), out["exit_codes"]
    assert set(out["exit_codes"]) == {"walker_sim", "recorder"}

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = Path(out["bag"])
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1 and (bag / "metadata.yaml").is_file()
    counts: Counter = Counter()
    lengths = []
    with open(files[0], "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic == "/walker/gait_metrics":
                lengths.append(decoded.step_length)
    for topic in ("/walker/gait_metrics", "/walker/joint_states", "/walker/response",
                  "/diagnostics"):
        assert counts[topic] > 0, (topic, counts)
    # every step the demo saw is in the bag, the last ones back at the step length
    assert len(lengths) >= out["steps"]
    assert lengths[-1] == pytest.approx(out["step_length_before"], abs=1e-3)


def test_demo_walker_bad_params_file(run, tmp_path):
    proc = run([*FRACMON, "demo", "--scenario", "walker", "--params-file",
                str(tmp_path / "missing.yaml"), "--out", str(tmp_path)], timeout=30)
    assert proc.returncode == 2 and "not found" in proc.stderr
