"""sweep_excitation's start (in one process, a real node and a real subscriber): no block before
its subscribers are there, then none before ``start_delay`` wall seconds more, and its status
says which of the two it waits for."""

from __future__ import annotations

import time
from contextlib import contextmanager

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


@contextmanager
def _sweep(context, name: str, *overrides: Parameter):
    """A sweep (4 lines, ``overrides``) in a namespace of its own, spun by its own executor, and
    ``listen(callback)``, which subscribes a listener node there to its force blocks; every node
    destroyed after."""
    ns = f"/{name}_{time.monotonic_ns() % 10**6}"
    sweep = SweepExcitationNode(context=context, namespace=ns, parameter_overrides=[
        *overrides, Parameter("n_lines", value=4)])
    executor = make_executor(context=context)
    executor.add_node(sweep)
    listeners = []

    def listen(callback) -> None:
        node = rclpy.create_node("listener", namespace=ns, context=context)
        node.create_subscription(SampleBlock, FORCE_TOPIC, callback, BLOCK_QOS)
        executor.add_node(node)
        listeners.append(node)

    try:
        yield sweep, executor, listen
    finally:
        for node in (*listeners, sweep):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def test_first_block_comes_start_delay_after_the_subscriber(rclpy_context):
    with _sweep(rclpy_context, "sweep_start", Parameter("start_delay", value=DELAY),
                Parameter("real_time_factor", value=100.0)) as (sweep, executor, listen):
        for _ in range(20):  # nobody listens: no start, and the status says so
            executor.spin_once(timeout_sec=0.01)
        assert sweep._status().level == WARN and not sweep.started
        blocks: list[float] = []
        listen(lambda m: blocks.append(time.monotonic()))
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

BLOCK_WALL = 1.0
"""Wall seconds of one block in the process-clock test (100 samples of 0.01 s at 1×)."""


@pytest.mark.parametrize("owed", [2.3, -1.5], ids=["due-before-subscriber", "due-after"])
def test_start_delay_from_process_keeps_the_due_time(rclpy_context, owed):
    """``start_delay_from: process``: sample time runs from the process's start plus the
    delay.  Due ``owed`` s before the subscriber comes, the blocks owed since go out at once
    (2 whole blocks for 2.3 s), every later one on the due time's schedule; due after it, none
    before then.  No block is ever early: block k (from 0) is complete at due + (k + 1) s."""
    from fracmon_ros.ros.lifetime import process_started

    subscribe_at = time.monotonic() + 0.5  # a tick or so after the sweep exists
    delay = subscribe_at - process_started() - owed
    with _sweep(rclpy_context, "sweep_clock", Parameter("start_delay", value=delay),
                Parameter("start_delay_from", value="process"),
                Parameter("real_time_factor", value=1.0),
                Parameter("block_size", value=100)) as (sweep, executor, listen):
        while time.monotonic() < subscribe_at:
            executor.spin_once(timeout_sec=0.01)
        assert not sweep.started
        blocks: list[tuple[int, float]] = []
        listen(lambda m: blocks.append((int(m.first_sample_index), time.monotonic())))
        deadline = time.monotonic() + 30.0
        while len(blocks) < 4 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
            if sweep.ready_wall is not None and not sweep.started:
                assert "from the process's start" in sweep._status().message
        assert len(blocks) == 4, f"{len(blocks)} force blocks within 30 s"
        due = sweep._due()
        assert due == pytest.approx(sweep.process_start + delay)
        late = sweep.ready_wall - due  # how long after its due time the sweep could start
        assert late == pytest.approx(owed, abs=0.45)
        for k, (first, at) in enumerate(blocks):
            assert first == 100 * k
            assert at >= due + (k + 1) * BLOCK_WALL - 0.05, f"block {k} early"
        owed_blocks = max(0, int(late // BLOCK_WALL))
        assert owed_blocks == (2 if owed > 0 else 0)
        for k in range(owed_blocks):  # at once, not one block time apart from the start
            assert blocks[k][1] - sweep.ready_wall < 0.9, f"owed block {k} not sent at once"
