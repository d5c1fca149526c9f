"""rclpy helpers for tools that work on the whole graph: the recorder, the bag player and the
``fracmon topic`` / ``fracmon param`` commands (usable by any node).

* message classes by type name: :func:`import_message_type`;
* QoS: :func:`bag_qos` (rclpy profile -> rosbags ``Qos`` for bag metadata),
  :func:`subscription_qos` (match a topic's current publishers, as rosbag2 does),
  :func:`playback_qos` (republish with the recorded QoS);
* discovery and spinning: :func:`spin_for`, :func:`spin_until`, :func:`wait_for_topic`;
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
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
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
    "cli_node",
    "discover",
    "graph_snapshot",
    "import_message_type",
    "playback_qos",
    "resolve_node_name",
    "spin_for",
    "spin_until",
    "subscription_qos",
    "topic_types",
    "use_fast_heartbeat",
    "wait_for_topic",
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


def resolve_node_name(name: str) -> str:
    """``network_sim`` -> ``/network_sim``; ``coverage/network_sim`` -> ``/coverage/...``."""
    name = name.strip()
    if not name or name == "/":
        raise ConfigurationError("empty node name")
    return name if name.startswith("/") else "/" + name


def topic_types(node: Node) -> dict[str, list[str]]:
    """{topic: [type, ...]} of the graph as ``node`` currently sees it."""
    return dict(node.get_topic_names_and_types())


def full_node_name(name: str, namespace: str) -> str:
    """``("identifier", "/coverage")`` -> ``/coverage/identifier``."""
    return f"{namespace.rstrip('/')}/{name}"


def node_names(node: Node, include_hidden: bool = False) -> list[str]:
    """Full names of the nodes on the graph as ``node`` sees it, sorted, without ``node`` itself;
    hidden ones (a name starting with ``_``) only with ``include_hidden``, as ``ros2 node list``
    does."""
    own = node.get_fully_qualified_name()
    names = {full_node_name(n, ns) for n, ns in node.get_node_names_and_namespaces()}
    names.discard(own)
    if not include_hidden:
        names = {n for n in names if not n.rpartition("/")[2].startswith("_")}
    return sorted(names)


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


STABLE_QUIET = 3.5
"""Seconds the graph must stay unchanged before :func:`discover` answers: longer than Fast DDS's
3 s period of participant announcements after the first burst, so a participant whose first
announcements were missed on a loaded machine is heard from before the answer."""

STABLE_LIMIT = 15.0
"""Seconds after which :func:`discover` answers even if the graph still changes."""


def graph_snapshot(node: Node) -> tuple:
    """What the graph looks like from ``node``: its nodes, topics with their types and their
    publisher and subscriber counts, services."""
    topics = sorted((name, tuple(types)) for name, types in node.get_topic_names_and_types())
    return (sorted(node.get_node_names_and_namespaces()), topics,
            [(name, node.count_publishers(name), node.count_subscribers(name))
             for name, _ in topics],
            sorted(name for name, _ in node.get_service_names_and_types()))


def discover(node: Node, min_time: float, quiet: float = STABLE_QUIET,
             limit: float = STABLE_LIMIT) -> None:
    """Spin ``node`` at least ``min_time`` seconds, then until the graph (:func:`graph_snapshot`)
    has not changed for ``quiet`` seconds, at most ``limit`` seconds in all: a fresh node learns
    the graph piecemeal (each participant, then each of its endpoints), and on a loaded machine a
    fixed spin time answers with half of it."""
    start = time.monotonic()
    spin_for(node, min_time)
    last, since = graph_snapshot(node), time.monotonic()
    while time.monotonic() - since < quiet and time.monotonic() - start < limit:
        spin_for(node, 0.1)
        now = graph_snapshot(node)
        if now != last:
            last, since = now, time.monotonic()


def spin_for(node_or_executor: Node | Executor, seconds: float) -> None:
    """Spin (process callbacks, discovery) for ``seconds``."""
    spin_until(node_or_executor, lambda: False, seconds)


def _spin_once(target: Node | Executor) -> Callable[[float], None]:
    if isinstance(target, Executor):
        return lambda t: target.spin_once(timeout_sec=t)
    import rclpy

    return lambda t: rclpy.spin_once(target, timeout_sec=t)


def wait_for_topic(node: Node, topic: str, timeout: float | None,
                   with_publishers: bool = True) -> list[str] | None:
    """Types of ``topic`` once it is on the graph (with a publisher, if ``with_publishers``);
    None after ``timeout`` seconds."""
    found: list[list[str]] = []

    def present() -> bool:
        types = topic_types(node).get(topic)
        if types and (not with_publishers or node.count_publishers(topic) > 0):
            found.append(types)
            return True
        return False

    return found[-1] if spin_until(node, present, timeout) else None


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


@contextmanager
def cli_node(purpose: str) -> Iterator[Node]:
    """A short-lived, hidden helper node (``_fracmon_<purpose>_<pid>``) for command-line tools:
    initialises rclpy without its signal handlers (use :class:`StopSignals`), and tears
    everything down on exit."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = rclpy.create_node(f"_fracmon_{purpose}_{os.getpid()}",
                                 start_parameter_services=False)
        yield node
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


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
