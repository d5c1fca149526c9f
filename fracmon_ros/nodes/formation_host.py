"""``formation_host``: one process, one DDS participant, the nodes of many formations.

The ROS 2 convention for many nodes in one process is a container (rclcpp_components'
``component_container``); this is its Python counterpart for this package's node classes.  The
host node (default name ``formation_host``; ``-r __node:=host1`` as launch gives it) reads

* ``formations`` (string array): the namespaces to host, e.g. ``[/f1, /f3, /f5]``;
* ``nodes`` (string array): the executables each formation gets (default ``network_sim``,
  ``identifier``, ``sweep_excitation``; also ``recorder``, ``fleet_monitor``),
* ``executor``: ``events`` (``rclpy.experimental.EventsExecutor``) or ``single``; the default
  is ``$FRACMON_EXECUTOR``, else ``single`` (:mod:`fracmon_ros.ros.executors`, every node
  process's choice), and ``executor_pace`` (:data:`EXECUTOR_PACE`),
* ``worker_threads`` (:data:`WORKER_THREADS`): the threads the hosted nodes' workers of one kind
  share (the identifiers' fits, the simulators' blocks; :mod:`fracmon_ros.nodes._worker`), 0 for
  a thread per node, and ``shared_diagnostics`` (default true): the hosted nodes' statuses go
  out in the host's one array a second (:func:`~fracmon_ros.ros.diagnostics.share_diagnostics`),
* ``spread_starts`` (default true): formation j (from 0) of the n hosted starts its sweep
  ``start_phase`` = j · min(1/hops, 1)/n of its period after the host's start (``start_delay_from:
  process``; :mod:`fracmon_ros.core.fleet.stagger`), so that the host's identifiers do not all
  complete their windows, and fit, in the same block arrival,

and creates every hosted node in its own rclpy context (one DDS participant for the process) with
``namespace=<formation>``, so each keeps its name, parameters, parameter services, topics and
``/diagnostics`` exactly as when it runs alone: ``ros2 node list`` shows ``/f37/network_sim``,
``ros2 param set /f37/network_sim damage …`` reaches it.  The hosted nodes ignore the host's
global arguments (like the components of ``component_container``, which load with
``use_global_arguments(false)``: the host's ``__node`` remap must not rename them); they get the
host's ``--params-file`` and ``-p`` arguments as their own, so a params file's
``/f37/network_sim:`` entry reaches exactly that node, as it would a node process.

Failure isolation: a hosted node whose constructor fails (e.g. an invalid parameter) is left out
and a callback that raises is caught; either is reported as that node's ERROR on ``/diagnostics``
(status ``"<namespace>/<node>: formation host"``, the reason in its message), logged once (then
every 100th time), and the host and every other node run on.  The host's own status
(``"/<host>: formation host"``) counts the nodes it runs and the failures.

Closing (SIGINT): the lanes stop first, then each hosted node closes and is destroyed in the order
it was created; the host's close budget is :data:`CLOSE_PER_NODE` per node, at least the node
processes' 3 s (:func:`close_budget`), since destroying DDS endpoints costs more the more a
participant holds.  ``fleet.launch.xml`` waits as long before its SIGTERM.
"""

from __future__ import annotations

import gc
import importlib
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import TracebackType

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.fleet.stagger import start_phase
from ..core.online.config import WindowSettings
from ..ros.diagnostics import ERROR, OK, WARN, DiagnosticsReporter, Status, share_diagnostics
from ..ros.executors import (
    DEFAULT,
    ENTITY_PACE,
    EXECUTOR_ENV,
    EXECUTORS,
    MAX_AUTO_PACE,
    auto_pace,
    entity_count,
    events_refusal,
    executor_kind,
    make_executor,
)
from ..ros.lifetime import (
    CLOSE_TIMEOUT,
    bounded_close,
    close_then_exit,
    close_timeout,
    die_with_parent,
)
from ..ros.node import FracmonNode
from ..ros.params import FIXED, declare_string_array, guard_fixed
from ..ros.runtime import StopSignals
from ..ros.security import init_rclpy
from ._common import SIGNAL_POLL, close_node
from ._worker import share_worker_threads, stop_shared_lanes

