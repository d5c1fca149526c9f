"""Reading rosbag2 bags: integrity check, summary (``fracmon bag info``) and message iteration.

:func:`inspect_bag` checks a bag before anything uses it and says precisely what is wrong when
it cannot be used: a missing path or ``metadata.yaml``, metadata that does not parse, a storage
file that is missing, not MCAP, or truncated (cut short, or left without summary and footer by a
recorder that was killed) — naming the file, the byte offset and how many complete chunks precede
the damage. :class:`BagReader` then yields the raw CDR messages in log-time order (via rosbags).

Bags are rosbag2 directories (``metadata.yaml`` + storage files); a bare ``.mcap`` file is
accepted too (its channels carry the QoS metadata rosbag2 writes).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores
from rosbags.typesys.base import TypesysError

from ..limits import (
    MCAP_MAX_RECORD_BYTES,
    Deadline,
    check_size,
    decompressed_pieces,
    load_yaml,
)
from .errors import BagError
from .typedefs import TypeDefinitions

__all__ = [
    "MCAP_MAGIC",
    "BagReader",
    "BagSummary",
    "McapScan",
    "TopicSummary",
    "inspect_bag",
    "scan_mcap",
]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_OPCODES = {
    0x01: "Header", 0x02: "Footer", 0x03: "Schema", 0x04: "Channel", 0x05: "Message",
    0x06: "Chunk", 0x07: "MessageIndex", 0x08: "ChunkIndex", 0x09: "Attachment",
    0x0A: "AttachmentIndex", 0x0B: "Statistics", 0x0C: "Metadata", 0x0D: "MetadataIndex",
    0x0E: "SummaryOffset", 0x0F: "DataEnd",
}


@dataclass(frozen=True)
class McapScan:
    """Record-level structure of one MCAP file (headers only, nothing decompressed)."""

    path: Path
    size: int
    records: int
    chunks: int
    complete: bool
    """Footer and closing magic present, at the end of the file."""
    good_until: int
    """Byte offset after the last complete record."""
    problem: str | None = None
    refused: str | None = None
    """A record beyond a limit of :mod:`fracmon_ros.limits` (the scan stopped before it)."""
    bad_chunks: tuple[tuple[int, str], ...] = ()
    """(offset, why) of every chunk whose content does not match its header (a compression
    bomb, a lying uncompressed size, a bad CRC, corrupt data): never handed to a reader."""

    @property
    def usable(self) -> bool:
        """Complete and every record within the limits and consistent."""
        return self.complete and self.refused is None and not self.bad_chunks

    def describe_refusal(self) -> str:
        """One line: the first limit or inconsistency found."""
        if self.refused is not None:
            return self.refused
        offset, why = self.bad_chunks[0]
        more = f" ({len(self.bad_chunks) - 1} more such chunks)" if len(self.bad_chunks) > 1 else ""
        return f"{self.path}: chunk at byte {offset}: {why}{more}"

    def describe_problem(self, bag: Path) -> str:
        """One line for the user: what is wrong and what can be done."""
        return (f"{self.path}: truncated MCAP file: {self.problem}; it has no summary/footer "
                f"(the recording did not finish, e.g. the recorder was killed, or the file was "
                f"cut). {self.chunks} complete chunk(s) lie before byte {self.good_until}: "
                f"'fracmon bag recover {bag}' rebuilds a readable bag from them")


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag."""

    name: str
    typename: str
    count: int
    serialization_format: str = "cdr"
    type_hash: str = ""
    qos: tuple[Qos, ...] = ()
    schema_encoding: str = ""
    """``ros2msg`` / ``ros2idl``; empty when the storage carries no definition."""
    definition: str = ""
    """Embedded message definition text (empty: readers cannot decode this topic)."""
    definition_hash_ok: bool | None = None
    """Whether the embedded definition hashes to ``type_hash`` (None: not checked)."""

    @property
    def has_definition(self) -> bool:
        """Whether a message definition is embedded for this topic."""
        return bool(self.definition.strip())


@dataclass(frozen=True)
class BagSummary:
    """What ``fracmon bag info`` prints."""

    path: Path
    storage: str
    files: tuple[tuple[Path, int], ...]
    """(file, size in bytes) of every storage file."""
    version: int | None
    ros_distro: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicSummary, ...]
    custom_data: dict[str, str] = field(default_factory=dict)
    problems: tuple[str, ...] = ()
    """Defects that do not stop reading (stale metadata, missing definitions, ...)."""

    @property
    def duration_ns(self) -> int:
        """Time between the first and the last message (ns)."""
        return max(0, self.end_ns - self.start_ns) if self.message_count else 0

    def topic(self, name: str) -> TopicSummary:
        """The topic called ``name``."""
        for topic in self.topics:
            if topic.name == name:
                return topic
        raise KeyError(name)


