"""Bounds on every file fracmon reads (CSV, YAML, MCAP): one place, named limits, one error.

A file from someone else may be huge (a sparse 2 GB CSV), deep (a YAML alias bomb) or lie
(an MCAP chunk of 131 KB that inflates to 4 GiB, or declares 100 bytes and holds 2 GiB).  Every
reader checks the sizes *before* it allocates, decompresses in bounded pieces *while* counting
against the declared size, and gives up after :data:`READ_SECONDS` of wall time; beyond a limit
it raises :class:`LimitExceeded` (an :class:`~fracmon_ros.core.errors.InputDataError`, so the
command line prints one line and exits 2) naming the file and the limit.

The limits and why they are where they are (each at least 10x what the project writes):

* :data:`CSV_MAX_BYTES`, :data:`CSV_MAX_LINES`: a measured frequency response has hundreds to a
  few thousand lines (analysers export up to 25 600); 100 000 lines of ``omega,real,imag``
  (about 60 bytes each, 6 MB) are read and fitted by ``fracmon identify`` within
  :data:`PEAK_MEMORY_BOUND` (``benchmarks/bench_limits.py`` measures the refusals);
* :data:`YAML_MAX_BYTES`, :data:`YAML_MAX_NODES`: params files are a few KB; a bag's
  ``metadata.yaml`` is about 1.1 KB per topic (QoS text included), so 1 MiB is some 900
  topics, parsed (libyaml) well within :data:`READ_SECONDS`; nodes are counted with aliases
  expanded (a billion-laughs document is small on disk);
* :data:`MCAP_MAX_RECORD_BYTES`: one MCAP record (compressed chunk, schema, channel, metadata,
  attachment) read whole; rosbag2 writes chunks of about 1 MiB, rosbags of 1 MiB;
* :data:`MCAP_MAX_CHUNK_BYTES`: the uncompressed size a chunk may declare; it is read whole by
  the readers (rosbags, mcap), so it is what a bag costs in memory besides the interpreter;
* :data:`DECOMPRESS_PIECE`: the piece size of streaming decompression;
* :data:`READ_SECONDS`: wall time of one reading pass over one file (checked per line, record or
  piece), so a slow disk or a pathological file ends with a message, not a hang.

Measured (``benchmarks/bench_limits.py``, BENCHMARKS.md): a process reading a hostile file of any
kind stays below :data:`PEAK_MEMORY_BOUND` of address space (the tests run each reader under
that ``RLIMIT_AS``), within a few MiB of the same command on a good file.
"""

from __future__ import annotations

import io
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from .core.errors import InputDataError

__all__ = [
    "CSV_MAX_BYTES", "CSV_MAX_LINES", "DECOMPRESS_PIECE", "MCAP_MAX_CHUNK_BYTES",
    "MCAP_MAX_RECORD_BYTES", "PEAK_MEMORY_BOUND", "READ_SECONDS", "YAML_MAX_BYTES",
    "YAML_MAX_NODES", "Deadline", "LimitExceeded", "check_size", "decompressed_pieces",
    "load_yaml", "params_files", "read_text",
]

MiB = 1 << 20

CSV_MAX_BYTES = 8 * MiB
CSV_MAX_LINES = 100_000
YAML_MAX_BYTES = 1 * MiB
YAML_MAX_NODES = 1_000_000
MCAP_MAX_RECORD_BYTES = 64 * MiB
MCAP_MAX_CHUNK_BYTES = 64 * MiB
DECOMPRESS_PIECE = 1 * MiB
READ_SECONDS = 60.0
PEAK_MEMORY_BOUND = 512 * MiB
"""Address space (RLIMIT_AS) a ``fracmon`` process reading any hostile file stays within
(the tests run the readers under it): measured, ``fracmon bag info`` peaks at 120 MiB of
address space (45 MiB resident), ``fracmon identify`` with numpy and scipy at 245 MiB; a
refused chunk costs its compressed record (at most :data:`MCAP_MAX_RECORD_BYTES`) and one
:data:`DECOMPRESS_PIECE`; a good chunk read whole by rosbags at most 3 x
:data:`MCAP_MAX_CHUNK_BYTES`."""


class LimitExceeded(InputDataError):
    """A file beyond one of the limits of this module; the text names the file and the limit."""


def _mb(n: float) -> str:
    if n >= 1 << 30:
        return f"{n / (1 << 30):.3g} GiB"
    return f"{n / MiB:.3g} MiB" if n >= MiB else f"{int(n)} bytes"


class Deadline:
    """Wall-clock budget of one reading pass over ``path`` (:data:`READ_SECONDS` by default)."""

    def __init__(self, path: Path | str, seconds: float = READ_SECONDS,
                 error: type[Exception] = LimitExceeded) -> None:
        self.path, self.seconds, self.error = path, seconds, error
        self._end = time.monotonic() + seconds

    def check(self) -> None:
        """Raise when the budget is spent."""
        if time.monotonic() > self._end:
            raise self.error(f"{self.path}: reading took longer than the limit of "
                             f"{self.seconds:g} s; giving up")


def check_size(path: Path | str, size: int, limit: int, what: str,
               error: type[Exception] = LimitExceeded) -> None:
    """Raise when ``size`` bytes of ``what`` exceed ``limit``."""
    if size > limit:
        raise error(f"{path}: {what} of {_mb(size)} exceeds the limit of {_mb(limit)}")


