"""The small graph the ``ros2`` command-line recordings in ``test/data/ros2cli`` were made
against, and the commands recorded: shared by the recording script and the test that diffs the
``fracmon`` stand-ins against them.

The graph is idle (the excitation waits for subscribers that never come), so every answer is
deterministic: the nodes, their endpoints and their parameters."""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
NS = "/cli"

CASES: dict[str, list[str]] = {
    "node_list": ["node", "list"],
    "node_info_recorder": ["node", "info", f"{NS}/recorder"],
    "node_info_absent": ["node", "info", f"{NS}/absent"],
    "param_dump_recorder": ["param", "dump", f"{NS}/recorder"],
    "param_get_topics": ["param", "get", f"{NS}/recorder", "topics"],
    "param_get_hops": ["param", "get", f"{NS}/identifier", "hops"],
    "param_get_absent_param": ["param", "get", f"{NS}/identifier", "absent"],
    "param_describe_hops": ["param", "describe", f"{NS}/identifier", "hops"],
    "param_set_fixed": ["param", "set", f"{NS}/identifier", "hops", "5"],
    "param_list_recorder": ["param", "list", f"{NS}/recorder"],
    "topic_info_estimate": ["topic", "info", f"{NS}/order_estimate"],
    # derived from ros2cli's code, not recorded (test/data/ros2cli/derive_echo_field.py)
    "topic_echo_field_frequencies": ["topic", "echo", "--once", f"{NS}/excitation/plan",
                                     "--field", "frequencies"],
    "interface_show_estimate": ["interface", "show", "fracmon_msgs/msg/OrderEstimate"],
    "interface_show_absent": ["interface", "show", "fracmon_msgs/msg/Absent"],
}
"""Recording name → the arguments after ``ros2`` (and after ``fracmon``)."""


def node_commands(bag: Path) -> dict[str, list[str]]:
    """Name → argv of the graph's nodes (``bag``: the recorder's output directory)."""
    formation = ["--params-file", str(REPO / "test" / "data" / "coverage_small.yaml")]

    def node(name: str, *extra: str) -> list[str]:
        return [sys.executable, "-m", f"fracmon_ros.nodes.{name}", "--ros-args",
                "-r", f"__ns:={NS}", *extra]

    return {
        "recorder": node("recorder", "-p", f"output:={bag}", "-p",
                         f"topics:=[{NS}/order_estimate]"),
        "identifier": node("identifier", *formation),
        "sweep_excitation": node("sweep_excitation", *formation, "-p", "min_subscribers:=9"),
    }


def render(code: int, stdout: str, stderr: str, bag: Path, prefix: Path) -> str:
    """One recording file's text: exit status, then stdout and stderr, with the run's bag
    directory written ``<BAG>`` and the install prefix ``<PREFIX>``."""
    text = f"exit: {code}\n--- stdout\n{stdout}--- stderr\n{stderr}"
    return text.replace(str(bag), "<BAG>").replace(str(prefix), "<PREFIX>")
