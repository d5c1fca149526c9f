"""``fracmon`` reports the errors a user can fix (a FracmonError: usage, bad data, bad setting,
failed computation) in one line with exit status 2, and anything else — a bug — with its
traceback."""

from __future__ import annotations

import subprocess

import pytest
from conftest import PYTHON

import fracmon_ros.commands.analysis.identify as identify_module
from fracmon_ros.cli import main


@pytest.mark.parametrize("args, message", [
    (["identify", "--damage", "spring:99:1=0.1"], "layer 99 is outside 1…7"),
    (["identify", "--resolution", "-1"], "resolution -1 must be positive"),
    (["identify", "--numerator-orders", "0,x"], "not a comma-separated list of numbers"),
    (["identify", "--numerator-orders", "0,nan"], "--numerator-orders '0,nan': not a comma"),
])
def test_bad_setting_is_one_line_exit_2(capsys, args, message):
    assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fracmon identify: error: ")
    assert message in lines[0]


@pytest.mark.parametrize("exc", [KeyError("bug"), ValueError("untyped"), TypeError("bug")])
def test_a_bug_is_not_reported_as_a_usage_error(monkeypatch, exc):
    def broken(*args, **kwargs):
        raise exc

    monkeypatch.setattr(identify_module, "identify_frf", broken)
    with pytest.raises(type(exc)):
        main(["identify"])


def test_a_bug_shows_its_traceback():
    code = ("import sys\n"
            "import fracmon_ros.commands.analysis.identify as m\n"
            "m.identify_frf = lambda *a, **k: 1 / 0\n"
            "from fracmon_ros.cli import main\n"
            "sys.exit(main(['identify']))\n")
    proc = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert "Traceback (most recent call last)" in proc.stderr
    assert proc.stderr.strip().endswith("ZeroDivisionError: division by zero")
    assert "fracmon identify: error" not in proc.stderr
