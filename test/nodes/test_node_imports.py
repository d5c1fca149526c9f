"""Each node pays at start-up only for what it computes with.

A node module is imported by every process that runs the node (hundreds in the test suite, one
per formation and node in a fleet), and scipy's subpackages cost ~0.2-0.9 s CPU each to import:
scipy.stats alone ~0.6 s. The graph's nodes that do no statistics must not load it, the bag
tools must not load scipy at all, and the ``fracmon`` commands that only talk to the graph or
to bags must not either. Each check runs in a fresh interpreter (``sys.modules`` of this one
holds whatever earlier tests imported).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

_PROBE = """
import importlib, json, sys
{action}
print(json.dumps(sorted(m for m in sys.modules if m == "scipy" or m.startswith("scipy."))))
"""


def _scipy_loaded(action: str) -> set[str]:
    """The scipy modules loaded by a fresh interpreter after running ``action``."""
    proc = subprocess.run([sys.executable, "-c", _PROBE.format(action=action)],
                          capture_output=True, text=True, check=True, timeout=120)
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("node", ["sweep_excitation", "recorder", "sensor_bridge",
                                  "fleet_monitor", "formation_host"])
def test_node_module_that_does_not_compute_loads_no_scipy(node):
    """These nodes move, record or summarise messages (the formation host imports the node
    classes of its formations when it starts them): no scipy at import."""
    assert _scipy_loaded(f"importlib.import_module('fracmon_ros.nodes.{node}')") == set()


def test_simulator_loads_no_statistics_or_optimiser():
    loaded = _scipy_loaded("import fracmon_ros.nodes.network_sim")
    assert not {"scipy.stats", "scipy.optimize"} & loaded, sorted(loaded)


def test_bag_player_loads_no_scipy():
    assert _scipy_loaded("import fracmon_ros.nodes.bag_player") == set()


def test_reading_qos_helpers_does_not_load_the_bag_reader():
    """``fracmon_ros.bagio`` re-exports lazily: the QoS choices every node uses come without
    mcap and the rosbags reader/writer."""
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from fracmon_ros.bagio import qos; "
         "print(sorted(m for m in ('mcap', 'rosbags.rosbag2', 'fracmon_ros.bagio.reader') "
         "if m in sys.modules))"],
        capture_output=True, text=True, check=True, timeout=120)
    assert proc.stdout.strip() == "[]"


@pytest.mark.parametrize("command", ["topic", "node", "param", "interface", "bag", "fleet",
                                     "demo"])
def test_graph_commands_load_no_scipy(command):
    """Building the parser of a command that talks to the graph or to bags (what ``fracmon
    <command> ...`` does before running it) imports no scipy."""
    loaded = _scipy_loaded(f"from fracmon_ros.cli import build_parser; build_parser({command!r})")
    assert loaded == set()
