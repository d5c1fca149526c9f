"""Test helper process: a small graph to record.

Publishes, after its publishers are matched (``--wait-subscribers N``):

* ``/excitation/plan`` fracmon_msgs/ExcitationPlan, reliable + transient local (depth 1), ONE
  message published at start-up, before anybody listens (latched);
* ``/chatter`` std_msgs/String, reliable;
* ``/blocks`` fracmon_msgs/SampleBlock with float arrays, reliable;
* ``/sensor`` sensor_msgs/Temperature, best effort;
* ``/diagnostics`` diagnostic_msgs/DiagnosticArray, reliable;
* with ``--late``: ``/late`` std_msgs/String, whose publisher appears only after the others are
  done (the recorder has to discover it).

It also declares and changes a parameter (``/parameter_events``) and logs (``/rosout``). Prints
one JSON line per phase on stdout (``{"ready": ...}``, ``{"done": ..., "counts": ...}``) and then
stays alive until SIGINT/SIGTERM. The expected contents are the module functions below, which the
tests import.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

PLAN_FREQUENCIES = [0.1, 0.2, 0.4]


def chatter_text(i: int) -> str:
    return f"hello {i}"


def block_arrays(i: int) -> tuple[list[float], list[float]]:
    force = [i + 0.25 * k for k in range(16)]
    displacement = [math.sin(0.1 * (i * 16 + k)) * 1e-3 for k in range(16)]
    return force, displacement


def temperature(i: int) -> float:
    return 20.0 + 0.5 * i


def diag_message(i: int) -> str:
    return f"status {i}"


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=10)
    parser.add_argument("--rate", type=float, default=50.0)
    parser.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                        help="wait until every publisher has N subscriptions")
    parser.add_argument("--late", action="store_true")
    parser.add_argument("--timeout", type=float, default=30.0)
    args = parser.parse_args()

    from fracmon_ros.ros.runtime import use_fast_heartbeat

    use_fast_heartbeat()  # wait_for_all_acked in ms, not up to 3 s
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from fracmon_msgs.msg import ExcitationPlan, SampleBlock
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Temperature
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node("graph_publisher")
    node.declare_parameter("gain", 1.0)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    plan_pub = node.create_publisher(ExcitationPlan, "/excitation/plan", latched)
    plan = ExcitationPlan(kind=ExcitationPlan.KIND_MULTISINE, frequencies=PLAN_FREQUENCIES,
                          amplitudes=[1.0, 0.5, 0.25], phases=[0.0, 1.0, 2.0], period=62.8,
                          sample_period=0.01, plan_id=7)
    plan.header.stamp.sec = 3
    plan_pub.publish(plan)

    pubs = {
        "/chatter": node.create_publisher(String, "/chatter", reliable),
        "/blocks": node.create_publisher(SampleBlock, "/blocks", reliable),
        "/sensor": node.create_publisher(Temperature, "/sensor", best_effort),
        "/diagnostics": node.create_publisher(DiagnosticArray, "/diagnostics", reliable),
    }

    def spin_until(pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                return False
            rclpy.spin_once(node, timeout_sec=0.05)
        return True

    def matched(publishers, graph_topics: tuple[str, ...] = ()) -> bool:
        wanted = max(1, args.wait_subscribers)
        return all(p.get_subscription_count() >= wanted for p in publishers) and all(
            node.count_subscribers(t) >= wanted for t in graph_topics)

    if args.wait_subscribers and not spin_until(
            lambda: matched([plan_pub, *pubs.values()], ("/rosout", "/parameter_events")),
            args.timeout):
        print(json.dumps({"error": "subscribers not matched"}), flush=True)
        return 1
    print(json.dumps({"ready": True}), flush=True)
    node.get_logger().info("graph_publisher: publishing")
    node.set_parameters([Parameter("gain", value=2.5)])

    period = 1.0 / args.rate
    for i in range(args.count):
        pubs["/chatter"].publish(String(data=chatter_text(i)))
        force, displacement = block_arrays(i)
        block = SampleBlock(sample_period=0.01, sequence=i, first_sample_index=16 * i,
                            force=force, displacement=displacement, force_name="F_in",
                            force_unit="N", displacement_name="x_in", displacement_unit="m",
                            source="graph_publisher")
        block.header.stamp.sec = i
        block.header.stamp.nanosec = 160_000_000
        block.header.frame_id = "tree7"
        pubs["/blocks"].publish(block)
        temp = Temperature(temperature=temperature(i), variance=0.01)
        pubs["/sensor"].publish(temp)
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name="graph_publisher: test",
                                  message=diag_message(i), hardware_id="helper",
                                  values=[KeyValue(key="i", value=str(i))])
        pubs["/diagnostics"].publish(DiagnosticArray(status=[status]))
        rclpy.spin_once(node, timeout_sec=period)

    counts = {name: args.count for name in pubs} | {"/excitation/plan": 1}
    if args.late:
        late = node.create_publisher(String, "/late", reliable)
        if not spin_until(lambda: matched([late]), args.timeout):
            print(json.dumps({"error": "late subscriber not matched"}), flush=True)
            return 1
        for i in range(3):
            late.publish(String(data=f"late {i}"))
        counts["/late"] = 3
        pubs["/late"] = late
    for name, pub in pubs.items():
        if name != "/sensor":
            pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
    node.get_logger().info("graph_publisher: done")
    print(json.dumps({"done": True, "counts": counts}), flush=True)
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    except rclpy.executors.ExternalShutdownException:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
