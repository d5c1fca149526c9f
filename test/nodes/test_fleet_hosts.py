"""Ten formations in two formation host processes (real processes, one DDS participant each):
every formation estimates, every node has its own name and parameter service (``fracmon node
list``, ``fracmon param set /f7/network_sim damage …`` as with a process per node), one
formation whose identifier cannot start is that node's ERROR on ``/diagnostics`` while its host
runs the others on, and SIGINT stops both hosts cleanly."""

from __future__ import annotations

import signal
import sys
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from fracmon_msgs.msg import OrderEstimate
from rclpy.qos import QoSProfile

from fracmon_ros.commands.demos.processes import config_dir, node_command, write_overrides
from fracmon_ros.ros.topics import DIAGNOSTICS_QOS, RESULT_QOS

FRACMON = [sys.executable, "-m", "fracmon_ros.cli"]
FORMATIONS = [f"/f{k}" for k in (1, 2, 3, 5, 6, 7, 8, 9, 10, 11)]
"""Ten trees (config/fleet.yaml's /f4 is the driving ladder, whose excitation period is 7 times
a tree's: left out to keep the test short)."""
BROKEN = "/f11"
ERROR = 2


class FleetObserver:
    """An in-test node: the first estimates of every formation and the latest statuses."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("fleet_observer", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.estimates: dict[str, int] = {ns: 0 for ns in FORMATIONS}
        self.status: dict[str, object] = {}
        qos = QoSProfile(depth=100, reliability=RESULT_QOS.reliability,
                         durability=RESULT_QOS.durability, history=RESULT_QOS.history)
        for ns in FORMATIONS:
            self.node.create_subscription(
                OrderEstimate, f"{ns}/order_estimate",
                lambda _m, ns=ns: self.estimates.__setitem__(ns, self.estimates[ns] + 1), qos)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: self.status.update(
            {s.name: s for s in m.status}), DIAGNOSTICS_QOS)

    def spin_until(self, predicate, timeout: float, what: str, procs) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            for p in procs:
                assert p.popen.poll() is None, f"{p.name} died waiting for {what}:\n" + \
                    p.describe()
            assert time.monotonic() < deadline, f"timeout ({timeout} s) waiting for {what}: " \
                f"estimates {self.estimates}\n" + "\n".join(p.describe()[-2000:] for p in procs)
            self.executor.spin_once(timeout_sec=0.05)

    def values(self, name: str) -> dict[str, str]:
        st = self.status.get(name)
        return {kv.key: kv.value for kv in st.values} if st is not None else {}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def fleet_observer(ros_env, monkeypatch):
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(key, ros_env[key])
    obs = FleetObserver()
    yield obs
    obs.close()


def test_ten_formations_in_two_hosts(spawn, run, fleet_observer, tmp_path):
    # no recorder to wait for; one estimate per period with 10 bootstrap replicates (what an
    # estimate costs is not what this test is about)
    overrides = write_overrides(tmp_path / "overrides.yaml", {
        "sweep_excitation": {"min_subscribers": 1, "min_response_subscribers": 1},
        "identifier": {"hops": 1, "bootstrap_samples": 10}})
    broken = tmp_path / "broken.yaml"
    broken.write_text(f"{BROKEN}/identifier:\n  ros__parameters:\n    hops: 0\n",
                      encoding="utf-8")
    hosts = []
    for k in (1, 2):
        mine = ",".join(FORMATIONS[k - 1::2])
        hosts.append(spawn([*node_command("formation_host"), "--ros-args",
                            "--params-file", str(config_dir() / "fleet.yaml"),
                            "--params-file", str(overrides), "--params-file", str(broken),
                            "-r", f"__node:=host{k}", "-p", f"formations:=[{mine}]"],
                           name=f"host{k}"))
    obs = fleet_observer
    healthy = [ns for ns in FORMATIONS if ns != BROKEN]
    obs.spin_until(lambda: all(obs.estimates[ns] for ns in healthy), 150,
                   "every healthy formation's first estimate", hosts)
    # the broken formation: its identifier's ERROR, named after it, with the reason
    name = f"{BROKEN}/identifier: formation host"
    obs.spin_until(lambda: name in obs.status, 10, name, hosts)
    st = obs.status[name]
    assert st.level[0] == ERROR and "failed to start" in st.message and "hops" in st.message
    assert "host2: formation host" not in {k for k, v in obs.status.items() if v.level[0]}
    assert obs.values("/host2: formation host")["failed_nodes"] == "1"
    assert obs.values("/host1: formation host")["failed_nodes"] == "0"
    assert obs.estimates[BROKEN] == 0
    # its simulator and excitation run on in the host beside the others'
    assert f"{BROKEN}/network_sim: simulation" in obs.status

    listed = run([*FRACMON, "node", "list", "--spin-time", "5"], timeout=60)
    assert listed.returncode == 0, listed.stderr
    names = set(listed.stdout.split())
    expected = {f"{ns}/{kind}" for ns in FORMATIONS
                for kind in ("network_sim", "sweep_excitation", "identifier")}
    assert expected - {f"{BROKEN}/identifier"} <= names, expected - names
    assert {"/host1", "/host2"} <= names

    # a parameter of one formation's node, through its own parameter service
    damaged = run([*FRACMON, "param", "set", "/f7/network_sim", "damage", "spring:1:1=0.1"],
                  timeout=60)
    assert damaged.returncode == 0, damaged.stdout + damaged.stderr
    obs.spin_until(lambda: obs.values("/f7/network_sim: simulation").get("damage", "none")
                   != "none", 20, "/f7's damage on /diagnostics", hosts)
    assert obs.values("/f6/network_sim: simulation").get("damage") == "none"

    for host in hosts:
        host.send(signal.SIGINT)
    for host in hosts:
        assert host.wait(30) == 0, host.describe()
        assert "Traceback" not in host.stderr, host.describe()


def _refusal(run, *args: str) -> str:
    """The one line ``formation_host args`` ends with when it refuses them (exit 2, no
    traceback)."""
    proc = run([*node_command("formation_host"), *args], timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc.stderr.strip().splitlines()[-1]


def test_host_refuses_bad_arguments(run):
    assert _refusal(run, "--ros-args", "-p", "nodes:=[simulator]", "-p", "formations:=[/f1]") == (
        "error: nodes: unknown executable simulator (one of network_sim, identifier, "
        "sweep_excitation, recorder, fleet_monitor)")
    assert "formations: no namespace given" in _refusal(run)
    # the EventsExecutor cannot call the identifier's (msg, info) callbacks: refused, not ten
    # SystemErrors a second
    assert _refusal(run, "--ros-args", "-p", "formations:=[/f1]", "-p", "executor:=events") == (
        "error: executor events: rclpy's EventsExecutor cannot deliver a message's MessageInfo, "
        "which /f1/identifier needs; use executor:=single")
