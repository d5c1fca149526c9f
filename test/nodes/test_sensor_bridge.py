"""A rig's standard sensor messages through ``sensor_bridge`` into the identifier (real processes).

network_sim in sensor output mode plays a rig: WrenchStamped force and JointState displacement at
100 Hz (the grid's rate: the bridge interpolates between jittered stamps), 5 % timing jitter, 1 %
of the messages lost.  sensor_bridge resamples them onto the
plan's 0.01 s grid; the identifier then gives the same baseline (1/2) and the same alert as the
SampleBlock path of test_graph_integration.  Garbage on the sensor topics (NaN, a foreign frame,
a JointState without the joint) from another publisher is counted and ignored (the bridge follows
the rig's publisher), reported on /diagnostics, and changes nothing else.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from test_graph_integration import CONFIG, node_cmd, observer  # noqa: E402, F401

from fracmon_ros.commands.demos.processes import write_overrides  # noqa: E402
from fracmon_ros.ros.sensors import displacement_message, force_message  # noqa: E402
from fracmon_ros.ros.topics import from_time  # noqa: E402

PERIOD = 89.42  # the demo plan's period (s of sample time)


@pytest.fixture(scope="module")
def rig_overrides(tmp_path_factory) -> Path:
    return write_overrides(tmp_path_factory.mktemp("params") / "rig.yaml", {
        "network_sim": {"output": "sensors", "sensor_rate": 100.0, "sensor_jitter": 0.05,
                        "sensor_drop": 0.01},
        # 20× real time: 4000 sensor messages per wall second through Python on both ends
        "sweep_excitation": {"real_time_factor": 20.0, "min_response_subscribers": 1},
        "identifier": {"stale_timeout": 5.0, "auto_band": False},
        "sensor_bridge": {"joint_name": "drive", "label": "tree7", "reliability": "reliable"}})


def _garbage(obs, ns: str) -> None:
    """NaN force, a force from another frame, a JointState without the joint."""
    node = obs.node
    force = node.create_publisher(WrenchStamped, f"{ns}/force", 10)
    disp = node.create_publisher(JointState, f"{ns}/displacement", 10)
    obs.spin_until(lambda: force.get_subscription_count() and disp.get_subscription_count(),
                   10, "the bridge's subscriptions")
    force.publish(force_message(1e6, math.nan, "force.x", "tree7/drive"))
    force.publish(force_message(1e6, 1.0, "force.x", "elsewhere"))
    disp.publish(displacement_message("joint_state", 1e6, 0.0, joint="other"))


@pytest.mark.parametrize("damage, kind, order", [
    ("spring:1:1=0.1", "stiffness_loss", 2 / 3),
    ("damper:1:1=0.1", "damping_loss", 1 / 3),
])
def test_sensor_messages_give_the_same_orders_and_alert(spawn, observer, rig_overrides,  # noqa: F811
                                                        damage, kind, order):
    ns = f"/rig_{damage.split(':')[0]}"
    obs = observer(ns)
    procs = [spawn(node_cmd(name, ns, rig_overrides), name=name)
             for name in ("identifier", "sensor_bridge", "network_sim", "sweep_excitation")]
    obs.spin_until(lambda: len(obs.estimates) >= 3, 90, "the baseline", procs)
    assert [e.dominant_order for e in obs.estimates[:3]] == pytest.approx([0.5] * 3)
    # J as on the SampleBlock path (0.395 ± 0.03 at 40 dB): resampling adds no visible error
    assert all(e.cost_j == pytest.approx(0.395, abs=0.03) for e in obs.estimates[:3])
    bridge = "sensor_bridge: sensor bridge"
    if kind == "stiffness_loss":
        # from another publisher than the rig's (the observer): counted and ignored, never read
        _garbage(obs, ns)
        obs.spin_until(lambda: int(obs.values(bridge).get(f"{ns}/force: ignored_messages", 0))
                       == 2 and int(obs.values(bridge).get(
                           f"{ns}/displacement: ignored_messages", 0)) == 1, 10,
                       "the garbage counted", procs)
        v = obs.values(bridge)
        assert v[f"{ns}/force: source"] == f"{ns}/network_sim"
        assert int(v["unreadable"]) == int(v["wrong_frame"]) == int(v["non_finite"]) == 0
        assert f"{ns}/observer" in obs.status[f"{ns}/{bridge}"].message

    ok = obs.set_params("network_sim", damage=[damage])
    assert ok[0].successful, ok[0].reason
    obs.spin_until(lambda: obs.alerts, 90, "the alert", procs)
    alert = obs.alerts[0]
    assert alert.kind_name == kind
    assert min(abs(alert.current_order - q) for q in (0.5, order)) < 1e-9
    assert damage.split("=")[0] in alert.suspected_components[:3]
    obs.spin_until(lambda: obs.values("network_sim: simulation").get("damage") == damage,
                   10, "network_sim diagnostics")
    applied = float(obs.values("network_sim: simulation")["damage_applied_at"])
    assert 0 < from_time(alert.header.stamp) - applied <= 2 * PERIOD
    n = len(obs.estimates)
    obs.spin_until(lambda: len(obs.estimates) >= n + 2, 60, "estimates after the alert", procs)
    assert obs.estimates[-1].dominant_order == pytest.approx(order)

    values = obs.values(bridge)
    sim = obs.values("network_sim: simulation")
    assert int(sim["sensor_dropped"]) > 0  # the simulated losses happened ...
    assert int(values["gaps"]) == 0 and int(values["restarts"]) == 0  # ... and cost no gap
    assert int(values["late"]) == 0
    assert 95 < float(values["force_rate_hz"]) < 105
    assert all(p.popen.poll() is None for p in procs)


def test_walker_probe_through_sensor_messages(spawn, observer, tmp_path):  # noqa: F811
    """walker_sim's controller probe as sensors (h and D^q h at 200 Hz, jitter and losses):
    through the bridge the identifier recovers the controller order q = 0.93 as from blocks."""
    probe = CONFIG.parent / "walker_probe.yaml"
    overrides = write_overrides(tmp_path / "probe.yaml", {
        "walker_sim": {"output": "sensors", "sensor_rate": 200.0, "sensor_jitter": 0.05,
                       "sensor_drop": 0.01, "real_time_factor": 10.0, "min_subscribers": 1},
        "sensor_bridge": {"joint_name": "drive", "label": "walker", "reliability": "reliable",
                          "block_size": 100}})
    ns = "/rig_walker"
    obs = observer(ns)
    procs = []
    for name in ("identifier", "sensor_bridge", "walker_sim"):
        cmd = node_cmd(name, ns, overrides)
        cmd[cmd.index(str(CONFIG))] = str(probe)
        procs.append(spawn(cmd, name=name))
    obs.spin_until(lambda: len(obs.estimates) >= 3, 90, "three estimates", procs)
    # as from the SampleBlock path (test_walker_probe): within 0.05 of q
    assert all(abs(e.dominant_order - 0.93) <= 0.05 for e in obs.estimates[:3])
    assert int(obs.values("sensor_bridge: sensor bridge").get("gaps", 1)) == 0
