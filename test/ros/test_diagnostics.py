"""DiagnosticsReporter: its timer and a node's worker thread both publish; one report at a time;
a host's nodes report through the host's one array (share_diagnostics)."""

from __future__ import annotations

import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from fracmon_ros.ros.diagnostics import (  # noqa: E402
    OK,
    WARN,
    DiagnosticsReporter,
    Status,
    share_diagnostics,
)
from fracmon_ros.ros.topics import DIAGNOSTICS_QOS, DIAGNOSTICS_TOPIC  # noqa: E402


def test_publish_now_runs_one_report_at_a_time(ros_env):
    """Two threads calling publish_now (as the 1 Hz timer and the identifier's worker do on an
    alert) never run the status functions concurrently: their warn-once state stays whole."""
    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("diagnostics_lock_test", context=context,
                             start_parameter_services=False)
    try:
        reporter = DiagnosticsReporter(node, period=3600.0)  # the timer never fires here
        inside, most, calls = [0], [0], [0]
        guard = threading.Lock()

        def status() -> Status:
            with guard:
                inside[0] += 1
                most[0] = max(most[0], inside[0])
            time.sleep(0.005)  # a report that takes a while (a snapshot, formatting)
            with guard:
                inside[0] -= 1
                calls[0] += 1
            return Status(OK, "ok")

        reporter.add("lock", status)
        threads = [threading.Thread(target=lambda: [reporter.publish_now() for _ in range(20)])
                   for _ in range(3)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(10.0)
        assert calls[0] == 60
        assert most[0] == 1
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_hosted_reporters_publish_in_the_hosts_array(ros_env):
    """Reporters created while share_diagnostics names a host's reporter have no timer or
    publisher of their own: the host's publish_now sends every status, names unchanged, in one
    array; a member's publish_now sends its own at once; retain drops members; a reporter of
    another context stays on its own."""
    context, other = Context(), Context()
    domain = int(ros_env["ROS_DOMAIN_ID"])
    rclpy.init(context=context, domain_id=domain)
    rclpy.init(context=other, domain_id=domain)
    host = rclpy.create_node("host", context=context, start_parameter_services=False)
    nodes = [rclpy.create_node(kind, namespace="/f1", context=context,
                               start_parameter_services=False) for kind in ("sim", "ident")]
    alone = rclpy.create_node("alone", context=other, start_parameter_services=False)
    received: list[list[str]] = []
    reader = host.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                      lambda m: received.append([s.name for s in m.status]),
                                      DIAGNOSTICS_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(host)
    try:
        outlet = DiagnosticsReporter(host, period=3600.0)
        outlet.add("host", lambda: Status(OK, "ok"))
        share_diagnostics(outlet)
        try:
            members = [DiagnosticsReporter(n, hardware_id=n.get_name(), period=3600.0)
                       for n in nodes]
            separate = DiagnosticsReporter(alone, period=3600.0)
        finally:
            share_diagnostics(None)
        for reporter, node in zip(members, nodes, strict=True):
            reporter.add("status", lambda n=node: Status(WARN, n.get_name(), {"x": 1.5}))
            assert not list(node.timers) and reporter._pub is outlet._pub
        assert outlet.members == 2 and separate._pub is not outlet._pub and list(alone.timers)
        assert reader is not None

        def publish_then_receive(reporter: DiagnosticsReporter) -> list[str]:
            before = len(received)
            reporter.publish_now()
            deadline = time.monotonic() + 5.0
            while len(received) == before and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            assert len(received) == before + 1, "no array arrived"
            return received[-1]

        assert publish_then_receive(outlet) == ["/host: host", "/f1/sim: status",
                                                "/f1/ident: status"]
        assert publish_then_receive(members[1]) == ["/f1/ident: status"]
        outlet.retain(nodes[:1])
        assert publish_then_receive(outlet) == ["/host: host", "/f1/sim: status"]
        outlet.retain([])
        assert publish_then_receive(outlet) == ["/host: host"]
    finally:
        executor.shutdown()
        for node in (host, *nodes, alone):
            node.destroy_node()
        rclpy.shutdown(context=context)
        rclpy.shutdown(context=other)
