"""rclpy helpers of the command-line tools that look at the whole graph (``fracmon topic``,
``param``, ``node``, ``fleet``): node names, topic types, waiting for a topic, spinning for a
while, and the command's own short-lived hidden node (:func:`cli_node`)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from rclpy.executors import Executor
from rclpy.node import Node

from fracmon_ros.core.errors import ConfigurationError

from ..ros.runtime import spin_until

__all__ = [
    "cli_node",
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
