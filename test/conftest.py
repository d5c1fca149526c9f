"""Shared fixtures for tests that run ROS 2 processes.

* ``ros_env`` — environment for child processes: this run's ``ROS_DOMAIN_ID`` (the Makefile sets
  one; otherwise a random 1..101 is chosen once per session; each pytest-xdist worker its own
  domain derived from it), localhost-only discovery,
  unbuffered Python output.
* ``spawn(argv, ...)`` — start a process with that environment; returns a :class:`Process` that
  collects stdout/stderr lines in the background. Every process still running at the end of the
  test is stopped (SIGINT, then SIGKILL).
* ``run(argv, ...)`` — run a command to completion (``subprocess.CompletedProcess``, text).
* ``netns_hosts(names)`` — the body of a fixture that yields hosts ``names`` in network
  namespaces of their own (``fracmon_ros/testing/netns.py``), skips with the reason where they
  are unavailable, and checks afterwards that nothing was left behind.
* ``HELPERS`` — directory of the helper scripts (``test/helpers``); ``PYTHON`` the interpreter.

And the offline reference case the core tests share (import them: ``from conftest import TREE``):

* ``TREE`` — the dissertation's coverage tree (7 layers, k = 2, b = 1);
* ``tree_plan(lines, dt)`` — a multisine on ``lines`` with amplitudes inverse to the tree's gain;
* ``tree_response(plan, total, damage, inject)`` — the tree's exact displacement under the plan's
  force, damaged from sample ``inject`` on;
* ``blocks_of(force, disp, dt, block)`` — those samples as the identifier's :class:`Block` s.
"""

from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np
import pytest

from fracmon_ros.core.networks.tree import TreeSpec

HELPERS = Path(__file__).resolve().parent / "helpers"
PYTHON = sys.executable

TREE = TreeSpec(7, 2.0, 1.0)
"""The reference case: the coverage tree of the dissertation (chapter 4)."""


def tree_plan(lines, dt: float, tree: TreeSpec = TREE):
    """A multisine on ``lines`` (rad/s) whose amplitudes are inverse to ``tree``'s gain."""
    from fracmon_ros.core.measurement.excitation import design_multisine
    from fracmon_ros.core.networks.tree import tree_compliance

    return design_multisine(lines, dt, amplitudes="inverse_gain",
                            gain=lambda w: tree_compliance(tree, w))


def tree_response(plan, total: int, damage: Sequence[str] = (), inject: int | None = None,
                  tree: TreeSpec = TREE) -> tuple[np.ndarray, np.ndarray]:
    """(force, displacement) of ``tree`` over the first ``total`` samples of ``plan``; with
    ``damage``, the tree is damaged from sample ``inject`` on (exact simulation)."""
    from fracmon_ros.core.networks.tree import tree_network
    from fracmon_ros.core.simulation.simulator import NetworkSimulator

    force = plan.samples(0, total)
    sim = NetworkSimulator(tree_network(tree), plan.sample_period)
    if not damage:
        return force, sim.step_block(force)
    inject = total if inject is None else inject
    disp = np.empty(total)
    disp[:inject] = sim.step_block(force[:inject])
    sim.set_network(tree_network(tree.with_damage(list(damage))))
    disp[inject:] = sim.step_block(force[inject:])
    return force, disp


def blocks_of(force, disp, dt: float, block: int, start: int = 0, stop: int | None = None,
              source: str = "network_sim") -> list:
    """Samples ``start … stop`` as consecutive blocks of ``block`` samples (sequence numbers
    from 0, stamps the sample times)."""
    from fracmon_ros.core.online.block_guard import Block

    stop = len(force) if stop is None else stop
    return [Block(i, dt, force[i:i + block], disp[i:i + block], i * dt, seq, source)
            for seq, i in enumerate(range(start, stop, block))]


XDIST_DOMAIN_STRIDE = 34
"""Domains of pytest-xdist workers: worker k (``gw<k>``) of a run on domain d gets
``(d - 1 + 34 k) mod 101 + 1``, so up to three workers stay in 1..101 (the domains whose Fast DDS
ports stay below Linux's ephemeral range) and never see each other's graphs."""


def netns_hosts(names: Sequence[str]) -> Iterator[object]:
    """Hosts ``names`` in network namespaces (see the module docstring); ``yield from`` it."""
    from fracmon_ros.testing import netns

    reason = netns.unavailable()
    if reason is not None:
        pytest.skip(f"network namespaces unavailable on this machine: {reason}")
    with netns.Hosts(list(names)) as h:
        yield h
    assert netns.leftovers(h.tag) == [], "namespaces left behind"


def _domain_id() -> str:
    value = os.environ.get("ROS_DOMAIN_ID", "").strip()
    base = int(value) if value else random.SystemRandom().randint(1, 101)
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if worker.startswith("gw"):
        base = (base - 1 + XDIST_DOMAIN_STRIDE * int(worker[2:])) % 101 + 1
    return str(base)


