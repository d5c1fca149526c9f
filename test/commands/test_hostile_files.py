"""Every reader bounded: hostile CSV, YAML and MCAP files, generated here and small
on disk (sparse files, zstd RLE bombs), end with one line naming the file and the limit, exit
status 2, in a child process whose address space is limited to ``PEAK_MEMORY_BOUND``
(``RLIMIT_AS``); ``bag recover`` keeps the good chunks and never raises."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fracmon_ros import limits
from fracmon_ros.limits import PEAK_MEMORY_BOUND, LimitExceeded

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "helpers"))
import hostile_mcap as h  # noqa: E402

_CHILD = """
import os, resource, sys
resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
from fracmon_ros.cli import main
rc = main(sys.argv[1:])
sys.stderr.write("maxrss_kib %d\\n" % resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
sys.exit(rc)
"""


def fracmon_limited(*args: str, timeout: float = 60.0) -> tuple[int, list[str], float]:
    """(exit status, stderr lines without the memory line, then the stdout lines, peak RSS in
    MiB) of ``fracmon args`` in a child under ``RLIMIT_AS = PEAK_MEMORY_BOUND``."""
    proc = subprocess.run([sys.executable, "-c", _CHILD.format(limit=PEAK_MEMORY_BOUND),
                           *map(str, args)], capture_output=True, text=True, timeout=timeout,
                          env={"OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})
    lines = proc.stderr.strip().splitlines()
    rss = [float(x.split()[1]) / 1024 for x in lines if x.startswith("maxrss_kib")]
    return proc.returncode, [x for x in lines if not x.startswith("maxrss_kib")] + \
        proc.stdout.splitlines(), rss[0] if rss else float("nan")


def refused(*args: str, expect: str) -> str:
    """Run ``fracmon args`` limited; it must exit 2 with one line containing ``expect``."""
    rc, lines, rss = fracmon_limited(*args)
    assert rc == 2 and len(lines) == 1 and expect in lines[0], (rc, lines)
    assert rss < PEAK_MEMORY_BOUND / 2**20, rss
    return lines[0]


# -- CSV ----------------------------------------------------------------------------------------

def test_sparse_2gb_csv_is_refused_by_its_size(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text("omega,real,imag\n")
    with path.open("r+b") as handle:
        handle.truncate(2 << 30)  # sparse: nothing written
    line = refused("identify", "--frf", path, expect=str(path))
    assert "larger than the limit of 8 MiB" in line


def test_csv_beyond_the_line_limit(tmp_path: Path) -> None:
    path = tmp_path / "lines.csv"
    path.write_text("omega,real,imag\n" + "#\n" * limits.CSV_MAX_LINES)
    line = refused("identify", "--frf", path, expect=str(path))
    assert f"more than {limits.CSV_MAX_LINES} lines" in line


def test_csv_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    from fracmon_ros.commands.analysis.frf_csv import read_frf_csv

    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbfomega,real,imag\r\n1.0,0.5,-0.25\r\n2.0,0.25,-0.5\r\n")
    data = read_frf_csv(path)
    omega, response = data.omega, data.response
    assert data.coherence is None
    assert omega.tolist() == pytest.approx([1.0, 2.0], rel=1e-15)
    assert response[1] == pytest.approx(0.25 - 0.5j, rel=1e-15)


# -- YAML -----------------------------------------------------------------------------------------

def _bag_dir(tmp_path: Path, metadata: bytes | None) -> Path:
    bag = tmp_path / "bag"
    bag.mkdir()
    h.write_mcap(bag / "bag.mcap")
    if metadata is not None:
        (bag / "metadata.yaml").write_bytes(metadata)
    return bag


def test_sparse_100mb_metadata_yaml(tmp_path: Path) -> None:
    bag = _bag_dir(tmp_path, b"rosbag2_bagfile_information:\n")
    with (bag / "metadata.yaml").open("r+b") as handle:
        handle.truncate(100 << 20)
    line = refused("bag", "info", bag, expect=f"{bag}/metadata.yaml")
    assert "limit of 1 MiB" in line


def test_yaml_alias_bomb_is_refused(tmp_path: Path) -> None:
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"] + [
        f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    bomb = ("\n".join(levels) + "\nrosbag2_bagfile_information: {storage_identifier: mcap, "
            "relative_file_paths: [*a8], topics_with_message_count: []}\n").encode()
    assert len(bomb) < 2000  # 10**9 nodes expanded
    bag = _bag_dir(tmp_path, bomb)
    refused("bag", "info", bag, expect=f"more than {limits.YAML_MAX_NODES} nodes")
    with pytest.raises(LimitExceeded, match="recursive YAML"):
        limits.load_yaml("x.yaml", text="a: &a [*a]\n")


def test_params_file_beyond_limits_is_one_error(tmp_path: Path) -> None:
    from fracmon_ros.commands.demos.formations import read_params_file
    from fracmon_ros.core.errors import ConfigurationError

    path = tmp_path / "p.yaml"
    path.write_text("x: " + "y" * limits.YAML_MAX_BYTES)
    with pytest.raises(ConfigurationError, match=r"p.yaml: YAML file larger than the limit"):
        read_params_file(path)


@pytest.mark.parametrize("node", ["network_sim", "recorder"])
def test_node_refuses_a_params_file_beyond_limits_before_rcl_reads_it(tmp_path: Path,
                                                                       node: str) -> None:
    """A node's --params-file goes to rcl's C parser, which has no bound: the node reads it with
    the bounded YAML reader first, so a sparse 100 MB params file (or an alias bomb) is one line
    and exit 2, under the same address-space limit as the commands."""
    sparse = tmp_path / "huge.yaml"
    with sparse.open("wb") as f:
        f.write(b"/**:\n  ros__parameters:\n    seed: 1\n")
        f.truncate(100 << 20)
    code = (f"import resource, sys\nresource.setrlimit(resource.RLIMIT_AS, "
            f"({PEAK_MEMORY_BOUND}, {PEAK_MEMORY_BOUND}))\n"
            f"from fracmon_ros.nodes.{node} import main\nsys.exit(main())\n")
    for path, expect in ((sparse, "larger than the limit"),
                         (tmp_path / "missing.yaml", "missing.yaml")):
        proc = subprocess.run([sys.executable, "-c", code, "--ros-args", "--params-file",
                               str(path)], capture_output=True, text=True, timeout=60,
                              env={"OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, (proc.returncode, lines)
        assert ": error: --params-file " in lines[0] and expect in lines[0], lines[0]


# -- MCAP -----------------------------------------------------------------------------------------

BOMB = 4 << 30
"""What the zstd bombs inflate to (4 GiB, far beyond the child's address space)."""


@pytest.mark.slow  # three child processes per case
@pytest.mark.parametrize("name, hostile, expect", [
    ("zstd-bomb", lambda: h.chunk(h.message(5), compression="zstd",
                                  data=h.zstd_rle_bomb(BOMB), declared=100),
     "inflates beyond its declared 100 bytes"),
    ("zstd-declares-4gib", lambda: h.chunk(h.message(5), compression="zstd",
                                           data=h.zstd_rle_bomb(BOMB), declared=BOMB),
     "declared uncompressed chunk of 4 GiB exceeds the limit of 64 MiB"),
    ("zstd-inflates-past-60mib", lambda: h.chunk(h.message(5), compression="zstd",
                                                 data=h.zstd_rle_bomb(BOMB),
                                                 declared=60 << 20),
     "inflates beyond its declared 62914560 bytes"),
    ("lz4-lies", lambda: h.chunk(h.message(5), compression="lz4",
                                 data=h.lz4_bomb(128 << 20), declared=100),
     "inflates beyond its declared 100 bytes"),
    ("records-length-2-60", lambda: h.chunk(h.message(5), records_length=1 << 60),
     "records length 1152921504606846976 does not match"),
])
def test_hostile_chunk_refused_and_recovered_around(tmp_path: Path, name, hostile,
                                                    expect) -> None:
    path = h.write_mcap(tmp_path / f"{name}.mcap", hostile())
    assert path.stat().st_size < 2 << 20
    started = time.monotonic()
    line = refused("bag", "info", path, expect=expect)
    assert line.startswith(f"fracmon bag: error: {path}: chunk at byte "), line
    out = tmp_path / "recovered"
    rc, lines, rss = fracmon_limited("bag", "recover", path, "--output", out)
    assert rc == 0 and not any("Traceback" in x for x in lines), lines
    assert any(expect in x for x in lines), lines  # the left-out chunk is named
    assert rss < PEAK_MEMORY_BOUND / 2**20
    rc, lines, _ = fracmon_limited("bag", "info", out, "--json")
    assert rc == 0, lines
    assert time.monotonic() - started < 60  # generous: never a hang


@pytest.mark.slow  # a child that imports scipy
def test_identify_bag_refuses_a_bomb(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    h.write_mcap(bag / "bag.mcap", h.chunk(h.message(5), compression="zstd",
                                           data=h.zstd_rle_bomb(BOMB), declared=100))
    (bag / "metadata.yaml").write_text(json.dumps({"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "relative_file_paths": ["bag.mcap"],
        "topics_with_message_count": [], "message_count": 0}}))
    refused("identify", "--bag", bag, expect="inflates beyond its declared 100 bytes")


def test_oversized_record_in_a_sparse_file(tmp_path: Path) -> None:
    """A metadata record that says 100 MiB (present, sparse) is beyond the record limit."""
    path = tmp_path / "meta.mcap"
    body_len = 100 << 20
    head = h.MAGIC + h.record(0x01, b"\0" * 8)
    with path.open("wb") as handle:
        handle.write(head + bytes([0x0C]) + body_len.to_bytes(8, "little"))
        handle.seek(len(head) + 9 + body_len)
        handle.write(h.end())
    line = refused("bag", "info", path, expect="Metadata record at byte")
    assert "exceeds the limit of 64 MiB" in line


def test_good_compressed_chunks_still_read(tmp_path: Path) -> None:
    import lz4.frame
    import zstandard

    from fracmon_ros.bagio import inspect_bag

    recs = b"".join(h.message(i) for i in range(3, 7))
    path = h.write_mcap(tmp_path / "ok.mcap",
                        h.chunk(recs, compression="zstd",
                                data=zstandard.ZstdCompressor().compress(recs)),
                        h.chunk(recs, compression="lz4", data=lz4.frame.compress(recs)))
    assert inspect_bag(path).topic(h.TOPIC).count == 11


def test_deadline() -> None:
    deadline = limits.Deadline("slow.mcap", seconds=0.0)
    time.sleep(0.01)
    with pytest.raises(LimitExceeded, match="slow.mcap: reading took longer than the limit"):
        deadline.check()
