"""What a recording missed, per topic (no rclpy): the recorder's answer to "was anything lost?".

rosbag2 has no loss field, so the recorder counts for itself, from what arrives:

* **sample-block topics** (``fracmon_msgs/msg/SampleBlock``): the producer's ``sequence``
  (+1 per block) and ``first_sample_index`` / sample count, read straight from the CDR bytes
  (:func:`block_header`, no deserialisation).  A jump forward is a loss (``lost_messages``,
  ``lost_samples``); the first block received tells how many were published before it
  (``before_start``, ``before_start_samples``: before the subscription existed and matched,
  or lost just after); a jump back is a restarted producer (``restarts``, not a loss);
* **every other topic**: the middleware's publication sequence number of each publisher (the
  writer's sample counter, ``MessageInfo["publication_sequence_number"]``): gaps between two
  received messages of one publisher are ``lost_messages``;
* **middleware events**: the DDS *sample lost* count (``dds_lost``), when the RMW supports it.

Tracking is per publisher (its GID), so two producers on one topic do not look like gaps; the
report gives each topic's ``publishers`` count and, when there were several, ``per_publisher``
counts (labelled with the node name the recorder learnt from the graph, else the GID).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field

from fracmon_ros.core.errors import InputDataError

__all__ = ["BLOCK_TYPE", "LossTracker", "TopicLoss", "block_header"]

BLOCK_TYPE = "fracmon_msgs/msg/SampleBlock"

_U32 = {True: struct.Struct("<I"), False: struct.Struct(">I")}
_TAIL = {True: struct.Struct("<dQQ"), False: struct.Struct(">dQQ")}


def _align(pos: int, size: int) -> int:
    """CDR alignment, relative to the end of the 4-byte encapsulation header."""
    return 4 + -(-(pos - 4) // size) * size


def _array(buf: memoryview, u32: struct.Struct, pos: int) -> tuple[int, int]:
    """(position after, length) of the float64 sequence at ``pos``."""
    pos = _align(pos, 4)
    (count,) = u32.unpack_from(buf, pos)
    end = (_align(pos + 4, 8) if count else pos + 4) + 8 * count
    if end > len(buf):
        raise struct.error("array beyond the payload")
    return end, count


def block_header(data: bytes | memoryview) -> tuple[int, int, int]:
    """``(sequence, first_sample_index, samples)`` of a serialized SampleBlock (plain CDR, either
    byte order); ``samples`` = the longer of ``force`` and ``displacement``.

    Raises ``InputDataError`` for bytes that are not such a message (truncated, other encoding).
    """
    buf = memoryview(data)
    if len(buf) < 4 or buf[0] != 0 or buf[1] not in (0, 1):
        raise InputDataError("not a plain CDR payload")
    little = buf[1] == 1
    u32, tail = _U32[little], _TAIL[little]
    try:
        (name_len,) = u32.unpack_from(buf, 12)  # after stamp (sec, nanosec)
        pos = _align(16 + name_len, 8)
        _, sequence, first = tail.unpack_from(buf, pos)
        pos, n_force = _array(buf, u32, pos + tail.size)
        _, n_disp = _array(buf, u32, pos)
    except struct.error:
        raise InputDataError("truncated SampleBlock") from None
    return int(sequence), int(first), int(max(n_force, n_disp))


@dataclass
class TopicLoss:
    """Counts of one recorded topic."""

    received: int = 0
    lost_messages: int = 0
    lost_samples: int = 0
    before_start: int = 0
    before_start_samples: int = 0
    dds_lost: int = 0
    restarts: int = 0
    undecodable: int = 0
    left_at_stop: int = 0
    """Messages the reader still held when the stopping recorder's time for writing ran out:
    taken and counted, not written (no later message would show them as a gap)."""

    @property
    def lost(self) -> int:
        """Messages missing while recording: the sequence gaps, or the middleware's count when
        it saw more.  Both see the same drops, and the middleware's also counts those lost
        between matching and the first block received, already in :attr:`before_start`.  Plus
        :attr:`left_at_stop`."""
        return max(self.lost_messages, self.dds_lost - self.before_start) + self.left_at_stop

    @property
    def anything_missing(self) -> bool:
        """Whether the bag lacks messages of this topic that were published."""
        return bool(self.lost or self.lost_samples or self.before_start)


@dataclass
class _Stream:
    """One publisher's expected next sequence number (and sample index), and its counts."""

    next_sequence: int
    next_index: int = 0
    received: int = 0
    lost_messages: int = 0
    lost_samples: int = 0
    before_start: int = 0
    before_start_samples: int = 0


@dataclass
class _Topic:
    blocks: bool
    loss: TopicLoss = field(default_factory=TopicLoss)
    streams: dict[bytes, _Stream] = field(default_factory=dict)


