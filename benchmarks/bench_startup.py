"""Benchmark: CPU a node process spends starting up, this code against a baseline commit's, side
by side in one run.

Every node of the graph is a process (or a formation host's node), and the test suite starts
hundreds of them: what a process pays before it does anything is paid hundreds of times.  Two
figures per kind, both CPU seconds (user + system) of the child process:

* **import** — ``python -c "import fracmon_ros.nodes.<kind>"`` from start to exit (the
  interpreter's own start-up and exit included; the ``floor`` row is
  ``import rclpy.node, fracmon_msgs.msg``, what every node needs whatever the code does);
  for the ``fracmon`` command: ``fracmon <command> --help`` (the sub-command's module and
  its parser);
* **first publish** — the node started alone with default parameters in its own namespace;
  its CPU (``/proc/<pid>/stat``) when its first ``/diagnostics`` status reaches a subscriber in
  this process, and the wall time to then.  The reporter's timer fires 1 s after the node is
  built, so both include about 1 s of idle spinning (the same for both codes).

The baseline is ``BASELINE_COMMIT``'s ``fracmon_ros/`` unpacked by ``git archive`` into a
temporary directory and put first on ``PYTHONPATH`` (children run from that directory, so the
worktree's own package is not found through the current directory); this code the same way
from the repository.  Runs alternate baseline / this code per kind and round, so that both see
the same machine load; the table gives the median of the rounds.

Usage: ``.venv/bin/python benchmarks/bench_startup.py [--rounds 5] [--publish-rounds 3]
[--base COMMIT] [--domain N]`` — prints a markdown table and writes
``benchmarks/results/startup.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse  # noqa: E402
import os  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
from _common import check_code, code_at, machine, write_results  # noqa: E402
from _graph import cpu_seconds, graph_env  # noqa: E402

BASELINE_COMMIT = "4e7cae9"
"""The code before the nodes' imports were trimmed."""

NODES = ("network_sim", "sweep_excitation", "recorder", "bag_player", "sensor_bridge",
         "fleet_monitor", "formation_host", "identifier")
COMMANDS = ("topic", "bag", "fleet", "demo", "identify")
PUBLISHERS = ("network_sim", "sweep_excitation", "recorder", "sensor_bridge", "fleet_monitor",
              "identifier")
"""Node kinds that report on /diagnostics when started alone with default parameters."""

FLOOR = "import rclpy.node, fracmon_msgs.msg"


def child_env(tree: Path, base: dict[str, str]) -> dict[str, str]:
    return {**base, "PYTHONPATH": str(tree)}


def run_cpu(code: str, env: dict[str, str], cwd: Path) -> float:
    """CPU seconds (user + system) of ``python -c code`` run to completion."""
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    if proc.returncode != 0:
        raise RuntimeError(f"{code!r} failed ({proc.returncode}): {err[-2000:]}")
    return usage.ru_utime + usage.ru_stime


def import_code(kind: str) -> str:
    if kind == "floor":
        return FLOOR
    if kind.startswith("fracmon "):
        command = kind.split()[1]
        return ("import sys; from fracmon_ros.cli import main\n"
                f"try:\n    main([{command!r}, '--help'])\nexcept SystemExit:\n    pass")
    return f"import fracmon_ros.nodes.{kind}"


