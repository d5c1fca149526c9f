"""Transit time of messages from their publisher to here: a subscriber process for the benchmarks
that put a graph on several hosts (network namespaces share this machine's clock, so the
reception time minus the DDS source timestamp is the time a message spent in the middleware and
on the network).

``_transit.py OUT.json TOPIC=PKG/msg/TYPE …`` subscribes raw (reliable, volatile, the block
subscriptions' depth), prints ``{"ready": true}``, and on SIGINT or SIGTERM writes
``{TOPIC: [transit s, …]}`` to OUT.json and exits 0.
"""

from __future__ import annotations

import argparse
import importlib
import json
import signal
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("specs", nargs="+", metavar="TOPIC=TYPE")
    args = parser.parse_args()

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from fracmon_ros.ros.topics import BLOCK_SUB_QOS

    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("transit_probe", start_parameter_services=False)
    transit: dict[str, list[float]] = {}
    for spec in args.specs:
        topic, _, typename = spec.partition("=")
        pkg, _, name = typename.split("/")
        cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
        times = transit.setdefault(topic, [])

        def on_message(_data: bytes, info, times: list[float] = times) -> None:
            times.append((info["received_timestamp"] - info["source_timestamp"]) * 1e-9)
        node.create_subscription(cls, topic, on_message, BLOCK_SUB_QOS, raw=True)
    print(json.dumps({"ready": True}), flush=True)
    while not stop:
        rclpy.spin_once(node, timeout_sec=0.1)
    args.out.write_text(json.dumps(transit))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
