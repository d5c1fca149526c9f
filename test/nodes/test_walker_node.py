"""``walker_sim``: the block-by-block walker core offline, and the node as a real process."""

import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fracmon_ros.core.walker import DISTURBANCE_STATE, make_controller, simulate_walker
from fracmon_ros.core.walker.stream import WalkerStream, initial_walker_state

ORBIT_STEP = 0.4445  # m, PD's periodic gait on flat ground (docs/science.md#walker)
# ∫|h| per step is a quadrature state of ~1e-4 (h stays near the constraint), so its error
# control is atol = 1e-10 per solver step, and each zero of h is a kink of |h| that DOP853's
# error estimate does not see.  The block run restarts the solver at every block boundary, so
# the two runs take different solver steps (26 … 115 per gait step here): their difference is
# bounded by ≈ 2 runs × 115 steps × 1e-10 = 2.3e-8.  Measured 2.2e-8 (step 6, where h hovers
# about zero; ≤ 1.2e-9 elsewhere), the same under plain, NPY_DISABLE_CPU_FEATURES="X86_V3
# X86_V4", OPENBLAS_CORETYPE=Haswell and OPENBLAS_NUM_THREADS=2; tolerance ≈ 4× that bound.
INT_ABS_H_ATOL = 1e-7


@pytest.fixture(scope="module")
def orbit():
    """Post-impact state of PD's periodic gait (K_P = 400, K_D = 60), computed once."""
    return initial_walker_state("orbit", 400.0, 60.0)


# ------------------------------------------------------------------ core: WalkerStream offline
def _collect(stream: WalkerStream, blocks: int, size: int):
    out = [stream.advance(size) for _ in range(blocks)]
    steps = [s for b in out for s in b.steps]
    cat = {name: np.concatenate([getattr(b, name) for b in out])
           for name in ("t", "theta1", "h", "v", "u")}
    return out, steps, cat


def test_blocks_reproduce_one_run():
    ctrl = make_controller(0.96)
    ref = simulate_walker(DISTURBANCE_STATE, ctrl, t_final=4.0, record_dt=0.01)
    stream = WalkerStream(ctrl, DISTURBANCE_STATE, 0.01)
    blocks, steps, cat = _collect(stream, 8, 50)
    assert [b.first_index for b in blocks] == list(range(0, 400, 50))
    assert np.allclose(cat["t"], np.arange(400) * 0.01, rtol=0, atol=1e-12)
    assert len(steps) == ref.n_steps >= 8
    # the other tolerances are ≥ 60× the measured differences (t_end 2.0e-12, length 2.8e-12,
    # ∫|u| 1.6e-8 relative, peak |u| 1.3e-11 relative; samples: h 8.7e-11, u 1.2e-8)
    for mine, theirs in zip(steps, ref.steps, strict=True):
        assert mine.t_end == pytest.approx(theirs.t_end, abs=1e-8)
        assert mine.length == pytest.approx(theirs.length, abs=1e-8)
        assert mine.int_abs_h == pytest.approx(theirs.int_abs_h, abs=INT_ABS_H_ATOL)
        assert mine.int_abs_u == pytest.approx(theirs.int_abs_u, rel=1e-6)
        assert mine.peak_abs_u == pytest.approx(theirs.peak_abs_u, rel=1e-6)
    assert [s.index for s in steps] == list(range(len(steps)))
    # samples on the grid: the single run's, post-impact where a strike falls on a grid point
    s = ref.samples
    on_grid = np.abs(s["t"] / 0.01 - np.round(s["t"] / 0.01)) < 1e-6
    k = np.round(s["t"][on_grid] / 0.01).astype(int)
    keep = k < 400
    assert np.allclose(cat["h"][k[keep]], s["h"][on_grid][keep], atol=1e-8)
    assert np.allclose(cat["u"][k[keep]], s["u"][on_grid][keep], rtol=1e-6, atol=1e-6)


def test_off_grid_disturbance_matches_a_split_run(orbit):
    ctrl = make_controller(1.0)
    state0 = orbit
    t_d, size = 2.2345, 2.0  # in the second step
    first = simulate_walker(state0, ctrl, t_final=t_d)
    kicked = np.array(first.final_state) + [0.0, 0.0, 0.0, size]
    second = simulate_walker(kicked, ctrl, t_final=4.0 - t_d)
    stream = WalkerStream(ctrl, state0, 0.01, disturbance_time=t_d, disturbance_size=size)
    blocks, steps, _ = _collect(stream, 8, 50)
    assert any("disturbance at t = 2.2345 s" in e for b in blocks for e in b.events)
    assert [s.t_end for s in steps] == pytest.approx(
        [s.t_end for s in first.steps] + [t_d + s.t_end for s in second.steps], abs=1e-8)
    assert steps[0].length == pytest.approx(ORBIT_STEP, abs=1e-4)


