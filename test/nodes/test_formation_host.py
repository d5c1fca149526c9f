"""The formation host in this process (its own rclpy context): nodes of many formations under
their own names in one context, a node that fails to start or whose callback raises reported as
that node's ERROR on ``/diagnostics`` while the host and the other nodes run on.  The fleet of
real host processes is in ``test_fleet_hosts.py``."""

from __future__ import annotations

import time

import pytest

from fracmon_ros.nodes import formation_host
from fracmon_ros.nodes.formation_host import FormationHost, forwarded_args, spin_host

ERROR = 2


def _ticker_class():
    from rclpy.node import Node

    from fracmon_ros.nodes._worker import Worker
    from fracmon_ros.ros.diagnostics import OK, DiagnosticsReporter, Status

    class Ticker(Node):
        """A stand-in node kind: counts its timer ticks on its worker, reports them on
        /diagnostics; in /f2 every tick raises, in /bad_start the constructor does (after its
        reporter and worker exist)."""

        def __init__(self, **options) -> None:
            super().__init__("ticker", **options)
            self.count = 0
            self.worked = 0
            self.diag = DiagnosticsReporter(self)
            self.diag.add("tick", lambda: Status(OK, f"{self.count} ticks"))
            self.worker = Worker("ticker", on_error=lambda exc: None)
            if self.get_namespace() == "/bad_start":
                raise ValueError("hops = 0 is below the minimum 1")
            self.create_timer(0.02, self.tick)

        def tick(self) -> None:
            self.count += 1
            self.worker.submit(self.work)
            if self.get_namespace() == "/f2":
                raise RuntimeError("division by zero in the tick")

        def work(self) -> None:
            self.worked += 1

        def close(self) -> None:
            self.worker.stop()

    return Ticker


def test_forwarded_args_keep_params_only():
    argv = ["formation_host", "--ros-args", "-r", "__node:=host1", "--params-file", "a.yaml",
            "-p", "formations:=[/f1]", "-p", "seed:=3", "--log-level", "warn", "--",
            "--params-file", "not_ros.yaml"]
    assert forwarded_args(argv) == ["--ros-args", "--params-file", "a.yaml", "-p", "seed:=3"]
    assert forwarded_args(["formation_host"]) == []


def test_freeze_created_hides_what_exists_from_the_collector():
    """What exists when the host has created its nodes is frozen (a full collection no longer
    scans it); what is made later is collected as before."""
    import gc

    class Cyclic:
        pass

    kept = [Cyclic() for _ in range(1000)]
    try:
        formation_host.freeze_created()
        assert gc.get_freeze_count() >= len(kept)
        later = Cyclic()
        later.me = later  # garbage in a cycle, made after the freeze
        before = gc.get_freeze_count()
        del later
        assert gc.collect() >= 1 and gc.get_freeze_count() == before
    finally:
        gc.unfreeze()  # the rest of the test session as before


