"""Recording writer: a rosbag2 directory (MCAP storage, ``metadata.yaml``) that grows as topics
are discovered, flushed regularly so that a killed recorder loses at most one flush period.

Built on ``rosbags.rosbag2.Writer`` (format version 9, MCAP storage plugin). What is on disk at
any moment:

* after :meth:`BagWriter.close` — a complete bag: ``<dir>/<dir>.mcap`` with summary section,
  footer and embedded ``ros2msg`` schemas, and the final ``metadata.yaml``;
* while recording, after each :meth:`BagWriter.flush` — every message written so far, in complete
  MCAP chunks (each followed by its message indexes), and a provisional ``metadata.yaml`` with the
  counts at that flush (``custom_data: {fracmon.state: recording}``). If the process dies without
  closing (SIGKILL, power loss), the MCAP file has no summary and no footer: standard readers
  refuse it, :func:`fracmon_ros.bagio.recover.recover_bag` (``fracmon bag recover``) rebuilds a
  complete bag from the flushed chunks.

A failing disk (full, read-only, I/O error): the first failed write raises
:class:`BagWriteFailed` and the writer writes nothing more; :meth:`BagWriter.finish_after_failure`
then makes what is on disk a readable bag in place: it frees the :data:`RESERVE_BYTES` reserve
file kept in the bag directory for this moment, cuts the MCAP file back to the end of the last
complete flush, closes it with a data-end record and a footer (a valid MCAP file without summary
section, which readers scan) and writes the final ``metadata.yaml`` with the counts of what is on
disk and the caller's failure record (``custom_data``).  Like ``ros2 bag record`` on a full disk
(rosbag2: stop, say why, exit non-zero; its proposed low-space action defaults to ``stop``), the
recording stops rather than pretending to go on.

rosbags writes chunks only when they reach 1 MiB; :meth:`BagWriter.flush` closes the pending
chunk early through the writer's MCAP storage object (``Writer.storage.close_chunk()``, rosbags
0.11). Without that hook (another rosbags version) flushing degrades to flushing the file buffer.
"""

from __future__ import annotations

import contextlib
import os
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import dump_qos_v9

from .errors import BagError
from .typedefs import MessageDefinition

__all__ = ["BagWriteFailed", "BagWriter", "RecordedTopic", "default_output_path"]

BAG_VERSION = 9
_ROOT = "rosbag2_bagfile_information"
RESERVE_BYTES = 256 * 1024
"""Disk space held back (a file of zeros in the bag directory) for finishing a bag on a full
disk: the closing records (about 60 bytes) and ``metadata.yaml`` (about 1 KB per topic)."""
RESERVE_NAME = ".fracmon-reserve"
_MCAP_END = (struct.pack("<BQI", 0x0F, 4, 0)  # DataEnd, no data-section CRC
             + struct.pack("<BQQQI", 0x02, 20, 0, 0, 0)  # Footer: no summary section
             + b"\x89MCAP0\r\n")


class BagWriteFailed(BagError):
    """A write to the bag failed (disk full, I/O error); nothing more is written."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: write failed: {reason}")
        self.reason = reason


def default_output_path(root: Path | str = "runs", now: float | None = None) -> Path:
    """``runs/<YYYYmmdd-HHMMSS>/bag`` (local time), the recorder's default ``output``."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(time.time() if now is None else now))
    return Path(root) / stamp / "bag"


@dataclass
class RecordedTopic:
    """One topic in the bag being written."""

    name: str
    typename: str
    connection: Connection
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    qos: list[Qos] = field(default_factory=list)


