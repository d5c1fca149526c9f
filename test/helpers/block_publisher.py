"""Helper process: SampleBlock load for the recorder (loss tests, ``benchmarks/bench_recorder``).

Publishes ``--count`` blocks of ``--samples`` force samples on each of ``--topics`` topics
``<prefix>/t<i>`` (reliable, volatile, keep-last ``--depth``), one round over all topics every
``1/--rate`` s (``--rate 0``: as fast as it can), once every publisher has ``--wait-subscribers``
matched subscriptions.  Deliberate faults, for the loss tests:

* ``--skip FIRST:COUNT`` — on ``t0``, sequences FIRST … FIRST+COUNT-1 are never published
  (sequence and sample index still advance, as if DDS had dropped them);
* ``--start SEQ`` — ``t1`` starts at sequence SEQ (as if SEQ blocks had gone out before).

Prints ``{"ready": true}``, then ``{"done": true, "published": {topic: n}, "seconds": s,
"message_bytes": b}`` and stays alive (so a reliable reader can still fetch its history) until
SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--prefix", default="/load")
    parser.add_argument("--topics", type=int, default=1)
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--rate", type=float, default=100.0, help="rounds per second; 0 = max")
    parser.add_argument("--depth", type=int, default=100)
    parser.add_argument("--wait-subscribers", type=int, default=1)
    parser.add_argument("--skip", default="", metavar="FIRST:COUNT")
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=30.0)
    args = parser.parse_args()

    from fracmon_ros.ros.runtime import use_fast_heartbeat

    use_fast_heartbeat()
    import numpy as np
    import rclpy
    from fracmon_msgs.msg import SampleBlock
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message

    rclpy.init()
    node = rclpy.create_node("block_publisher")
    qos = QoSProfile(depth=args.depth, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    names = [f"{args.prefix}/t{i}" for i in range(args.topics)]
    pubs = [node.create_publisher(SampleBlock, name, qos) for name in names]
    skip_first, skip_count = (int(v) for v in args.skip.split(":")) if args.skip else (-1, 0)
    msgs = []
    for _ in range(args.topics):
        msg = SampleBlock(sample_period=0.01, force=np.linspace(0.0, 1.0, args.samples),
                          force_name="F_in", force_unit="N", source="block_publisher")
        msg.header.frame_id = "load"
        msgs.append(msg)
    size = len(serialize_message(msgs[0]))

    end = time.monotonic() + args.timeout
    while not all(p.get_subscription_count() >= args.wait_subscribers for p in pubs):
        if time.monotonic() > end:
            print(json.dumps({"error": "subscribers not matched"}), flush=True)
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"ready": True}), flush=True)
    sequences = [args.start if i == 1 else 0 for i in range(args.topics)]
    published = dict.fromkeys(names, 0)
    period = 1.0 / args.rate if args.rate > 0 else 0.0
    start = time.monotonic()
    for k in range(args.count):
        for i, (pub, msg) in enumerate(zip(pubs, msgs, strict=True)):
            seq = sequences[i]
            if i == 0 and skip_first <= seq < skip_first + skip_count:
                seq = sequences[i] = skip_first + skip_count
            msg.sequence = seq
            msg.first_sample_index = seq * args.samples
            pub.publish(msg)
            published[names[i]] += 1
            sequences[i] = seq + 1
        if period:
            delay = start + (k + 1) * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
    took = time.monotonic() - start
    print(json.dumps({"done": True, "published": published, "seconds": took,
                      "message_bytes": size}), flush=True)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    try:
        while not stop:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
