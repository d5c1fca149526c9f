"""The science core stays pure: importing every ``fracmon_ros.core`` module loads neither
matplotlib (figures live in ``fracmon_ros.figures``) nor rclpy (ROS lives in the nodes)."""

import json
import subprocess
import sys

_PROBE = """
import importlib, json, pkgutil, sys
import fracmon_ros.core as core
names = [m.name for m in pkgutil.walk_packages(core.__path__, "fracmon_ros.core.")]
for name in names:
    importlib.import_module(name)
print(json.dumps({"modules": names,
                  "loaded": sorted(m for m in sys.modules
                                   if m.split(".")[0] in ("matplotlib", "rclpy"))}))
"""


def test_core_imports_neither_matplotlib_nor_rclpy():
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                          check=True, timeout=300)
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(report["modules"]) > 30 and "fracmon_ros.core.walker.study" in report["modules"]
    assert report["loaded"] == []