class BagWriter:
    """Write raw CDR messages of any number of topics into one rosbag2 MCAP bag.

    ``path`` is the bag directory; it must not exist yet (its parents are created).
    """

    def __init__(self, path: Path | str, *, custom_data: dict[str, str] | None = None) -> None:
        self.path = Path(path)
        try:
            self._writer = Writer(self.path, version=BAG_VERSION,
                                  storage_plugin=StoragePlugin.MCAP)
        except WriterError as exc:
            raise BagError(f"cannot create bag {self.path}: {exc}") from None
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        self._custom_data = dict(custom_data or {})
        self.topics: dict[str, RecordedTopic] = {}
        self._open = False
        self._dirty = False
        self.failure: str | None = None
        """Why writing failed (None while it works)."""
        self.durable: dict[str, int] = {}
        """Messages per topic on disk in complete chunks as of the last successful flush."""
        self._durable_offset = 0
        self._topic_texts: dict[str, str] = {}
        """Topic name -> its ``topic_metadata`` lines in ``metadata.yaml`` (they do not
        change once the topic is added)."""

    def set_custom_data(self, key: str, value: str) -> None:
        """Set a ``custom_data`` entry of ``metadata.yaml`` (also in the MCAP file's ``rosbag2``
        metadata record); the provisional metadata carries it from the next flush on."""
        self._writer.set_custom_data(key, value)
        self._custom_data[key] = value
        self._dirty = True

    # -- lifecycle -------------------------------------------------------------------------
    def open(self) -> None:
        """Create the bag directory and the MCAP file."""
        try:
            self._writer.open()
            (self.path / RESERVE_NAME).write_bytes(bytes(RESERVE_BYTES))
        except (WriterError, OSError) as exc:
            if self._writer.storage is not None:
                self._writer.abort()
            raise BagError(f"cannot create bag {self.path}: {exc}") from None
        self._open = True
        self._durable_offset = self._writer.storage.bio.tell()

    @property
    def is_open(self) -> bool:
        """Whether messages can be written."""
        return self._open

    @property
    def storage_path(self) -> Path:
        """The MCAP file inside the bag directory."""
        return self.path / f"{self.path.name}.mcap"

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return {name: topic.count for name, topic in self.topics.items()}

    def add_topic(self, name: str, definition: MessageDefinition | None, *, typename: str,
                  offered_qos: Sequence[Qos] = (), type_hash: str | None = None) -> RecordedTopic:
        """Start a topic. ``definition`` None records without an embedded schema (readers
        then cannot decode it); ``type_hash`` (from the publisher) overrides the computed hash."""
        if name in self.topics:
            raise BagError(f"{self.path}: topic {name} is already being recorded")
        msgdef = definition.text if definition is not None else ""
        rihs01 = type_hash or (definition.rihs01 if definition is not None else "")
        if not rihs01:
            raise BagError(f"{self.path}: no type hash for {name} ({typename})")
        connection = self._writer.add_connection(
            name, typename, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=list(offered_qos))
        topic = RecordedTopic(name=name, typename=typename, connection=connection,
                              qos=list(offered_qos))
        self.topics[name] = topic
        return topic

    def write(self, topic: RecordedTopic, log_time_ns: int, data: bytes | memoryview) -> None:
        """Append one serialized message with its log time (ns since the epoch); raises
        :class:`BagWriteFailed` on the first failed disk write and after it."""
        if self.failure is not None:
            raise BagWriteFailed(self.path, self.failure)
        try:
            self._writer.write(topic.connection, int(log_time_ns), data)
        except OSError as exc:
            self._failed(exc)
        topic.count += 1
        if topic.first_ns is None or log_time_ns < topic.first_ns:
            topic.first_ns = log_time_ns
        if topic.last_ns is None or log_time_ns > topic.last_ns:
            topic.last_ns = log_time_ns
        self._dirty = True

    def flush(self) -> None:
        """Put every message written so far into complete MCAP chunks on disk and refresh the
        provisional ``metadata.yaml``. Cheap when nothing was written since the last flush."""
        if self.failure is not None:
            raise BagWriteFailed(self.path, self.failure)
        if not self._open or not self._dirty:
            return
        storage = self._writer.storage
        chunk = getattr(storage, "chunk", None)
        try:
            if chunk is not None and getattr(chunk, "msgs", None) and hasattr(storage,
                                                                              "close_chunk"):
                storage.close_chunk()
            bio = getattr(storage, "bio", None)
            if bio is not None:
                bio.flush()
                self._durable_offset = bio.tell()
            self.durable = self.counts
            self._write_provisional_metadata()
        except OSError as exc:
            self._failed(exc)
        self._dirty = False

    def _failed(self, exc: OSError) -> None:
        self.failure = exc.strerror or str(exc)
        raise BagWriteFailed(self.path, self.failure) from None

    def finish_after_failure(self, custom_data: dict[str, str]) -> dict[str, int]:
        """After :class:`BagWriteFailed`: a readable bag of what the last successful flush put
        on disk (module docstring), ``custom_data`` added to its metadata; returns its message
        count per topic. Raises :class:`BagError` if even that cannot be written."""
        self._open = False
        with contextlib.suppress(OSError):
            (self.path / RESERVE_NAME).unlink()
        storage, self._writer.storage = self._writer.storage, None
        bio = getattr(storage, "bio", None)
        if bio is not None:
            with contextlib.suppress(OSError):  # its buffer may still hold the failed bytes
                bio.close()
        try:
            with open(self.storage_path, "r+b") as handle:
                handle.truncate(self._durable_offset)
                handle.seek(self._durable_offset)
                handle.write(_MCAP_END)
            self._custom_data.update(custom_data)
            self._write_provisional_metadata(self.durable, state="write failed")
        except OSError as exc:
            raise BagError(f"cannot finish bag {self.path} after the failed write: "
                           f"{exc.strerror or exc}") from None
        return dict(self.durable)

    def close(self) -> dict[str, int]:
        """Finish the MCAP file (summary, footer) and write the final ``metadata.yaml``;
        returns the message count per topic.

        rosbags' ``Writer.close`` less its two metadata dumps by ruamel's pure-Python emitter
        (17 ms of CPU each for 8 topics, most of a recorder's close: seconds of wall time at
        load 40 on 2 cores); the same metadata, dumped by libyaml (:func:`_yaml_text`)."""
        if self._open:
            self._open = False
            with contextlib.suppress(OSError):
                os.unlink(self.path / RESERVE_NAME)  # the room the summary and metadata need
            info = self._metadata(self.counts, self._custom_data or None)
            storage = self._writer.storage
            try:
                storage.close(BAG_VERSION, _yaml_text(info).strip())
                self._writer.storage = None
                _replace_text(self.path / "metadata.yaml",
                              self._metadata_text(self.counts, self._custom_data or None))
            except (WriterError, OSError) as exc:
                raise BagError(f"cannot finish bag {self.path}: {exc}") from None
        return self.counts

    def abort(self) -> None:
        """Close the file without summary (after an error)."""
        if self._open:
            self._open = False
            with contextlib.suppress(OSError):
                os.unlink(self.path / RESERVE_NAME)
            with contextlib.suppress(OSError):
                self._writer.abort()

    # -- provisional metadata ---------------------------------------------------------------
    def _write_provisional_metadata(self, counts: dict[str, int] | None = None,
                                    state: str = "recording") -> None:
        """``metadata.yaml`` of the messages written (or ``counts`` of them), marked with
        ``custom_data`` ``fracmon.state`` (readers warn while it says ``recording``)."""
        _replace_text(self.path / "metadata.yaml", self._metadata_text(
            self.counts if counts is None else counts,
            {**self._custom_data, "fracmon.state": state}))

    def _metadata_text(self, counts: dict[str, int], custom_data: dict[str, str] | None) -> str:
        """``metadata.yaml``: the text of ``_yaml_text({"rosbag2_bagfile_information":
        self._metadata(counts, custom_data)})``, at a fraction of its cost.

        Most of that file is the topics' ``topic_metadata`` (a few KB for a topic with many
        publishers' QoS profiles: 0.5 MB for a fleet's 500 topics, 0.2 s of CPU a dump), which
        does not change after :meth:`add_topic`: each is dumped once, at the column it has in
        the whole file (so it is the same text), and kept; the rest (counts, times,
        ``custom_data``) is dumped at every call, around them."""
        info = self._metadata(counts, custom_data, topics=False)
        keys = list(info)
        at = keys.index("topics_with_message_count")
        parts = [f"{_ROOT}:\n", _nested({k: info[k] for k in keys[:at]})]
        if self.topics:
            parts.append("  topics_with_message_count:\n")
            for t in self.topics.values():
                parts.append(self._topic_text(t))
                parts.append(f"    message_count: {int(counts.get(t.name, 0))}\n")
        else:
            parts.append(_nested({"topics_with_message_count": []}))
        parts.append(_nested({k: info[k] for k in keys[at + 1:]}))
        return "".join(parts)

    def _topic_text(self, topic: RecordedTopic) -> str:
        """The ``- topic_metadata:`` lines of ``topic`` in ``metadata.yaml`` (cached)."""
        text = self._topic_texts.get(topic.name)
        if text is None:
            entry = _nested({"topics_with_message_count": [
                {"topic_metadata": _topic_metadata(topic), "message_count": 0}]})
            lines = entry.splitlines(keepends=True)
            if lines[0] != "  topics_with_message_count:\n" or \
                    lines[-1] != "    message_count: 0\n":
                raise AssertionError(f"unexpected YAML layout of a topic: {entry!r}")
            text = self._topic_texts[topic.name] = "".join(lines[1:-1])
        return text

    def _metadata(self, counts: dict[str, int], custom_data: dict[str, str] | None, *,
                  topics: bool = True) -> dict:
        """The ``rosbag2_bagfile_information`` of ``metadata.yaml`` (as rosbags writes it) for
        ``counts`` messages per topic (``topics`` False: an empty
        ``topics_with_message_count``)."""
        firsts = [t.first_ns for t in self.topics.values() if t.first_ns is not None]
        lasts = [t.last_ns for t in self.topics.values() if t.last_ns is not None]
        start = min(firsts) if firsts else 0
        duration = max(0, (max(lasts) if lasts else 0) - start)
        count = sum(counts.get(t.name, 0) for t in self.topics.values())
        name = self.storage_path.name
        return {
            "version": BAG_VERSION,
            "storage_identifier": "mcap",
            "relative_file_paths": [name],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": _topic_metadata(t), "message_count": counts.get(t.name, 0)}
                for t in self.topics.values() if topics
            ],
            "compression_format": "",
            "compression_mode": "",
            "files": [{
                "path": name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }],
            "custom_data": custom_data,
            "ros_distro": "rosbags",
        }


def _topic_metadata(topic: RecordedTopic) -> dict:
    """The ``topic_metadata`` of ``topic`` in ``metadata.yaml``."""
    return {
        "name": topic.name,
        "type": topic.typename,
        "serialization_format": "cdr",
        "offered_qos_profiles": dump_qos_v9(topic.qos),
        "type_description_hash": topic.connection.digest,
    }


def _nested(data: dict) -> str:
    """The lines ``data`` has in ``metadata.yaml`` as keys of ``rosbag2_bagfile_information``
    (dumped at that depth, so that the emitter puts and folds them as in the whole file)."""
    return _yaml_text({_ROOT: data}).removeprefix(f"{_ROOT}:\n")


def _yaml_text(data: dict) -> str:
    """``data`` as block-style YAML, by libyaml when PyYAML has it (ten times faster than
    ruamel's pure-Python emitter)."""
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    return yaml.dump(data, Dumper=dumper, default_flow_style=False, sort_keys=False,
                     allow_unicode=True)


def _replace_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` by a rename (readers see the old file or the new one)."""
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(text, "utf-8")
    tmp.replace(path)