def scan_mcap(path: Path | str) -> McapScan:
    """Walk the top-level records of an MCAP file and report where (if at all) it is damaged.

    Every record must fit in the file and within :data:`~fracmon_ros.limits.MCAP_MAX_RECORD_BYTES`
    (else :attr:`McapScan.refused`, and the scan stops there); every chunk is decompressed in
    pieces against its declared size and CRC (:func:`_check_chunk`; else it is listed in
    :attr:`McapScan.bad_chunks`), so that a reader that decompresses chunks whole (rosbags,
    mcap) is only ever given chunks of known, bounded size. The pass ends after
    :data:`~fracmon_ros.limits.READ_SECONDS`.

    Raises :class:`BagError` when the file is missing, unreadable, not MCAP at all, or the scan
    runs out of time.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        handle = path.open("rb")
    except OSError as exc:
        raise BagError(f"{path}: cannot read: {exc.strerror or exc}") from None
    deadline = Deadline(path, error=BagError)
    bad: list[tuple[int, str]] = []
    with handle:
        head = handle.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            what = "empty" if not head else f"starts with {head[:8]!r}"
            raise BagError(f"{path}: not an MCAP file ({what}, expected the MCAP magic)")
        offset, records, chunks = len(MCAP_MAGIC), 0, 0

        def result(complete: bool, until: int, problem: str | None = None,
                   refused: str | None = None) -> McapScan:
            return McapScan(path, size, records, chunks, complete, until, problem, refused,
                            tuple(bad))

        while offset < size:
            deadline.check()
            if offset + 9 > size:
                return result(False, offset,
                              f"file ends inside a record header at byte {offset} of {size}")
            handle.seek(offset)
            opcode, length = struct.unpack("<BQ", handle.read(9))
            name = _OPCODES.get(opcode, f"unknown (opcode 0x{opcode:02x})")
            if opcode == 0 or offset + 9 + length > size:
                present = size - offset - 9
                problem = (f"file ends inside a {name} record at byte {offset} "
                           f"({length} bytes long, {present} present)"
                           if opcode != 0 else f"invalid record (opcode 0x00) at byte {offset}")
                return result(False, offset, problem)
            try:
                check_size(f"{path}: {name} record at byte {offset}", length,
                           MCAP_MAX_RECORD_BYTES, "record", BagError)
            except BagError as exc:
                return result(False, offset, refused=str(exc))
            if opcode == 0x06:
                why = _check_chunk(handle, length, f"{path}: chunk at byte {offset}", deadline)
                if why is not None:
                    bad.append((offset, why))
            records += 1
            chunks += opcode == 0x06
            offset += 9 + length
            if opcode == 0x02:
                handle.seek(offset)
                tail = handle.read(len(MCAP_MAGIC) + 1)
                if tail != MCAP_MAGIC:
                    return result(False, offset,
                                  f"no closing magic after the footer at byte {offset}")
                return result(True, offset + len(MCAP_MAGIC))
        return result(False, offset, f"file ends after {records} complete records (byte {size}) "
                      "without a footer")


_CHUNK_HEAD = struct.Struct("<QQQII")
"""Chunk record fields up to the compression name: start and end time, uncompressed size,
uncompressed CRC, length of the compression name."""


def chunk_fields(record: bytes) -> tuple[int, int, str, int]:
    """(uncompressed size, CRC, compression, offset of the compressed records) of the body of
    a chunk record; raises ``ValueError`` when its lengths do not add up to the record's."""
    if len(record) < _CHUNK_HEAD.size + 8:
        raise ValueError("chunk record shorter than its header")
    _, _, declared, crc, name_len = _CHUNK_HEAD.unpack_from(record)
    start = _CHUNK_HEAD.size + name_len
    if start + 8 > len(record):
        raise ValueError(f"compression name of {name_len} bytes beyond the record")
    compression = record[_CHUNK_HEAD.size:start].decode("ascii", "replace")
    (records_len,) = struct.unpack_from("<Q", record, start)
    if start + 8 + records_len != len(record):
        raise ValueError(f"records length {records_len} does not match the record "
                         f"({len(record) - start - 8} bytes)")
    return declared, crc, compression, start + 8


