"""``fracmon identify`` / ``fracmon bode`` through the real console entry point."""

import json
import subprocess
import sys

import pytest

from fracmon_ros.cli import main


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fracmon_ros.cli", *args],
                          capture_output=True, text=True, timeout=120)


def test_identify_json_reference_case():
    proc = run("identify", "--network", "tree", "--layers", "7", "--k", "2", "--b", "1",
               "--damage", "spring:1:1=0.1", "--band", "-0.8", "1.6", "--step", "0.1", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for key in ("orders", "coefficients", "numerator", "J", "shares", "dominant_order",
                "dominant_orders", "frequencies"):
        assert key in out
    assert len(out["frequencies"]) == 25
    assert out["J"] <= 1.3219 + 0.5e-4
    assert out["dominant_order"] == pytest.approx(2 / 3)


def test_identify_table_and_nf(capsys):
    assert main(["identify", "--band", "-0.8", "1.6", "--nf", "13"]) == 0
    text = capsys.readouterr().out
    assert "13 frequencies" in text and "dominant  1/2" in text


def test_identify_ladder(capsys):
    assert main(["identify", "--network", "ladder", "--vehicles", "1000", "--k", "100",
                 "--b", "1", "--band", "-3.4", "0.6", "--step", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["J"] <= 0.3495 + 0.5e-4 and out["dominant_order"] == pytest.approx(0.5)


@pytest.mark.parametrize("args, message", [
    (["--band", "1.6", "-0.8"], "HIGH must be greater than LOW"),
    (["--step", "0.07"], "does not divide the band"),
    (["--damage", "spring:8:1=0.5"], "layer 8 is outside 1…7"),
    (["--damage", "bolt:1:1=0.5"], "unknown element"),
    (["--resolution", "0.05", "--max-order", "13/6"], "does not divide the range"),
])
def test_identify_errors_are_one_line(args, message):
    proc = run("identify", *args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


def test_bode_writes_png(tmp_path):
    out = tmp_path / "bode.png"
    assert main(["bode", "--damage", "damper:1:1=0.1", "--out", str(out)]) == 0
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
