"""``fracmon walker-study`` through the real console entry point."""

import json
import subprocess
import sys

import pytest

from fracmon_ros.cli import main


@pytest.mark.slow
def test_walker_study_json(tmp_path):
    out = tmp_path / "study"
    proc = subprocess.run(
        [sys.executable, "-m", "fracmon_ros.cli", "walker-study", "--q-min", "0.96",
         "--q-max", "1.0", "--q-step", "0.02", "--kd-step", "0.06", "--out", str(out),
         "--json"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)  # one JSON object, nothing else on stdout
    assert "walker-study:" in proc.stderr  # progress goes to stderr
    for key in ("rows", "best_q", "improvement", "reduced_gain", "pd", "conventions",
                "settings", "improvement_own_steps", "outputs"):
        assert key in result
    rows = result["rows"]
    assert [r["q"] for r in rows] == [0.96, 0.98, 1.0]
    for r in rows:
        for key in ("q", "int_abs_h", "int_abs_u", "peak_u", "steps"):
            assert key in r
    pd = next(r for r in rows if r["q"] == 1.0)
    assert pd["steps"] == 10 and pd["status"] == "ok"
    best = next(r for r in rows if r["q"] == result["best_q"])
    assert best["int_abs_h"] < pd["int_abs_h"]
    assert result["improvement"] == 1 - best["int_abs_h"] / pd["int_abs_h"]
    assert result["improvement"] > 0
    reduced = result["reduced_gain"]
    assert reduced["q"] == result["best_q"] and result["settings"]["kd_step"] == 0.06
    if reduced["found"]:
        assert reduced["int_abs_u"] < pd["int_abs_u"]
        assert abs(reduced["int_abs_h"] / pd["int_abs_h"] - 1) <= 0.05
    for name in ("walker_study.csv", "walker_study.md", "walker_study.json",
                 "walker_h_traces.png", "walker_int_abs_h_vs_q.png", "walker_torque.png"):
        assert (out / name).is_file(), name
    assert json.loads((out / "walker_study.json").read_text())["best_q"] == result["best_q"]


def test_walker_study_table_single_q(tmp_path, capsys):
    assert main(["walker-study", "--q-min", "1", "--q-max", "1", "--no-figures",
                 "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "| 1.00 |" in text and "best q = 1.00" in text
    assert (tmp_path / "walker_study.csv").is_file()
    assert not (tmp_path / "walker_h_traces.png").exists()


def test_walker_study_usage_errors(tmp_path, capsys):
    assert main(["walker-study", "--q-step", "0.03", "--out", str(tmp_path)]) == 2
    assert "--q-step 0.03 does not divide" in capsys.readouterr().err
    assert main(["walker-study", "--q-min", "1.2", "--out", str(tmp_path)]) == 2
    assert "--q-min 1.2" in capsys.readouterr().err
    assert main(["walker-study", "--kd", "0", "--out", str(tmp_path)]) == 2
    assert "--kd 0" in capsys.readouterr().err
    # gains that do not walk: the core's reason, one line, exit 2
    assert main(["walker-study", "--kp", "10", "--kd", "1", "--q-min", "1", "--q-max", "1",
                 "--no-figures", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("fracmon walker-study: error: PD with K_P = 10.0")