_SESSION_DOMAIN = _domain_id()
# Tests that build their environment from os.environ (and rclpy inits in this process) use the
# worker's domain too.
os.environ["ROS_DOMAIN_ID"] = _SESSION_DOMAIN


@pytest.fixture(scope="session")
def ros_env() -> dict[str, str]:
    """Environment for ROS child processes (isolated domain, localhost discovery)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = _SESSION_DOMAIN
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Process:
    """A child process whose output lines are collected as they arrive."""

    def __init__(self, argv: Sequence[str], env: dict[str, str], cwd: Path | None = None,
                 name: str | None = None) -> None:
        self.argv = [str(a) for a in argv]
        self.name = name or Path(self.argv[0]).name
        self.popen = subprocess.Popen(self.argv, env=env, cwd=cwd, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True, bufsize=1)
        self._lines: dict[str, list[str]] = {"stdout": [], "stderr": []}
        self._changed = threading.Condition()
        self._threads = [threading.Thread(target=self._pump, args=(stream, key), daemon=True)
                         for stream, key in ((self.popen.stdout, "stdout"),
                                             (self.popen.stderr, "stderr"))]
        for thread in self._threads:
            thread.start()

    def _pump(self, stream: object, key: str) -> None:
        for line in stream:
            with self._changed:
                self._lines[key].append(line.rstrip("\n"))
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    @property
    def pid(self) -> int:
        return self.popen.pid

    @property
    def stdout(self) -> str:
        return "\n".join(self._lines["stdout"])

    @property
    def stderr(self) -> str:
        return "\n".join(self._lines["stderr"])

    def lines(self, stream: str = "stdout") -> list[str]:
        with self._changed:
            return list(self._lines[stream])

    def describe(self) -> str:
        return (f"{self.name} (pid {self.pid}, exit {self.popen.poll()})\n"
                f"--- stdout:\n{self.stdout}\n--- stderr:\n{self.stderr}")

    def wait_for(self, pattern: str | Callable[[str], bool], timeout: float = 30.0,
                 stream: str = "stdout") -> str:
        """The first line of ``stream`` matching ``pattern`` (regex search or predicate);
        fails the test (with the output so far) on timeout or when the process ended."""
        match = (lambda line: re.search(pattern, line) is not None) if isinstance(
            pattern, str) else pattern
        deadline = time.monotonic() + timeout
        with self._changed:
            while True:
                for line in self._lines[stream]:
                    if match(line):
                        return line
                if self.popen.poll() is not None and not any(t.is_alive()
                                                             for t in self._threads):
                    raise AssertionError(f"process ended before {pattern!r}:\n"
                                         + self.describe())
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"no {pattern!r} within {timeout} s:\n"
                                         + self.describe())
                self._changed.wait(min(left, 0.2))

    def send(self, sig: int) -> None:
        """Send ``sig`` if the process is still running."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)

    def wait(self, timeout: float = 30.0) -> int:
        """Exit status (fails the test if it does not end in time)."""
        try:
            code = self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"{self.name} still running after {timeout} s:\n"
                                 + self.describe()) from None
        for thread in self._threads:
            thread.join(5.0)
        return code

    def stop(self, grace: float = 5.0) -> None:
        """SIGINT, then SIGKILL after ``grace`` seconds."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(grace)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(5.0)
        for thread in self._threads:
            thread.join(5.0)


@pytest.fixture
def rclpy_context():
    """A fresh rclpy context in this process (this run's ``ROS_DOMAIN_ID``), shut down after
    the test."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=None)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def spawn(ros_env: dict[str, str]) -> Iterator[Callable[..., Process]]:
    """Start processes with ``ros_env``; all are stopped at teardown."""
    started: list[Process] = []

    def start(argv: Sequence[str], *, env: dict[str, str] | None = None,
              cwd: Path | None = None, name: str | None = None) -> Process:
        proc = Process(argv, {**ros_env, **(env or {})}, cwd=cwd, name=name)
        started.append(proc)
        return proc

    yield start
    for proc in reversed(started):
        proc.stop()


@pytest.fixture
def run(ros_env: dict[str, str]) -> Callable[..., subprocess.CompletedProcess]:
    """Run a command to completion with ``ros_env`` (text output captured)."""

    def execute(argv: Sequence[str], *, timeout: float = 60.0, env: dict[str, str] | None = None,
                cwd: Path | None = None) -> subprocess.CompletedProcess:
        return subprocess.run([str(a) for a in argv], env={**ros_env, **(env or {})}, cwd=cwd,
                              capture_output=True, text=True, timeout=timeout, check=False)

    return execute


GRAPH_FIXTURES = frozenset({"ros_env", "spawn", "run", "observer"})
"""Fixtures that start ROS processes or commands: a test using one is a ``graph`` test."""


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "graph: starts ROS 2 node processes or commands "
                            "(deselected by the quick unit run, `make quick`)")
    config.addinivalue_line("markers", "slow: an offline test that needs several seconds by "
                            "nature (statistical coverage, whole recordings, studies); "
                            "deselected by the quick unit run, `make quick`")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if GRAPH_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.graph)
