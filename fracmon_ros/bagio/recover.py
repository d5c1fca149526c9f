"""Rebuild a complete bag from an MCAP file that was never closed (recorder killed) or was cut.

Every complete top-level record before the damage is kept: schemas, channels (with their
``offered_qos_profiles`` metadata) and the messages of every complete chunk, in file order.
The result is a fresh rosbag2 directory (MCAP, ``metadata.yaml``) written by rosbags.

Hostile content is skipped, never trusted: a chunk that inflates beyond its declared size, lies
about it, fails its CRC or does not decompress (:func:`~fracmon_ros.bagio.reader.scan_mcap`)
is left out and named in the report; records are decompressed in bounded pieces
(:mod:`fracmon_ros.limits`) and parsed one top-level record at a time, so a damaged chunk loses
only its own messages. Every failure is a :class:`BagError` of one line.
"""

from __future__ import annotations

import io
import shutil
import struct
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, McapRecord, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores
from rosbags.typesys.base import TypesysError

from ..limits import MCAP_MAX_RECORD_BYTES, Deadline, decompressed_pieces, load_yaml
from .errors import BagError
from .reader import McapScan, chunk_fields, scan_mcap
from .typedefs import TypeDefinitions

__all__ = ["RecoveryReport", "recover_bag"]


@dataclass
class RecoveryReport:
    """What :func:`recover_bag` salvaged."""

    source: Path
    output: Path
    counts: dict[str, int] = field(default_factory=dict)
    damaged: list[str] = field(default_factory=list)
    """One line per damaged source file (where and how it ended)."""

    @property
    def message_count(self) -> int:
        """Messages in the rebuilt bag."""
        return sum(self.counts.values())


def _source_files(path: Path) -> tuple[list[Path], dict[str, str]]:
    """Storage files of ``path`` and the type hashes its (possibly provisional) metadata lists."""
    if path.is_file():
        return [path], {}
    if not path.is_dir():
        raise BagError(f"{path}: no such bag (path does not exist)")
    hashes: dict[str, str] = {}
    meta = path / "metadata.yaml"
    files: list[Path] = []
    if meta.is_file():
        try:
            info = load_yaml(meta, BagError)["rosbag2_bagfile_information"]
            files = [path / Path(str(p)).name for p in info.get("relative_file_paths", [])]
            for entry in info.get("topics_with_message_count", []):
                topic = entry["topic_metadata"]
                if topic.get("type_description_hash"):
                    hashes[topic["type"]] = topic["type_description_hash"]
        except (BagError, KeyError, TypeError, AttributeError):
            files = []  # unusable metadata: fall back to the files present
    files = [f for f in files if f.is_file()] or sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: no .mcap file to recover from")
    return files, hashes


def _type_hash(name: str, definition: str, known: dict[str, str]) -> str:
    if name in known:
        return known[name]
    try:
        types = TypeDefinitions(prefixes=[], distro=Stores.EMPTY)
        types.register_text(name, definition)
        return types.typestore.hash_rihs01(name)
    except (BagError, TypesysError, KeyError, ValueError):
        return f"RIHS01_{'0' * 64}"


def recover_bag(path: Path | str, output: Path | str | None = None) -> RecoveryReport:
    """Copy every readable message of bag ``path`` into a new complete bag at ``output``
    (default: ``<path>-recovered`` next to it). Raises :class:`BagError` when nothing usable
    is found or ``output`` exists.

    The bag is written into a hidden staging directory next to ``output`` and renamed to
    ``output`` only when complete, so a failed (or killed) recovery leaves nothing that blocks
    the retry; parent directories it had to create are removed again on failure."""
    path = Path(path)
    out = Path(output) if output is not None else path.with_name(f"{path.name}-recovered")
    files, hashes = _source_files(path)
    if out.exists():
        raise BagError(f"{out} exists already; choose another output")
    created = _first_missing(out.parent)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.recovering-", dir=out.parent))
    except OSError as exc:
        _remove_created(created)
        raise BagError(f"cannot create {out}: {exc.strerror or exc}") from None
    done = False
    try:
        # the staging bag has the final name (rosbags names the .mcap after its directory)
        report = _recover_into(path, files, hashes, staging / out.name)
        try:
            (staging / out.name).rename(out)
        except OSError as exc:
            raise BagError(f"cannot create {out}: {exc.strerror or exc}") from None
        report.output = out
        done = True
        return report
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        if not done:
            _remove_created(created)