class LossTracker:
    """Counts received and missing messages of every recorded topic."""

    def __init__(self) -> None:
        self._topics: dict[str, _Topic] = {}
        self.labels: dict[bytes, str] = {}
        """Publisher GID -> name (node) used in the per-publisher report."""

    def add_topic(self, name: str, typename: str) -> None:
        """Start tracking ``name``; sample-block topics are tracked by their payload."""
        self._topics.setdefault(name, _Topic(blocks=typename == BLOCK_TYPE))

    def observe(self, name: str, data: bytes | memoryview, publisher: bytes = b"",
                publication_sequence: int | None = None) -> str | None:
        """Account one received message; returns why its payload could not be read (a sample
        block that is not one), else None."""
        topic = self._topics[name]
        loss = topic.loss
        loss.received += 1
        if topic.blocks:
            try:
                sequence, first, samples = block_header(data)
            except ValueError as exc:
                loss.undecodable += 1
                return str(exc)
            self._advance(topic, publisher, sequence, first, samples)
        elif publication_sequence:
            self._advance(topic, publisher, publication_sequence, None, 0)
        if publisher in topic.streams:
            topic.streams[publisher].received += 1
        return None

    @staticmethod
    def _advance(topic: _Topic, publisher: bytes, sequence: int, first: int | None,
                 samples: int) -> None:
        loss = topic.loss
        stream = topic.streams.get(publisher)
        if stream is None:
            stream = topic.streams[publisher] = _Stream(sequence + 1, (first or 0) + samples)
            if first is not None:  # block sequences count from 0 at the producer's start
                loss.before_start += sequence
                loss.before_start_samples += first
                stream.before_start, stream.before_start_samples = sequence, first
            return
        if sequence < stream.next_sequence:
            loss.restarts += 1
        else:
            loss.lost_messages += sequence - stream.next_sequence
            stream.lost_messages += sequence - stream.next_sequence
            if first is not None and first > stream.next_index:
                loss.lost_samples += first - stream.next_index
                stream.lost_samples += first - stream.next_index
        stream.next_sequence = sequence + 1
        if first is not None:
            stream.next_index = first + samples

    def message_lost(self, name: str, count_change: int) -> None:
        """A middleware *sample lost* event of ``name``'s subscription."""
        self._topics[name].loss.dds_lost += max(0, int(count_change))

    def not_written(self, name: str, count: int = 1) -> None:
        """``count`` messages of ``name`` taken at the stop and not written
        (:attr:`TopicLoss.left_at_stop`)."""
        self._topics[name].loss.left_at_stop += count

    def topic(self, name: str) -> TopicLoss:
        return self._topics[name].loss

    def is_blocks(self, name: str) -> bool:
        return self._topics[name].blocks

    @property
    def topics(self) -> dict[str, TopicLoss]:
        return {name: t.loss for name, t in self._topics.items()}

    def missing(self) -> dict[str, TopicLoss]:
        """Topics with anything missing."""
        return {name: t.loss for name, t in self._topics.items() if t.loss.anything_missing}

    def publishers(self, name: str) -> int:
        """Publishers heard on ``name``."""
        return len(self._topics[name].streams)

    def next_indices(self, name: str) -> dict[str, int]:
        """Per publisher of the block topic ``name``: the sample index after its last block
        received."""
        return {self._label(gid): s.next_index for gid, s in self._topics[name].streams.items()}

    def _label(self, gid: bytes) -> str:
        return self.labels.get(gid) or (gid.hex() if gid else "(unknown)")

    def report(self) -> dict[str, dict[str, object]]:
        """Per topic: every count, plus ``lost`` (see :attr:`TopicLoss.lost`), ``publishers``
        and, with several, ``per_publisher`` counts."""
        # vars(), not dataclasses.asdict (a deep copy): this runs at every flush, for every
        # topic (74 ms for a fleet's 500 topics with asdict, the recorder's largest cost after
        # the metadata dump)
        out: dict[str, dict[str, object]] = {}
        for name, t in sorted(self._topics.items()):
            entry: dict[str, object] = {**vars(t.loss), "lost": t.loss.lost,
                                        "publishers": len(t.streams)}
            if len(t.streams) > 1:
                entry["per_publisher"] = {
                    self._label(gid): {k: v for k, v in vars(s).items()
                                       if k not in ("next_sequence", "next_index")}
                    for gid, s in t.streams.items()}
            out[name] = entry
        return out

    def to_json(self) -> str:
        """:meth:`report` as compact JSON (the bag's ``fracmon.loss`` custom data)."""
        return json.dumps(self.report(), separators=(",", ":"), sort_keys=True)