class FirstStatus:
    """The first ``/diagnostics`` status of each namespace, seen by a node in this process."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("bench_startup_watch", start_parameter_services=False)
        self.waiting: dict[str, int] = {}  # namespace -> pid
        self.seen: dict[str, tuple[float, float]] = {}  # namespace -> (cpu, monotonic)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)

        def on_diag(msg: DiagnosticArray) -> None:
            now = time.monotonic()
            for st in msg.status:
                for ns, pid in list(self.waiting.items()):
                    if st.name.startswith(ns + "/") and ns not in self.seen:
                        self.seen[ns] = (cpu_seconds(pid), now)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos)

    def measure(self, kind: str, env: dict[str, str], cwd: Path, ns: str,
                timeout: float = 60.0) -> tuple[float, float]:
        """(CPU s, wall s) of node ``kind`` in namespace ``ns`` until its first status."""
        import rclpy

        argv = [sys.executable, "-m", f"fracmon_ros.nodes.{kind}", "--ros-args",
                "-r", f"__ns:={ns}"]
        if kind == "recorder":
            argv += ["-p", f"output:={cwd / ('bag' + ns.replace('/', '_'))}"]
        start = time.monotonic()
        proc = subprocess.Popen(argv, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        self.waiting[ns] = proc.pid
        try:
            while ns not in self.seen:
                if time.monotonic() - start > timeout or proc.poll() is not None:
                    raise RuntimeError(f"{kind} in {ns}: no /diagnostics status "
                                       f"(exit {proc.poll()})")
                rclpy.spin_once(self.node, timeout_sec=0.02)
        finally:
            del self.waiting[ns]
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        cpu, seen_at = self.seen[ns]
        return cpu, seen_at - start

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown()


def median(values: list[float]) -> float:
    v = sorted(values)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5, help="import runs per kind and code")
    ap.add_argument("--publish-rounds", type=int, default=3,
                    help="first-publish runs per kind and code (0: skip)")
    ap.add_argument("--base", default=BASELINE_COMMIT)
    ap.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: the "
                    "environment's, else 63)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    load_start = os.getloadavg()
    env = graph_env(63, args.domain)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    with tempfile.TemporaryDirectory(prefix="bench_startup_") as tmp:
        work = Path(tmp)
        trees = {args.base: code_at(args.base, work / "base"), "this code": REPO}
        envs = {name: child_env(tree, env) for name, tree in trees.items()}
        for name, tree in trees.items():
            check_code(tree, envs[name], work)
        kinds = ["floor", *NODES, *(f"fracmon {c}" for c in COMMANDS)]
        imports: dict[str, dict[str, list[float]]] = {k: {n: [] for n in trees} for k in kinds}
        for _ in range(args.rounds):
            for kind in kinds:
                for name in trees:
                    imports[kind][name].append(run_cpu(import_code(kind), envs[name], work))
        publish: dict[str, dict[str, list[tuple[float, float]]]] = {}
        if args.publish_rounds > 0:
            watch = FirstStatus()
            try:
                for r in range(args.publish_rounds):
                    for kind in PUBLISHERS:
                        for i, name in enumerate(trees):
                            ns = f"/bench_startup_{os.getpid()}_{kind}_{r}_{i}"
                            publish.setdefault(kind, {n: [] for n in trees})[name].append(
                                watch.measure(kind, envs[name], work, ns))
            finally:
                watch.close()
    names = list(trees)
    rows = []
    for kind in kinds:
        row = {"kind": kind, **{f"import {n}": median(imports[kind][n]) for n in names}}
        if kind in publish:
            for n in names:
                row[f"publish cpu {n}"] = median([c for c, _ in publish[kind][n]])
                row[f"publish wall {n}"] = median([w for _, w in publish[kind][n]])
        rows.append(row)
    payload = {"machine": machine(), "base": args.base, "rounds": args.rounds,
               "publish_rounds": args.publish_rounds,
               "loadavg": [load_start[0], os.getloadavg()[0]],
               "seconds": time.perf_counter() - t0, "rows": rows,
               "raw": {"import": imports, "publish": publish}}
    write_results("startup", payload)
    base, ours = names
    print(f"load average {load_start[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end; "
          f"{payload['seconds']:.0f} s; medians of {args.rounds} import runs and "
          f"{args.publish_rounds} first-publish runs per kind and code, alternating\n")
    print(f"| kind | import CPU {base} (s) | import CPU this code (s) | ratio | "
          f"first publish CPU {base} (s) | first publish CPU this code (s) | "
          f"first publish wall {base} / this code (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for row in rows:
        b, o = row[f"import {base}"], row[f"import {ours}"]
        cells = [row["kind"], f"{b:.2f}", f"{o:.2f}", f"{b / o:.1f}×"]
        if f"publish cpu {base}" in row:
            cells += [f"{row[f'publish cpu {base}']:.2f}", f"{row[f'publish cpu {ours}']:.2f}",
                      f"{row[f'publish wall {base}']:.1f} / {row[f'publish wall {ours}']:.1f}"]
        else:
            cells += ["", "", ""]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