def _check_chunk(handle, length: int, where: str, deadline: Deadline) -> str | None:
    """Why the chunk record of ``length`` bytes at the handle's position is unusable, or None:
    decompressed in pieces (:func:`~fracmon_ros.limits.decompressed_pieces`), never more than
    its declared size, CRC checked when one is given."""
    record = handle.read(length)
    try:
        declared, crc, compression, start = chunk_fields(record)
        actual = 0
        for piece in decompressed_pieces(memoryview(record)[start:], compression, declared,
                                         where, BagError, deadline):
            actual = zlib.crc32(piece, actual)
    except ValueError as exc:  # BagError is one
        return str(exc).removeprefix(f"{where}: ")
    if crc and actual != crc:
        return f"CRC {actual:#010x} of the uncompressed records, header says {crc:#010x}"
    return None


def _load_metadata(meta: Path) -> dict[str, Any]:
    data = load_yaml(meta, BagError)
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{meta}: not rosbag2 metadata (no 'rosbag2_bagfile_information')")
    for key in ("storage_identifier", "relative_file_paths", "topics_with_message_count"):
        if key not in info:
            raise BagError(f"{meta}: rosbag2 metadata without '{key}'")
    return info


def _locate(path: Path) -> tuple[Path, dict[str, Any] | None, list[Path]]:
    """(bag path as given to rosbags, metadata or None, storage files)."""
    if not path.exists():
        raise BagError(f"{path}: no such bag (path does not exist)")
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path}: not a bag (expected a rosbag2 directory or a .mcap file)")
        return path, None, [path]
    meta = path / "metadata.yaml"
    if not meta.is_file():
        found = sorted(p.name for p in path.glob("*.mcap"))
        if found:
            raise BagError(
                f"{path}: no metadata.yaml next to {', '.join(found)} (recording killed before "
                f"its first flush?); read the file directly or run "
                f"'fracmon bag recover {path}'")
        raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml in this directory)")
    info = _load_metadata(meta)
    files = [path / Path(str(name)).name for name in info["relative_file_paths"]]
    if missing := [f for f in files if not f.is_file()]:
        raise BagError(f"{meta} lists {', '.join(f.name for f in missing)}, which "
                       f"{'is' if len(missing) == 1 else 'are'} missing from {path}")
    return path, info, files


def _mcap_schemas(path: Path) -> tuple[dict[str, tuple[str, str]], dict[str, int]]:
    """{topic: (schema encoding, definition text)} and {topic: message count} from the
    summary of a complete MCAP file."""
    try:
        with path.open("rb") as handle:
            summary = SeekingReader(handle, record_size_limit=MCAP_MAX_RECORD_BYTES).get_summary()
    except (McapError, OSError, struct.error, ValueError) as exc:
        raise BagError(f"{path}: unreadable MCAP summary: {exc}") from None
    if summary is None:
        return {}, {}
    schemas: dict[str, tuple[str, str]] = {}
    counts: dict[str, int] = {}
    stats = summary.statistics.channel_message_counts if summary.statistics else {}
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        if schema is not None:
            schemas[channel.topic] = (schema.encoding,
                                      schema.data.decode("utf-8", errors="replace"))
        counts[channel.topic] = counts.get(channel.topic, 0) + stats.get(channel.id, 0)
    return schemas, counts


def _hash_matches(typename: str, definition: str, type_hash: str) -> bool | None:
    if not type_hash or not definition.strip():
        return None
    try:
        types = TypeDefinitions(prefixes=[], distro=Stores.EMPTY)  # the embedded text alone
        types.register_text(typename, definition)
        return types.typestore.hash_rihs01(typename) == type_hash
    except (BagError, TypesysError, KeyError, ValueError):
        return False


def inspect_bag(path: Path | str) -> BagSummary:
    """Check ``path`` (rosbag2 directory or ``.mcap`` file) and summarise it.

    Raises :class:`BagError` naming the path and the defect when the bag cannot be read.
    """
    summary, reader = _inspect(Path(path))
    reader.close()
    return summary


