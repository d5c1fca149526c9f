"""Test helper process: ``/diagnostics`` of a synthetic fleet, for ``fleet_monitor``.

Every second one ``DiagnosticArray`` per node of ``--formations N`` formations ``/s1 … /sN``
(nodes identifier, network_sim, sweep_excitation; all OK, the identifier with ``order`` and
``baseline_order`` 0.5), except: ``/s2``'s identifier is ERROR, ``/s3``'s network_sim WARN,
and the formations listed in ``--silent`` stop reporting once the process gets SIGUSR1 (sent by
the test when it has seen them: a time of their own would race a monitor that starts slowly on a
loaded machine).
Each second also one array of garbage (a nameless status, a level 9, a name without a colon)
and, once, the previous second's array of ``/s1``'s identifier again (overtaken, duplicated).
Prints ``{"ready": true}`` once publishing; stops on SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import signal

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException

NODES = ("identifier", "network_sim", "sweep_excitation")
LEVELS = {("s2", "identifier"): 2, ("s3", "network_sim"): 1}


def _array(stamp, statuses) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = statuses
    return msg


def _status(formation: str, node: str) -> DiagnosticStatus:
    level = LEVELS.get((formation, node), 0)
    values = [KeyValue(key="order", value="0.5"), KeyValue(key="baseline_order", value="0.5")
              ] if node == "identifier" else []
    return DiagnosticStatus(level=bytes([level]), name=f"/{formation}/{node}: {node}",
                            message="damage" if level == 2 else "fine", values=values,
                            hardware_id=formation)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--formations", type=int, default=40)
    parser.add_argument("--silent", nargs="*", default=[])
    args = parser.parse_args()
    silenced: set[str] = set()
    signal.signal(signal.SIGUSR1, lambda *_: silenced.update(args.silent))
    rclpy.init()
    node = rclpy.create_node("fleet_statuses")
    pub = node.create_publisher(DiagnosticArray, "/diagnostics", 1000)
    garbage = [DiagnosticStatus(level=b"\x00", name="", message="nameless"),
               DiagnosticStatus(level=b"\x09", name="/s1/identifier: x", message="level 9"),
               DiagnosticStatus(level=b"\x00", name="/s1/identifier", message="no colon")]
    overtaken = None
    ready = False
    try:
        while rclpy.ok():
            stamp = node.get_clock().now().to_msg()
            for i in range(1, args.formations + 1):
                name = f"s{i}"
                if name in silenced:
                    continue
                for n in NODES:
                    pub.publish(_array(stamp, [_status(name, n)]))
            pub.publish(_array(stamp, garbage))
            if overtaken is None:  # stamped now, sent a second later, once
                old = _status("s1", "identifier")
                old.level, old.message = b"\x02", "overtaken"
                overtaken = _array(stamp, [old])
            elif overtaken is not False:
                pub.publish(overtaken)
                overtaken = False
            if not ready:
                print(json.dumps({"ready": True}), flush=True)
                ready = True
            rclpy.spin_once(node, timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
