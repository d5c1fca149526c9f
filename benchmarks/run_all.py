"""Run every ``benchmarks/bench_*.py`` and write BENCHMARKS.md from what they print.

Each benchmark measures our method and its baseline side by side in the same run and prints a
Markdown section; this script runs them one after another (never in parallel: the machine is
shared) and collects the sections, with the machine and load they were measured on.

Usage: ``.venv/bin/python benchmarks/run_all.py [--only NAME …]`` (``make bench``).
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import datetime as dt
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

TITLES = {
    "freqresp": "Exact frequency response: recursion vs nodal solves",
    "simulation": "Time-domain simulation: exact discretisation vs solve_ivp",
    "grunwald": "Grünwald–Letnikov: FFT vs direct sum",
    "identification": "Identification: the fit against the fit it replaced, and Levy / Vinagre",
    "measured": "Identification on measured data",
    "walker": "Walker simulation speed",
    "graph": "End-to-end ROS graph",
    "localization": "Localisation and the order bootstrap",
    "recorder": "Recorder: loss under load and capacity",
    "load": "The graph under load: a saturated machine, many formations",
    "excitation": "Detection delay by kind of excitation",
    "capacity": "Fleet capacity: formation hosts, discovery server",
    "hosts": "Across hosts: network namespaces, a host unplugged, capacity",
    "estimate": "CPU per estimate on the demo tree: all bootstrap replicates at once",
    "executor": "Executors: EventsExecutor vs SingleThreadedExecutor",
    "fleet": "fleet_monitor at 100 and 1000 formations",
    "limits": "Hostile files: bounded readers",
    "startup": "Node start-up: CPU to import and to the first publish",
    "stop": "Stopping: SIGINT to exit, idle and under load, against the old stop path",
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, help="benchmark names (bench_NAME.py)")
    parser.add_argument("--out", default=str(ROOT / "BENCHMARKS.md"))
    args = parser.parse_args()
    scripts = sorted(HERE.glob("bench_*.py"))
    selected = [s for s in scripts
                if not args.only or s.stem.removeprefix("bench_") in args.only]
    results = HERE / "results"
    results.mkdir(exist_ok=True)
    for script in selected:
        name = script.stem.removeprefix("bench_")
        print(f"[bench] {name} …", file=sys.stderr, flush=True)
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                              cwd=ROOT)
        took = time.perf_counter() - start
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            body = (f"**failed** (exit {proc.returncode}) on {dt.datetime.now():%Y-%m-%d %H:%M}"
                    f" — see `benchmarks/{script.name}`.")
        else:
            body = (f"`benchmarks/{script.name}` ({took:.0f} s, "
                    f"{dt.datetime.now():%Y-%m-%d %H:%M}, load average "
                    f"{os.getloadavg()[0]:.1f}, BLAS threads "
                    f"{os.environ.get('OPENBLAS_NUM_THREADS')})\n\n{proc.stdout.strip()}")
        (results / f"{name}.md").write_text(body + "\n")
    # BENCHMARKS.md from every section on disk, so --only refreshes some and keeps the rest
    sections = []
    for script in scripts:
        name = script.stem.removeprefix("bench_")
        section = results / f"{name}.md"
        if section.exists():
            sections.append(f"## {TITLES.get(name, name)}\n\n{section.read_text().strip()}\n")
    header = (
        "# Benchmarks\n\n"
        "Every figure is a ratio against a baseline measured side by side in the same run "
        "(`make bench` regenerates this file; raw numbers in `benchmarks/results/*.json`).\n"
        f"Measured on {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; each section says when and at what load (the machine is "
        "shared: absolute times are noisy, ratios less so).\n")
    Path(args.out).write_text(header + "\n" + "\n".join(sections))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