@pytest.mark.graph
@pytest.mark.parametrize("executor", ["single", "events"])
def test_failures_are_the_failing_nodes(monkeypatch, ros_env, executor):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from fracmon_ros.ros.topics import DIAGNOSTICS_QOS

    for name in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(name, ros_env[name])
    ticker = _ticker_class()
    real = formation_host.node_class
    monkeypatch.setitem(formation_host.NODE_CLASSES, "ticker", "")
    monkeypatch.setattr(formation_host, "node_class",
                        lambda kind: ticker if kind == "ticker" else real(kind))
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    try:
        host = FormationHost(context=context, parameter_overrides=[
            Parameter("formations", value=["/f1", "f2", "/bad_start", "/f3"]),
            Parameter("nodes", value=["ticker"])])
        assert sorted(n.get_fully_qualified_name() for n in host.hosted) == [
            "/f1/ticker", "/f2/ticker", "/f3/ticker"]
        assert all(n.context is context for n in host.hosted)
        # the default executor pace is chosen from the host's size; a given one is kept
        from fracmon_ros.ros.executors import auto_pace, entity_count

        assert host.pace() == auto_pace(entity_count([host, *host.hosted])) > 0
        host.executor_pace = 0.05
        assert host.pace() == 0.05
        statuses: dict[str, tuple[int, str]] = {}
        listener = rclpy.create_node("listener", context=context)
        listener.create_subscription(
            DiagnosticArray, "/diagnostics", lambda m: statuses.update(
                {s.name: (s.level[0], s.message) for s in m.status}), DIAGNOSTICS_QOS)
        if executor == "events":
            from rclpy.experimental import EventsExecutor

            spinner = EventsExecutor(context=context)
        else:
            spinner = SingleThreadedExecutor(context=context)
        for node in (host, *host.hosted, listener):
            spinner.add_node(node)
        deadline = time.monotonic() + 2.5
        spin_host(host, spinner, lambda: time.monotonic() > deadline)

        ticks = {n.get_namespace(): n.count for n in host.hosted}
        # the failing node kept being called, and so did the others (20 ms timers, 2.5 s;
        # a loaded machine may run them late, not never)
        assert min(ticks.values()) >= 10, ticks
        failures = host.failures
        assert set(failures) == {"/f2/ticker", "/bad_start/ticker"}, failures
        # (the EventsExecutor reports each raising tick too)
        assert failures["/f2/ticker"].count == ticks["/f2"]
        assert not failures["/bad_start/ticker"].started
        level, message = statuses["/f2/ticker: formation host"]
        assert level == ERROR and "RuntimeError: division by zero" in message, message
        level, message = statuses["/bad_start/ticker: formation host"]
        assert level == ERROR and message == "failed to start: ValueError: hops = 0 is below " \
                                             "the minimum 1", message
        level, message = statuses["/formation_host: formation host"]
        assert "3 nodes, 2 failed" in message, message
        assert "/f1/ticker: formation host" not in statuses
        # the hosted nodes' statuses came in the host's array (no timer of their own; not the
        # node that failed to start), their jobs ran on one shared lane
        assert {name for name in statuses if name.endswith(": tick")} == {
            "/f1/ticker: tick", "/f2/ticker: tick", "/f3/ticker: tick"}, statuses
        assert host.diag.members == 3
        assert all(len(list(n.timers)) == 1 for n in host.hosted)
        lanes = {id(n.worker._lane) for n in host.hosted}
        assert len(lanes) == 1 and host.hosted[0].worker._lane is not None
        assert all(n.worked >= 5 for n in host.hosted), [n.worked for n in host.hosted]
        host.close()
        assert host.hosted == []
        spinner.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.graph
@pytest.mark.parametrize("spread", [True, False])
def test_spread_starts_stagger_the_hosted_sweeps(monkeypatch, ros_env, spread):
    """With ``spread_starts`` (the default) formation j of a host's n starts its sweep
    j·min(1/hops, 1)/n of its period after the host's start, hops those of its identifier;
    without, each sweep keeps its own start parameters."""
    import rclpy
    from rclpy.parameter import Parameter

    for name in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(name, ros_env[name])
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    try:
        # hops 2 for the hosted nodes (the host forwards its -p arguments to them)
        host = FormationHost(["formation_host", "--ros-args", "-p", "hops:=2"],
                             context=context, parameter_overrides=[
            Parameter("formations", value=["/f1", "/f2", "/f3", "/f4"]),
            Parameter("nodes", value=["identifier", "sweep_excitation"]),
            Parameter("spread_starts", value=spread)])
        try:
            sweeps = [n for n in host.hosted if n.get_name() == "sweep_excitation"]
            assert [s.get_namespace() for s in sweeps] == ["/f1", "/f2", "/f3", "/f4"]
            phases = [s.get_parameter("start_phase").value for s in sweeps]
            origins = {s.get_parameter("start_delay_from").value for s in sweeps}
            wall = sweeps[0].signal.period / sweeps[0].p.real_time_factor
            if spread:
                assert phases == pytest.approx([0, 1 / 8, 2 / 8, 3 / 8], abs=1e-12)
                assert origins == {"process"}
                # one clock for all (the process's start, read by each sweep from /proc and
                # the clocks, to a few µs): due times an eighth of a period apart
                dues = [s._due() for s in sweeps]
                assert [d - dues[0] for d in dues] == pytest.approx(
                    [k * wall / 8 for k in range(4)], abs=1e-4)
            else:
                assert phases == [0.0] * 4 and origins == {"subscribers"}
                assert {s.start_delay() for s in sweeps} == {0.0}
        finally:
            host.close()
    finally:
        rclpy.try_shutdown(context=context)
