"""``sensor_bridge``: a real rig's force and displacement messages → the identifier's blocks.

Subscribes to a force/torque sensor (``geometry_msgs/WrenchStamped`` on ``force_topic``, one
component, times ``force_scale``) and a displacement sensor (``sensor_msgs/JointState`` — one
joint's position —, ``geometry_msgs/PointStamped`` or ``PoseStamped`` — one axis — on
``displacement_topic``, times ``displacement_scale``), aligns the two streams by their header
stamps and resamples them onto one uniform grid of ``sample_period``
(:class:`~fracmon_ros.core.measurement.resampling.StreamResampler`: reorder window, linear
interpolation, gaps, clock resets), and publishes ``SampleBlock``s on ``response`` — the topic
``network_sim`` publishes — so the identifier works unchanged.

Subscriptions are best effort (they match reliable and best-effort sensor drivers alike) with a
deep history, and each callback drains what else is waiting (up to ``DRAIN`` messages): the
executor builds a wait set for every message it delivers, which costs far more than taking the
waiting messages in a loop, and would otherwise cap the bridge's message rate well below what
a sensor driver publishes.  Nothing is dropped silently: late,
duplicated, non-finite, unstamped, wrong-frame and unreadable messages, gaps and clock resets
are counted on ``/diagnostics`` (WARN while they keep occurring), the node goes STALE when no
block could be published for ``stale_after`` s, and it warns when an input arrives slower than
the output grid (interpolation then invents samples).
Frames: ``force_frame`` / ``displacement_frame`` empty accept the first frame seen and then
only that one.  Publishers likewise (:mod:`fracmon_ros.ros.sources`): each input follows the node
named by ``force_source`` / ``displacement_source``, or else the first publisher heard; messages
of other publishers are counted and ignored, and ``/diagnostics`` lists each input's publishers
(WARN when there are several).
"""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from fracmon_msgs.msg import SampleBlock
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.measurement.resampling import ResampledBlock, StreamResampler

from ..ros.diagnostics import OK, STALE, WARN, DiagnosticsReporter, Status
from ..ros.node import FracmonNode
from ..ros.params import Param, declare
from ..ros.sensors import (
    AXES,
    DISPLACEMENT_TYPES,
    FORCE_COMPONENTS,
    displacement_reader,
    force_reader,
)
from ..ros.sources import InputSources
from ..ros.topics import BLOCK_QOS, RESPONSE_TOPIC, block_msg
from ._common import run_node

__all__ = ["SensorBridgeNode", "main", "PARAMS", "sensor_qos"]

DRAIN = 2000
"""Messages taken per callback at most (the executor's other work waits that long)."""

SENSOR_DEPTH = 20000
"""Reader history of the sensor subscriptions: 100 s of a 200 Hz sensor, so a busy executor or
a simulator that publishes a block's messages at once loses nothing in the reader."""


def sensor_qos(reliability: str) -> QoSProfile:
    """``best_effort`` matches every publisher (drivers often use the sensor-data profile);
    ``reliable`` matches only reliable ones, and then no message is lost on the way."""
    return QoSProfile(depth=SENSOR_DEPTH, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if reliability == "reliable"
                      else ReliabilityPolicy.BEST_EFFORT)


def _nonzero(value) -> str | None:
    return None if value != 0 and math.isfinite(value) else f"{value} must be finite and ≠ 0"


