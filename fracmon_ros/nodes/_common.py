"""What the monitoring nodes share: the network parameters and a clean ``main``.

``network``, ``layers``, ``vehicles``, ``k``, ``b`` and ``masses`` mean the same in
``network_sim`` (which simulates the network) and ``sweep_excitation`` (which uses the healthy
model for ``amplitudes: inverse_gain``), so one ``/**:`` section of a params file feeds both.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from fracmon_ros.core.networks.model import NETWORK_KINDS, NetworkModel, parse_network

from ..ros.diagnostics import DELIVERY_WAIT, DiagnosticsReporter
from ..ros.executors import make_executor
from ..ros.lifetime import bounded_close, close_then_exit, die_with_parent
from ..ros.params import Param
from ..ros.runtime import StopSignals
from ..ros.security import init_rclpy, report_security_failure

__all__ = ["NETWORK_PARAMS", "network_model", "damage_list", "run_node"]


def damage_list(value) -> list[str]:
    """A damage parameter (one comma-separated string or a list of strings) as a list."""
    if value is None:
        return []
    if isinstance(value, str):
        items = value.split(",")
    else:
        items = [str(v) for v in value]
    return [s.strip() for s in items if s.strip()]


def _check_masses(value) -> str | None:
    if value < 0:
        return f"masses = {value} must be ≥ 0"
    return None


NETWORK_PARAMS = (
    Param("network", "tree", "Network formation: tree (coverage) or ladder (driving).",
          choices=NETWORK_KINDS),
    Param("layers", 7, "Tree: number of spring/damper layers (7 = eight generations).",
          low=1, high=16),
    Param("vehicles", 1000, "Ladder: number of vehicles.", low=1, high=100000),
    Param("k", 2.0, "Nominal spring constant (N/m).", low=1e-12, high=1e12),
    Param("b", 1.0, "Nominal damper constant (N*s/m).", low=1e-12, high=1e12),
    Param("masses", 0.0, "Mass of every node (kg); 0 = massless.", low=0.0, high=1e12),
)


def network_model(p) -> NetworkModel:
    """From a :class:`~fracmon_ros.ros.params.ParamSet` holding :data:`NETWORK_PARAMS`."""
    return parse_network(p.network, p.layers, p.vehicles, p.k, p.b, float(p.masses))


SIGNAL_POLL = 0.1
"""Seconds between checks for a stop signal while spinning (the longest reaction time)."""


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """``rclpy.init``, build the node, spin until SIGINT/SIGTERM, close and end the process.

    rclpy's own signal handlers are off: they shut the context down at the signal, while a worker
    thread may still publish and ``close`` still logs (``publisher's context is invalid``). A signal
    only ends the spin (:class:`~fracmon_ros.ros.runtime.StopSignals`); then the node is closed and
    destroyed, and the context shut down last, within ``CLOSE_TIMEOUT``, and the process ends there
    (:func:`~fracmon_ros.ros.lifetime.close_then_exit`): a worker's job still running is cancelled,
    the interpreter is not finalised. So this returns only when rclpy could not be initialised
    (2); an invalid parameter (from the command line or a params file) ends the process with
    status 2 and the reason on stderr. Started with ``FRACMON_PARENT_PID`` set, the process stops
    when that parent dies (:func:`~fracmon_ros.ros.lifetime.die_with_parent`).
    """
    if not init_rclpy(list(args) if args is not None else sys.argv, Path(sys.argv[0]).name):
        return 2
    stop = StopSignals()
    die_with_parent()
    node = None
    status = 0
    try:
        try:
            node = factory()
        except (InvalidParameterValueException, InvalidParameterTypeException,
                ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            status = 2
        except Exception as exc:
            if not report_security_failure(exc, Path(sys.argv[0]).name):
                raise
            status = 2
        if node is not None:
            _spin(node, stop)
    except BaseException:  # a bug: close as well, then let Python report it (status 1)
        with bounded_close(_label(node)):
            _close(node)
        raise

    def close() -> int:
        _close(node)
        return status

    close_then_exit(_label(node), close)


def _label(node: Node | None) -> str:
    return node.get_name() if node is not None else "node"


def _spin(node: Node, stop: StopSignals) -> None:
    """Spin ``node`` until a stop signal, or until its context is shut down."""
    executor = make_executor()  # $FRACMON_EXECUTOR (ros/executors.py)
    executor.add_node(node)
    try:
        while stop.requested is None and node.context.ok():
            executor.spin_once(timeout_sec=SIGNAL_POLL)
    except ExternalShutdownException:
        pass


def close_node(node: Node, deliver_wait: float = DELIVERY_WAIT) -> None:
    """Run ``node.close()`` if it has one (a failure is reported, not raised: the others still
    close), wait at most ``deliver_wait`` seconds for its last /diagnostics statuses to be
    delivered, destroy it."""
    close = getattr(node, "close", None)
    if close is not None:
        try:
            close()
        except Exception as exc:  # shutting down: report, do not mask the status
            print(f"warning: while closing {node.get_fully_qualified_name()}: {exc}",
                  file=sys.stderr)
    reporter = getattr(node, "diagnostics", None)
    if isinstance(reporter, DiagnosticsReporter):
        reporter.wait_delivered(deliver_wait)
    node.destroy_node()


def _close(node: Node | None) -> None:
    """Close and destroy ``node`` and shut rclpy down (destroying the last node of the context
    deletes its DDS participant: peers see it leave at once)."""
    if node is not None:
        close_node(node)
    rclpy.try_shutdown()
