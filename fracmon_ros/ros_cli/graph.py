"""rclpy helpers of the command-line tools that look at the whole graph (``fracmon topic``,
``param``, ``node``, ``fleet``): node names, topic types, waiting for a topic, spinning for a
while, and the command's own short-lived hidden node (:func:`cli_node`)."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager

from rclpy.executors import Executor
from rclpy.node import Node

from fracmon_ros.core.errors import ConfigurationError

from ..ros.runtime import spin_until

__all__ = [
    "cli_node",
    "discover",
    "graph_snapshot",
    "full_node_name",
    "node_names",
    "resolve_node_name",
    "spin_for",
    "topic_types",
    "wait_for_topic",
]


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


def spin_for(node_or_executor: Node | Executor, seconds: float) -> None:
    """Spin (process callbacks, discovery) for ``seconds``."""
    spin_until(node_or_executor, lambda: False, seconds)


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