def read_text(path: Path | str, limit: int, what: str = "file",
              error: type[Exception] = LimitExceeded, label: str | None = None) -> str:
    """The UTF-8 text of ``path`` (a leading byte-order mark dropped) if it has at most
    ``limit`` bytes; never reads more than ``limit`` + 1 bytes (a sparse or growing file cannot
    make it read more).  Messages start with ``label`` (default: the path)."""
    label = str(path) if label is None else label
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as exc:
        raise error(f"{label}: cannot read: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise error(f"{label}: {what} larger than the limit of {_mb(limit)}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{label}: not UTF-8 text (byte {exc.start})") from None


def load_yaml(path: Path | str, error: type[Exception] = LimitExceeded, *,
              text: str | None = None) -> Any:
    """``yaml.safe_load`` of the file at ``path`` (or of ``text`` read from it) within
    :data:`YAML_MAX_BYTES` and :data:`YAML_MAX_NODES` (aliases expanded; a recursive document is
    refused).  Raises ``error`` for a file beyond a limit or that is not YAML."""
    import yaml

    if text is None:
        text = read_text(path, YAML_MAX_BYTES, "YAML file", error)
    elif len(text) > YAML_MAX_BYTES:
        raise error(f"{path}: YAML text larger than the limit of {_mb(YAML_MAX_BYTES)}")
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        data = yaml.load(text, Loader=loader)  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise error(f"{path}: YAML nested too deeply") from None
    if _expanded_nodes(data, path, error) > YAML_MAX_NODES:
        raise error(f"{path}: YAML document of more than {YAML_MAX_NODES} nodes (aliases "
                    "expanded); refused")
    return data


def _expanded_nodes(data: Any, path: Path | str, error: type[Exception]) -> int:
    """Nodes of ``data`` with every shared (aliased) object counted each time it is referenced;
    linear in the distinct objects (sizes memoised by identity)."""
    sizes: dict[int, int] = {}
    on_path: set[int] = set()

    def size(obj: Any) -> int:
        if not isinstance(obj, (list, dict)):
            return 1
        key = id(obj)
        if key in sizes:
            return sizes[key]
        if key in on_path:
            raise error(f"{path}: recursive YAML (an alias inside its own anchor); refused")
        on_path.add(key)
        items = obj.items() if isinstance(obj, dict) else ((None, v) for v in obj)
        total = 1
        for k, v in items:
            total += size(v) + (k is not None)
            if total > YAML_MAX_NODES:
                break
        on_path.discard(key)
        sizes[key] = total
        return total

    try:
        return size(data)
    except RecursionError:
        raise error(f"{path}: YAML nested too deeply") from None


def decompressed_pieces(data: bytes | memoryview, compression: str, declared: int,
                        where: str, error: type[Exception] = LimitExceeded,
                        deadline: Deadline | None = None) -> Iterator[bytes]:
    """The decompressed bytes of one MCAP chunk in pieces of at most :data:`DECOMPRESS_PIECE`,
    checked against its ``declared`` uncompressed size: before (``declared`` at most
    :data:`MCAP_MAX_CHUNK_BYTES`) and while decompressing (no byte beyond ``declared`` is
    produced; fewer is an error at the end).  ``compression``: ``""``, ``"zstd"`` or ``"lz4"``."""
    check_size(where, declared, MCAP_MAX_CHUNK_BYTES, "declared uncompressed chunk", error)
    produced = 0
    for piece in _pieces(data, compression, declared + 1, where, error):
        produced += len(piece)
        if produced > declared:
            raise error(f"{where}: chunk inflates beyond its declared {declared} bytes "
                        "(a lying or bomb chunk); refused")
        if deadline is not None:
            deadline.check()
        yield piece
    if produced != declared:
        raise error(f"{where}: chunk holds {produced} bytes, declares {declared}")


def _pieces(data: bytes | memoryview, compression: str, most: int, where: str,
            error: type[Exception]) -> Iterator[bytes]:
    """Decompressed pieces, at most ``most`` bytes in all (then the caller has seen enough)."""
    if compression == "":
        yield bytes(data[:most])
        return
    import lz4.frame
    import zstandard

    try:
        if compression == "zstd":
            reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data),
                                                                read_across_frames=True)
            while most > 0 and (piece := reader.read(min(DECOMPRESS_PIECE, most))):
                most -= len(piece)
                yield piece
        elif compression == "lz4":
            inflater = lz4.frame.LZ4FrameDecompressor()
            piece = inflater.decompress(bytes(data), max_length=min(DECOMPRESS_PIECE, most))
            while piece:
                most -= len(piece)
                yield piece
                if most <= 0 or inflater.eof or inflater.needs_input:
                    break
                piece = inflater.decompress(b"", max_length=min(DECOMPRESS_PIECE, most))
        else:
            raise error(f"{where}: unsupported chunk compression {compression!r}")
    except (zstandard.ZstdError, RuntimeError, OSError) as exc:  # lz4: RuntimeError
        raise error(f"{where}: corrupt {compression} data: {exc}") from None


def params_files(args: Sequence[str]) -> list[str]:
    """The files a node's command line hands rcl with ``--params-file PATH`` (after
    ``--ros-args``), in order."""
    found, ros = [], False
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            ros = True
        elif arg == "--":
            ros = False
        elif ros and arg == "--params-file" and i + 1 < len(args):
            found.append(args[i + 1])
    return found