PARAMS = (
    Param("force_topic", "force", "WrenchStamped topic of the force/torque sensor."),
    Param("force_component", "force.x", "Component of the wrench that is the force.",
          choices=FORCE_COMPONENTS),
    Param("force_scale", 1.0, "Factor on the force component (sign and unit → N).",
          check=_nonzero),
    Param("displacement_topic", "displacement", "Topic of the displacement sensor."),
    Param("displacement_type", "joint_state", "Message type of the displacement sensor.",
          choices=tuple(DISPLACEMENT_TYPES)),
    Param("joint_name", "", "JointState: joint whose position is the displacement "
          "(empty = the first joint)."),
    Param("displacement_axis", "x", "PointStamped/PoseStamped: axis of the position.",
          choices=AXES),
    Param("displacement_scale", 1.0, "Factor on the displacement (sign and unit → m).",
          check=_nonzero),
    Param("force_frame", "", "Required header.frame_id of the force messages "
          "(empty = the first one seen)."),
    Param("displacement_frame", "", "Required header.frame_id of the displacement messages "
          "(empty = the first one seen)."),
    Param("sample_period", 0.01, "Sample period of the published blocks (s).", low=1e-6,
          high=100.0),
    Param("block_size", 500, "Samples per published block.", low=1, high=10_000_000),
    Param("reorder_window", 0.05, "How late (s) a message may arrive and still be used.",
          low=0.0, high=60.0),
    Param("max_gap", 0.0, "Longest input spacing (s) interpolated over; 0 = 5 sample periods.",
          low=0.0, high=3600.0),
    Param("reliability", "best_effort", "QoS of the sensor subscriptions: best_effort (matches "
          "every driver) or reliable (matches reliable publishers only; nothing lost on the "
          "way).", choices=("best_effort", "reliable")),
    Param("label", "rig", "Name of the monitored network, written into the blocks' frame_id."),
    Param("stale_after", 2.0, "STALE on /diagnostics after this long (wall s) without a "
          "published block.", low=0.1, high=3600.0, dynamic=True),
    Param("force_source", "", "Node (fully qualified) whose force messages are used; empty = "
          "the first publisher heard."),
    Param("displacement_source", "", "Node (fully qualified) whose displacement messages are "
          "used; empty = the first publisher heard."),
)

_PROBLEMS = ("late", "duplicates", "non_finite", "gaps", "restarts", "wrong_frame",
             "unreadable", "unstamped")


