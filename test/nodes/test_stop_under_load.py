"""Stopping is bounded, under load, and nothing outlives the process that started it.

* A formation (excitation, simulator, identifier, recorder) under two busy loops gets SIGINT
  while blocks are simulated and ingested (at a lower load, while a window is fitted): every
  node ends by itself, with status 0 (closed within its budget: 3 s, the recorder 4 s) or 3
  and one line saying the budget ran out; never killed. The stop times are printed: the goals
  (2 s, launch's 5 s) are figures, not assertions, on a shared machine (at load 40 on 2 cores a
  process gets a twentieth of a core).
* SIGTERM to a node already closing ends it at once (the kernel's default action), and a close
  that hangs past ``CLOSE_TIMEOUT`` (3 s) ends the process with status 3 and one line.
* ``fracmon demo`` stopped with SIGTERM, or killed with SIGKILL, leaves no node process behind:
  SIGTERM stops its graph as a Ctrl-C does; after SIGKILL every node gets SIGTERM from the kernel
  (``PR_SET_PDEATHSIG``) and stops by itself.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "test" / "data"
NS = "/stopload"


def _node(name: str, *extra: str) -> list[str]:
    return [sys.executable, "-m", f"fracmon_ros.nodes.{name}", "--ros-args",
            "-r", f"__ns:={NS}", *extra]


@pytest.fixture
def busy_loops():
    loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield loops
    for loop in loops:
        loop.kill()
        loop.wait()


def _stop_times(procs: dict, limit: float) -> dict[str, float | None]:
    """Seconds from now until each (conftest) Process ended; None if not within ``limit``."""
    start, times = time.monotonic(), {}
    while len(times) < len(procs) and time.monotonic() - start < limit:
        for name, proc in procs.items():
            if name not in times and proc.popen.poll() is not None:
                times[name] = time.monotonic() - start
        time.sleep(0.02)
    return {name: times.get(name) for name in procs}


def test_formation_stops_within_budget_under_load(spawn, tmp_path: Path, busy_loops):
    bag = tmp_path / "bag"
    formation = ("--params-file", str(DATA / "coverage_small.yaml"))
    nodes = {
        "recorder": spawn(_node("recorder", "-p", f"output:={bag}"), name="recorder"),
        "network_sim": spawn(_node("network_sim", *formation), name="network_sim"),
        "identifier": spawn(_node("identifier", *formation), name="identifier"),
        "sweep_excitation": spawn(_node("sweep_excitation", *formation,
                                        "-p", "min_subscribers:=2",
                                        "-p", "min_response_subscribers:=2"),
                                  name="sweep_excitation"),
    }
    nodes["identifier"].wait_for("estimates every", timeout=180, stream="stderr")
    time.sleep(3.0)  # blocks are being simulated and ingested: both workers are busy
    for proc in nodes.values():
        proc.send(signal.SIGINT)
    times = _stop_times(nodes, 30.0)
    print(f"stop times under two busy loops (load {os.getloadavg()[0]:.1f}): "
          + ", ".join(f"{n} {t:.2f} s" if t is not None else f"{n} > 30 s"
                      for n, t in times.items()))
    for name, proc in nodes.items():
        assert times[name] is not None, f"{name} still running 30 s after SIGINT:\n" \
            + proc.describe()
        code = proc.wait(5.0)
        assert "Traceback" not in proc.stderr, proc.describe()
        # closed in time (0), or out of its budget and said so in one line (3); never killed
        assert code in (0, 3), proc.describe()
        if code == 3:
            over = [line for line in proc.stderr.splitlines() if "closing took longer" in line]
            assert len(over) == 1, proc.describe()
    if nodes["recorder"].popen.returncode == 0:
        files = list(bag.glob("*.mcap"))
        assert len(files) == 1 and (bag / "metadata.yaml").is_file()
        from mcap.reader import make_reader

        with files[0].open("rb") as handle:
            assert make_reader(handle).get_summary() is not None, "bag not closed"


HUNG_CLOSE = textwrap.dedent("""
    import sys, time
    from fracmon_ros.nodes import _common
    from rclpy.node import Node

    class Hung(Node):
        def __init__(self):
            super().__init__("hung")
            self.get_logger().info("ready")
        def close(self):
            time.sleep(float(sys.argv[1]))

    sys.exit(_common.run_node(Hung, ["hung"]))
""")


@pytest.mark.parametrize("then", ["wait", "sigterm"])
def test_hung_close_is_bounded(spawn, then):
    # with SIGTERM to come, a close budget long enough that it surely comes first
    env = {"FRACMON_CLOSE_TIMEOUT": "30"} if then == "sigterm" else {}
    proc = spawn([sys.executable, "-c", HUNG_CLOSE, "60"], name="hung", env=env)
    proc.wait_for("ready", timeout=120, stream="stderr")
    proc.send(signal.SIGINT)
    if then == "sigterm":
        time.sleep(0.5)  # closing now (SIGINT is ignored while closing)
        proc.send(signal.SIGINT)
        assert proc.popen.poll() is None
        proc.send(signal.SIGTERM)
        assert proc.wait(10.0) == -signal.SIGTERM
    else:
        assert proc.wait(20.0) == 3, proc.describe()
        lines = [line for line in proc.stderr.splitlines() if "closing took longer" in line]
        assert lines == ["hung: error: closing took longer than 3 s; exiting with status 3"]


def _children(pid: int) -> set[int]:
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text()
        found |= {int(p) for p in text.split()}
    return found


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            continue
        if state != "Z":
            alive.add(pid)
    return alive


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "sigkill"])
def test_killed_demo_leaves_no_node(spawn, tmp_path: Path, sig):
    demo = spawn([sys.executable, "-m", "fracmon_ros.cli", "demo", "--out",
                  str(tmp_path / "runs"), "--timeout", "300"], cwd=tmp_path, name="demo")
    demo.wait_for("graph started", timeout=120)
    children = _children(demo.pid)
    assert len(children) == 4, children  # recorder, identifier, network_sim, sweep_excitation
    time.sleep(2.0)  # the nodes are up (their PR_SET_PDEATHSIG set)
    demo.send(sig)
    demo.wait(60.0)
    deadline = time.monotonic() + 60.0
    while _alive(children) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = _alive(children)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"node processes left after {sig.name} to the demo: {left}"
    if sig == signal.SIGTERM:
        assert "interrupted" in demo.stdout + demo.stderr, demo.describe()
