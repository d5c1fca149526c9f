"""Publishers are identities: which publisher of an input topic a node follows (no rclpy).

Anyone on a ROS domain can publish on any topic (docs/security.md).  A second publisher of
``response`` ahead in sample index looks to the stream checks like a restarted producer; the
identifier would follow it and reject the real blocks as going backwards.  So each input topic
follows **one source**: the publisher of the first message received, or the publisher whose
node is named by a parameter (fully qualified, e.g. ``/coverage/network_sim``).  Messages of
every other publisher are counted (per publisher) and ignored; a restart is therefore only
ever seen from the followed source.

A source that restarts gets a new middleware identity (GID) but keeps its node name: a
publisher of the *same node name* whose GID has not been heard before, or any of that name once
the followed GID has left the graph, is followed from then on (counted as ``source_changes``);
the graph may list a killed publisher until its DDS lease expires, so its absence is not waited
for.  The old GID is never followed again (two live nodes of one name do not alternate).
Until the node name of the first publisher is known (the graph lags the first message by
milliseconds), a first-message source is pinned by its GID.

The node adapter feeds :meth:`SourceSelector.publishers_seen` with ``(gid, node name)`` from
``get_publishers_info_by_topic`` and calls :meth:`SourceSelector.accept` with the GID of each
message (``MessageInfo["publisher_gid"]``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

__all__ = ["SourceSelector", "sources_report"]


@dataclass
class SourceSelector:
    """The one followed publisher of ``topic``.

    Attributes
    ----------
    topic
        The topic.
    source
        The node to follow (empty: the first heard).
    followed, followed_node
        GID and node name of the followed publisher.
    nodes
        GID -> node name of the publishers in the graph at the last update.
    ignored
        Messages ignored, per publisher (node name, or the GID in hex while unknown).
    source_changes
        Times the followed source restarted under a new GID.
    heard
        GIDs heard so far besides the followed one (never followed after).
    """

    topic: str
    source: str = ""
    followed: bytes | None = None
    followed_node: str = ""
    nodes: dict[bytes, str] = field(default_factory=dict)
    """GID -> node name of the publishers in the graph at the last update."""
    ignored: Counter[str] = field(default_factory=Counter)
    """Messages ignored, per publisher (node name, or the GID in hex while unknown)."""
    source_changes: int = 0
    heard: set[bytes] = field(default_factory=set)
    """GIDs heard so far besides the followed one (never followed after)."""

    def publishers_seen(self, publishers: Iterable[tuple[bytes, str]]) -> None:
        """Record the publishers the graph lists now.

        Parameters
        ----------
        publishers
            ``(GID, fully qualified node name)`` pairs.
        """
        self.nodes = {bytes(gid): name for gid, name in publishers}
        if self.followed is not None and not self.followed_node:
            self.followed_node = self.nodes.get(self.followed, "")

    def knows(self, gid: bytes) -> bool:
        """Whether ``gid`` is in the last graph update (else the adapter should update).

        Parameters
        ----------
        gid
            A publisher's GID.

        Returns
        -------
        bool
        """
        return gid in self.nodes

    def _name(self, gid: bytes) -> str:
        return self.nodes.get(gid) or f"gid {gid.hex()}"

    def accept(self, gid: bytes) -> bool:
        """Whether the message of publisher ``gid`` is from the followed source.

        Parameters
        ----------
        gid
            The message's publisher GID.

        Returns
        -------
        bool
            True for the followed source (following ``gid`` when no source is followed yet, or
            when it is the followed node restarted); otherwise the message is counted and must be
            ignored.
        """
        node = self.nodes.get(gid, "")
        if gid == self.followed:
            return True
        if self.followed is None:
            if not self.source or node == self.source:
                self.followed, self.followed_node = gid, node or self.followed_node
                return True
        elif node and node == (self.source or self.followed_node) and (
                gid not in self.heard or self.followed not in self.nodes):
            self.heard.add(self.followed)
            self.followed, self.source_changes = gid, self.source_changes + 1  # restarted
            return True
        self.heard.add(gid)
        self.ignored[self._name(gid)] += 1
        return False

    @property
    def publisher_count(self) -> int:
        """Publishers of the topic in the last graph update."""
        return len(self.nodes)

    def others(self) -> list[str]:
        """Node names of the publishers that are not followed.

        Returns
        -------
        list of str
        """
        return sorted(self._name(gid) for gid in self.nodes if gid != self.followed)

    def rivals(self) -> list[str]:
        """Node names of the other publishers that may be another producer: named, and not the
        followed node.  The graph lists a killed process's publishers until their DDS lease
        expires, under its node's name or none (a host killed and started again sees its old
        simulator's for up to a lease); such a publisher, silent, cannot disturb the stream, and
        its first message would be ignored and counted.

        Returns
        -------
        list of str
        """
        return sorted(name for gid, name in self.nodes.items()
                      if gid != self.followed and name and name != self.followed_node)


def sources_report(selectors: Iterable[SourceSelector]) -> tuple[bool, str, dict[str, object]]:
    """The ``/diagnostics`` report of the inputs' publishers.

    Parameters
    ----------
    selectors
        One per input topic.

    Returns
    -------
    tuple
        ``(warn, text, key-values)``: warn when any input has a rival publisher
        (:meth:`SourceSelector.rivals`) or messages were ignored; the text names every other
        publisher.
    """
    warn, parts, values = False, [], {}
    for sel in selectors:
        values[f"{sel.topic}: publishers"] = sel.publisher_count
        values[f"{sel.topic}: source"] = sel.followed_node or sel.source or "(none yet)"
        values[f"{sel.topic}: ignored_messages"] = sum(sel.ignored.values())
        if sel.source_changes:
            values[f"{sel.topic}: source_changes"] = sel.source_changes
        others = sel.others()
        if sel.rivals() or sel.ignored:
            warn = True
            names = others or sorted(sel.ignored)
            parts.append(f"{sel.publisher_count} publishers on {sel.topic} (following "
                         f"{sel.followed_node or sel.source or 'none yet'}; ignoring "
                         f"{', '.join(names)}: {sum(sel.ignored.values())} messages)")
    return warn, "; ".join(parts), values