__all__ = ["CLOSE_PER_NODE", "NODE_CLASSES", "FORMATION_KINDS", "FormationHost", "close_budget",
           "forwarded_args", "main"]

NODE_CLASSES = {
    "network_sim": "fracmon_ros.nodes.network_sim:NetworkSimNode",
    "identifier": "fracmon_ros.nodes.identifier:IdentifierNode",
    "sweep_excitation": "fracmon_ros.nodes.sweep_excitation:SweepExcitationNode",
    "recorder": "fracmon_ros.nodes.recorder:Recorder",
    "fleet_monitor": "fracmon_ros.nodes.fleet_monitor:FleetMonitorNode",
}
"""The executables a host can run, by name: ``module:class``."""

FORMATION_KINDS = ("network_sim", "identifier", "sweep_excitation")
"""A formation's nodes (the default of ``nodes``)."""

CLOSE_PER_NODE = 0.08
"""Seconds of the host's close budget per hosted node, where that is more than the node
processes' :data:`~fracmon_ros.ros.lifetime.CLOSE_TIMEOUT`: destroying a node's DDS endpoints
costs in proportion to the endpoints still in the participant (Fast DDS searches them), so a
host's close grows faster than its nodes.  75 nodes closed in 0.6 s alone and in 4.8 s with
four such hosts closing at once on 2 cores (64 ms a node); ``FRACMON_CLOSE_TIMEOUT`` overrides
it as for every node process."""


HOST_PARAMS = ("formations", "nodes", "executor", "executor_pace", "worker_threads",
               "shared_diagnostics", "spread_starts")
"""The host's own parameters (not forwarded to the hosted nodes)."""

EXECUTOR_PACE = -1.0
"""Default ``executor_pace`` (s): negative, chosen from the host's size
(:func:`~fracmon_ros.ros.executors.auto_pace`).  rclpy's ``SingleThreadedExecutor`` rebuilds
its wait set from Python at every wait, in proportion to the entities of every node it spins
(~31 per formation: 1550 for 50), and waits again at every arrival; with each hosted node
publishing its ``/diagnostics`` at 1 Hz and blocks arriving between, a host of 50 formations
waits 20 times a second even at a 50 ms pace.  Measured (``benchmarks/bench_host_wait.py``, 50
formations at 1×): 57, 37 and 28 % of a core at a pace of 0.05, 0.1 and 0.2 s — each wait ~20
ms of CPU.  A callback starts at most the pace later than it is due.  (Measured with rclpy's
rebuild at every wait; the kept wait set of :mod:`fracmon_ros.ros.wait_set` costs less per wait,
and the pace was left as it was.)"""

WORKER_THREADS = 1
"""Default ``worker_threads``: one thread for every hosted identifier's fits, one for every
simulator's blocks.  The GIL runs one thread's Python at a time, so more threads do not fit
faster; with a thread per node every fit that is ready runs at once and ends as late as the
last, and the executor thread waits behind all of them for the GIL."""

MAX_WORKER_THREADS = 64

STATUS = "formation host"
"""The ``what`` of the statuses a host publishes."""


def forwarded_args(argv: Sequence[str]) -> list[str]:
    """The ``--params-file FILE`` and ``-p NAME:=VALUE`` arguments of ``argv``'s ``--ros-args``
    sections, as one ``--ros-args`` list for the hosted nodes (remaps, log levels, the
    :data:`HOST_PARAMS` and the rest stay the host's)."""
    out: list[str] = []
    inside = False
    items = list(argv)
    i = 0
    while i < len(items):
        arg = items[i]
        if arg == "--ros-args":
            inside = True
        elif arg == "--":
            inside = False
        elif inside and arg in ("--params-file", "-p", "--param") and i + 1 < len(items):
            if items[i + 1].partition(":=")[0] not in HOST_PARAMS:
                out += [arg, items[i + 1]]
            i += 1
        i += 1
    return ["--ros-args", *out] if out else []


def node_class(kind: str) -> type[Node]:
    """The node class of executable ``kind`` (imported on first use)."""
    module, _, name = NODE_CLASSES[kind].partition(":")
    return getattr(importlib.import_module(module), name)


