"""Test helper process: feeds an identifier healthy tree responses mixed with bad blocks.

``garbage_source.py --namespace /bad [--rtf 100] [--periods 6]`` publishes, in its namespace,
the excitation plan of ``config/demo.yaml`` (7-layer tree, 25 lines, inverse-gain amplitudes;
transient-local, plan id 42) and ``response`` SampleBlocks of 500 samples simulated from the
healthy tree, in sample time at ``rtf`` times wall time, while something subscribes to
``response`` (the mix pauses while nothing does: an identifier restarted on a loaded machine
resumes mid-stream instead of finding the stream over).  Mixed in after the first good blocks
(see :data:`FAULTS`): NaN and inf samples,
mismatched force/displacement lengths, sample periods 0, −dt and 2·dt, a duplicate, a block
starting in the past, and one good block left out (a gap).  Prints JSON lines
``{"ready": true}``, ``{"faults": {...}}`` and ``{"done": BLOCKS}``, then stays alive (keeping
the transient-local plan available) until SIGINT/SIGTERM.

``--attack`` replaces that mix with one attack on an otherwise healthy stream:

* ``absurd``: block 20 carries one displacement of 1e300, block 30 one of 1e6 (each in place of
  the good block, so the stream has a gap there);
* ``huge``: after block 10, one valid block of ``--huge-samples`` samples (the stream goes on
  after it);
* ``glitch``: block 20 has sequence 0 (a reset), block 30 its sequence + 1000 (a jump); the
  samples are continuous and the other blocks go on with the old sequence;
* ``none``: the healthy stream alone (with ``--name`` and ``--offset``: a second publisher, ahead
  in sample index).
"""

from __future__ import annotations

import argparse
import json
import signal
import time

import numpy as np

BLOCK = 500
DT = 0.01
FAULTS = {"non_finite": 2, "length": 1, "sample_period": 3, "duplicate": 1, "backwards": 1,
          "gaps": 1}