def _inspect(path: Path) -> tuple[BagSummary, Reader]:
    """The summary and the open rosbags reader."""
    bag, info, files = _locate(path)
    storage = str(info["storage_identifier"]) if info is not None else "mcap"
    problems: list[str] = []
    schemas: dict[str, tuple[str, str]] = {}
    mcap_counts: dict[str, int] = {}
    if storage == "mcap":
        for file in files:
            scan = scan_mcap(file)
            if scan.refused is None and not scan.complete:
                raise BagError(scan.describe_problem(bag))
            if not scan.usable:
                raise BagError(scan.describe_refusal())
            file_schemas, file_counts = _mcap_schemas(file)
            schemas.update(file_schemas)
            for topic, count in file_counts.items():
                mcap_counts[topic] = mcap_counts.get(topic, 0) + count
    elif storage != "sqlite3":
        raise BagError(f"{bag}: storage '{storage}' is not supported (mcap or sqlite3)")

    reader = Reader(bag)
    try:
        reader.open()
        connections: list[Connection] = list(reader.connections)
        start, end = reader.start_time, reader.end_time
        total = reader.message_count
        distro = reader.ros_distro or ""
    except (ReaderError, OSError, KeyError, ValueError, struct.error, McapError) as exc:
        if reader.is_open:
            reader.close()
        raise BagError(f"{bag}: unreadable bag: {exc}") from None

    topics: list[TopicSummary] = []
    for conn in connections:
        encoding, definition = schemas.get(conn.topic, ("", ""))
        if not definition and conn.msgdef.data:
            encoding = "ros2msg" if conn.msgdef.format.name == "MSG" else "ros2idl"
            definition = conn.msgdef.data
        qos = tuple(getattr(conn.ext, "offered_qos_profiles", ()) or ())
        topic = TopicSummary(
            name=conn.topic, typename=conn.msgtype, count=conn.msgcount,
            serialization_format=getattr(conn.ext, "serialization_format", "cdr"),
            type_hash=conn.digest or "", qos=qos, schema_encoding=encoding,
            definition=definition,
            definition_hash_ok=_hash_matches(conn.msgtype, definition, conn.digest or "")
            if encoding == "ros2msg" else None)
        topics.append(topic)
        if not topic.has_definition:
            problems.append(f"{conn.topic}: no message definition embedded for {conn.msgtype} "
                            "(MCAP readers such as Foxglove cannot decode it)")
        elif topic.definition_hash_ok is False:
            problems.append(f"{conn.topic}: embedded definition of {conn.msgtype} does not hash "
                            f"to the recorded {conn.digest}")
        if conn.topic in mcap_counts and mcap_counts[conn.topic] != conn.msgcount:
            problems.append(f"{conn.topic}: metadata.yaml says {conn.msgcount} messages, the "
                            f"MCAP statistics {mcap_counts[conn.topic]} (stale metadata)")
    custom = {str(k): str(v) for k, v in ((info or {}).get("custom_data") or {}).items()}
    if custom.get("fracmon.state") == "recording":
        problems.append("metadata.yaml is provisional (written while recording)")
    elif custom.get("fracmon.state") == "write failed":
        problems.append("recording stopped after a write failed: "
                        f"{custom.get('fracmon.write_failure', '(no record)')}")
    if total:
        end = end - 1  # rosbags reports the end as one past the last message
    summary = BagSummary(
        path=bag, storage=storage,
        files=tuple((f, f.stat().st_size) for f in files),
        version=int(info["version"]) if info is not None and "version" in info else None,
        ros_distro=distro, start_ns=start if total else 0, end_ns=end if total else 0,
        message_count=total, topics=tuple(topics), custom_data=custom,
        problems=tuple(problems))
    return summary, reader


class BagReader:
    """Iterate a checked bag's raw messages in log-time order (the bag is checked and opened
    on construction; :meth:`close` or ``with`` releases it).

    >>> with BagReader("runs/x/bag") as bag:              # doctest: +SKIP
    ...     for topic, log_ns, data in bag.messages({"/response"}):
    ...         ...
    """

    def __init__(self, path: Path | str) -> None:
        self.summary, self._reader = _inspect(Path(path))
        self.path = self.summary.path

    @property
    def topics(self) -> tuple[TopicSummary, ...]:
        """Every topic in the bag."""
        return self.summary.topics

    def __enter__(self) -> BagReader:
        if self._reader is None:
            raise BagError(f"{self.path}: reader is closed")
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Release the bag's files."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def messages(self, topics: Collection[str] | None = None
                 ) -> Iterator[tuple[TopicSummary, int, bytes]]:
        """(topic, log time in ns, CDR bytes) of every message, or of ``topics`` only."""
        if self._reader is None:
            raise BagError(f"{self.path}: reader is not open")
        by_name = {t.name: t for t in self.summary.topics}
        wanted = [c for c in self._reader.connections if topics is None or c.topic in topics]
        if not wanted:
            return
        try:
            for conn, log_ns, data in self._reader.messages(connections=wanted):
                yield by_name[conn.topic], log_ns, bytes(data)
        except (ReaderError, McapError, struct.error, ValueError) as exc:
            raise BagError(f"{self.path}: unreadable message data: {exc}") from None


def qos_from_metadata(text: str) -> list[Qos]:
    """Parse an ``offered_qos_profiles`` string (as stored in MCAP channel metadata)."""
    try:
        return parse_qos(text)
    except (ReaderError, KeyError, TypeError) as exc:
        raise BagError(f"invalid offered_qos_profiles: {exc}") from None