@dataclass
class _Failure:
    """What went wrong in one hosted node (or, ``node`` None, where the host cannot tell)."""

    fqn: str
    started: bool
    count: int = 0
    last: str = ""

    def status(self) -> Status:
        values = {"failures": self.count, "last_error": self.last}
        if not self.started:
            return Status(ERROR, f"failed to start: {self.last}", values)
        return Status(ERROR, f"{self.count} callback failure{'s' * (self.count != 1)}, "
                      f"last: {self.last}", values)


class FormationHost(FracmonNode):
    """The container node: creates the hosted nodes, spins them all, isolates their failures."""

    def __init__(self, argv: Sequence[str] = (), **options) -> None:
        super().__init__("formation_host", **options)
        guard_fixed(self, lambda name: name in HOST_PARAMS)
        formations = declare_string_array(self, "formations", ParameterDescriptor(
            description=f"Namespaces of the formations to host, e.g. [/f1, /f3] ({FIXED})."))
        kinds = self.declare_parameter("nodes", list(FORMATION_KINDS), ParameterDescriptor(
            description="Executables each formation gets, started in this order (one of "
                        + ", ".join(NODE_CLASSES) + f"; {FIXED}).")).value
        self.executor_kind = self.declare_parameter(
            "executor", executor_kind(), ParameterDescriptor(
                description="The executor spinning every hosted node: " + " or ".join(EXECUTORS)
                            + f" (default ${EXECUTOR_ENV}, else {DEFAULT}; {FIXED}).")).value
        executor_kind(self.executor_kind)  # ValueError naming the choices
        self.executor_pace = float(self.declare_parameter(
            "executor_pace", EXECUTOR_PACE, ParameterDescriptor(
                description="single: seconds between the starts of two executor waits, 0 = "
                            "rclpy's own pace, negative = chosen from the hosted nodes' "
                            f"entities, {ENTITY_PACE:g} s each, at most {MAX_AUTO_PACE:g} s "
                            "(each wait costs CPU in proportion to every hosted node's "
                            f"entities; {FIXED}).")).value)
        if not self.executor_pace <= 1.0:
            raise ValueError(f"executor_pace = {self.executor_pace}: expected at most 1 s "
                             "(negative: chosen from the host's size)")
        self.worker_threads = int(self.declare_parameter(
            "worker_threads", WORKER_THREADS, ParameterDescriptor(
                description="Threads the hosted nodes' workers of one kind share (the "
                            "identifiers' fits, the simulators' blocks), first come first "
                            f"served; 0 = a thread per node ({FIXED}).")).value)
        if not 0 <= self.worker_threads <= MAX_WORKER_THREADS:
            raise ValueError(f"worker_threads = {self.worker_threads}: expected 0 (a thread per "
                             f"node) … {MAX_WORKER_THREADS}")
        shared_diagnostics = bool(self.declare_parameter(
            "shared_diagnostics", True, ParameterDescriptor(
                description="The hosted nodes' /diagnostics statuses (names unchanged) go out in "
                            "the host's one DiagnosticArray a second, not one per node "
                            f"({FIXED}).")).value)
        self.spread_starts = bool(self.declare_parameter(
            "spread_starts", True, ParameterDescriptor(
                description="Stagger the hosted sweeps: formation j (from 0) of the n hosted "
                            "gets start_phase j·min(1/hops, 1)/n and start_delay_from process, "
                            "so that the identifiers' windows end at different moments; false: "
                            f"the sweeps' own start parameters ({FIXED}).")).value)
        unknown = [k for k in kinds if k not in NODE_CLASSES]
        if unknown:
            raise ValueError(f"nodes: unknown executable {', '.join(unknown)} (one of "
                             f"{', '.join(NODE_CLASSES)})")
        if not formations:
            raise ValueError("formations: no namespace given (e.g. -p formations:=[/f1,/f2])")
        bad = [f for f in formations if not f.strip("/") or " " in f]
        if bad:
            raise ValueError(f"formations: {bad[0]!r} is not a namespace")
        self.node_args = forwarded_args(argv)
        self.hosted: list[Node] = []
        self.failures: dict[str, _Failure] = {}
        self.diag = DiagnosticsReporter(self, hardware_id="formation_host")
        self.diag.add(STATUS, self._status)
        # the nodes created now share the host's workers and /diagnostics (process-wide
        # settings, for the constructors; undone after them)
        share_worker_threads(self.worker_threads)
        share_diagnostics(self.diag if shared_diagnostics else None)
        try:
            for j, ns in enumerate(formations):
                ns = "/" + ns.strip("/")
                for kind in kinds:
                    self._start(kind, ns, self._overrides(kind, ns, j, len(formations)))
        finally:
            share_worker_threads(0)
            share_diagnostics(None)
        self.diag.retain(self.hosted)  # not those of nodes that failed to start
        # (an identifier's or a recorder's (msg, info) callbacks ended every spin_once with a
        # SystemError, ten a second, and nothing was estimated)
        refusal = events_refusal(self.hosted, "use executor:=single") \
            if self.executor_kind == "events" else None
        if refusal is not None:
            raise ValueError(refusal)
        self.get_logger().info(
            f"hosting {len(self.hosted)} nodes of {len(formations)} formations "
            f"({', '.join(kinds)}) in one process" +
            (f"; {len(self.failures)} failed to start" if self.failures else ""))

    def pace(self) -> float:
        """The executor pace (s): ``executor_pace``, or when negative the one
        :func:`~fracmon_ros.ros.executors.auto_pace` chooses for this host's nodes."""
        if self.executor_pace >= 0:
            return self.executor_pace
        return auto_pace(entity_count([self, *self.hosted]))

    def _overrides(self, kind: str, ns: str, j: int, n: int) -> list[Parameter]:
        """The parameters the host gives the node of ``kind`` of formation ``ns``, the ``j``-th
        of ``n``: the sweep's staggered start with ``spread_starts`` (its hops those of the
        formation's identifier, created before it, else the identifier's default)."""
        if kind != "sweep_excitation" or not self.spread_starts:
            return []
        hops = WindowSettings().hops
        last = self.hosted[-1] if self.hosted else None
        if last is not None and last.get_namespace() == ns and last.get_name() == "identifier":
            hops = int(last.get_parameter("hops").value)
        return [Parameter("start_phase", value=start_phase(j, n, hops)),
                Parameter("start_delay_from", value="process")]

    def _start(self, kind: str, ns: str, overrides: Sequence[Parameter] = ()) -> None:
        fqn = f"{ns}/{kind}"
        try:
            node = node_class(kind)(namespace=ns, context=self.context,
                                    cli_args=self.node_args, use_global_arguments=False,
                                    parameter_overrides=list(overrides))
        except Exception as exc:  # one formation's mistake: its ERROR, not the host's end
            self._failed(fqn, exc, started=False)
            return
        self.hosted.append(node)

    def _failed(self, fqn: str, exc: BaseException, started: bool = True) -> None:
        failure = self.failures.get(fqn)
        if failure is None:
            failure = self.failures[fqn] = _Failure(fqn, started)
            self.diag.add(STATUS, failure.status, name=f"{fqn}: {STATUS}")
        failure.count += 1
        failure.last = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        if failure.count == 1 or failure.count % 100 == 0:
            where = "" if started else " (not started)"
            self.get_logger().error(f"{fqn}{where}: {failure.last} (failure {failure.count})")
            if started and failure.count == 1:
                self.get_logger().error("".join(traceback.format_exception(exc)).rstrip())
        if failure.count == 1:
            self.diag.publish_now()

    def owner(self, tb: TracebackType | None) -> Node | None:
        """The hosted node whose code raised: the outermost frame of the traceback whose
        ``self`` is a hosted node, or an object of one (``self.node``)."""
        hosted = {id(n): n for n in self.hosted}
        while tb is not None:
            obj = tb.tb_frame.f_locals.get("self")
            for candidate in (obj, getattr(obj, "node", None)):
                if id(candidate) in hosted:
                    return hosted[id(candidate)]
            tb = tb.tb_next
        return None

    def on_callback_error(self, exc: Exception) -> None:
        """A callback raised ``exc``: its node's failure (the host's, if no node is found)."""
        node = self.owner(exc.__traceback__)
        if node is None:
            fqn = self.get_fully_qualified_name()
        else:
            fqn = node.get_fully_qualified_name()
        self._failed(fqn, exc)

    def _status(self) -> Status:
        values = {"nodes": len(self.hosted), "failed_nodes": len(self.failures),
                  "worker_threads": self.worker_threads,
                  "shared_diagnostics": self.diag.members,
                  "node_names": " ".join(n.get_fully_qualified_name() for n in self.hosted)}
        if self.failures:
            return Status(WARN, f"{len(self.hosted)} nodes, {len(self.failures)} failed "
                          "(see their statuses)", values)
        return Status(OK, f"{len(self.hosted)} nodes", values)

    def close(self) -> None:
        """Close and destroy every hosted node (their ``close`` first, e.g. the recorder's
        bag, the workers' threads)."""
        self.diag.retain([])
        stop_shared_lanes()  # no new fits for the nodes not yet closed
        # in creation order: DDS finds an endpoint to delete by a search from the oldest
        # (150 nodes: 1.5 s, against 2.1 s newest first)
        for node in self.hosted:
            # no wait for each of many nodes' statuses: the host's close budget could not hold it
            close_node(node, deliver_wait=0.0)
        self.hosted.clear()