def test_failure_restarts_or_stops(orbit):
    state0 = orbit
    stream = WalkerStream(make_controller(0.96), state0, 0.01, disturbance_time=2.0,
                          disturbance_size=10.0)
    blocks, steps, cat = _collect(stream, 8, 50)
    events = [e for b in blocks for e in b.events]
    assert any(e.startswith("walker singular") for e in events), events
    assert any(e.startswith("restarted from the initial state") for e in events)
    assert stream.restarts == 1 and cat["t"].size == 400  # no gap in the samples
    assert steps[-1].length == pytest.approx(ORBIT_STEP, abs=1e-3)  # walking again
    stopping = WalkerStream(make_controller(0.96), state0, 0.01, disturbance_time=2.0,
                            disturbance_size=10.0, restart_on_failure=False)
    _, _, cat = _collect(stopping, 8, 50)
    assert stopping.stopped and stopping.status == "singular"
    assert 200 < cat["t"].size < 220 and stopping.advance(50).count == 0


def test_message_conversions(orbit):
    from fracmon_ros.nodes.walker_sim import gait_metrics_msg, joint_state_msgs, response_msg

    stream = WalkerStream(make_controller(0.96), orbit, 0.01)
    stream.advance(95)
    block = stream.advance(50)  # samples 95 … 144, the first step ends at 1.292 s
    joints = joint_state_msgs(block, every=10)
    assert [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in joints] == \
        pytest.approx([1.0, 1.1, 1.2, 1.3, 1.4])
    assert list(joints[0].name) == ["theta1", "theta2"]
    assert joints[0].effort[0] == block.u[5] and joints[0].effort[1] == 0.0
    assert joints[0].velocity[1] == block.dtheta2[5]
    resp = response_msg(block, 7)
    assert resp.first_sample_index == 95 and resp.sequence == 7
    assert resp.header.stamp.sec == 0 and resp.header.stamp.nanosec == 950_000_000
    assert np.array_equal(np.asarray(resp.force), -block.v)
    assert np.array_equal(np.asarray(resp.displacement), block.h)
    assert (resp.force_name, resp.displacement_name) == ("-v", "h")
    (step,) = block.steps
    gm = gait_metrics_msg(step, 0.96)
    assert gm.step_index == 0 and gm.controller == "PDq" and gm.q == 0.96
    assert gm.step_length == pytest.approx(ORBIT_STEP, abs=1e-4)
    assert gm.header.stamp.sec + gm.header.stamp.nanosec * 1e-9 == pytest.approx(step.t_end)


