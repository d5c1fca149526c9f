"""The measured frequency responses of a recorded bag (``fracmon identify --bag PATH``).

The bag's ``<ns>/excitation/plan`` and ``<ns>/response`` messages go through the identifier's
own code path: :func:`~fracmon_ros.ros.topics.plan_from_msg` and
:func:`~fracmon_ros.ros.topics.block_from_msg`, then
:meth:`~fracmon_ros.core.online.session.IdentifierSession.plan` and
:meth:`~fracmon_ros.core.online.session.IdentifierSession.ingest` with the identifier's window
settings (its parameters, or a params file as the node reads it), in the bag's log-time order.
Every window completed on the way is kept, with the sample time the identifier stamps its
estimate of that window with.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ...errors import UsageError

__all__ = ["BagWindow", "identifier_params", "bag_windows", "pick_window"]

PLAN = "/excitation/plan"
RESPONSE = "/response"


@dataclass(frozen=True)
class BagWindow:
    """One completed window of a bag: samples ``start … end`` (inclusive, the estimate's
    ``window_start_index``/``window_end_index``), its sample time (s, the estimate's stamp), the
    sample period (s) and its response."""

    number: int
    start: int
    end: int
    sample_time: float
    sample_period: float
    frequencies: np.ndarray
    response: np.ndarray


def identifier_params(params_file: str | Path | None) -> SimpleNamespace:
    """The identifier's parameter values: its declared defaults, overridden by what
    ``params_file`` gives the node ``identifier`` (``/**``, ``/**/identifier``, ``identifier``)."""
    from fracmon_ros.nodes.identifier import PARAMS

    from ..demos.processes import node_params

    values = {p.name: p.default for p in PARAMS}
    if params_file is not None:
        path = Path(params_file)
        try:
            values.update(node_params(path, "identifier"))
        except OSError as exc:
            raise UsageError(f"--params-file {path}: cannot read: {exc.strerror or exc}"
                             ) from None
        except (ValueError, AttributeError) as exc:  # yaml errors are ValueErrors
            raise UsageError(f"--params-file {path}: not a ROS params file: "
                             f"{str(exc).splitlines()[0]}") from None
    return SimpleNamespace(**values)


def _namespace(topics: dict[str, str], namespace: str | None, path: Path) -> str:
    """The formation namespace whose response blocks to use (the only one, or ``namespace``)."""
    found = sorted(name[:-len(RESPONSE)] for name, kind in topics.items()
                   if name.endswith(RESPONSE) and kind == "fracmon_msgs/msg/SampleBlock")
    if namespace is not None:
        ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
        if ns not in found:
            raise UsageError(f"--bag {path}: no {ns}{RESPONSE} topic (response topics: "
                             f"{', '.join(n + RESPONSE for n in found) or 'none'})")
        return ns
    if len(found) != 1:
        raise UsageError(f"--bag {path}: " + (
            f"{len(found)} formations ({', '.join(found)}); choose one with --namespace"
            if found else "no <namespace>/response topic of SampleBlock messages"))
    return found[0]


def bag_windows(path: str | Path, params: SimpleNamespace,
                namespace: str | None = None) -> tuple[str, list[BagWindow]]:
    """(namespace, every window the identifier with ``params`` completes on the bag)."""
    from fracmon_msgs.msg import ExcitationPlan, SampleBlock
    from rclpy.serialization import deserialize_message

    from fracmon_ros.bagio import BagReader
    from fracmon_ros.core.online.session import IdentifierSession
    from fracmon_ros.nodes.identifier import monitor_config
    from fracmon_ros.ros.topics import block_from_msg, plan_from_msg

    bag = Path(path)
    if not bag.exists():
        raise UsageError(f"--bag {bag}: no such file or directory")
    session = IdentifierSession(monitor_config(params),
                                unplanned=params.excitation == "unplanned", windows_only=True)
    windows: list[BagWindow] = []

    def collect(results) -> None:
        if session.unplanned_refused:
            raise UsageError(f"--bag {bag}: {session.last_error}")
        if not results or session.monitor.source is None:
            return
        dt = session.monitor.source.sample_period
        for win in session.take_windows():
            windows.append(BagWindow(
                len(windows), win.start, win.end - 1, session.window_sample_time(win), dt,
                np.asarray(win.response.frequencies, float),
                np.asarray(win.response.response, complex)))

    with BagReader(bag) as reader:
        ns = _namespace({t.name: t.typename for t in reader.topics}, namespace, bag)
        types = {ns + PLAN: ExcitationPlan, ns + RESPONSE: SampleBlock}
        for topic, _log_ns, data in reader.messages(set(types)):
            msg = deserialize_message(data, types[topic.name])
            if topic.name == ns + RESPONSE:
                collect([session.ingest(block_from_msg(msg))])
            else:  # the node refuses an inconsistent plan and goes on, so do we
                collect(session.plan(lambda msg=msg: plan_from_msg(msg), int(msg.plan_id),
                                     float(msg.start_time)))
    if not windows:
        refused = session.monitor.counters["rejected_plans"]
        why = "" if session.unplanned or session.monitor.plan is not None else \
            f" ({session.last_error})" if refused else f" (no {ns}{PLAN} message)"
        raise UsageError(f"--bag {bag}: no complete window in {ns}{RESPONSE}{why}")
    return ns, windows


def pick_window(windows: list[BagWindow], number: int | None = None,
                sample_time: float | None = None) -> BagWindow:
    """The window ``number`` (from 0; negative counts from the end), or the one whose sample
    time is ``sample_time`` (within half a sample period), or else the last one."""
    if sample_time is not None:
        best = min(windows, key=lambda win: abs(win.sample_time - sample_time))
        if not abs(best.sample_time - sample_time) <= 0.5 * best.sample_period:
            times = [f"{win.sample_time:.6g}" for win in windows]
            ends = ", ".join(times if len(times) <= 6 else [*times[:3], "…", *times[-2:]])
            raise UsageError(f"--window-end {sample_time:g}: no window ends there; the "
                             f"{len(windows)} windows end at {ends} s")
        return best
    if number is None:
        return windows[-1]
    if not -len(windows) <= number < len(windows):
        raise UsageError(f"--window {number}: the bag has {len(windows)} complete windows "
                         f"(0 … {len(windows) - 1}, or -1 for the last)")
    return windows[number]
