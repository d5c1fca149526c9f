"""Rebuild a complete bag from an MCAP file that was never closed (recorder killed) or was cut.

Every complete top-level record before the damage is kept: schemas, channels (with their
``offered_qos_profiles`` metadata) and the messages of every complete chunk, in file order.
The result is a fresh rosbag2 directory (MCAP, ``metadata.yaml``) written by rosbags.
"""

from __future__ import annotations

import io
import shutil
import struct
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores
from rosbags.typesys.base import TypesysError

from .errors import BagError
from .reader import scan_mcap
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


class _Prefix(io.RawIOBase):
    """The first ``limit`` bytes of a binary file, as a stream."""

    def __init__(self, handle: io.BufferedReader, limit: int) -> None:
        self._handle, self._left = handle, limit

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: memoryview) -> int:  # type: ignore[override]
        size = min(len(buffer), self._left)
        data = self._handle.read(size)
        buffer[: len(data)] = data
        self._left -= len(data)
        return len(data)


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
            info = yaml.safe_load(meta.read_text("utf-8"))["rosbag2_bagfile_information"]
            files = [path / Path(str(p)).name for p in info.get("relative_file_paths", [])]
            for entry in info.get("topics_with_message_count", []):
                topic = entry["topic_metadata"]
                if topic.get("type_description_hash"):
                    hashes[topic["type"]] = topic["type_description_hash"]
        except (yaml.YAMLError, OSError, KeyError, TypeError, AttributeError):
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
            schemas: dict[int, Schema] = {}
            connections = {}
            with file.open("rb") as handle:
                stream = io.BufferedReader(_Prefix(handle, scan.good_until))
                records = StreamReader(stream, skip_magic=False).records
                try:
                    for record in records:
                        if isinstance(record, Schema):
                            schemas[record.id] = record
                        elif isinstance(record, Channel):
                            schema = schemas.get(record.schema_id)
                            name = schema.name if schema else ""
                            text = schema.data.decode("utf-8", "replace") if schema else ""
                            qos = parse_qos(record.metadata.get("offered_qos_profiles", ""))
                            key = (record.topic, name)
                            existing = next((c for c in writer.connections
                                             if (c.topic, c.msgtype) == key), None)
                            connections[record.id] = existing or writer.add_connection(
                                record.topic, name, msgdef=text,
                                rihs01=_type_hash(name, text, hashes),
                                offered_qos_profiles=qos)
                        elif isinstance(record, Message) and record.channel_id in connections:
                            conn = connections[record.channel_id]
                            writer.write(conn, record.log_time, record.data)
                            report.counts[conn.topic] = report.counts.get(conn.topic, 0) + 1
                except (McapError, struct.error, ValueError, UnicodeDecodeError) as exc:
                    if scan.complete:
                        report.damaged.append(f"{file}: unreadable record: {exc}")
    except BaseException:
        writer.abort()
        raise
    writer.close()
    if not report.counts:
        raise BagError(f"{path}: no complete message found to recover "
                       f"({'; '.join(report.damaged) or 'empty bag'}); nothing written")
    return report