def spin_host(host: FormationHost, executor, done: Callable[[], bool]) -> None:
    """Spin ``host`` and its nodes until ``done()`` (e.g. a stop signal); a callback's
    exception is its node's failure (:meth:`FormationHost.on_callback_error`), never the end
    of the loop."""
    while not done() and host.context.ok():
        try:
            executor.spin_once(timeout_sec=SIGNAL_POLL)
        except ExternalShutdownException:
            return
        except Exception as exc:  # noqa: BLE001 - isolated per node
            host.on_callback_error(exc)


def main(args: Sequence[str] | None = None) -> int:
    argv = list(args) if args is not None else sys.argv
    if not init_rclpy(argv, "formation_host"):
        return 2
    stop = StopSignals()
    die_with_parent()
    host = None
    status = 0
    try:
        t0 = time.monotonic()
        try:
            host = FormationHost(argv)
        except Exception as exc:  # the host's own parameters: one line, status 2
            print(f"error: {exc}", file=sys.stderr)
            status = 2
        if host is not None:
            pace = host.pace()
            executor = make_executor(host.executor_kind, pace=pace)
            for node in (host, *host.hosted):
                executor.add_node(node)
            freeze_created()
            host.get_logger().info(f"{len(host.hosted)} nodes up in "
                                   f"{time.monotonic() - t0:.1f} s; executor pace {pace:.3f} s")
            spin_host(host, executor, lambda: stop.requested is not None)
    except BaseException:  # a bug: close as well, then let Python report it (status 1)
        with bounded_close("formation_host", close_budget(host)):
            _close(host)
        raise

    def close() -> int:
        _close(host)
        return status

    # closed: the process ends at once
    close_then_exit("formation_host", close, close_budget(host))


def freeze_created() -> None:
    """Move every object made so far (the hosted nodes, their parameters, handles and
    imported modules: ~130 000 at 50 formations) out of the garbage collector's sight
    (``gc.freeze``): they live as long as the process, and each full collection scanned them
    all again with the GIL held, a pause for every hosted node's callbacks and fits.  Measured
    in a host of 50 formations over a 200 s run: full collections 1.28–1.33 s in all, the
    longest 0.15 s; frozen, 0.14–0.17 s, the longest 0.03 s."""
    gc.collect()
    gc.freeze()


def close_budget(host: FormationHost | None) -> float:
    """Seconds the host may take to close: :data:`CLOSE_PER_NODE` per hosted node, at least
    :data:`~fracmon_ros.ros.lifetime.CLOSE_TIMEOUT` (``FRACMON_CLOSE_TIMEOUT`` overrides)."""
    nodes = len(host.hosted) if host is not None else 0
    return close_timeout(max(CLOSE_TIMEOUT, CLOSE_PER_NODE * nodes))


def _close(host: FormationHost | None) -> None:
    if host is not None:
        host.close()
        host.destroy_node()
    rclpy.try_shutdown()

if __name__ == "__main__":
    sys.exit(main())
