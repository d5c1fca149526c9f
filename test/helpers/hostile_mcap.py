"""Hand-built MCAP files for the hostile-input tests: small on disk, hostile in content.

Records are written with ``struct`` from the MCAP specification (opcode u8, length u64, body),
so a test can make any field lie: a chunk whose zstd data inflates to GiB (RLE blocks, 4 bytes
per 128 KiB), a chunk that declares 100 bytes, a records-length of 2**60.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

MAGIC = b"\x89MCAP0\r\n"
TOPIC = "/chatter"


def _str(text: str) -> bytes:
    data = text.encode()
    return struct.pack("<I", len(data)) + data


def record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def schema_and_channel() -> bytes:
    """Schema 1 (std_msgs/msg/String) and channel 1 on /chatter, as records."""
    schema = record(0x03, struct.pack("<H", 1) + _str("std_msgs/msg/String") + _str("ros2msg")
                    + _str("string data"))
    metadata = _str("offered_qos_profiles") + _str("")
    channel = record(0x04, struct.pack("<HH", 1, 1) + _str(TOPIC) + _str("cdr")
                     + struct.pack("<I", len(metadata)) + metadata)
    return schema + channel


def message(index: int) -> bytes:
    """A std_msgs/String message record (CDR) at log time ``index`` s."""
    text = f"hello {index}".encode() + b"\0"
    cdr = b"\x00\x01\x00\x00" + struct.pack("<I", len(text)) + text
    t = (index + 1) * 10**9
    return record(0x05, struct.pack("<HIQQ", 1, index, t, t) + cdr)


def chunk(records: bytes, *, compression: str = "", data: bytes | None = None,
          declared: int | None = None, records_length: int | None = None,
          crc: bool = True) -> bytes:
    """A chunk record holding ``records`` (compressed ``data`` if given), with its declared
    uncompressed size and records-length overridable (a liar)."""
    data = records if data is None else data
    declared = len(records) if declared is None else declared
    length = len(data) if records_length is None else records_length
    body = (struct.pack("<QQQI", 10**9, 10**12, declared, zlib.crc32(records) if crc else 0)
            + _str(compression) + struct.pack("<Q", length) + data)
    return record(0x06, body)


def zstd_rle_bomb(total: int) -> bytes:
    """A zstd frame of RLE blocks (no content size) inflating to ``total`` zero bytes."""
    out = bytearray(struct.pack("<I", 0xFD2FB528) + bytes([0x00, 0x38]))  # window 128 KiB
    block = 1 << 17
    left = total
    while left > 0:
        size = min(block, left)
        left -= size
        header = (int(left == 0)) | (1 << 1) | (size << 3)
        out += struct.pack("<I", header)[:3] + b"\0"
    return bytes(out)


def lz4_bomb(total: int) -> bytes:
    """An lz4 frame of ``total`` zero bytes (about 250:1), compressed in pieces."""
    import lz4.frame

    piece = bytes(1 << 20)
    compressor = lz4.frame.LZ4FrameCompressor()
    out = [compressor.begin()]
    for _ in range(total // len(piece)):
        out.append(compressor.compress(piece))
    out.append(compressor.flush())
    return b"".join(out)


def end() -> bytes:
    """DataEnd, a footer without summary, the closing magic."""
    return record(0x0F, struct.pack("<I", 0)) + record(0x02, struct.pack("<QQI", 0, 0, 0)) + MAGIC


def write_mcap(path: Path, *chunks: bytes, good: int = 3) -> Path:
    """An MCAP file: header, a good chunk (schema, channel, ``good`` messages), then
    ``chunks``, then the end records."""
    header = record(0x01, _str("ros2") + _str("test"))
    first = chunk(schema_and_channel() + b"".join(message(i) for i in range(good)))
    path.write_bytes(MAGIC + header + first + b"".join(chunks) + end())
    return path