"""Rejected blocks of each reason (and gaps) that one run sends."""


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--namespace", default="/bad")
    parser.add_argument("--rtf", type=float, default=100.0)
    parser.add_argument("--periods", type=float, default=6.0)
    parser.add_argument("--attack", choices=("faults", "absurd", "huge", "glitch", "none"),
                        default="faults")
    parser.add_argument("--name", default="garbage_source", help="node name")
    parser.add_argument("--subscribers", type=int, default=1,
                        help="subscriptions of response to wait for before streaming")
    parser.add_argument("--offset", type=int, default=0,
                        help="added to every block's first sample index (an intruder ahead)")
    parser.add_argument("--huge-samples", type=int, default=1_000_000)
    args = parser.parse_args()

    import rclpy
    from fracmon_msgs.msg import SampleBlock
    from rclpy.signals import SignalHandlerOptions

    from fracmon_ros.core.measurement.excitation import design_multisine
    from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance, tree_network
    from fracmon_ros.core.simulation.simulator import NetworkSimulator
    from fracmon_ros.ros.topics import (
        BLOCK_QOS,
        PLAN_QOS,
        PLAN_TOPIC,
        RESPONSE_TOPIC,
        block_msg,
        f64,
        plan_msg,
    )

    stop = {"now": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(args.name, namespace=args.namespace)
    tree = TreeSpec(7, 2.0, 1.0)
    plan = design_multisine(10 ** (np.arange(25) / 10 - 0.8), DT, amplitudes="inverse_gain",
                            gain=lambda w: tree_compliance(tree, w))
    plan_pub = node.create_publisher(type(plan_msg(plan)), PLAN_TOPIC, PLAN_QOS)
    pub = node.create_publisher(SampleBlock, RESPONSE_TOPIC, BLOCK_QOS)
    plan_pub.publish(plan_msg(plan, "multisine", 42, 0.0, "tree7"))

    total = int(args.periods * plan.samples_per_period) // BLOCK * BLOCK
    huge_at = 10
    if args.attack == "huge":
        total += args.huge_samples
    force = plan.samples(0, total)
    disp = NetworkSimulator(tree_network(tree), DT).step_block(force)
    print(json.dumps({"ready": True}), flush=True)
    while pub.get_subscription_count() < args.subscribers and not stop["now"]:
        rclpy.spin_once(node, timeout_sec=0.05)

    def good(k: int, seq: int) -> SampleBlock:
        i = k * BLOCK
        return block_msg(i, DT, 0.0, force[i:i + BLOCK], disp[i:i + BLOCK], seq, "tree7",
                         "garbage_source")

    def raw(first: int, dt: float, f, x) -> SampleBlock:
        msg = SampleBlock(sample_period=dt, first_sample_index=first, source="garbage")
        msg.header.frame_id = "tree7"
        msg.force, msg.displacement = f64(f), f64(x)
        return msg

    if args.attack != "faults":
        seq = attack(args, node, pub, force, disp, stop, huge_at)
        return linger(node, stop, seq)
    blocks = total // BLOCK
    gap_at = 12
    wall0 = time.monotonic()
    seq = 0
    for k in range(blocks):
        while not stop["now"] and (time.monotonic() - wall0 < k * BLOCK * DT / args.rtf
                                   or pub.get_subscription_count() == 0):
            waited = time.monotonic()
            rclpy.spin_once(node, timeout_sec=0.002)
            if pub.get_subscription_count() == 0:  # paused: the pace resumes where it stopped
                wall0 += time.monotonic() - waited
        if stop["now"]:
            break
        if k == gap_at:
            continue
        msg = good(k, seq)
        seq += 1
        pub.publish(msg)
        nxt = (k + 1) * BLOCK
        f, x = force[nxt:nxt + BLOCK], disp[nxt:nxt + BLOCK]
        if k == 3:
            bad = x.copy()
            bad[7] = np.nan
            pub.publish(raw(nxt, DT, f, bad))
        elif k == 4:
            bad = f.copy()
            bad[0] = np.inf
            pub.publish(raw(nxt, DT, bad, x))
        elif k == 5:
            pub.publish(raw(nxt, DT, f, x[:-3]))
        elif k == 6:
            for dt in (0.0, -DT, 2 * DT):
                pub.publish(raw(nxt, dt, f, x))
        elif k == 7:
            pub.publish(msg)  # the same block again
        elif k == 8:
            back = k * BLOCK - 3 * BLOCK + 17
            pub.publish(raw(back, DT, force[back:back + BLOCK], disp[back:back + BLOCK]))
    print(json.dumps({"faults": FAULTS}), flush=True)
    return linger(node, stop, seq)


def linger(node, stop: dict, sent: int) -> int:
    """Say ``{"done": sent}`` and keep the node (and its transient-local plan) up until a
    signal."""
    import rclpy

    print(json.dumps({"done": sent}), flush=True)
    while not stop["now"]:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def attack(args, node, pub, force, disp, stop, huge_at: int) -> int:
    """Stream healthy blocks with the one attack of ``args.attack``; the blocks sent."""
    import rclpy

    from fracmon_ros.ros.topics import block_msg

    wall0 = time.monotonic()
    seq, first, sent = 0, 0, 0
    k = 0
    while first + BLOCK <= force.size and not stop["now"]:
        # paced by ordinary blocks: the huge one arrives at once, the stream goes on after it
        while not stop["now"] and time.monotonic() - wall0 < k * BLOCK * DT / args.rtf:
            rclpy.spin_once(node, timeout_sec=0.002)
        n = args.huge_samples if args.attack == "huge" and k == huge_at else BLOCK
        f, x = force[first:first + n], disp[first:first + n]
        sequence = seq
        if args.attack == "absurd" and k in (20, 30):
            x = x.copy()
            x[7] = 1e300 if k == 20 else 1e6
        elif args.attack == "glitch" and k == 20:
            sequence = 0
        elif args.attack == "glitch" and k == 30:
            sequence = seq + 1000
        pub.publish(block_msg(first + args.offset, DT, 0.0, f, x, sequence, "tree7",
                              "garbage_source"))
        sent += 1
        seq += 1
        first += n
        k += 1
    return sent


if __name__ == "__main__":
    raise SystemExit(main())
