"""``bag_player``: replay a bag's topics with their recorded timing and QoS.

Parameters:

``bag`` (string, required)
    rosbag2 directory (or ``.mcap`` file) to play;
``rate`` (double, default 1.0, changeable at run time)
    speed factor against the recorded log times; 0 = as fast as possible, order kept;
``loop`` (bool, default false)
    start over at the end;
``topics`` (string[], default empty = all) and ``exclude`` (regex)
    which of the bag's topics to play;
``paused`` (bool, default false, changeable at run time)
    hold playback (``fracmon param set /bag_player paused false`` starts it);
``start_delay`` (s, default 1.0)
    time for subscribers to match the new publishers before the first message;
``wait_for_topics`` (string[]) and ``wait_timeout`` (s, default 10)
    before playing, wait until each of these topics has a subscriber;
``queue_depth`` (int, default 1000)
    keep-last depth of the publishers;
``ack_every`` (int, default 50; 0 = every ``queue_depth // 2``)
    after this many messages on a reliable topic, wait until its subscribers acknowledged them.

Each message is published as the original CDR bytes, so its header stamps (SAMPLE time in this
project) are untouched; only the wall-clock spacing is reproduced, scaled by ``rate``. Publishers
use the recorded offered QoS (reliable unless all recorded publishers were best effort, transient
local if any was). Reliable publishers never overwrite unacknowledged messages: every
``ack_every`` messages (at most ``queue_depth // 2``) on a topic the player waits for its
subscribers' acknowledgements (the process uses a 20 ms Fast DDS heartbeat so that takes
milliseconds, see :func:`fracmon_ros.ros.runtime.use_fast_heartbeat`). An acknowledgement means the
message reached the subscriber's history, not that the subscriber processed it: a subscriber with
a keep-last depth smaller than what arrives before it catches up still drops the oldest, so play
at ``rate`` 0 only into subscribers that keep up (or use a rate they can follow).

An unreadable or truncated bag ends the node at once with one line naming the file and the
defect (exit status 1). SIGINT/SIGTERM stop playback (exit 0).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import ReliabilityPolicy

from ..bagio import BagError, BagReader, PlaybackClock, TopicSummary
from ..bagio.select import TopicFilter
from ..core.errors import ConfigurationError
from ..ros.node import FracmonNode
from ..ros.params import FIXED, declare_string_array, guard_fixed
from ..ros.runtime import (
    StopSignals,
    import_message_type,
    playback_qos,
    spin_until,
    use_fast_heartbeat,
)
from ..ros.security import init_rclpy, report_security_failure

__all__ = ["BagPlayer", "main"]

_ACK_TIMEOUT = Duration(seconds=5.0)


@dataclass
class _Output:
    publisher: Publisher
    reliable: bool
    unacked: int = 0


class BagPlayer(FracmonNode):
    """Publishes the messages of one bag; :meth:`run` plays it."""

    FIXED_PARAMETERS = frozenset({"bag", "loop", "topics", "exclude", "start_delay",
                                  "wait_for_topics", "wait_timeout", "queue_depth", "ack_every"})
    """Parameters fixed at start-up (setting one to its value is accepted); ``rate`` and
    ``paused`` may change at run time."""

    def __init__(self, node_name: str = "bag_player", **kwargs: object) -> None:
        super().__init__(node_name, **kwargs)
        fixed = {"additional_constraints": FIXED}
        guard_fixed(self, lambda name: name in self.FIXED_PARAMETERS)
        self.bag_path = self.declare_parameter(
            "bag", "", ParameterDescriptor(description="bag directory or .mcap file",
                                           **fixed)).value
        self.rate = self.declare_parameter("rate", 1.0, ParameterDescriptor(
            description="speed factor (0 = as fast as possible)",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0,
                                                     step=0.0)])).value
        self.loop = self.declare_parameter(
            "loop", False, ParameterDescriptor(description="start over at the end",
                                               **fixed)).value
        topics = declare_string_array(self, "topics", ParameterDescriptor(
            description="topics to play; empty = all", **fixed))
        exclude = self.declare_parameter(
            "exclude", "", ParameterDescriptor(description="regex: topics not played",
                                               **fixed)).value
        self.paused = self.declare_parameter(
            "paused", False, ParameterDescriptor(description="hold playback")).value
        self.start_delay = self.declare_parameter("start_delay", 1.0, ParameterDescriptor(
            description="seconds between creating the publishers and the first message",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=60.0, step=0.0)],
            **fixed)).value
        self.wait_for_topics = declare_string_array(self, "wait_for_topics", ParameterDescriptor(
            description="topics that need a subscriber before playing", **fixed))
        self.wait_timeout = self.declare_parameter("wait_timeout", 10.0, ParameterDescriptor(
            description="seconds to wait for wait_for_topics",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0, step=0.0)],
            **fixed)).value
        depth = self.declare_parameter(
            "queue_depth", 1000, ParameterDescriptor(description="publisher keep-last depth",
                                                     **fixed)).value
        if not self.bag_path:
            raise ConfigurationError("parameter 'bag' is required (-p bag:=PATH)")
        ack_every = self.declare_parameter(
            "ack_every", 50, ParameterDescriptor(
                description="messages between acknowledgement waits (0 = queue_depth // 2)",
                **fixed)).value
        if depth < 2:
            raise ConfigurationError(f"queue_depth must be at least 2, got {depth}")
        if ack_every < 0:
            raise ConfigurationError(f"ack_every must be >= 0, got {ack_every}")
        self.queue_depth = int(depth)
        self.ack_every = min(int(ack_every) or depth // 2, depth // 2)
        wanted = TopicFilter((self.resolve_topic_name(t) for t in topics if t), exclude)
        self.reader = BagReader(self.bag_path)  # checks the bag: BagError names the defect
        self.selected = [t for t in self.reader.topics if wanted(t.name)]
        if missing := wanted.missing(t.name for t in self.reader.topics):
            raise BagError(f"{self.reader.path}: no topic {', '.join(missing)} in the bag "
                           f"(it has {', '.join(t.name for t in self.reader.topics)})")
        self.outputs: dict[str, _Output] = {}
        for topic in self.selected:
            self._create_output(topic)
        if not self.outputs:
            raise BagError(f"{self.reader.path}: nothing to play (no selected topic)")
        self.clock: PlaybackClock | None = None
        self.sent = 0
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

    def _create_output(self, topic: TopicSummary) -> None:
        try:
            cls = import_message_type(topic.typename)
        except ValueError as exc:
            self.get_logger().warning(f"not playing {topic.name}: {exc}")
            return
        qos = playback_qos(topic.qos, self.queue_depth)
        self.outputs[topic.name] = _Output(
            self.create_publisher(cls, topic.name, qos),
            reliable=qos.reliability == ReliabilityPolicy.RELIABLE)

    # -- run-time parameters --------------------------------------------------------------------
    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name == "rate" and not (isinstance(param.value, float)
                                             and math.isfinite(param.value)
                                             and param.value >= 0):
                return SetParametersResult(successful=False,
                                           reason=f"rate must be a number >= 0, got {param.value}")
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        now = time.monotonic_ns()
        for param in params:
            if param.name == "rate":
                self.rate = param.value
                if self.clock is not None:
                    self.clock.set_rate(self.rate, now)
            elif param.name == "paused":
                self.paused = bool(param.value)
                if self.clock is not None:
                    (self.clock.pause if self.paused else self.clock.resume)(now)
            else:
                continue
            self.get_logger().info(f"{param.name} = {param.value}")

    # -- playback ---------------------------------------------------------------------------
    def _wait(self, executor: SingleThreadedExecutor, stop: StopSignals) -> None:
        waiting = [self.resolve_topic_name(t) for t in self.wait_for_topics]
        if unknown := [t for t in waiting if t not in self.outputs]:
            self.get_logger().warning(f"wait_for_topics: {unknown} are not played; ignored")
        outs = [self.outputs[t].publisher for t in waiting if t in self.outputs]
        if outs and not spin_until(
                executor,
                lambda: stop.requested is not None
                or all(p.get_subscription_count() > 0 for p in outs),
                self.wait_timeout):
            lonely = [p.topic_name for p in outs if p.get_subscription_count() == 0]
            self.get_logger().warning(
                f"no subscriber on {lonely} after {self.wait_timeout:g} s; playing anyway")
        spin_until(executor, lambda: stop.requested is not None, self.start_delay)

    def _publish(self, topic: TopicSummary, data: bytes) -> None:
        out = self.outputs[topic.name]
        out.publisher.publish(data)
        self.sent += 1
        if out.reliable:
            out.unacked += 1
            if out.unacked >= self.ack_every:
                out.publisher.wait_for_all_acked(_ACK_TIMEOUT)
                out.unacked = 0

    def _play_once(self, executor: SingleThreadedExecutor, stop: StopSignals) -> bool:
        """One pass through the bag; False when stopped."""
        self.clock = None
        for topic, log_ns, data in self.reader.messages(self.outputs.keys()):
            if self.clock is None:
                self.clock = PlaybackClock(self.rate, log_ns, time.monotonic_ns(), self.paused)
            while True:
                if stop.requested is not None or not rclpy.ok():
                    return False
                wait_ns = self.clock.due(log_ns) - time.monotonic_ns()
                if wait_ns <= 0:
                    break
                executor.spin_once(timeout_sec=min(wait_ns / 1e9, 0.05))
            self._publish(topic, data)
            self.clock.advance_to(log_ns)
            if self.sent % 64 == 0:
                executor.spin_once(timeout_sec=0.0)
        return True

    def run(self, executor: SingleThreadedExecutor, stop: StopSignals) -> None:
        """Wait for subscribers, then play (repeatedly with ``loop``) until done or stopped."""
        total = sum(t.count for t in self.selected if t.name in self.outputs)
        self.get_logger().info(
            f"playing {total} messages on {len(self.outputs)} topics from {self.reader.path} "
            f"at rate {self.rate:g}{' (looping)' if self.loop else ''}")
        self._wait(executor, stop)
        with self.reader:
            while self._play_once(executor, stop) and self.loop:
                pass
        for out in self.outputs.values():
            if out.reliable and out.unacked:
                out.publisher.wait_for_all_acked(_ACK_TIMEOUT)
        self.get_logger().info(f"played {self.sent} messages"
                               + (f" ({stop.name})" if stop.requested else ""))


def main(argv: Sequence[str] | None = None, **node_kwargs: object) -> int:
    """Console script ``bag_player``: 0 when played (or stopped by a signal), 1 for an unusable
    bag, 2 for invalid parameters. ``node_kwargs`` go to the node (``parameter_overrides``)."""
    use_fast_heartbeat(0.02)  # acknowledgements within ~20 ms: cheap flow control, quick exit
    if not init_rclpy(argv, "bag_player"):
        return 2
    stop = StopSignals()
    player: BagPlayer | None = None
    try:
        player = BagPlayer(**node_kwargs)
        executor = SingleThreadedExecutor()
        executor.add_node(player)
        player.run(executor, stop)
        return 0
    except BagError as exc:
        print(f"bag_player: error: {exc}", file=sys.stderr)
        return 1
    except (ValueError, ParameterException) as exc:
        print(f"bag_player: error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        if not report_security_failure(exc, "bag_player"):
            raise
        return 2
    finally:
        stop.ignore()
        if player is not None:
            player.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
