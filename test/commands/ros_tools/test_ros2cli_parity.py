"""The ``fracmon node/param/topic/interface`` stand-ins answer as the real ``ros2`` tools do:
each command's exit status, stdout and stderr, line by line, against the ros2cli output recorded
on the same graph (``test/data/ros2cli/<case>.txt``, made by ``test/data/ros2cli/record.py``; see
the README there). CI cannot run ros2cli, so only the recordings are compared. One case is derived
from ros2cli's code, not recorded: ``topic echo --field`` of a ``float64[]`` field,
``topic_echo_field_frequencies.txt`` — ros2cli prints the field's Python value as rclpy holds it
(``print(submsg, end='\n---\n')`` in ros2topic/verb/echo.py: ``array('d', [...])``); see
``test/data/ros2cli/derive_echo_field.py``."""

from __future__ import annotations

import difflib
import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "helpers"))

from cli_graph import CASES, node_commands, render  # noqa: E402

RECORDED = Path(__file__).resolve().parents[2] / "data" / "ros2cli"
FRACMON = [sys.executable, "-m", "fracmon_ros.cli"]
WAITING = re.compile(r"^waiting for a publisher on \S+ \.\.\.\n", re.M)
"""The stand-ins' progress line when discovering a publisher takes over 2 s (a loaded machine:
it came in one fresh-clone run); it says nothing about the answer, which is compared."""


@pytest.fixture
def cli_graph(spawn, tmp_path: Path):
    procs = {name: spawn(argv, name=name)
             for name, argv in node_commands(tmp_path / "bag").items()}
    procs["recorder"].wait_for("recording to", timeout=120, stream="stderr")
    procs["identifier"].wait_for("waiting for", timeout=120, stream="stderr")
    procs["sweep_excitation"].wait_for("plan id", timeout=120, stream="stderr")
    return procs


def test_stand_ins_answer_as_ros2cli(cli_graph, run, tmp_path: Path):
    diffs = []
    for name, args in CASES.items():
        done = run([*FRACMON, *args], timeout=120)
        got = render(done.returncode, done.stdout, WAITING.sub("", done.stderr), tmp_path / "bag",
                     Path(sys.prefix)).splitlines()
        want = (RECORDED / f"{name}.txt").read_text(encoding="utf-8").splitlines()
        if got != want:
            diffs.append(f"== fracmon {' '.join(args)}\n" + "\n".join(
                difflib.unified_diff(want, got, "ros2 (recorded)", "fracmon", lineterm="")))
    assert not diffs, "\n".join(diffs)
