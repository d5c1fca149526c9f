"""The rclpy side of :mod:`fracmon_ros.core.online.sources`: one followed publisher per input.

:class:`InputSources` holds a :class:`~fracmon_ros.core.online.sources.SourceSelector` per
input topic of a node, feeds it the publishers of the graph (``get_publishers_info_by_topic``:
at start, when a message arrives from a GID the graph did not list, and with a ``/diagnostics``
report at most every :data:`REFRESH_SECONDS`) and the GID of each message
(``MessageInfo["publisher_gid"]``, given to subscription callbacks that take two arguments).
:meth:`InputSources.merge` adds the publisher counts to a node's status: WARN when an input has
a rival publisher (another node's) or ignored messages, naming the publishers.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from rclpy.node import Node

from fracmon_ros.core.online.sources import SourceSelector, sources_report

from .diagnostics import WARN, Status

__all__ = ["REFRESH_SECONDS", "RESOLVE_SECONDS", "GraphQuery", "InputSources", "message_gid",
           "node_of"]

RESOLVE_SECONDS = 1.0
"""How long a message of a new publisher waits for the graph to name its node."""

REFRESH_SECONDS = 10.0
"""How often a ``/diagnostics`` report reads the inputs' publishers from the graph (a publisher
that sends is read at its first message, :meth:`InputSources.accept`; one that only joins
shows in the publisher count within this time).  Not at every report: each graph query
(``get_publishers_info_by_topic``, and even ``count_publishers``) walks the participant's graph,
and a formation host's 50 identifiers reporting at 1 Hz spent 8 % of the host's samples in
them at 100 formations on two hosts."""


class GraphQuery:
    """``query()``'s last answer, asked again at most every ``seconds`` (:data:`REFRESH_SECONDS`:
    graph queries walk the participant's whole graph)."""

    def __init__(self, query: Callable[[], Any], seconds: float = REFRESH_SECONDS) -> None:
        self.query, self.seconds = query, seconds
        self.asked = -float("inf")
        self.value: Any = None

    def __call__(self) -> Any:
        """The answer, asked again if ``seconds`` have passed."""
        if time.monotonic() - self.asked >= self.seconds:
            self.value, self.asked = self.query(), time.monotonic()
        return self.value

    def expire(self) -> None:
        """Ask again at the next call."""
        self.asked = -float("inf")


def message_gid(info: Mapping[str, Any] | None) -> bytes:
    """The publisher GID of a message's ``MessageInfo`` (empty when the RMW gives none)."""
    gid = (info or {}).get("publisher_gid")
    return bytes(gid["data"]) if gid else b""


UNKNOWN = "_NODE_NAME_UNKNOWN_"
"""What the graph says for the node of an endpoint discovered before its node (milliseconds)."""


def node_of(endpoint: Any) -> str:
    """Fully qualified node name of a ``TopicEndpointInfo`` ("" while the graph does not know
    it yet)."""
    if UNKNOWN in endpoint.node_name:
        return ""
    return f"{endpoint.node_namespace.rstrip('/')}/{endpoint.node_name}"


class InputSources:
    """Followed sources of ``node``'s input topics: ``{topic: source node name or ""}``."""

    def __init__(self, node: Node, sources: Mapping[str, str]) -> None:
        self.node = node
        self.selectors = {node.resolve_topic_name(topic): SourceSelector(
            node.resolve_topic_name(topic), _absolute(source)) for topic, source in
            sources.items()}
        self._by_name = {topic: self.selectors[node.resolve_topic_name(topic)]
                         for topic in sources}
        self._tried: set[bytes] = set()
        """Publishers whose node name was waited for already."""
        self._due = GraphQuery(self._read)

    def refresh(self) -> None:
        """Read every input's publishers from the graph."""
        self._due.expire()
        self._due()

    def _read(self) -> None:
        for topic, selector in self.selectors.items():
            selector.publishers_seen(
                (bytes(p.endpoint_gid), node_of(p))
                for p in self.node.get_publishers_info_by_topic(topic))

    def accept(self, topic: str, info: Mapping[str, Any] | None) -> bool:
        """Whether the message on ``topic`` (as given to the constructor) with ``info`` is from
        the followed source; messages without a GID are accepted (nothing to tell apart)."""
        gid = message_gid(info)
        if not gid:
            return True
        selector = self._by_name[topic]
        if not selector.nodes.get(gid) and gid not in self._tried:
            self._tried.add(gid)
            self._resolve(selector, gid)
        accepted = selector.accept(gid)
        if not accepted and sum(selector.ignored.values()) == 1:
            self.node.get_logger().warning(
                f"{selector.topic}: ignoring messages of {selector.others() or 'another'} "
                f"publisher; following {selector.followed_node or selector.source}")
        return accepted

    def _resolve(self, selector: SourceSelector, gid: bytes) -> None:
        """Read the graph until it names the node of ``gid`` (the data of a new publisher can
        arrive a few milliseconds before its node is discovered), at most
        :data:`RESOLVE_SECONDS` once per publisher: the graph cache fills in the background."""
        deadline = time.monotonic() + RESOLVE_SECONDS
        self.refresh()
        while not selector.nodes.get(gid) and time.monotonic() < deadline:
            time.sleep(0.01)
            self.refresh()

    def merge(self, status: Status) -> Status:
        """``status`` with the publisher counts of every input (WARN when one has a rival or
        ignored messages)."""
        self._due()
        warn, text, values = sources_report(self.selectors.values())
        level, message = status.level, status.message
        if warn:
            level = max(level, WARN)
            message = f"{message}; {text}" if message else text
        return Status(level, message, {**status.values, **values})


def _absolute(name: str) -> str:
    name = str(name).strip()
    return "/" + name.lstrip("/") if name else ""
