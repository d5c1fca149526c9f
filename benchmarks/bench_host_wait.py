"""Benchmark: the CPU of a formation host's executor waits, this code against a base commit.

A formation host spins every hosted node with one ``SingleThreadedExecutor``
(:class:`~fracmon_ros.ros.executors.PacedExecutor`), which rebuilds its wait set in Python at
every wait: its cost grows with the entities of all the hosted nodes (and, for waitables such
as QoS-event handlers, with their square; ``fracmon_ros/ros/node.py``).  Each point is one
child process: a :class:`~fracmon_ros.nodes.formation_host.FormationHost` of N formations of
``config/demo.yaml`` at 1× real time (a 500-sample block every 5 s from each sweep and simulator;
no estimate yet, the first comes after two excitation periods: what is measured is the blocks,
the 1 Hz ``/diagnostics`` of every node, the timers and the waits themselves), spun at the
host's default pace for ``--seconds`` after ``--warm``; it reports its CPU time (all threads),
the number of waits, and the waitables of the hosted nodes.  The base is ``--base``'s
``fracmon_ros`` (``git archive``, first on the child's ``PYTHONPATH``); the two codes alternate
``--rounds`` times, so both see the same machine load.  ``--paces`` adds rows of this code
at fixed paces (s) instead of the host's default (chosen from its size, ``auto_pace``).

    .venv/bin/python benchmarks/bench_host_wait.py --base 5d58f19 --formations 25 50 \
        --paces 0.05 0.1 0.2

Writes ``benchmarks/results/host_wait.json`` and prints a Markdown table.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import check_code, code_at, machine, write_results  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PARAMS = REPO / "config" / "demo.yaml"

CHILD = r"""
import fracmon_ros.blas  # noqa: F401
import json, sys, time
import rclpy
from rclpy.parameter import Parameter
from fracmon_ros.nodes.formation_host import EXECUTOR_PACE, FormationHost
from fracmon_ros.ros.executors import PacedExecutor

n, warm, seconds, params = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
pace = float(sys.argv[5]) if len(sys.argv) > 5 else EXECUTOR_PACE
args = ["host", "--ros-args", "--params-file", params, "--params-file", "one_x.yaml"]
rclpy.init(args=args)
names = [f"/w{i}" for i in range(1, n + 1)]
host = FormationHost(args, parameter_overrides=[Parameter("formations", value=names)])
if pace < 0:  # the host's default: chosen from its size (a base before it never gets here)
    pace = host.pace()
executor = PacedExecutor(pace, context=host.context)
for node in [host, *host.hosted]:
    executor.add_node(node)
waits = [0]
inner = PacedExecutor._wait_for_ready_callbacks

def counted(self, *a, **k):
    waits[0] += 1
    yield from inner(self, *a, **k)

PacedExecutor._wait_for_ready_callbacks = counted

def spin(duration):
    end = time.monotonic() + duration
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.1)

spin(warm)
waits[0], cpu0, wall0 = 0, time.process_time(), time.monotonic()
spin(seconds)
cpu, wall = time.process_time() - cpu0, time.monotonic() - wall0
print(json.dumps({"cpu_s": cpu, "wall_s": wall, "waits": waits[0], "pace_s": pace,
                  "waitables": sum(len(list(nd.waitables)) for nd in host.hosted),
                  "entities": sum(len(list(nd.subscriptions)) + len(list(nd.services))
                                  + len(list(nd.timers)) for nd in host.hosted)}))
host.close()
rclpy.try_shutdown()
"""


def run(tree: Path | None, n: int, warm: float, seconds: float, cwd: Path,
        pace: float | None = None) -> dict:
    """One child: ``tree``'s code (None: this checkout's)."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(random.randint(120, 200)))
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), env.get("PYTHONPATH", "")])
        check_code(tree, env, cwd)
    # a file, not -p: the params file's /**/sweep_excitation entry outranks a -p (all nodes)
    (cwd / "one_x.yaml").write_text("/**/sweep_excitation:\n  ros__parameters:\n"
                                    "    real_time_factor: 1.0\n")
    argv = [str(n), str(warm), str(seconds), str(PARAMS), *([] if pace is None else [str(pace)])]
    done = subprocess.run([sys.executable, "-c", CHILD, *argv], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=warm + seconds + 300)
    if done.returncode != 0:
        raise SystemExit(f"child failed ({done.returncode}): {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", required=True, help="the commit to compare with")
    parser.add_argument("--formations", type=int, nargs="+", default=[25, 50])
    parser.add_argument("--warm", type=float, default=20.0)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--paces", type=float, nargs="*", default=[],
                        help="also this code at these executor paces (s)")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = code_at(args.base, Path(tmp) / "base")
        for n in args.formations:
            codes = [("base", base, None), ("this", None, None),
                     *((f"this at {p:g} s", None, p) for p in args.paces)]
            runs: dict[str, list[dict]] = {label: [] for label, _, _ in codes}
            for _ in range(args.rounds):
                for label, tree, pace in codes:
                    runs[label].append(run(tree, n, args.warm, args.seconds, Path(tmp), pace))
            row = {"formations": n, "load_average": os.getloadavg()[0]}
            for label, results in runs.items():
                cpu = sum(r["cpu_s"] for r in results)
                row[label] = {"cpu_percent": 100 * cpu / sum(r["wall_s"] for r in results),
                              "ms_per_wait": 1000 * cpu / max(sum(r["waits"] for r in results),
                                                              1),
                              "waits_per_s": sum(r["waits"] for r in results)
                              / sum(r["wall_s"] for r in results),
                              "pace_s": results[0].get("pace_s"),
                              "waitables": results[0]["waitables"],
                              "entities": results[0]["entities"]}
            rows.append(row)
    write_results("host_wait", {"base": args.base, "rounds": args.rounds,
                                "seconds": args.seconds, "rows": rows})
    print("| formations | code | pace (s) | waitables | other entities | CPU % of a core | "
          "waits/s | CPU ms per wait | load |\n|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        for label in (k for k in row if k not in ("formations", "load_average")):
            r = row[label]
            code = args.base if label == "base" else label.replace("this", "this code")
            pace = "" if r["pace_s"] is None else f"{r['pace_s']:.3f}"
            print(f"| {row['formations']} | {code} | {pace} | {r['waitables']} | "
                  f"{r['entities']} | {r['cpu_percent']:.1f} | {r['waits_per_s']:.1f} | "
                  f"{r['ms_per_wait']:.2f} | {row['load_average']:.1f} |")
    print(f"machine: {machine()}")


if __name__ == "__main__":
    main()
