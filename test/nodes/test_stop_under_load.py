"""Stopping is bounded, under load, and nothing outlives the process that started it.

* A formation (excitation, simulator, identifier, recorder) under two busy loops gets SIGINT
  while huge blocks are simulated and ingested and windows fitted, and is stopped as
  ``ros2 launch`` stops it: no node needs launch's SIGTERM, 5 s after the SIGINT; each ends by
  itself, with status 0 (closed within its budget: 3 s, the recorder 4 s) or 3 and one line
  saying the budget ran out; the simulator's running block is cancelled. The stop times are
  printed; they are measured in ``benchmarks/bench_stop.py`` (BENCHMARKS.md, "Stopping").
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


LAUNCH_SIGTERM_TIMEOUT = 5.0
"""Seconds ``ros2 launch`` waits after SIGINT before it escalates to SIGTERM (its
``sigterm_timeout`` default), then as long again before SIGKILL."""


def _stop_like_launch(procs: dict) -> dict[str, float | None]:
    """SIGINT to every (conftest) Process, then what ``ros2 launch`` does: SIGTERM to those still
    running after :data:`LAUNCH_SIGTERM_TIMEOUT`. Seconds from SIGINT until each ended by
    itself; None for one that needed SIGTERM (it is then left to end, or to the fixture)."""
    for proc in procs.values():
        proc.send(signal.SIGINT)
    start, times = time.monotonic(), {}
    while len(times) < len(procs) and time.monotonic() - start < LAUNCH_SIGTERM_TIMEOUT:
        for name, proc in procs.items():
            if name not in times and proc.popen.poll() is not None:
                times[name] = time.monotonic() - start
        time.sleep(0.02)
    for name, proc in procs.items():
        if name not in times:
            proc.send(signal.SIGTERM)
    return {name: times.get(name) for name in procs}


def test_formation_stops_within_budget_under_load(spawn, tmp_path: Path, busy_loops):
    """Blocks of 100 000 samples as fast as the simulator answers and 3000 bootstrap replicates
    per fit: network_sim is always simulating a huge block, the identifier ingesting one or
    fitting, when SIGINT comes."""
    bag = tmp_path / "bag"
    heavy = (DATA / "coverage_small.yaml").read_text()
    for small, big in (("block_size: 250", "block_size: 100000"),
                       ("real_time_factor: 10.0", "real_time_factor: 0.0"),
                       ("bootstrap_samples: 30", "bootstrap_samples: 3000")):
        assert small in heavy
        heavy = heavy.replace(small, big)
    (tmp_path / "heavy.yaml").write_text(heavy)
    formation = ("--params-file", str(tmp_path / "heavy.yaml"))
    nodes = {
        "recorder": spawn(_node("recorder", "-p", f"output:={bag}"), name="recorder"),
        "network_sim": spawn(_node("network_sim", *formation), name="network_sim"),
        "identifier": spawn(_node("identifier", *formation), name="identifier"),
        "sweep_excitation": spawn(_node("sweep_excitation", *formation,
                                        "-p", "min_subscribers:=2",
                                        "-p", "min_response_subscribers:=2"),
                                  name="sweep_excitation"),
    }
    nodes["sweep_excitation"].wait_for("excitation started", timeout=180, stream="stderr")
    time.sleep(5.0)  # huge blocks are being simulated and ingested: both workers are busy
    times = _stop_like_launch(nodes)
    print(f"SIGINT -> exit under two busy loops (load {os.getloadavg()[0]:.1f}): "
          + ", ".join(f"{n} {t:.2f} s" if t is not None else f"{n} needed SIGTERM"
                      for n, t in times.items()))
    for name, proc in nodes.items():
        assert times[name] is not None, (
            f"{name} still running {LAUNCH_SIGTERM_TIMEOUT:g} s after SIGINT: launch would "
            f"have escalated to SIGTERM\n" + proc.describe())
        code = proc.wait(5.0)
        assert "Traceback" not in proc.stderr, proc.describe()
        # closed in time (0), or out of its budget and said so in one line (3); never killed
        assert code in (0, 3), proc.describe()
        if code == 3:
            over = [line for line in proc.stderr.splitlines() if "closing took longer" in line]
            assert len(over) == 1, proc.describe()
    # it really stopped in the middle of a block (cancelled, not awaited)
    assert "the block being simulated is cancelled" in nodes["network_sim"].stderr, \
        nodes["network_sim"].describe()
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
