"""sweep_excitation's start (in one process, a real node and a real subscriber): no block before
its subscribers are there, then none before ``start_delay`` wall seconds more, and its status
says which of the two it waits for."""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy")

from fracmon_msgs.msg import SampleBlock  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from fracmon_ros.nodes.sweep_excitation import SweepExcitationNode  # noqa: E402
from fracmon_ros.ros.diagnostics import OK, WARN  # noqa: E402
from fracmon_ros.ros.executors import make_executor  # noqa: E402
from fracmon_ros.ros.topics import BLOCK_QOS, FORCE_TOPIC  # noqa: E402

DELAY = 1.5
"""Wall seconds of ``start_delay`` (a few of the sweep's 50 ms waiting ticks)."""


def test_first_block_comes_start_delay_after_the_subscriber(rclpy_context):
    context = rclpy_context
    ns = f"/sweep_start_{time.monotonic_ns() % 10**6}"
    sweep = SweepExcitationNode(context=context, namespace=ns, parameter_overrides=[
        Parameter("start_delay", value=DELAY), Parameter("real_time_factor", value=100.0),
        Parameter("n_lines", value=4)])
    executor = make_executor(context=context)
    executor.add_node(sweep)
    try:
        for _ in range(20):  # nobody listens: no start, and the status says so
            executor.spin_once(timeout_sec=0.01)
        assert sweep._status().level == WARN and not sweep.started
        listener = rclpy.create_node("listener", namespace=ns, context=context)
        blocks: list[float] = []
        listener.create_subscription(SampleBlock, FORCE_TOPIC,
                                     lambda m: blocks.append(time.monotonic()), BLOCK_QOS)
        executor.add_node(listener)
        subscribed = time.monotonic()
        deadline = subscribed + DELAY + 30.0
        while not blocks and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
            if sweep.ready_wall is not None and not sweep.started:
                status = sweep._status()
                assert status.level == OK and "delay of 1.5 s" in status.message
        assert blocks, "no force block within 30 s of the delay"
        # the sweep sees the subscriber only after it exists, and waits DELAY from then on
        assert blocks[0] - subscribed >= DELAY
        assert sweep.started and sweep._status().message == "exciting"
        executor.remove_node(listener)
        listener.destroy_node()
    finally:
        executor.remove_node(sweep)
        executor.shutdown()
        sweep.destroy_node()
