"""The executor choice (``FRACMON_EXECUTOR``): both kinds spin a real node's timer and
subscription; a wrong value is one clear error naming the variable."""

from __future__ import annotations

import time

import pytest
import rclpy
from std_msgs.msg import String

from fracmon_ros.ros.executors import EXECUTOR_ENV, executor_kind, make_executor


def test_kind_from_argument_environment_and_default(monkeypatch):
    monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    assert executor_kind() == "single"
    monkeypatch.setenv(EXECUTOR_ENV, "events")
    assert executor_kind() == "events" and executor_kind("single") == "single"
    monkeypatch.setenv(EXECUTOR_ENV, "multi")
    with pytest.raises(ValueError, match=r"FRACMON_EXECUTOR='multi': choose one of events, single"):
        executor_kind()


@pytest.mark.parametrize("kind", ["events", "single"])
def test_both_executors_run_timers_and_subscriptions(kind, rclpy_context):
    node = rclpy.create_node(f"executor_{kind}", context=rclpy_context)
    got: list[str] = []
    pub = node.create_publisher(String, "~/chatter", 10)
    node.create_subscription(String, "~/chatter", lambda m: got.append(m.data), 10)
    ticks = []
    node.create_timer(0.01, lambda: (ticks.append(1), pub.publish(String(data="x"))))
    executor = make_executor(kind, context=rclpy_context)
    executor.add_node(node)
    for _ in range(500):
        executor.spin_once(timeout_sec=0.01)
        if len(got) >= 3:
            break
    assert len(ticks) >= 3 and got[:3] == ["x", "x", "x"]
    executor.remove_node(node)
    executor.shutdown()
    node.destroy_node()


def test_events_executor_still_cannot_deliver_message_info(rclpy_context):
    """Why ``single`` is the default (ros/executors.py): the nodes' subscriptions take
    ``(msg, MessageInfo)`` to know each message's publisher, and this rclpy's EventsExecutor fails
    on such a callback.  When this test fails, rclpy has fixed it: make ``events`` the default."""
    node = rclpy.create_node("executor_info", context=rclpy_context)
    infos: list[object] = []
    pub = node.create_publisher(String, "~/chatter", 10)
    node.create_subscription(String, "~/chatter", lambda m, info: infos.append(info), 10)
    node.create_timer(0.01, lambda: pub.publish(String(data="x")))
    for kind in ("single", "events"):
        executor = make_executor(kind, context=rclpy_context)
        executor.add_node(node)
        try:
            for _ in range(500):
                executor.spin_once(timeout_sec=0.01)
                if infos:
                    break
            outcome = "delivered" if infos else "nothing"
        except SystemError:
            outcome = "SystemError"
        executor.remove_node(node)
        executor.shutdown()
        assert outcome == ("delivered" if kind == "single" else "SystemError"), kind
        infos.clear()
    node.destroy_node()


def test_paced_executor_waits_between_rounds_unless_hurried(rclpy_context):
    """PacedExecutor: a 1 ms timer runs at most once per interval (one wait per interval), and
    at every round when hurried."""
    from fracmon_ros.ros.executors import PacedExecutor

    node = rclpy.create_node("executor_paced", context=rclpy_context)
    executor = PacedExecutor(0.1, context=rclpy_context)
    ticks = []
    node.create_timer(0.001, lambda: ticks.append(1))
    executor.add_node(node)
    start = time.monotonic()
    while time.monotonic() - start < 0.5:
        executor.spin_once(timeout_sec=0.05)
    assert 1 <= len(ticks) <= 0.5 / 0.1 + 2
    # hurried: 20 more ticks within 3 s (paced at 1 s per round: at most 4)
    executor.interval, goal = 1.0, len(ticks) + 20
    start = time.monotonic()
    while len(ticks) < goal and time.monotonic() - start < 3.0:
        executor.hurry()
        executor.spin_once(timeout_sec=0.05)
    assert len(ticks) >= goal
    executor.shutdown()
    node.destroy_node()


