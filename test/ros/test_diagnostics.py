"""DiagnosticsReporter: its timer and a node's worker thread both publish; one report at a time."""

from __future__ import annotations

import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402

from fracmon_ros.ros.diagnostics import OK, DiagnosticsReporter, Status  # noqa: E402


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
