"""rclpy helpers of a running process that works on the graph's topics (the recorder, the bag
player, every node's clean stop; the command-line tools use them too, with their own in
:mod:`fracmon_ros.ros_cli.graph`).

* message classes by type name: :func:`import_message_type`;
* QoS: :func:`bag_qos` (rclpy profile -> rosbags ``Qos`` for bag metadata),
  :func:`subscription_qos` (match a topic's current publishers, as rosbag2 does),
  :func:`playback_qos` (republish with the recorded QoS);
* spinning until a condition holds: :func:`spin_until`;
* graceful stop on SIGINT/SIGTERM without rclpy tearing the context down under the node:
  :class:`StopSignals`;
* :func:`use_fast_heartbeat` — make ``Publisher.wait_for_all_acked`` return in tens of ms
  instead of up to 3 s (Fast DDS acknowledges only on the writer's heartbeat, 3 s by default).
"""

from __future__ import annotations

import importlib
import os
import signal
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any

from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from fracmon_ros.core.errors import ConfigurationError

from ..bagio import qos as bagqos
from ..bagio.typedefs import normalize_typename

__all__ = [
    "StopSignals",
    "bag_qos",
    "import_message_type",
    "playback_qos",
    "spin_until",
    "subscription_qos",
    "use_fast_heartbeat",
]

_INFINITE_NS = 2**63 - 1


def import_message_type(typename: str) -> type:
    """The generated class of ``pkg/msg/Type`` (``importlib.import_module("pkg.msg").Type``).

    Raises ``ConfigurationError`` naming the type when its package is not installed.
    """
    pkg, _, name = normalize_typename(typename).split("/")
    try:
        cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError) as exc:
        raise ConfigurationError(f"message type {typename} is not available here "
                                 f"(python package {pkg}.msg: {exc})") from None
    return cls


def _qos_time(duration: Duration) -> QosTime:
    sec, nsec = divmod(int(duration.nanoseconds), 10**9)
    return QosTime(sec, nsec)


def _duration(value: QosTime) -> Duration:
    if value.sec >= 2**31 - 1:  # older rosbag2 writes "infinite" as (INT32_MAX, UINT32_MAX)
        return Duration(nanoseconds=_INFINITE_NS)
    return Duration(nanoseconds=min(_INFINITE_NS, value.sec * 10**9 + value.nsec))


def bag_qos(profile: QoSProfile) -> Qos:
    """A publisher's offered QoS (``TopicEndpointInfo.qos_profile``) as rosbags stores it."""
    return Qos(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(publishers: Sequence[TopicEndpointInfo], depth: int) -> QoSProfile:
    """Keep-last ``depth`` profile that matches every publisher in ``publishers`` (reliable and
    transient local only when all of them are, see :mod:`fracmon_ros.bagio.qos`)."""
    reliability, durability = bagqos.subscription_policies(
        [bag_qos(p.qos_profile) for p in publishers])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy(reliability.value),
                      durability=DurabilityPolicy(durability.value))


def playback_qos(recorded: Sequence[Qos], depth: int) -> QoSProfile:
    """Keep-last ``depth`` profile for republishing a topic recorded with ``recorded``
    offered profiles (reliable unless all were best effort; transient local if any was)."""
    reliability, durability = bagqos.playback_policies(recorded)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy(reliability.value),
                      durability=DurabilityPolicy(durability.value))


def spin_until(node_or_executor: Node | Executor, predicate: Callable[[], bool],
               timeout: float | None, step: float = 0.05) -> bool:
    """Spin until ``predicate()`` holds (True) or ``timeout`` seconds pass (False);
    ``timeout`` None waits forever."""
    deadline = None if timeout is None else time.monotonic() + timeout
    spin = _spin_once(node_or_executor)
    while not predicate():
        if deadline is not None and time.monotonic() >= deadline:
            return False
        spin(step if deadline is None else max(0.0, min(step, deadline - time.monotonic())))
    return True


def _spin_once(target: Node | Executor) -> Callable[[float], None]:
    if isinstance(target, Executor):
        return lambda t: target.spin_once(timeout_sec=t)
    import rclpy

    return lambda t: rclpy.spin_once(target, timeout_sec=t)


class StopSignals:
    """SIGINT/SIGTERM set :attr:`requested` instead of shutting rclpy down at once.

    Use with ``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)`` and a loop that
    checks ``requested`` between short ``spin_once`` calls; the node can then drain its queues
    and close files before ``rclpy.shutdown()``. A second signal restores the previous handlers
    and re-raises the default action on the next one.
    """

    def __init__(self, signals: Sequence[int] = (signal.SIGINT, signal.SIGTERM)) -> None:
        self.requested: int | None = None
        self.signals = tuple(signals)
        self._previous: dict[int, Any] = {}
        for sig in signals:
            self._previous[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.requested is not None:
            self.restore()
        self.requested = signum

    @property
    def name(self) -> str:
        """Name of the signal received (``SIGINT``), or empty."""
        return signal.Signals(self.requested).name if self.requested else ""

    def restore(self) -> None:
        """Put the previous handlers back."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def ignore(self) -> None:
        """Ignore the signals from now on, when the process is ending (closing and destroying the
        node, shutting rclpy down, exiting): another signal (launch sends one, a Ctrl-C in the
        terminal another to the process group) must not interrupt that, nor kill the interpreter
        while it exits (which puts back the default action of a signal with a Python handler)."""
        self._previous.clear()
        for sig in self.signals:
            signal.signal(sig, signal.SIG_IGN)


_HEARTBEAT_XML = """<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <data_writer profile_name="fracmon_fast_heartbeat" is_default_profile="true">
      <times>
        <heartbeat_period><sec>0</sec><nanosec>{nanosec}</nanosec></heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>
"""


def use_fast_heartbeat(period: float = 0.05) -> str | None:
    """Give this process's Fast DDS writers a ``period``-second heartbeat (call before
    ``rclpy.init``).

    Reliable readers acknowledge samples only when the writer sends a heartbeat, every 3 s by
    default in Fast DDS, so ``Publisher.wait_for_all_acked`` takes up to 3 s however fast the
    subscriber is. This writes a default data-writer XML profile to the temp directory and points
    ``FASTDDS_DEFAULT_PROFILES_FILE`` at it. Nothing changes when the user already set a profiles
    file or another RMW is selected. Returns the profile path used, or None.
    """
    import tempfile

    rmw = os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if not rmw.startswith("rmw_fastrtps") or any(
            os.environ.get(v) for v in ("FASTDDS_DEFAULT_PROFILES_FILE",
                                        "FASTRTPS_DEFAULT_PROFILES_FILE")):
        return None
    nanosec = max(1_000_000, min(999_999_999, int(period * 1e9)))
    path = os.path.join(tempfile.gettempdir(), f"fracmon_fastdds_heartbeat_{nanosec}.xml")
    text = _HEARTBEAT_XML.format(nanosec=nanosec)
    try:
        with open(path, encoding="utf-8") as handle:
            current = handle.read()
    except OSError:
        current = ""
    if current != text:
        tmp = f"{path}.{os.getpid()}.tmp"
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.replace(tmp, path)
    os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] = path
    return path
