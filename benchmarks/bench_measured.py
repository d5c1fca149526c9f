"""Benchmark: identification on measured data — our default fit against impedance.py's best
constant-phase-element circuit, on real measured spectra (``benchmarks/data/measured``).

Ours: ``identify_frf`` at its defaults (numerator orders chosen by BIC, robust line weights),
exactly what ``fracmon identify --frf FILE`` runs, on the points its CSV reader returns.  The
peer: ``benchmarks/peer_impedance.py`` — impedance.py's ``R0-p(R1,CPE1)`` and
``R0-p(R1,CPE1)-p(R2,CPE2)`` from multi-start guesses, the better of the two — run in a
scratch virtual environment (``$TMPDIR/fracmon-peer-venv``, outside the repository, created
with ``--system-site-packages`` and ``pip install impedance pandas`` when missing; impedance.py
is not a dependency of fracmon_ros).  Same lines for both; error = relative RMS complex error
``√(mean |F − G|² / |G|²)``.  Goal: ours ≤ 1.1× the peer's error on every spectrum, each of our
fits < 2 s CPU on one core.

Usage: ``.venv/bin/python benchmarks/bench_measured.py [--peer-json FILE]`` — prints a markdown
table and writes ``benchmarks/results/measured.json``.  ``--peer-json`` takes the peer's output
(JSON lines) of an earlier run of ``peer_impedance.py`` on the same files instead of running it
(its multi-start fits take minutes of CPU; the table says so, and lists only files it has).
``benchmarks/results/peer_impedance.jsonl`` is such an output for every committed spectrum.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_results  # noqa: E402

from fracmon_ros.blas import blas_threads  # noqa: E402
from fracmon_ros.commands.analysis.frf_csv import read_frf_csv  # noqa: E402
from fracmon_ros.core.identification.frf_fit import identify_frf  # noqa: E402

HERE = Path(__file__).resolve().parent
DATA = HERE / "data" / "measured"
PEER_VENV = Path(tempfile.gettempdir()) / "fracmon-peer-venv"
TARGET_RATIO = 1.1


def relative_rms(model: np.ndarray, data: np.ndarray) -> float:
    """``√(mean |F − G|² / |G|²)``."""
    return float(np.sqrt(np.mean(np.abs(model - data) ** 2 / np.abs(data) ** 2)))


def peer_python() -> Path:
    """The scratch venv's python with impedance.py importable (created on first use)."""
    python = PEER_VENV / "bin" / "python"
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(PEER_VENV)],
                       check=True)
    probe = subprocess.run([str(python), "-c", "import impedance, pandas"], capture_output=True)
    if probe.returncode != 0:
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", "impedance", "pandas"],
                       check=True)
    return python


def peer_version(python: Path) -> str:
    return subprocess.run([str(python), "-c", "import impedance; print(impedance.__version__)"],
                          capture_output=True, text=True, check=True).stdout.strip()


def ours(path: Path) -> dict:
    data = read_frf_csv(path)
    start = time.process_time()
    fit = identify_frf(data.omega, data.response, coherence=data.coherence)
    cpu = time.process_time() - start
    chosen = fit.extra["structure"]["chosen"]
    return {"rel_rms": relative_rms(fit.evaluate(fit.frequencies), fit.response), "J": fit.J,
            "cpu_s": cpu, "numerator_orders": chosen["numerator_orders"],
            "terms": chosen["terms"], "lines": int(fit.frequencies.size),
            "down_weighted": len(fit.extra.get("down_weighted", [])),
            "band_hz": [float(fit.frequencies[0] / (2 * np.pi)),
                        float(fit.frequencies[-1] / (2 * np.pi))]}