def _first_missing(directory: Path) -> Path | None:
    """The outermost ancestor of ``directory`` (itself included) that does not exist yet."""
    missing = None
    for candidate in (directory, *directory.parents):
        if candidate.exists():
            break
        missing = candidate
    return missing


def _remove_created(top: Path | None) -> None:
    """Remove the (empty) directories this recovery created, from ``top`` down."""
    if top is not None:
        shutil.rmtree(top, ignore_errors=True)


def _recover_into(path: Path, files: list[Path], hashes: dict[str, str],
                  out: Path) -> RecoveryReport:
    """Write the recoverable content of ``files`` as a bag at ``out`` (which must not exist)."""
    report = RecoveryReport(source=path, output=out)
    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    try:
        writer.open()
    except (WriterError, OSError) as exc:
        raise BagError(f"cannot create {out}: {exc}") from None
    try:
        for file in files:
            scan = scan_mcap(file)
            if not scan.complete:
                report.damaged.append(f"{file}: {scan.problem}")
            if scan.refused is not None:
                report.damaged.append(f"{file}: {scan.refused}")
            report.damaged.extend(f"{file}: chunk at byte {offset} left out: {why}"
                                  for offset, why in scan.bad_chunks)
            schemas: dict[int, Schema] = {}
            connections = {}
            for record in _records(file, scan, report):
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    schema = schemas.get(record.schema_id)
                    name = schema.name if schema else ""
                    text = schema.data.decode("utf-8", "replace") if schema else ""
                    try:
                        qos = parse_qos(record.metadata.get("offered_qos_profiles", ""))
                    except Exception:  # noqa: BLE001 - rosbags raises several kinds; keep going
                        qos = []
                    key = (record.topic, name)
                    existing = next((c for c in writer.connections
                                     if (c.topic, c.msgtype) == key), None)
                    try:
                        connections[record.id] = existing or writer.add_connection(
                            record.topic, name, msgdef=text,
                            rihs01=_type_hash(name, text, hashes), offered_qos_profiles=qos)
                    except WriterError as exc:
                        report.damaged.append(f"{file}: channel {record.topic!r} left out: "
                                              f"{exc}")
                elif isinstance(record, Message) and record.channel_id in connections:
                    conn = connections[record.channel_id]
                    try:
                        writer.write(conn, record.log_time, record.data)
                    except WriterError as exc:
                        report.damaged.append(f"{file}: a message of {conn.topic} left out: "
                                              f"{exc}")
                        continue
                    report.counts[conn.topic] = report.counts.get(conn.topic, 0) + 1
    except BaseException:
        writer.abort()
        raise
    writer.close()
    if not report.counts:
        raise BagError(f"{path}: no complete message found to recover "
                       f"({'; '.join(report.damaged) or 'empty bag'}); nothing written")
    return report


_KEPT = (0x03, 0x04, 0x05)
"""Top-level opcodes that carry what a bag needs: Schema, Channel, Message (Chunks apart)."""


def _records(file: Path, scan: McapScan, report: RecoveryReport) -> Iterator[McapRecord]:
    """Schemas, channels and messages of ``file`` up to the damage, in file order: each
    top-level record parsed alone (a chunk after bounded decompression), so one bad record
    loses only itself (named in ``report.damaged``)."""
    bad = {offset for offset, _ in scan.bad_chunks}
    deadline = Deadline(file, error=BagError)
    try:
        handle = file.open("rb")
    except OSError as exc:
        report.damaged.append(f"{file}: cannot read: {exc.strerror or exc}")
        return
    with handle:
        offset = 8
        while offset + 9 <= scan.good_until:
            handle.seek(offset)
            opcode, length = struct.unpack("<BQ", handle.read(9))
            here, offset = offset, offset + 9 + length
            if here in bad or (opcode != 0x06 and opcode not in _KEPT):
                continue
            body = handle.read(length)
            try:
                if opcode == 0x06:
                    declared, _, compression, start = chunk_fields(body)
                    data = b"".join(decompressed_pieces(
                        memoryview(body)[start:], compression, declared,
                        f"{file}: chunk at byte {here}", BagError))
                else:
                    data = struct.pack("<BQ", opcode, len(body)) + body
                stream = io.BytesIO(data)
                records = StreamReader(stream, skip_magic=True,
                                       record_size_limit=MCAP_MAX_RECORD_BYTES).records
                while stream.tell() < len(data):
                    deadline.check()
                    yield next(records)
            except (McapError, struct.error, ValueError, UnicodeDecodeError) as exc:
                why = str(exc) or f"{type(exc).__name__} (a record runs past its chunk)"
                report.damaged.append(f"{file}: record at byte {here} left out: {why}")
