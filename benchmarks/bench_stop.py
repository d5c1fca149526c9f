"""Stopping: SIGINT to exit of every node of a formation, idle and under load, this code against
the code of an older commit.

A formation (recorder, network_sim, identifier, sweep_excitation) runs the coverage tree of
``test/data/coverage_small.yaml`` made heavy, as in ``test/nodes/test_stop_under_load.py``:
blocks of 100 000 samples as fast as the simulator answers and 3000 bootstrap replicates per
fit, so when SIGINT comes network_sim is simulating a huge block and the identifier ingesting
one or fitting. ``--loops`` busy-loop processes (``python -c 'while True: pass'``, started
before the formation and killed after it) load the machine: 0 (idle), 2 (the test's load) and
20 (a load of 20 and more on 2 cores). Every node gets SIGINT at once; measured per
node: the seconds until the process is gone (a waiting thread per process), its exit status,
and, from the phase marks of ``benchmarks/_stop_phases.py`` (the node module run under a
wrapper that only marks the functions it calls), the seconds until the signal handler ran, the
node was destroyed, rclpy was shut down, and the interpreter's finalisation began.

The baseline is the same formation from ``git archive --baseline`` (default: the commit before
the stop path was reworked), run from a temporary directory on ``PYTHONPATH``, alternating with
this code run by run, in the same conditions. ``ros2 launch`` would send SIGTERM to a node still
running 5 s after SIGINT; the table counts those.

Uses ``ROS_DOMAIN_ID`` from the environment, else 200 + pid mod 33; localhost discovery.
Prints a Markdown section, writes ``benchmarks/results/stop.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
from io import BytesIO
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_results  # noqa: E402
from _graph import graph_env  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PHASES = Path(__file__).resolve().parent / "_stop_phases.py"
NODES = ("recorder", "network_sim", "identifier", "sweep_excitation")
LAUNCH_SIGTERM_TIMEOUT = 5.0
BASELINE = "4e7cae9"
"""The last commit before the stop path was reworked (the close that ends the process)."""


def heavy_params(out: Path) -> Path:
    """``coverage_small.yaml`` with huge blocks, no pacing and heavy fits."""
    text = (ROOT / "test" / "data" / "coverage_small.yaml").read_text()
    for small, big in (("block_size: 250", "block_size: 100000"),
                       ("real_time_factor: 10.0", "real_time_factor: 0.0"),
                       ("bootstrap_samples: 30", "bootstrap_samples: 3000")):
        text = text.replace(small, big)
    path = out / "heavy.yaml"
    path.write_text(text)
    return path


def checkout(commit: str, out: Path) -> Path:
    """``fracmon_ros`` as of ``commit`` in ``out`` (for ``PYTHONPATH``)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "fracmon_ros"],
                             check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(out, filter="data")
    return out