def peer_j(path: Path, circuit: str, params: list[float], python: Path) -> float:
    """J (eq. 4.2) of the peer's circuit, evaluated in the peer's venv."""
    code = ("import sys, json, numpy as np\n"
            "from impedance.models.circuits import CustomCircuit\n"
            "d = np.loadtxt(sys.argv[1], delimiter=',', skiprows=1)\n"
            "c = CustomCircuit(sys.argv[2], initial_guess=json.loads(sys.argv[3]))\n"
            "z = d[:, 1] + 1j * d[:, 2]\n"
            "print(float(np.sum(np.abs(c.predict(d[:, 0], use_initial=True) - z) / np.abs(z))))")
    out = subprocess.run([str(python), "-c", code, str(path), circuit, json.dumps(params)],
                         capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--peer-json", default=None, help="peer_impedance.py output to reuse")
    args = parser.parse_args()
    files = sorted(DATA.glob("*.csv"))
    python = peer_python()
    t0 = time.time()
    mine = {p.name: ours(p) for p in files}
    if args.peer_json:
        peer_lines = Path(args.peer_json).read_text()
    else:
        peer_lines = subprocess.run(
            [str(python), str(HERE / "peer_impedance.py"), *map(str, files)], check=True,
            capture_output=True, text=True,
            env=os.environ | {"PYTHONWARNINGS": "ignore"}).stdout
    peer_by_name = {Path(r["file"]).name: r["circuits"]
                    for r in map(json.loads, peer_lines.splitlines()) if r}
    rows = []
    for path in files:
        a = mine[path.name]
        if path.name not in peer_by_name:  # a partial --peer-json: ours only
            rows.append({"file": path.name, "ours": a, "peer": None, "ratio": None})
            continue
        circuits = peer_by_name[path.name]
        name, best = min(circuits.items(), key=lambda kv: kv[1]["rel_rms"])
        peer = {"circuit": name, "rel_rms": best["rel_rms"], "parameters": best["parameters"],
                "cpu_s": sum(c["cpu_s"] for c in circuits.values()),
                "J": peer_j(path, name, best["parameters"], python)}
        rows.append({"file": path.name, "ours": a, "peer": peer,
                     "ratio": a["rel_rms"] / peer["rel_rms"]})
    load = os.getloadavg()[0]
    threads = blas_threads()
    peer_source = f"from {Path(args.peer_json).name}, an earlier run" if args.peer_json \
        else "run here"
    print(f"`benchmarks/bench_measured.py` ({time.time() - t0:.0f} s, "
          f"{time.strftime('%Y-%m-%d %H:%M')}, load average {load:.1f}, BLAS threads "
          f"{threads['OPENBLAS_NUM_THREADS']} (OPENBLAS_NUM_THREADS), impedance.py "
          f"{peer_version(python)}; peer {peer_source})\n")
    print("| spectrum | lines | band Hz | ours rel. RMS | ours J | numerator orders | terms | "
          "down-weighted | ours CPU s | peer circuit | peer rel. RMS | peer J | peer CPU s "
          "(all starts) | ours / peer |")
    print("|---|---:|---|---:|---:|---|---:|---:|---:|---|---:|---:|---:|---:|")
    for r in rows:
        a, p = r["ours"], r["peer"]
        top = a["numerator_orders"][-1]
        theirs = "| not run | | | | |" if p is None else \
            (f"| {p['circuit']} | {p['rel_rms']:.4g} | {p['J']:.4g} | {p['cpu_s']:.1f} | "
             f"{r['ratio']:.2f} |")
        print(f"| {r['file'].removesuffix('.csv')} | {a['lines']} | {a['band_hz'][0]:.3g}…"
              f"{a['band_hz'][1]:.3g} | {a['rel_rms']:.4g} | {a['J']:.4g} | 0…{top:.3g} | "
              f"{a['terms']} | {a['down_weighted']} | {a['cpu_s']:.2f} {theirs}")
    compared = [r for r in rows if r["peer"] is not None]
    slowest = max(r["ours"]["cpu_s"] for r in rows)
    passed = sum(r["ratio"] <= TARGET_RATIO for r in compared)
    worst = max(compared, key=lambda r: r["ratio"], default=None)
    worst_text = f" (worst {worst['ratio']:.2f}×, {worst['file']})" if worst else ""
    print(f"\nOurs ≤ {TARGET_RATIO}× the peer's error on {passed} of {len(compared)} spectra "
          f"compared{worst_text}, {len(rows) - len(compared)} without a peer result; slowest "
          f"fit {slowest:.2f} s CPU.  Sources and licences: "
          "`benchmarks/data/measured/README.md`.")
    write_results("measured", {"rows": rows, "load_average": load, "threads": threads})


if __name__ == "__main__":
    main()