class SensorBridgeNode(FracmonNode):
    def __init__(self) -> None:
        super().__init__("sensor_bridge")
        self.p = declare(self, PARAMS)
        dt = float(self.p.sample_period)
        if float(self.p.max_gap) and float(self.p.max_gap) < dt:
            raise ConfigurationError(
                f"max_gap = {self.p.max_gap} s is below sample_period = {dt} s")
        self.resampler = StreamResampler(dt, int(self.p.block_size),
                                         float(self.p.reorder_window),
                                         float(self.p.max_gap) or None)
        self._read_force = force_reader(self.p.force_component)
        msg_type, self._read_disp = displacement_reader(
            self.p.displacement_type, self.p.displacement_axis, self.p.joint_name)
        self._scale = {"force": float(self.p.force_scale),
                       "displacement": float(self.p.displacement_scale)}
        self._frames = {"force": self.p.force_frame, "displacement": self.p.displacement_frame}
        self._counts = dict.fromkeys(("wrong_frame", "unreadable", "unstamped"), 0)
        self._last_error = ""
        self._last_stamp = {"force": -math.inf, "displacement": -math.inf}
        self._spacing = {s: deque(maxlen=200) for s in ("force", "displacement")}
        """The last input spacings (s) of each stream."""
        self._seq = 0
        self._published = 0
        self._last_block_wall = time.monotonic()
        self._reported = dict.fromkeys(_PROBLEMS, 0)
        self.pub = self.create_publisher(SampleBlock, RESPONSE_TOPIC, BLOCK_QOS)
        qos = sensor_qos(self.p.reliability)
        self._topics = {"force": str(self.p.force_topic),
                        "displacement": str(self.p.displacement_topic)}
        self.sources = InputSources(self, {self._topics["force"]: str(self.p.force_source),
                                           self._topics["displacement"]:
                                           str(self.p.displacement_source)})
        self._subs = {
            "force": self.create_subscription(
                WrenchStamped, self.p.force_topic,
                lambda m, i: self._drain("force", self._read_force, m, i), qos),
            "displacement": self.create_subscription(
                msg_type, self.p.displacement_topic,
                lambda m, i: self._drain("displacement", self._read_disp, m, i), qos)}
        self.timer = self.create_timer(min(0.05, max(0.005, 0.25 * dt * int(self.p.block_size))),
                                       self._publish)
        self.diag = DiagnosticsReporter(self, hardware_id=self.p.label)
        self.diag.add("sensor bridge", lambda: self.sources.merge(self._status()))
        self.get_logger().info(
            f"force: {self.p.force_topic} (WrenchStamped {self.p.force_component} × "
            f"{self.p.force_scale:g}); displacement: {self.p.displacement_topic} "
            f"({self.p.displacement_type}) × {self.p.displacement_scale:g}; "
            f"grid {dt} s, blocks of {self.p.block_size} on {self.pub.topic_name}")

    def _drain(self, stream: str, read, msg, info) -> None:
        """The executor's message, then those already waiting on the same subscription (taken
        as rclpy's own ``wait_for_message`` takes them)."""
        self._on(stream, read, msg, info)
        sub = self._subs[stream]
        with sub.handle:
            for _ in range(DRAIN):
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    break
                self._on(stream, read, *taken)

    def _on(self, stream: str, read, msg, info) -> None:
        if not self.sources.accept(self._topics[stream], info):  # another publisher's
            return
        try:
            stamp, value, frame = read(msg)
        except (InputDataError, AttributeError, TypeError) as exc:
            self._counts["unreadable"] += 1
            self._last_error = f"{stream}: {exc}"
            return
        expected = self._frames[stream]
        if not expected:
            self._frames[stream] = expected = frame
        if frame != expected:
            self._counts["wrong_frame"] += 1
            self._last_error = f"{stream}: frame {frame!r}, expected {expected!r}"
            return
        if stamp == 0.0:  # the driver does not stamp: the best we have is the arrival time
            self._counts["unstamped"] += 1
            stamp = self.get_clock().now().nanoseconds * 1e-9
        last = self._last_stamp[stream]
        if stamp > last:
            if math.isfinite(last):
                self._spacing[stream].append(stamp - last)
            self._last_stamp[stream] = stamp
        self.resampler.push(stream, stamp, value * self._scale[stream])

    def _publish(self) -> None:
        for block in self.resampler.pull():
            self._send(block)

    def _send(self, block: ResampledBlock) -> None:
        if block.after_restart:
            self._seq = 0  # a new run for the identifier's block guard
        self.pub.publish(block_msg(block.start_index, block.sample_period, 0.0, block.force,
                                   block.displacement, self._seq, self.p.label,
                                   "sensor_bridge"))
        self._seq += 1
        self._published += 1
        self._last_block_wall = time.monotonic()

    def _input_rate(self, stream: str) -> float:
        """Median message rate of ``stream`` over its last 200 messages (Hz)."""
        spacing = self._spacing[stream]
        return 1.0 / float(np.median(spacing)) if spacing else math.nan

    def _status(self) -> Status:
        c = self.resampler.counters
        totals = {"late": c.late, "duplicates": c.duplicates, "non_finite": c.non_finite,
                  "gaps": c.gaps, "restarts": c.restarts, **self._counts}
        new = {k: v - self._reported[k] for k, v in totals.items() if v > self._reported[k]}
        self._reported = totals
        rates = {s: self._input_rate(s) for s in ("force", "displacement")}
        values = {"blocks_published": self._published, "samples_published": c.samples_out,
                  "force_messages": c.received["force"],
                  "displacement_messages": c.received["displacement"],
                  "force_rate_hz": rates["force"], "displacement_rate_hz": rates["displacement"],
                  "gap_seconds": c.gap_seconds, **totals,
                  "force_frame": self._frames["force"],
                  "displacement_frame": self._frames["displacement"],
                  "last_error": self._last_error}
        grid_rate = 1.0 / float(self.p.sample_period)
        if not self._published and not (c.received["force"] and c.received["displacement"]):
            missing = [s for s in ("force", "displacement") if not c.received[s]]
            return Status(STALE, f"waiting for {' and '.join(missing)} messages", values)
        if time.monotonic() - self._last_block_wall > float(self.p.stale_after):
            return Status(STALE, f"no block for {float(self.p.stale_after):g} s", values)
        slow = [s for s, r in rates.items() if math.isfinite(r) and r < grid_rate]
        if slow:
            return Status(WARN, f"{' and '.join(slow)} at {rates[slow[0]]:.3g} Hz, below the "
                          f"grid's {grid_rate:.3g} Hz: interpolation invents samples", values)
        if new:
            return Status(WARN, ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in new.items())
                          + " since the last report", values)
        return Status(OK, f"{self._published} blocks", values)

    def close(self) -> None:
        """Publish the partial block, if the context still allows it."""
        if self.context.ok():
            for block in self.resampler.flush():
                self._send(block)


def main(args=None) -> int:
    return run_node(SensorBridgeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
