"""Derive what ``ros2 topic echo --once TOPIC --field FIELD`` prints for a field that is not a
message, on the graph of ``test/helpers/cli_graph.py``, from ros2cli's own code — for the cases
in ``DERIVED`` (no ros2cli could be run when they were added; ``record.py`` with a real ``ros2``
replaces them with recordings).

    ROS_DOMAIN_ID=<free id> ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
      .venv/bin/python test/data/ros2cli/derive_echo_field.py

ros2topic/verb/echo.py (ros2cli 0.36.1), ``EchoVerb._subscriber_callback``, for a selected field:
``submsg = getattr(submsg, field)`` for each part of the dotted name, then, when ``submsg`` has no
``__slots__`` (not a message), ``print(submsg, end='\\n---\\n')``: Python's ``str`` of the value as
rclpy's generated class holds it, not truncated. ``_callback`` below repeats those lines on the
message as this process's rclpy subscription receives it (same type support, same QoS matching as
the tool), so only the tool's process around it is not ros2cli's; ``--once`` ends after the first
message with exit status 0 and nothing on stderr.
"""

from __future__ import annotations

import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "helpers"))

from cli_graph import CASES, node_commands, render  # noqa: E402

DERIVED = ("topic_echo_field_frequencies",)
"""Cases of ``cli_graph.CASES`` whose ``<case>.txt`` this script writes."""


def _callback(msg: object, fields: list[str]) -> str:
    """ros2cli's ``_subscriber_callback`` for a non-message field, printing into a string."""
    submsg = msg
    for field in fields:
        submsg = getattr(submsg, field)
    assert not hasattr(submsg, "__slots__"), "a message field: ros2cli prints YAML"
    out = io.StringIO()
    print(submsg, end="\n---\n", file=out)
    return out.getvalue()


def main() -> int:
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from fracmon_ros.ros.runtime import import_message_type

    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        commands = node_commands(bag)
        procs = [subprocess.Popen(commands["sweep_excitation"], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)]
        rclpy.init()
        node = rclpy.create_node("_derive_echo_field")
        try:
            for name in DERIVED:
                args = CASES[name]
                topic, fields = args[args.index("--once") + 1], args[args.index("--field") + 1]
                types = []
                deadline = time.monotonic() + 120
                while not types and time.monotonic() < deadline:
                    rclpy.spin_once(node, timeout_sec=0.2)
                    types = [t for n, ts in node.get_topic_names_and_types() if n == topic
                             for t in ts]
                got: list[str] = []
                qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
                sub = node.create_subscription(
                    import_message_type(types[0]), topic,
                    lambda m, f=fields, out=got: out.append(_callback(m, f.split("."))), qos)
                while not got and time.monotonic() < deadline:
                    rclpy.spin_once(node, timeout_sec=0.2)
                node.destroy_subscription(sub)
                (HERE / f"{name}.txt").write_text(render(0, got[0], "", bag, Path(sys.prefix)),
                                                  encoding="utf-8")
                print(name)
        finally:
            node.destroy_node()
            rclpy.shutdown()
            for proc in procs:
                proc.send_signal(2)
                proc.wait(30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
