"""``walker_sim`` survives a fall: it restarts the walk (``restart_on_failure``) or stops
simulating and says so on ``/diagnostics``, but the process keeps running either way.

The walker is made to fall by a kick: ``disturbance_size`` 10 rad/s added to θ̇2 at sample
time 2 s of PD^q's periodic gait (``initial_state: orbit``, q = 0.96) drives it into the
decoupling singularity (the core's ``test_walker_node.py::test_failure_restarts_or_stops``
shows the same run offline).  A fall is logged as a warning and the other walker events as
info; rclpy refuses two severities from one logging call site, so this once ended the node
with ``ValueError: Logger severity cannot be changed between calls`` at the first fall.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable

import pytest

ORBIT_STEP = 0.4445  # m, PD's periodic gait on flat ground (docs/science.md#walker)
BLOCK = 50  # walker_sim's default block_size


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.mark.parametrize("restart", [True, False], ids=["restart", "stop"])
def test_walker_falls_and_the_node_keeps_running(spawn, ros_env, monkeypatch, restart):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from fracmon_msgs.msg import GaitMetrics, SampleBlock
    from sensor_msgs.msg import JointState

    from fracmon_ros.nodes.walker_sim import GAIT_QOS, JOINT_QOS
    from fracmon_ros.ros.topics import BLOCK_SUB_QOS, DIAGNOSTICS_QOS

    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(key, ros_env[key])
    ns = f"/walker_fall_{int(restart)}_{int(time.time() * 1e3) % 100000}"
    # min_subscribers 1: start once this test listens on all three topics (none is lost)
    proc = spawn([sys.executable, "-m", "fracmon_ros.nodes.walker_sim", "--ros-args",
                  "-p", "q:=0.96", "-p", "initial_state:=orbit", "-p", "real_time_factor:=20.0",
                  "-p", "disturbance_time:=2.0", "-p", "disturbance_size:=10.0",
                  "-p", f"restart_on_failure:={str(restart).lower()}",
                  "-p", "min_subscribers:=1", "-r", f"__ns:={ns}"], name="walker_sim")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("walker_fall_test", context=ctx)
        gaits: list = []
        blocks: list = []
        status: dict[str, DiagnosticStatus] = {}

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                if st.name == f"{ns}/walker_sim: walker":
                    status["walker"] = st

        node.create_subscription(GaitMetrics, f"{ns}/gait_metrics", gaits.append, GAIT_QOS)
        node.create_subscription(SampleBlock, f"{ns}/response", blocks.append, BLOCK_SUB_QOS)
        node.create_subscription(JointState, f"{ns}/joint_states", lambda _m: None, JOINT_QOS)
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, DIAGNOSTICS_QOS)
        executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        executor.add_node(node)

        def spin_until(predicate: Callable[[], bool], what: str, limit: float = 60.0) -> None:
            deadline = time.monotonic() + limit
            while not predicate():
                assert proc.popen.poll() is None, f"walker_sim ended before {what}:\n" \
                    + proc.describe()
                assert time.monotonic() < deadline, f"no {what}:\n{proc.describe()}"
                executor.spin_once(timeout_sec=0.05)

        def values() -> dict[str, str]:
            st = status.get("walker")
            return {} if st is None else {kv.key: kv.value for kv in st.values}

        if restart:
            spin_until(lambda: values().get("restarts") == "1", "restart on /diagnostics")
            restarted_at = float(values()["last_event"].rsplit("t = ", 1)[1].split()[0])
            assert values()["last_event"].startswith("restarted from the initial state")
            assert 2.0 < restarted_at < 2.2, values()
            # walking again: three whole steps after the restart, on the periodic gait
            spin_until(lambda: sum(_stamp(g) > restarted_at for g in gaits) >= 3,
                       "three steps after the restart")
            after = [g for g in gaits if _stamp(g) > restarted_at]
            assert after[-1].step_length == pytest.approx(ORBIT_STEP, abs=1e-3)
            assert [g.step_index for g in gaits] == list(range(len(gaits)))
            spin_until(lambda: status["walker"].message.startswith("walking; restarted"),
                       "the WARN status of a restarted walk")
            assert status["walker"].level == DiagnosticStatus.WARN
            # the samples run on across the fall: no block lost, none repeated
            assert [b.first_sample_index for b in blocks] == [
                BLOCK * i for i in range(len(blocks))]
            assert len(blocks) * BLOCK > restarted_at / 0.01
        else:
            spin_until(lambda: "walker" in status
                       and status["walker"].level == DiagnosticStatus.ERROR,
                       "ERROR status of the stopped walker")
            assert status["walker"].message == "walker singular; stopped"
            assert values()["restarts"] == "0"
            seen = len(blocks)
            last = blocks[-1].first_sample_index + len(blocks[-1].displacement)
            assert 200 < last < 220  # stopped at the fall, shortly after 2 s
            # the process lives on (it answers /diagnostics) and publishes no more samples
            status.clear()
            spin_until(lambda: "walker" in status, "diagnostics after the stop")
            assert len(blocks) == seen
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    lines = proc.lines("stdout") + proc.lines("stderr")

    def logged(level: str, text: str) -> bool:
        return any(f"[{level}]" in line and text in line for line in lines)

    assert logged("INFO", "disturbance at t = 2 s"), proc.describe()
    assert logged("WARN", "walker singular at t = "), proc.describe()
    if restart:
        assert logged("INFO", "restarted from the initial state"), proc.describe()
    else:
        assert logged("ERROR", "stopped (restart_on_failure is false)"), proc.describe()
    proc.send(signal.SIGINT)
    assert proc.wait(20.0) == 0, proc.describe()
