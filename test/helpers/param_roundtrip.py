"""Dump every parameter of running nodes through their parameter services, as ``ros2 param
dump`` does (list, then get), and load each dump back with rclpy's
``AsyncParameterClient.load_parameter_file`` (what ``ros2 param load`` calls).

    param_roundtrip.py DIR NODE...

writes ``DIR/<node with / as _>.yaml`` and prints one JSON line per node:
``{"node": ..., "names": [...], "refused": {name: reason}}``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import rclpy
import yaml
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient


def _done(node, future):
    rclpy.spin_until_future_complete(node, future, timeout_sec=90.0)
    if not future.done():
        raise SystemExit(f"no answer from {future}")
    return future.result()


def main() -> int:
    out = Path(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("_param_roundtrip")
    for target in sys.argv[2:]:
        client = AsyncParameterClient(node, target)
        if not client.wait_for_services(timeout_sec=120.0):
            raise SystemExit(f"{target}: no parameter services")
        names = sorted(_done(node, client.list_parameters()).result.names)
        values = _done(node, client.get_parameters(names)).values
        params = {n: parameter_value_to_python(v) for n, v in zip(names, values, strict=True)}
        path = out / (target.strip("/").replace("/", "_") + ".yaml")
        path.write_text(yaml.safe_dump({target: {"ros__parameters": params}}), encoding="utf-8")
        results = _done(node, client.load_parameter_file(str(path))).results
        refused = {n: r.reason for n, r in zip(names, results, strict=True) if not r.successful}
        print(json.dumps({"node": target, "names": names, "refused": refused}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
