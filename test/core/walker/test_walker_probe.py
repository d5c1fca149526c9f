"""``walker_sim`` in ``mode: controller_probe``: the identifier recovers the controller order q.

The goal: sample blocks (torque as force, h as displacement) that the identifier can consume; run
on the controller's h→v relation, the identifier recovers the controller order q within 0.05.
The probe drives the walker's PD^q controller alone with a multisine on h and publishes the
plan and blocks with force = the controller's D^q h estimate (``X/F = 1/R_n ≈ s^−q``).

* offline: the probe core (:mod:`fracmon_ros.core.walker.probe`) through the very message
  conversions the nodes use, fed to :class:`~fracmon_ros.core.online.monitor.OrderMonitor` with the
  identifier's configuration of ``config/walker_probe.yaml``: the dominant and mean orders are
  within 0.05 of q (third-order Padé: the grid point nearest q; first order: the approximant's
  own order, still within 0.05); the block fields; the force channels;
* online: ``walker_sim`` and ``identifier`` as separate processes on the test ROS domain with
  ``config/walker_probe.yaml``: every ``order_estimate`` within 0.05 of q, the blocks stamped
  in sample time and contiguous, no block rejected, no alert.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import yaml

from fracmon_ros.core.online.monitor import OrderMonitor
from fracmon_ros.core.walker import FractionalPDController, make_controller
from fracmon_ros.core.walker.controller_order import (
    controller_probe_signals,
    identify_controller_order,
)
from fracmon_ros.core.walker.probe import ControllerProbe, probe_plan
from fracmon_ros.core.walker.stream import WalkerStream
from fracmon_ros.nodes.walker_sim import probe_response_msg, resolve_force, response_msg
from fracmon_ros.ros.topics import block_from_msg, from_time, plan_from_msg, plan_msg

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "config" / "walker_probe.yaml"
BIN = Path(sys.executable).parent
KP, KD = 400.0, 60.0
TOL = 0.05  # the requirement


def _config() -> dict[str, dict[str, Any]]:
    data = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))
    return {key.split("/")[-1]: value["ros__parameters"] for key, value in data.items()}


def _identifier_monitor() -> OrderMonitor:
    """An OrderMonitor configured exactly as the identifier node with walker_probe.yaml."""
    from fracmon_ros.nodes.identifier import PARAMS, monitor_config

    values = {p.name: p.default for p in PARAMS}
    values.update(_config()["identifier"])
    return OrderMonitor(monitor_config(SimpleNamespace(**values)))


def _probe(q: float, pade_order: int) -> ControllerProbe:
    walker = _config()["walker_sim"]
    plan = probe_plan(walker["s0"], walker["probe_band_low"], walker["probe_band_high"],
                      walker["probe_lines"], walker["sample_period"], walker["probe_rms"])
    ctrl = FractionalPDController(q=q, kp=KP, kd=KD, order=pade_order, s0=walker["s0"])
    return ControllerProbe(ctrl, plan)


# ------------------------------------------------------------------ offline: the probe core
@pytest.mark.slow
@pytest.mark.parametrize("q, pade_order", [(0.93, 3), (0.96, 3), (0.93, 1), (0.96, 1)])
def test_probe_blocks_give_the_controller_order(q, pade_order):
    probe = _probe(q, pade_order)
    plan = probe.plan
    block_size = int(_config()["walker_sim"]["block_size"])
    monitor = _identifier_monitor()
    # the plan through its message, as the identifier receives it
    assert monitor.set_plan(plan_from_msg(plan_msg(plan, "multisine", 5, 0.0, "walker")), 5)
    n = plan.samples_per_period
    estimates = []
    seq = 0
    while probe.next_index < n + n // 4:  # one period and a hop: two estimates
        out = monitor.push(block_from_msg(probe_response_msg(probe.advance(block_size), seq)))
        assert out.rejected is None, out.message
        estimates += out.estimates
        seq += 1
    assert len(estimates) == 2
    for est in estimates:
        assert abs(est.fit.dominant_order - q) <= TOL, est.model
        assert abs(est.fit.mean_order - q) <= TOL, est.model
    # the same relation as the offline check's derivative channel (same order grid)
    ident = _config()["identifier"]
    ref = identify_controller_order(q, KP, KD, pade_order, 1.0, channel="derivative",
                                    lines=plan.frequencies.size, resolution=ident["resolution"],
                                    max_order=ident["max_order"])
    assert ref.plan.period == plan.period
    assert estimates[0].fit.dominant_order == pytest.approx(ref.dominant_order, abs=1e-9)
    assert estimates[0].fit.mean_order == pytest.approx(ref.fit.mean_order, abs=1e-3)
    if pade_order == 3:  # the approximant is q-like over the band: the grid point nearest q
        grid = 1 / 60
        assert estimates[0].fit.dominant_order == pytest.approx(round(q / grid) * grid)
        assert abs(estimates[0].fit.mean_order - q) <= 0.005


def test_probe_block_fields_and_channels():
    probe = _probe(0.93, 3)
    plan = probe.plan
    n = plan.samples_per_period
    h, y, v = controller_probe_signals(probe.controller, plan)
    first = probe.advance(n - 30)  # a block straddling the period boundary next
    block = probe.advance(100)
    assert block.first_index == n - 30 and block.count == 100
    idx = (n - 30 + np.arange(100)) % n
    assert np.array_equal(block.h, h[idx]) and np.array_equal(block.y, y[idx])
    assert np.array_equal(block.t, (n - 30 + np.arange(100)) * plan.sample_period)
    assert np.allclose(block.force("minus_v"), KP * block.h + KD * block.y, rtol=1e-13)
    assert np.array_equal(first.h, h[: n - 30])
    msg = probe_response_msg(block, 7)
    assert msg.first_sample_index == n - 30 and msg.sequence == 7
    assert msg.sample_period == plan.sample_period
    assert from_time(msg.header.stamp) == pytest.approx((n - 30) * plan.sample_period, abs=1e-9)
    assert np.array_equal(np.asarray(msg.force), block.y)
    assert np.array_equal(np.asarray(msg.displacement), block.h)
    assert (msg.force_name, msg.force_unit) == ("D^q h", "rad/s^q")
    assert (msg.displacement_name, msg.displacement_unit) == ("h", "rad")
    assert msg.source == "walker_sim" and msg.header.frame_id == "walker"
    minus_v = probe_response_msg(block, 7, "minus_v")
    assert minus_v.force_name == "-v" and np.array_equal(np.asarray(minus_v.force), -block.v)
    with pytest.raises(ValueError, match="channel"):
        block.force("torque")
    # a controller change applies from the next block on (its periodic steady state)
    probe.set_controller(FractionalPDController(q=0.8, kp=KP, kd=KD, order=3))
    after = probe.advance(10)
    _, y08, _ = controller_probe_signals(probe.controller, plan)
    assert after.first_index == n + 70
    assert np.array_equal(after.y, y08[70:80])


def test_probe_plan_band_and_errors():
    plan = probe_plan(1.0, -0.5, 0.5, 11, 0.01, 0.01)
    assert plan.frequencies.size == 11 and plan.period == pytest.approx(44.82)
    assert plan.frequencies[0] == pytest.approx(10**-0.5, rel=0.15)
    assert plan.frequencies[-1] == pytest.approx(10**0.5, rel=0.05)
    assert math.sqrt(np.mean(plan.samples(0, plan.samples_per_period) ** 2)) == \
        pytest.approx(0.01, rel=1e-6)
    with pytest.raises(ValueError, match="band"):
        probe_plan(1.0, 0.5, -0.5)
    with pytest.raises(ValueError):
        probe_plan(100.0, -0.5, 0.5, 11, 0.01)  # lines above the Nyquist frequency


def test_response_force_semantics():
    assert resolve_force("walk", "auto") == "minus_v"
    assert resolve_force("controller_probe", "auto") == "derivative"
    assert resolve_force("walk", "derivative") == "derivative"
    assert resolve_force("controller_probe", "minus_v") == "minus_v"
    with pytest.raises(ValueError, match="torque"):
        resolve_force("controller_probe", "torque")
    # walking: the derivative channel is the control law solved for D^q h; PD: exactly ḣ
    state = (-0.25, -0.15, 2.1, 0.46)
    for ctrl in (make_controller(1.0, KP, KD), make_controller(0.93, KP, KD)):
        block = WalkerStream(ctrl, state, 0.01).advance(30)
        msg = response_msg(block, 0, "derivative", (KP, KD))
        y = np.asarray(msg.force)
        assert msg.force_name == "D^q h"
        assert np.allclose(-(KD * y + KP * block.h), block.v, rtol=1e-12, atol=1e-9)
        if ctrl.n_states == 0:
            assert np.allclose(y, block.dh, rtol=1e-9, atol=1e-9)
        assert np.array_equal(np.asarray(response_msg(block, 0, "auto").force), -block.v)


# ------------------------------------------------------------------ online: the two nodes
def _node_cmd(name: str, ns: str, overrides: Path) -> list[str]:
    script = BIN / name
    exe = [str(script)] if script.exists() else [sys.executable, "-m",
                                                  f"fracmon_ros.nodes.{name}"]
    return [*exe, "--ros-args", "--params-file", str(CONFIG), "--params-file", str(overrides),
            "-r", f"__ns:={ns}"]


@pytest.mark.parametrize("q, pade_order", [(0.93, 3), (0.96, 1)])
def test_identifier_node_recovers_q(spawn, ros_env, monkeypatch, tmp_path, q, pade_order):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate, SampleBlock

    from fracmon_ros.ros.topics import BLOCK_SUB_QOS, DIAGNOSTICS_QOS, PLAN_QOS, RESULT_QOS

    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(key, ros_env[key])
    ns = f"/walker_probe_{pade_order}_{int(time.time() * 1e3) % 100000}"
    overrides = tmp_path / "overrides.yaml"
    # a later params file beats config/walker_probe.yaml; wait for the identifier AND this
    # test's response subscription, so both see every block from sample 0
    overrides.write_text(yaml.safe_dump({"/**/walker_sim": {"ros__parameters": {
        "q": q, "pade_order": pade_order, "real_time_factor": 50.0, "min_subscribers": 2}}}),
        encoding="utf-8")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("probe_test", namespace=ns, context=ctx)
        estimates: list = []
        alerts: list = []
        blocks: list = []
        plans: list = []
        status: dict[str, dict[str, str]] = {}

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                if st.name.startswith(ns + "/"):
                    status[st.name[len(ns) + 1:]] = {kv.key: kv.value for kv in st.values}

        node.create_subscription(OrderEstimate, "order_estimate", estimates.append, RESULT_QOS)
        node.create_subscription(DamageAlert, "damage_alert", alerts.append, RESULT_QOS)
        node.create_subscription(SampleBlock, "response", blocks.append, BLOCK_SUB_QOS)
        node.create_subscription(ExcitationPlan, "excitation/plan", plans.append, PLAN_QOS)
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, DIAGNOSTICS_QOS)
        executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        procs = [spawn(_node_cmd(name, ns, overrides), name=name)
                 for name in ("identifier", "walker_sim")]

        def spin_until(predicate, what: str, limit: float = 40.0) -> None:
            deadline = time.monotonic() + limit
            while not predicate():
                for p in procs:
                    assert p.popen.poll() is None, f"{p.name} died before {what}:\n" \
                        + p.describe()
                if time.monotonic() > deadline:
                    raise AssertionError(f"no {what} within {limit} s; estimates "
                                         f"{[e.dominant_order for e in estimates]}\n"
                                         + "\n".join(p.describe()[-3000:] for p in procs))
                executor.spin_once(timeout_sec=0.05)

        # three estimates learn the baseline, the fourth is assessed against it
        spin_until(lambda: len(estimates) >= 4, "four order estimates")
        ident = "identifier: fractional order"
        spin_until(lambda: int(status.get(ident, {}).get("estimates", "0")) >= 4,
                   "the identifier's diagnostics")
        for est in estimates:
            assert abs(est.dominant_order - q) <= TOL, (est.dominant_order, est.model)
            assert abs(est.mean_order - q) <= TOL, (est.mean_order, est.model)
            assert est.periods_averaged == 1 and len(est.frequencies) == 11
        if pade_order == 3:
            assert estimates[0].dominant_order == pytest.approx(56 / 60)
        assert not alerts, [a.message for a in alerts]
        values = status[ident]
        assert values["rejected_blocks"] == "0" and values["gaps"] == "0", values
        assert values["lost_samples"] == "0", values
        # the plan and the blocks: sample time, contiguous, the probe's force channel
        (plan,) = plans
        assert plan.samples_per_period == 4482 and len(plan.frequencies) == 11
        assert plan.header.frame_id == "walker"
        first = [b.first_sample_index for b in blocks]
        assert first[0] == 0 and np.all(np.diff(first) == 100), first[:5]
        assert [b.sequence for b in blocks] == list(range(len(blocks)))
        for b in blocks[:50]:
            assert from_time(b.header.stamp) == pytest.approx(b.first_sample_index * 0.01,
                                                              abs=1e-9)
            assert b.sample_period == 0.01 and b.force_name == "D^q h"
        spin_until(lambda: status.get("walker_sim: walker", {}).get("mode") is not None,
                   "walker_sim diagnostics")
        walker = status["walker_sim: walker"]
        assert walker["mode"] == "controller_probe" and walker["plan_id"] == str(plan.plan_id)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