class Node:
    """A node process whose stderr lines and exit time are collected."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], cwd: Path) -> None:
        self.name = name
        self.lines: list[str] = []
        self.ended: float | None = None
        self.popen = subprocess.Popen(argv, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.PIPE, text=True)
        threading.Thread(target=self._pump, daemon=True).start()
        threading.Thread(target=self._wait, daemon=True).start()

    def _pump(self) -> None:
        for line in self.popen.stderr:
            self.lines.append(line.rstrip("\n"))

    def _wait(self) -> None:
        self.popen.wait()
        self.ended = time.time()

    def saw(self, text: str) -> bool:
        return any(text in line for line in list(self.lines))

    def marks(self) -> dict[str, float]:
        """First wall time of each phase mark."""
        out: dict[str, float] = {}
        for line in list(self.lines):
            if line.startswith("STOP "):
                _, stamp, phase = line.split(" ", 2)
                out.setdefault(phase, float(stamp))
        return out


def procs_running() -> int:
    with open("/proc/stat") as handle:
        for line in handle:
            if line.startswith("procs_running"):
                return int(line.split()[1])
    return -1


def one_stop(code: Path, loops: int, env: dict[str, str], params: Path, tmp: Path,
             namespace: str) -> dict:
    """Start the formation from ``code`` beside ``loops`` busy loops, SIGINT it while it works;
    per node the stop's figures."""
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(loops)]
    bag = tmp / f"bag{namespace.strip('/')}"
    extra = {"recorder": ["-p", f"output:={bag}"],
             "sweep_excitation": ["--params-file", str(params), "-p", "min_subscribers:=2",
                                  "-p", "min_response_subscribers:=2"]}
    run_env = {**env, "PYTHONPATH": str(code)}
    nodes: dict[str, Node] = {}
    try:
        for name in NODES:
            args = extra.get(name, ["--params-file", str(params)])
            nodes[name] = Node(name, [sys.executable, str(PHASES), name, "--ros-args", "-r",
                                      f"__ns:={namespace}", *args], run_env, tmp)
        deadline = time.monotonic() + 300
        while not nodes["sweep_excitation"].saw("excitation started"):
            if time.monotonic() > deadline or any(n.popen.poll() is not None
                                                  for n in nodes.values()):
                raise RuntimeError("the formation did not start:\n" + "\n".join(
                    f"{n.name}: {n.lines[-5:]}" for n in nodes.values()))
            time.sleep(0.2)
        time.sleep(5.0)  # huge blocks simulated and ingested, windows fitted
        load, running = os.getloadavg()[0], procs_running()
        start = time.time()
        for node in nodes.values():
            node.popen.send_signal(signal.SIGINT)
        limit = time.monotonic() + 30.0
        while any(n.ended is None for n in nodes.values()) and time.monotonic() < limit:
            time.sleep(0.05)
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()
        for node in nodes.values():
            if node.popen.poll() is None:
                node.popen.kill()
                node.popen.wait()
    out = {"load": load, "procs_running": running, "nodes": {}}
    for name, node in nodes.items():
        marks = node.marks()
        total = None if node.ended is None else node.ended - start
        out["nodes"][name] = {
            "seconds": total,
            "status": node.popen.returncode,
            "cancelled": node.saw("is cancelled") or node.saw("is abandoned"),
            **{phase: marks[phase] - start for phase in
               ("signal", "destroy>", "destroy<", "shutdown<", "finalise", "os._exit")
               if phase in marks},
        }
    return out


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def table(runs: list[dict], loops: list[int]) -> str:
    """Per node kind and condition: median (max) SIGINT -> exit, this code and baseline."""
    lines = ["| node | busy loops | load (procs running) | this code: exit s, median (max) "
             "| baseline: exit s, median (max) | ratio of medians | > 5 s (launch's SIGTERM), "
             "this / baseline |", "|---|---:|---|---|---|---:|---|"]
    for count in loops:
        mine = [r for r in runs if r["loops"] == count and r["code"] == "this"]
        base = [r for r in runs if r["loops"] == count and r["code"] == "baseline"]
        loads = ", ".join(f"{r['load']:.0f} ({r['procs_running']})" for r in mine + base)
        for name in NODES:
            def cells(group: list[dict], name: str = name) -> tuple[str, float, int]:
                secs = [r["nodes"][name]["seconds"] for r in group]
                done = [s for s in secs if s is not None]
                late = sum(1 for s in secs if s is None or s > LAUNCH_SIGTERM_TIMEOUT)
                if not done:
                    return "> 30", float("nan"), late
                text = f"{_median(done):.2f} ({max(done):.2f})"
                return text + (" + not ended" if len(done) < len(secs) else ""), \
                    _median(done), late
            a, ma, la = cells(mine)
            b, mb, lb = cells(base)
            ratio = ma / mb if mb == mb and mb > 0 else float("nan")
            lines.append(f"| {name} | {count} | {loads} | {a} | {b} | {ratio:.2f} | "
                         f"{la} / {lb} of {len(mine)} / {len(base)} |")
    return "\n".join(lines)


def phases(runs: list[dict], count: int) -> str:
    """Where the time goes: median seconds after SIGINT of each phase, per node and code."""
    cols = ("signal", "destroy>", "destroy<", "shutdown<", "finalise", "seconds")
    lines = [f"Phases at {count} busy loops (median seconds after SIGINT; finalisation: the "
             "interpreter's exit began, which this code skips — and so did the baseline when a "
             "worker's job was left running: then –):", "",
             "| node | code | handler ran | destroy_node begins | destroy_node done | "
             "rclpy shut down | finalisation begins | process gone |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for name in NODES:
        for code in ("this", "baseline"):
            group = [r["nodes"][name] for r in runs if r["loops"] == count and r["code"] == code]
            row = []
            for col in cols:
                values = [g[col] for g in group if g.get(col) is not None]
                row.append(f"{_median(values):.2f}" if values else "–")
            lines.append(f"| {name} | {code} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loops", type=int, nargs="*", default=[0, 2, 20],
                        help="busy-loop processes per condition (default 0 2 20)")
    parser.add_argument("--repeats", type=int, default=2, help="runs per code and condition")
    parser.add_argument("--baseline", default=BASELINE, help="commit of the baseline code")
    args = parser.parse_args()
    env = graph_env(200 + os.getpid() % 33)
    t0 = time.time()
    runs: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="bench_stop_") as tmpdir:
        tmp = Path(tmpdir)
        params = heavy_params(tmp)
        codes = {"this": ROOT, "baseline": checkout(args.baseline, tmp / "baseline")}
        k = 0
        for count in args.loops:
            for _ in range(args.repeats):
                for code, path in codes.items():
                    k += 1
                    result = one_stop(path, count, env, params, tmp, f"/stop{k}")
                    runs.append({"code": code, "loops": count, **result})
                    print(f"[stop] {code} loops {count}: " + ", ".join(
                        f"{n} {v['seconds']:.2f}" if v["seconds"] is not None else f"{n} -"
                        for n, v in result["nodes"].items()), file=sys.stderr, flush=True)
    write_results("stop", {"baseline": args.baseline, "repeats": args.repeats, "runs": runs,
                           "seconds": time.time() - t0})
    print(f"SIGINT to every node of a formation at work (blocks of 100 000 samples as fast as "
          f"the simulator answers, 3000-replicate fits), until each process is gone; this code "
          f"against `{args.baseline}` (before the rework), alternating, {args.repeats} runs "
          f"each per condition; load: the 1-minute load average at the SIGINT (processes "
          f"running then).\n")
    print(table(runs, args.loops))
    print()
    print(phases(runs, max(args.loops)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