def test_paced_executor_drains_a_ready_subscription_each_round(rclpy_context):
    """PacedExecutor: the messages queued on a subscription all run in one round (rclpy's
    executor takes one per wait: a paced topic would carry one message per interval), at most
    DRAIN of them, and a subscription left with more hurries the next round."""
    from std_msgs.msg import Int32

    from fracmon_ros.ros.executors import DRAIN, PacedExecutor

    node = rclpy.create_node("executor_drain", context=rclpy_context)
    got: list[int] = []
    node.create_subscription(Int32, "drained", lambda m: got.append(m.data), DRAIN + 40)
    pub = node.create_publisher(Int32, "drained", DRAIN + 40)
    executor = PacedExecutor(1.0, context=rclpy_context)
    executor.add_node(node)
    deadline = time.monotonic() + 5.0
    while pub.get_subscription_count() < 1:
        assert time.monotonic() < deadline, "no match"
        time.sleep(0.01)
    for k in range(DRAIN + 20):
        pub.publish(Int32(data=k))
    time.sleep(0.2)  # all delivered to the reader's queue (intra-process, one host)
    executor.spin_once(timeout_sec=0.5)
    assert got == list(range(DRAIN)), got[:5]
    # the rest at once, without the 1 s pause: the round was hurried
    start = time.monotonic()
    while len(got) < DRAIN + 20 and time.monotonic() - start < 0.9:
        executor.spin_once(timeout_sec=0.05)
    assert got == list(range(DRAIN + 20)) and time.monotonic() - start < 0.9
    executor.shutdown()
    node.destroy_node()


def test_events_refusal_names_the_nodes_that_take_message_info(rclpy_context):
    from std_msgs.msg import Empty

    from fracmon_ros.ros.executors import events_refusal

    plain = rclpy.create_node("plain", context=rclpy_context)
    plain.create_subscription(Empty, "e", lambda m: None, 1)
    infos = [rclpy.create_node(f"info{k}", namespace="/f1", context=rclpy_context)
             for k in range(3)]
    for node in infos:
        node.create_subscription(Empty, "e", lambda m, info: None, 1)
    assert events_refusal([plain], "no") is None
    assert events_refusal([plain, *infos], "use single") == (
        "executor events: rclpy's EventsExecutor cannot deliver a message's MessageInfo, "
        "which /f1/info0 (and 2 more) needs; use single")
    for node in (plain, *infos):
        node.destroy_node()


def test_make_executor_paces_the_single_threaded_one_only(rclpy_context):
    from rclpy.executors import SingleThreadedExecutor

    from fracmon_ros.ros.executors import PacedExecutor

    paced = make_executor("single", context=rclpy_context, pace=0.05)
    assert isinstance(paced, PacedExecutor) and paced.interval == 0.05
    plain = make_executor("single", context=rclpy_context)
    assert type(plain) is SingleThreadedExecutor
    events = make_executor("events", context=rclpy_context, pace=0.05)
    assert not isinstance(events, SingleThreadedExecutor)
    assert type(events).__name__ == "EventsExecutor"


def test_auto_pace_grows_with_the_wait_set_up_to_its_cap(rclpy_context):
    """A node's entities are counted (timers, subscriptions, services and the rest); the pace is
    ENTITY_PACE per entity, at most MAX_AUTO_PACE."""
    from std_msgs.msg import Empty

    from fracmon_ros.ros.executors import ENTITY_PACE, MAX_AUTO_PACE, auto_pace, entity_count

    node = rclpy.create_node("executor_counted", context=rclpy_context)
    before = entity_count([node])
    assert before >= 6  # rclpy's parameter services at least
    node.create_timer(1.0, lambda: None)
    node.create_subscription(Empty, "counted", lambda _msg: None, 1)
    assert entity_count([node]) == before + 2 + 2  # + the subscription's two event handlers
    node.destroy_node()
    assert auto_pace(0) == 0.0
    assert auto_pace(100) == pytest.approx(100 * ENTITY_PACE)
    assert auto_pace(1550) == MAX_AUTO_PACE  # 50 formations in one host
    assert 0.05 < auto_pace(775) < MAX_AUTO_PACE  # 25


