"""Helper process of ``bench_recorder.py --fleet``: the topics of ``--formations`` formations, as
a recorder of a fleet sees them, from one process (no simulation: the recorder is measured, not
the formations).

Per formation ``/f<i>``: ``excitation/force`` (force only) and ``response`` (force and
displacement) SampleBlocks of ``--samples`` samples, ``--block-rate`` blocks/s each (reliable,
keep-last 100, as ``BLOCK_QOS``); ``excitation/plan`` (latched, published once);
``order_estimate`` (one every ``--estimate-period`` s) and ``damage_alert`` (never published,
as in a healthy formation); and ``--nodes`` publishers on ``/diagnostics`` (one per node of the
formation, each in a node of that name), each one status with 8 key-values per second.  The
topics' publications are spread evenly over each second (formations do not tick together).

Prints ``{"ready": true}`` once every publisher has ``--wait-subscribers`` matched
subscriptions, then publishes until SIGINT/SIGTERM and prints ``{"done": true, "published":
{topic: n}}``.
"""

from __future__ import annotations

import argparse
import heapq
import json
import signal
import sys
import time


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--formations", type=int, default=100)
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--block-rate", type=float, default=1.0)
    parser.add_argument("--nodes", type=int, default=3, help="/diagnostics publishers each")
    parser.add_argument("--estimate-period", type=float, default=18.3)
    parser.add_argument("--wait-subscribers", type=int, default=1)
    parser.add_argument("--timeout", type=float, default=120.0)
    args = parser.parse_args()

    import numpy as np
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate, SampleBlock

    from fracmon_ros.ros.topics import (
        BLOCK_QOS,
        DIAGNOSTICS_QOS,
        PLAN_QOS,
        RESULT_QOS,
    )

    rclpy.init()
    node = rclpy.create_node("fleet_load", start_parameter_services=False)
    samples = np.linspace(0.0, 1.0, args.samples)
    periodic: list[tuple[float, float, object, object, str]] = []
    """(period, phase, publisher, message, topic)."""
    waited = []
    n = args.formations
    for i in range(n):
        ns = f"/f{i}"
        for j, (topic, both) in enumerate((("excitation/force", False), ("response", True))):
            msg = SampleBlock(sample_period=0.01, force=samples, force_name="F_in",
                              force_unit="N", source=f"{ns}/network_sim")
            if both:
                msg.displacement = samples
                msg.displacement_name, msg.displacement_unit = "x_out", "m"
            pub = node.create_publisher(SampleBlock, f"{ns}/{topic}", BLOCK_QOS)
            waited.append(pub)
            periodic.append((1.0 / args.block_rate, (2 * i + j) / (2 * n) / args.block_rate,
                             pub, msg, pub.topic_name))
        plan = node.create_publisher(ExcitationPlan, f"{ns}/excitation/plan", PLAN_QOS)
        plan.publish(ExcitationPlan(frequencies=[0.1, 1.0], amplitudes=[1.0, 1.0],
                                    phases=[0.0, 0.0], period=18.3, sample_period=0.01))
        estimate = node.create_publisher(OrderEstimate, f"{ns}/order_estimate", RESULT_QOS)
        periodic.append((args.estimate_period, args.estimate_period * i / n, estimate,
                         OrderEstimate(orders=[0.5, 1.0], coefficients=[1.0, 0.1],
                                       mean_order=0.5), estimate.topic_name))
        node.create_publisher(DamageAlert, f"{ns}/damage_alert", RESULT_QOS)
        for k, what in enumerate(("network_sim", "sweep_excitation", "identifier")[:args.nodes]):
            # a node of its own, as in a formation (the loss record counts per node)
            owner = rclpy.create_node(what, namespace=ns, enable_rosout=False,
                                      start_parameter_services=False)
            diag = owner.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
            status = DiagnosticStatus(
                name=f"{ns}/{what}: running", hardware_id=what, message="ok",
                values=[KeyValue(key=f"value {m}", value=str(m * 1.5)) for m in range(8)])
            periodic.append((1.0, (k * n + i) / (args.nodes * n), diag,
                             DiagnosticArray(status=[status]), "/diagnostics"))

    end = time.monotonic() + args.timeout
    while not all(p.get_subscription_count() >= args.wait_subscribers for p in waited):
        if time.monotonic() > end:
            print(json.dumps({"error": "subscribers not matched"}), flush=True)
            return 1
        time.sleep(0.1)
    print(json.dumps({"ready": True}), flush=True)
    stop: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    published: dict[str, int] = {}
    sequence = [0] * len(periodic)
    start = time.monotonic()
    due = [(start + phase, k) for k, (_, phase, *_) in enumerate(periodic)]
    heapq.heapify(due)
    while not stop:
        when, k = due[0]
        delay = when - time.monotonic()
        if delay > 0:
            time.sleep(min(delay, 0.1))
            continue
        period, _, pub, msg, topic = periodic[k]
        if isinstance(msg, SampleBlock):
            msg.sequence = sequence[k]
            msg.first_sample_index = sequence[k] * args.samples
        pub.publish(msg)
        sequence[k] += 1
        published[topic] = published.get(topic, 0) + 1
        heapq.heapreplace(due, (when + period, k))
    print(json.dumps({"done": True, "published": published}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