# ------------------------------------------------------------------ the node as a process
def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_walker_sim_node(spawn, ros_env, monkeypatch):
    import rclpy
    from fracmon_msgs.msg import GaitMetrics
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState

    from fracmon_ros.nodes.walker_sim import GAIT_QOS, JOINT_QOS

    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(key, ros_env[key])
    ns = f"/walker_test_{int(time.time() * 1e3) % 100000}"
    proc = spawn([sys.executable, "-m", "fracmon_ros.nodes.walker_sim", "--ros-args",
                  "-p", "q:=0.96", "-p", "initial_state:=orbit", "-p", "real_time_factor:=20.0",
                  "-r", f"__ns:={ns}"], name="walker_sim")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("walker_test", context=ctx)
        joints: list = []
        gaits: list = []
        node.create_subscription(JointState, f"{ns}/joint_states", joints.append, JOINT_QOS)
        node.create_subscription(GaitMetrics, f"{ns}/gait_metrics", gaits.append, GAIT_QOS)
        executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        executor.add_node(node)

        def spin_until(predicate, what: str, limit: float = 60.0) -> None:
            deadline = time.monotonic() + limit
            while not predicate():
                assert proc.popen.poll() is None, proc.describe()
                assert time.monotonic() < deadline, f"no {what}:\n{proc.describe()}"
                executor.spin_once(timeout_sec=0.05)

        spin_until(lambda: len(gaits) >= 6 and len(joints) >= 300, "steps and joint states")
        for g in gaits:
            assert g.step_length == pytest.approx(ORBIT_STEP, abs=2e-3)
            assert g.step_time == pytest.approx(1.292, abs=0.01)
            assert g.controller == "PDq" and g.q == pytest.approx(0.96)
            assert g.speed == pytest.approx(g.step_length / g.step_time)
        idx = [g.step_index for g in gaits]
        assert idx == list(range(idx[0], idx[0] + len(idx)))  # reliable: none lost
        assert _stamp(gaits[1]) - _stamp(gaits[0]) == pytest.approx(gaits[1].step_time, abs=1e-6)
        j = joints[-1]
        assert list(j.name) == ["theta1", "theta2"] and len(j.effort) == 2 and j.effort[1] == 0
        stamps = np.array([_stamp(m) for m in joints])
        # in sample time: 0.01 s apart, or a whole number of samples where this process, at
        # 2000 joint states a wall second, fell more than the history (200) behind on a loaded
        # machine and missed some (KEEP_LAST: the viewer's topic, not the data path)
        steps = np.diff(stamps) / 0.01
        assert np.allclose(steps, np.round(steps), atol=1e-4) and steps.min() > 0.5, steps
        assert np.mean(np.round(steps) == 1) >= 0.95, steps

        client = AsyncParameterClient(node, f"{ns}/walker_sim")
        assert client.wait_for_services(20.0)

        def set_param(name, value):
            future = client.set_parameters([Parameter(name, value=value)])
            spin_until(future.done, f"answer to {name} = {value}")
            return future.result().results[0]

        for name, value, words in (("q", 1.5, "q"), ("kp", -1.0, "kp"),
                                   ("kd", 0.0, "kd"), ("initial_state", "upside_down",
                                                       "initial_state"),
                                   ("sample_period", 0.02, "fixed at start-up")):
            result = set_param(name, value)
            assert not result.successful, (name, value)
            assert words in result.reason, result.reason
        result = set_param("q", 1.0)  # switch to PD at run time
        assert result.successful, result.reason
        seen = len(gaits)
        spin_until(lambda: any(g.controller == "PD" for g in gaits[seen:]), "a PD step")
        pd_steps = [g for g in gaits[seen:] if g.controller == "PD"]
        assert pd_steps[0].q == 1.0
        assert pd_steps[0].step_length == pytest.approx(ORBIT_STEP, abs=2e-3)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    proc.send(signal.SIGINT)
    assert proc.wait(20.0) == 0, proc.describe()


def test_walker_demo_scenario(run, tmp_path):
    """``fracmon demo --scenario walker``'s runner: record, kick at 3 s, recover."""
    import json

    import yaml

    from fracmon_ros.commands.demos.processes import config_dir
    from fracmon_ros.commands.demos.walker_demo import recovery_index

    assert recovery_index([0.3, 0.44, 0.4445, 0.4446, 0.4445], 0.4445) == 2
    assert recovery_index([0.3, 0.4445, 0.2, 0.4445], 0.4445) is None
    data = yaml.safe_load((config_dir() / "walker.yaml").read_text())
    data["/**/walker_sim"]["ros__parameters"]["disturbance_time"] = 3.0
    params = tmp_path / "walker.yaml"
    params.write_text(yaml.safe_dump(data))
    code = ("import argparse, sys\n"
            "from fracmon_ros.commands.demos.walker_demo import run_walker_demo\n"
            f"sys.exit(run_walker_demo(argparse.Namespace(params_file={str(params)!r}, "
            f"json=True, out={str(tmp_path / 'runs')!r}, no_record=False, "
            "real_time_factor=20.0, timeout=60.0)))\n")
    proc = run([sys.executable, "-c", code], timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["outcome"] == "ok" and summary["controller"] == "PDq"
    assert summary["step_length_before"] == pytest.approx(ORBIT_STEP, abs=1e-3)
    assert 1 <= summary["recovered_after_steps"] <= 6
    assert set(summary["exit_codes"].values()) == {0}
    meta = yaml.safe_load((Path(summary["bag"]) / "metadata.yaml").read_text())
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["rosbag2_bagfile_information"]["topics_with_message_count"]}
    assert counts["/walker/gait_metrics"] >= summary["steps"] - 1
    # walker_sim waited for the recorder: every sample from t = 0 is in the bag (a block's
    # joint states are published before its response block)
    blocks = counts["/walker/response"]
    assert blocks > 0 and 50 * blocks <= counts["/walker/joint_states"] <= 50 * (blocks + 1)