def test_fracmon_nodes_have_no_default_event_handlers(rclpy_context):
    """FracmonNode: no rclpy QoS-event handler on its publishers and subscriptions (those of
    /parameter_events included); handlers a node asks for are kept."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from std_msgs.msg import Empty

    from fracmon_ros.ros.node import FracmonNode

    node = FracmonNode("no_handlers", context=rclpy_context)
    node.create_publisher(Empty, "out", 1)
    node.create_subscription(Empty, "in", lambda _msg: None, 1)
    assert list(node.waitables) == []
    node.create_subscription(Empty, "in2", lambda _msg: None, 1, event_callbacks=(
        SubscriptionEventCallbacks(matched=lambda _info: None)))
    assert len(list(node.waitables)) == 3  # matched + the two defaults it asked for
    plain = rclpy.create_node("with_handlers", context=rclpy_context)
    assert len(list(plain.waitables)) == 2  # rclpy's own /parameter_events publisher's
    node.destroy_node()
    plain.destroy_node()


def test_paced_executor_keeps_its_wait_set_until_the_entities_change(rclpy_context,
                                                                     monkeypatch):
    """PacedExecutor keeps one wait set while the nodes' entities stay the same: timers,
    subscriptions and services all run from it; an entity created or destroyed while spinning
    builds a new one (the new subscription is served, the destroyed one no longer); a node with
    a waitable (a QoS event handler) is served from it too; one with a guard condition is
    waited on rclpy's way, and served."""
    from rcl_interfaces.srv import ListParameters
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Int32

    from fracmon_ros.ros import wait_set
    from fracmon_ros.ros.executors import PacedExecutor
    from fracmon_ros.ros.node import FracmonNode

    built = []
    real_init = wait_set.KeptWaitSet.__init__

    def counted(self, *args, **kwargs):
        built.append(1)
        real_init(self, *args, **kwargs)

    monkeypatch.setattr(wait_set.KeptWaitSet, "__init__", counted)
    # (rclpy's plain nodes have QoS event handlers, waitables: FracmonNode's have none)
    node = FracmonNode("executor_kept", context=rclpy_context)
    client_node = FracmonNode("executor_kept_client", context=rclpy_context)
    ticks, got, late = [], [], []
    node.create_timer(0.01, lambda: ticks.append(1))
    first = node.create_subscription(Int32, "kept", lambda m: got.append(m.data), 10)
    pub = node.create_publisher(Int32, "kept", 10)
    # the node's own parameter service
    client = client_node.create_client(ListParameters, "/executor_kept/list_parameters")
    executor = PacedExecutor(0.005, context=rclpy_context)
    executor.add_node(node)
    executor.add_node(client_node)

    def spin_until(done, seconds: float = 5.0) -> None:
        deadline = time.monotonic() + seconds
        while not done():
            assert time.monotonic() < deadline, "not served in time"
            executor.spin_once(timeout_sec=0.05)

    spin_until(lambda: pub.get_subscription_count() >= 1 and client.service_is_ready()
               and len(ticks) >= 2)
    builds = len(built)
    assert builds >= 1
    future = client.call_async(ListParameters.Request())
    spin_until(future.done)
    assert "use_sim_time" in future.result().result.names
    for k in range(3):
        pub.publish(Int32(data=k))
    spin_until(lambda: len(got) >= 3 and len(ticks) >= 20)
    assert got == [0, 1, 2]
    # nothing created or destroyed meanwhile: the same wait set for every round
    # (call_async's coroutine round aside, which is rclpy's)
    assert len(built) == builds
    # a new subscription while spinning: a new wait set, and it is served
    node.create_subscription(Int32, "kept", lambda m: late.append(m.data), 10)
    node.destroy_subscription(first)
    spin_until(lambda: pub.get_subscription_count() == 1)
    pub.publish(Int32(data=7))
    spin_until(lambda: late == [7])
    assert got == [0, 1, 2] and len(built) > builds
    # a node with a waitable (a QoS event handler): kept too, and its event runs (a reliable
    # reader offered a best-effort writer: incompatible QoS)
    events = FracmonNode("executor_kept_events", context=rclpy_context)
    seen, incompatible = [], []
    events.create_subscription(Int32, "kept", lambda m: seen.append(m.data), 10,
                               event_callbacks=SubscriptionEventCallbacks(
                                   incompatible_qos=incompatible.append))
    executor.add_node(events)
    builds = len(built)
    spin_until(lambda: pub.get_subscription_count() == 2)
    pub.publish(Int32(data=8))
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    events.create_publisher(Int32, "kept", best_effort)
    spin_until(lambda: seen == [8] and late == [7, 8] and incompatible)
    assert len(built) > builds
    # a subscription destroyed by itself (its node still lists it): that round is rclpy's,
    # which skips the dead handle, and the others are served
    doomed = events.create_subscription(Int32, "kept", lambda m: None, 10)
    spin_until(lambda: pub.get_subscription_count() == 3)
    executor.spin_once(timeout_sec=0.05)
    doomed.destroy()
    pub.publish(Int32(data=9))
    spin_until(lambda: seen == [8, 9] and late == [7, 8, 9])
    # a guard condition: rclpy's rounds (no new kept wait set), and it is served
    builds, guarded = len(built), []
    guard = events.create_guard_condition(lambda: guarded.append(1))
    guard.trigger()
    pub.publish(Int32(data=10))
    spin_until(lambda: guarded and seen == [8, 9, 10])
    assert len(built) == builds
    executor.shutdown()
    for n in (node, client_node, events):
        n.destroy_node()
