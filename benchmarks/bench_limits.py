"""Hostile files: what reading one costs with the bounded readers, against a good file and
against whole-chunk decompression (what rosbags and mcap do with a chunk).

Each case runs ``fracmon`` in a child process under ``RLIMIT_AS = PEAK_MEMORY_BOUND``
(:mod:`fracmon_ros.limits`) and reports its exit status, peak RSS and wall time next to the same
command on a good file of the same kind, measured in the same run.  The baseline column
decompresses the hostile chunk whole (``zstandard.decompress`` / ``lz4.frame.decompress``, as
the readers would) under the same limit.  The files are generated here (sparse files, zstd RLE
bombs) in a temporary directory.

Prints a Markdown section, writes ``benchmarks/results/limits.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "test" / "helpers"))
import hostile_mcap as h  # noqa: E402
from _common import write_results  # noqa: E402

from fracmon_ros.limits import PEAK_MEMORY_BOUND  # noqa: E402

_CHILD = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
from fracmon_ros.cli import main
rc = main(sys.argv[1:])
sys.stderr.write("maxrss_kib %d\\n" % resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
sys.exit(rc)
"""

_WHOLE = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
data = open(sys.argv[2], "rb").read()
try:
    if sys.argv[1] == "zstd":
        import zstandard
        out = zstandard.ZstdDecompressor().decompressobj().decompress(data)
    else:
        import lz4.frame
        out = lz4.frame.decompress(data)
    print("decompressed", len(out))
except (MemoryError, RuntimeError) as exc:  # lz4 reports a failed allocation as RuntimeError
    print(type(exc).__name__ + ": " + str(exc)[:40])
sys.stderr.write("maxrss_kib %d\\n" % resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def _run(code: str, *args: object) -> dict[str, object]:
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code.format(limit=PEAK_MEMORY_BOUND),
                           *map(str, args)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    took = time.perf_counter() - start
    lines = proc.stderr.strip().splitlines()
    rss = [int(x.split()[1]) / 1024 for x in lines if x.startswith("maxrss_kib")]
    said = [x for x in lines if not x.startswith("maxrss_kib")] + proc.stdout.splitlines()
    return {"rc": proc.returncode, "rss_mib": rss[0] if rss else float("nan"),
            "seconds": took, "said": said[-1] if said else ""}


def main() -> int:
    import zstandard

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        recs = b"".join(h.message(i) for i in range(3, 7))
        good = h.write_mcap(d / "good.mcap", h.chunk(
            recs, compression="zstd", data=zstandard.ZstdCompressor().compress(recs)))
        zbomb = h.zstd_rle_bomb(4 << 30)
        lbomb = h.lz4_bomb(128 << 20)
        (d / "zstd.bin").write_bytes(zbomb)
        (d / "lz4.bin").write_bytes(lbomb)
        cases = [
            ("zstd bomb: 129 KB inflating to 4 GiB, declares 100 B", "mcap", h.write_mcap(
                d / "zbomb.mcap", h.chunk(h.message(5), compression="zstd", data=zbomb,
                                          declared=100)), good, ("zstd", d / "zstd.bin")),
            ("zstd bomb declaring 60 MiB (within the limit), inflating to 4 GiB", "mcap",
             h.write_mcap(d / "z60.mcap", h.chunk(h.message(5), compression="zstd",
                                                  data=zbomb, declared=60 << 20)), good,
             ("zstd", d / "zstd.bin")),
            ("lz4 chunk: 0.5 MB inflating to 128 MiB, declares 100 B", "mcap", h.write_mcap(
                d / "lz4.mcap", h.chunk(h.message(5), compression="lz4", data=lbomb,
                                        declared=100)), good, ("lz4", d / "lz4.bin")),
        ]
        csv = d / "sparse.csv"
        csv.write_text("omega,real,imag\n")
        os.truncate(csv, 2 << 30)
        good_csv = d / "good.csv"
        good_csv.write_text("omega,real,imag\n" + "".join(
            f"{w},{1 / w},{-1 / w}\n" for w in range(1, 41)))
        bag = d / "bag"
        bag.mkdir()
        h.write_mcap(bag / "bag.mcap")
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n")
        os.truncate(bag / "metadata.yaml", 100 << 20)
        for name, _kind, path, base, whole in cases:
            rows.append({"case": name, "command": "bag info",
                         "hostile": _run(_CHILD, "bag", "info", path),
                         "good": _run(_CHILD, "bag", "info", base),
                         "whole": _run(_WHOLE, *whole)})
        rows.append({"case": "sparse 2 GB CSV", "command": "identify --frf",
                     "hostile": _run(_CHILD, "identify", "--frf", csv),
                     "good": _run(_CHILD, "identify", "--frf", good_csv), "whole": None})
        rows.append({"case": "sparse 100 MB metadata.yaml", "command": "bag info",
                     "hostile": _run(_CHILD, "bag", "info", bag),
                     "good": _run(_CHILD, "bag", "info", good), "whole": None})
    load = os.getloadavg()[0]
    print(f"Each command in a child process under RLIMIT_AS = {PEAK_MEMORY_BOUND >> 20} MiB "
          "(`fracmon_ros/limits.py`); the files generated (sparse, zstd RLE bombs).\n")
    print("| file | command | exit | peak RSS (MiB) | wall (s) | same command, good file: "
          "peak RSS (MiB), wall (s) | whole-chunk decompression, same limit |")
    print("|---|---|---:|---:|---:|---:|---|")
    for r in rows:
        hh, g, w = r["hostile"], r["good"], r["whole"]
        whole = "—" if w is None else f"{w['said']} (peak RSS {w['rss_mib']:.0f} MiB)"
        print(f"| {r['case']} | {r['command']} | {hh['rc']} | {hh['rss_mib']:.0f} | "
              f"{hh['seconds']:.1f} | {g['rss_mib']:.0f}, {g['seconds']:.1f} | {whole} |")
    print("\nExit 2 is the one-line refusal naming the file and the limit (e.g. "
          f"`{rows[0]['hostile']['said']}`).")
    write_results("limits", {"rows": rows, "load": load, "limit": PEAK_MEMORY_BOUND})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
