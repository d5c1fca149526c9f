"""The walker scenario of ``fracmon demo``: walk, take a kick, recover.

:func:`run_walker_demo` starts ``recorder`` (unless ``--no-record``) and ``walker_sim``
(``--ros-args --params-file config/walker.yaml -r __ns:=/walker``) as separate processes, prints
every step from ``/walker/gait_metrics`` as it arrives, waits for the disturbance the params file
schedules (default: θ̇2 += 3.4 rad/s at sample time 10 s) and for the walker to recover —
``recovery_steps`` consecutive steps whose length is within ``tolerance`` of the step length
before the kick — stops the processes (SIGINT; the recorder last) and prints a summary, or with
``--json`` only the summary.  The bag is ``<out>/<YYYYmmdd-HHMMSS>/bag``, node logs beside it.

It takes the ``fracmon demo`` options (``--params-file``, ``--json``, ``--out``,
``--no-record``, ``--real-time-factor``, ``--timeout``); ``demo`` dispatches to it for
``--scenario walker``.  ROS environment as ``demo``: the caller's ``ROS_DOMAIN_ID``, discovery
``LOCALHOST`` unless set.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

from ...errors import UsageError
from .processes import (
    NodeProcess,
    config_dir,
    new_run_dir,
    node_command,
    node_params,
    stop_nodes,
    stop_on_termination,
    write_overrides,
)

__all__ = ["NAMESPACE", "recovery_index", "run_walker_demo"]

NAMESPACE = "/walker"
CONFIG = "walker.yaml"


def recovery_index(lengths: list[float], reference: float, tolerance: float = 1e-3,
                   run: int = 3) -> int | None:
    """Index of the first of ``run`` consecutive steps within ``tolerance`` of ``reference``."""
    count = 0
    for i, length in enumerate(lengths):
        count = count + 1 if abs(length - reference) <= tolerance else 0
        if count >= run:
            return i - run + 1
    return None


def run_walker_demo(args: argparse.Namespace, recovery_steps: int = 3,
                    tolerance: float = 1e-3) -> int:
    """Run the walker scenario (module docstring); exit status 0 when the walker recovered."""
    params_file = getattr(args, "params_file", None) or (config_dir() / CONFIG)
    params_file = Path(params_file)
    if not params_file.is_file():
        raise UsageError(f"params file {params_file} not found")
    params = node_params(params_file, "walker_sim")
    t_kick = float(params.get("disturbance_time", 0.0))
    kick = float(params.get("disturbance_size", 0.0))
    as_json = bool(getattr(args, "json", False))
    no_record = bool(getattr(args, "no_record", False))
    timeout = float(getattr(args, "timeout", 120.0) or 120.0)
    rtf = getattr(args, "real_time_factor", None)
    say = (lambda *a, **k: None) if as_json else (lambda *a, **k: print(*a, **k, flush=True))

    wall0 = time.monotonic()
    run_dir = new_run_dir(Path(getattr(args, "out", None) or "runs"))
    logs = run_dir / "logs"
    bag = run_dir / "bag"
    # a node-specific params-file entry beats `-p`: overrides go in a second params file
    overrides: dict[str, object] = {"min_subscribers": 1 if no_record else 2}
    if rtf is not None:
        overrides["real_time_factor"] = float(rtf)
    override_file = write_overrides(run_dir / "overrides.yaml", {"walker_sim": overrides})

    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]

    import rclpy
    from fracmon_msgs.msg import GaitMetrics
    from rclpy.signals import SignalHandlerOptions

    from ...nodes.walker_sim import GAIT_QOS
    from ...ros.topics import from_time

    say("fracmon demo: two-link PD^q walker, kicked mid-stride")
    say(f"  params {params_file}, namespace {NAMESPACE}, ROS_DOMAIN_ID "
        f"{env.get('ROS_DOMAIN_ID', '0 (default)')}, run directory {run_dir}")
    if kick:
        say(f"  disturbance: dtheta2 += {kick:g} rad/s at sample time {t_kick:g} s")
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("fracmon_walker_demo", namespace=NAMESPACE)
    steps: list[GaitMetrics] = []

    def on_step(msg: GaitMetrics) -> None:
        steps.append(msg)
        t = from_time(msg.header.stamp)
        say(f"  t = {t:7.2f} s  step {msg.step_index:3d}  length {msg.step_length:.4f} m  "
            f"time {msg.step_time:.3f} s  ∫|h| {msg.int_abs_h:.5f}  peak |u| "
            f"{msg.peak_abs_u:6.2f} N·m  ({msg.controller} q = {msg.q:g})")

    node.create_subscription(GaitMetrics, "gait_metrics", on_step, GAIT_QOS)
    children: list[NodeProcess] = []
    outcome = "ok"
    reference = math.nan
    recovered: int | None = None
    after: list[GaitMetrics] = []

    def status() -> bool:
        nonlocal reference, recovered, after
        before = [s for s in steps if from_time(s.header.stamp) <= t_kick]
        after = [s for s in steps if from_time(s.header.stamp) > t_kick]
        if not kick:
            return len(steps) >= 10
        if not before or not after:
            return False
        reference = before[-1].step_length
        recovered = recovery_index([s.step_length for s in after], reference, tolerance,
                                   recovery_steps)
        return recovered is not None

    stop_on_termination()  # SIGTERM/SIGHUP: stop the nodes as on a Ctrl-C
    try:
        if not no_record:
            children.append(NodeProcess("recorder", node_command("recorder") + [
                "--ros-args", "-p", f"output:={bag}", "-r", f"__ns:={NAMESPACE}"], env,
                logs / "recorder.log"))
        children.append(NodeProcess("walker_sim", node_command("walker_sim") + [
            "--ros-args", "--params-file", str(params_file), "--params-file", str(override_file),
            "-r", f"__ns:={NAMESPACE}"], env, logs / "walker_sim.log"))
        deadline = wall0 + timeout
        while not status():
            for child in children:
                if not child.alive():
                    raise RuntimeError(f"{child.name} exited (status {child.popen.returncode})"
                                       f":\n{child.tail()}")
            if time.monotonic() >= deadline:
                outcome = "not recovered" if steps else "no steps"
                break
            rclpy.spin_once(node, timeout_sec=0.05)
    except KeyboardInterrupt:
        outcome = "interrupted"
    except RuntimeError as exc:
        outcome = f"failed: {exc}"
    finally:
        codes = stop_nodes(children)
        node.destroy_node()
        rclpy.try_shutdown()

    rec = after[recovered] if recovered is not None else None
    before_time = next((s.step_time for s in reversed(steps)
                        if from_time(s.header.stamp) <= t_kick), None)
    summary = {
        "scenario": "walker",
        "outcome": outcome,
        "steps": len(steps),
        "controller": steps[-1].controller if steps else None,
        "q": steps[-1].q if steps else None,
        "step_length_before": None if math.isnan(reference) else reference,
        "step_time_before": before_time,
        "step_time_at_recovery": rec.step_time if rec is not None else None,
        "disturbance": {"time": t_kick, "size": kick},
        "recovered_after_steps": recovered,
        "recovery_sample_time": from_time(rec.header.stamp) if rec is not None else None,
        "max_int_abs_h_after": max((s.int_abs_h for s in after), default=None),
        "max_peak_u_after": max((s.peak_abs_u for s in after), default=None),
        "bag": None if no_record else str(bag),
        "run_dir": str(run_dir),
        "exit_codes": codes,
        "wall_time_s": time.monotonic() - wall0,
    }
    if as_json:
        print(json.dumps(summary, indent=2))
    else:
        print()
        print(f"summary (walker): {outcome}")
        if recovered is not None:
            print(f"  step length {reference:.4f} m before the kick; back within "
                  f"{tolerance * 1e3:g} mm after {recovered} step(s), at sample time "
                  f"{summary['recovery_sample_time']:.2f} s (step time then "
                  f"{summary['step_time_at_recovery']:.3f} s, {before_time:.3f} s before: "
                  "the walker is still faster and slows down over the next ~20 steps)")
        if summary["bag"]:
            print(f"  bag                 {bag}")
        print(f"  node logs           {logs}")
        print(f"  wall time           {summary['wall_time_s']:.1f} s")
    return 0 if outcome == "ok" else 1
