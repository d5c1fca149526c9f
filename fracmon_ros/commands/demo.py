"""``fracmon demo``: run the monitoring graph, inject damage, watch the alert.

Starts ``recorder``, ``identifier``, ``network_sim`` and ``sweep_excitation`` as separate
processes (``--ros-args --params-file config/<scenario>.yaml -r __ns:=<namespace>``), waits for
the healthy baseline, sets ``network_sim``'s ``damage`` parameter through the standard parameter
service, prints the order estimates and the alert as they arrive, stops the graph (SIGINT, then
SIGKILL after a grace period), and leaves the bag under ``<out>/<YYYYmmdd-HHMMSS>/bag`` and the
node logs beside it in ``logs/``.

ROS environment: the demo and its nodes use the caller's ``ROS_DOMAIN_ID`` (ROS default 0 when
unset) and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (``LOCALHOST`` when unset, so an unconfigured run
stays on this machine).  Run two demos at once only on different domains.

``--scenario walker`` runs the walker instead (:mod:`.walker_demo`: ``walker_sim`` and the
recorder with ``config/walker.yaml``, a kick mid-stride, the summary once the step length has
recovered); it takes the same ``--params-file``, ``--json``, ``--out``, ``--no-record``,
``--real-time-factor`` and ``--timeout`` (``--damage`` does not apply).

Detection delay: sample time of the alert (the end of the window that confirmed it) minus the
sample time at which ``network_sim`` applied the damage (its ``/diagnostics`` key
``damage_applied_at``).

The damage is injected relative to what the identifier has processed, not to what the simulator
has produced: after the baseline, the demo waits (up to ``--catch-up`` s) until the identifier's
sample-time lag behind the stream (``lag_sample_s`` on its ``/diagnostics``) is within one
excitation period, so a busy machine delays the injection, not the verdict.  The summary gives
the identifier's lag at the injection, its largest block-to-estimate latency and the windows it
skipped because it was behind.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from fracmon_ros.core.identification.formatting import format_order

from ..errors import UsageError
from .processes import (
    NodeProcess,
    config_dir,
    node_command,
    node_params,
    stop_nodes,
    write_overrides,
)

__all__ = ["SCENARIOS", "Scenario", "register", "run"]


@dataclass(frozen=True)
class Scenario:
    config: str
    namespace: str
    damage: tuple[str, ...]
    kind: str | None
    """Alert kind expected (None: no alert expected)."""
    order: float
    """Dominant order expected after the damage."""
    description: str


SCENARIOS = {
    "tree_spring": Scenario("demo.yaml", "/coverage", ("spring:1:1=0.1",), "stiffness_loss",
                            2 / 3, "7-layer coverage tree, first spring at 10 %"),
    "tree_damper": Scenario("tree_damper.yaml", "/coverage", ("damper:1:1=0.1",),
                            "damping_loss", 1 / 3, "7-layer coverage tree, first damper at 10 %"),
    "ladder_spring": Scenario("ladder.yaml", "/driving", ("spring:1=0.1",), "stiffness_loss",
                              1 / 3, "1000-vehicle driving ladder, first spring at 10 %"),
    "no_damage": Scenario("no_damage.yaml", "/coverage", (), None, 0.5,
                          "7-layer coverage tree, no damage (false-alarm check)"),
}

NODES = ("identifier", "network_sim", "sweep_excitation")


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "demo", help="run the monitoring graph, inject damage, show the alert",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", choices=sorted([*SCENARIOS, "walker"]),
                        default="tree_spring",
                        help="what to run (default tree_spring: " +
                             SCENARIOS["tree_spring"].description.replace("%", "%%") +
                             "; walker: the two-link PD^q walker kicked mid-stride, "
                             "config/walker.yaml)")
    parser.add_argument("--params-file", type=Path, default=None,
                        help="ROS params file instead of the scenario's config/*.yaml")
    parser.add_argument("--damage", action="append", default=None, metavar="SPEC",
                        help="damage to inject instead of the scenario's (repeatable)")
    parser.add_argument("--json", action="store_true", help="print only the summary, as JSON")
    parser.add_argument("--out", type=Path, default=Path("runs"),
                        help="directory for the run (default runs/)")
    parser.add_argument("--no-record", action="store_true", help="do not start the recorder")
    parser.add_argument("--real-time-factor", type=float, default=None,
                        help="override the scenario's sample-time speed-up")
    parser.add_argument("--timeout", type=float, default=120.0,
                        help="give up after this many wall seconds (default 120)")
    parser.add_argument("--catch-up", type=float, default=20.0,
                        help="wall seconds to wait, after the baseline, for the identifier to "
                             "lag less than one period behind the stream (default 20)")
    parser.set_defaults(func=run)


# --------------------------------------------------------------------------------------------
@dataclass
class _Watch:
    """What the demo node has seen."""

    plan_period: float = float("nan")
    estimates: list = field(default_factory=list)
    alerts: list = field(default_factory=list)
    applied_at: float | None = None
    applied_damage: str = ""
    alert_wall: float | None = None
    identifier: dict = field(default_factory=dict)
    """Key-values of the identifier's last ``/diagnostics`` status."""


def _suspects(msg) -> str:
    """``spring:1:1 x0.1 (1.00), …`` of a DamageAlert."""
    return ", ".join(f"{c} x{f:.3g} ({p:.2f})" for c, f, p in zip(
        msg.suspected_components, msg.estimated_factors, msg.likelihoods, strict=False))


def _draw_order_spectrum(estimates: list, n_baseline: int, path: Path) -> Path | None:
    """PNG of the local order across the band (phase and slope) of the last baseline estimate
    and of the last estimate, from the OrderEstimate fields: which band moved."""
    if len(estimates) <= n_baseline:
        return None
    import numpy as np

    from fracmon_ros.core.identification.order_spectrum import OrderSpectrum
    from fracmon_ros.figures.spectrum import plot_order_spectrum

    def spectrum(msg) -> OrderSpectrum:
        nan = np.full(len(msg.frequencies), np.nan)
        return OrderSpectrum(np.asarray(msg.frequencies), np.asarray(msg.local_order_phase),
                             np.asarray(msg.local_order_slope), nan, nan)

    def seconds(msg) -> float:
        return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

    base, last = estimates[n_baseline - 1], estimates[-1]
    return plot_order_spectrum(
        [(f"baseline (t = {seconds(base):.0f} s)", spectrum(base)),
         (f"last estimate (t = {seconds(last):.0f} s)", spectrum(last))],
        path, title="local order across the band")


def _number(text) -> float | None:
    """A ``/diagnostics`` value as a finite number, or None."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def run(args: argparse.Namespace) -> int:
    if args.scenario == "walker":
        from .walker_demo import run_walker_demo

        return run_walker_demo(args)
    scenario = SCENARIOS[args.scenario]
    params_file = args.params_file or (config_dir() / scenario.config)
    if not params_file.is_file():
        raise UsageError(f"params file {params_file} not found")
    damage = tuple(args.damage) if args.damage is not None else scenario.damage
    ident = node_params(params_file, "identifier")
    n_baseline = int(ident.get("baseline_estimates", 3))
    say = (lambda *a, **k: None) if args.json else (lambda *a, **k: print(*a, **k, flush=True))

    wall0 = time.monotonic()
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run_dir = args.out / stamp
    suffix = 1
    while run_dir.exists():
        run_dir = args.out / f"{stamp}-{suffix}"
        suffix += 1
    logs = run_dir / "logs"
    logs.mkdir(parents=True)
    bag = run_dir / "bag"

    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    ns = scenario.namespace

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.signals import SignalHandlerOptions

    from ..ros.blocks import DIAGNOSTICS_QOS, PLAN_QOS, RESULT_QOS, from_time

    say(f"fracmon demo: {scenario.description}")
    say(f"  params {params_file}, namespace {ns}, ROS_DOMAIN_ID "
        f"{env.get('ROS_DOMAIN_ID', '0 (default)')}, run directory {run_dir}")

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("fracmon_demo", namespace=ns)
    watch = _Watch()

    def on_plan(msg: ExcitationPlan) -> None:
        watch.plan_period = float(msg.period)

    def on_estimate(msg: OrderEstimate) -> None:
        watch.estimates.append(msg)
        t = from_time(msg.header.stamp)
        tag = ""
        if len(watch.estimates) <= n_baseline:
            tag = f"  [baseline {len(watch.estimates)}/{n_baseline}]"
        say(f"  t = {t:9.1f} s  order {format_order(msg.dominant_order, digits=3):>5}  mean "
            f"{msg.mean_order:.3f}  J {msg.cost_j:6.3f}  {msg.model}{tag}")

    def on_alert(msg: DamageAlert) -> None:
        watch.alerts.append(msg)
        if watch.alert_wall is None and msg.level > 0:
            watch.alert_wall = time.monotonic()
        label = "UPDATE" if msg.update_of else "ALERT"
        say(f"  {label} [{('OK', 'WARN', 'ERROR')[min(msg.level, 2)]}] {msg.kind_name}: "
            f"{msg.message}")
        if msg.suspected_components:
            say(f"        suspected: {_suspects(msg)}")

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == f"{ns}/identifier: fractional order":
                watch.identifier = {kv.key: kv.value for kv in st.values}
            if st.name != f"{ns}/network_sim: simulation":
                continue
            values = {kv.key: kv.value for kv in st.values}
            applied = values.get("damage_applied_at", "nan")
            if values.get("damage", "none") != "none" and applied not in ("nan", ""):
                if watch.applied_at is None:
                    watch.applied_at = float(applied)
                    watch.applied_damage = values["damage"]
                    say(f"  network_sim applied {values['damage']} at sample time "
                        f"{watch.applied_at:.1f} s")

    node.create_subscription(ExcitationPlan, "excitation/plan", on_plan, PLAN_QOS)
    node.create_subscription(OrderEstimate, "order_estimate", on_estimate, RESULT_QOS)
    node.create_subscription(DamageAlert, "damage_alert", on_alert, RESULT_QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, DIAGNOSTICS_QOS)

    children: list[NodeProcess] = []
    ros_args = ["--ros-args", "--params-file", str(params_file), "-r", f"__ns:={ns}"]
    outcome = "ok"
    injected_wall = None
    lag_at_injection = None

    def spin(seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return
            rclpy.spin_once(node, timeout_sec=min(0.05, left))

    def spin_until(predicate, timeout: float, what: str) -> bool:
        deadline = min(time.monotonic() + timeout, wall0 + args.timeout)
        while not predicate():
            for child in children:
                if not child.alive():
                    raise RuntimeError(f"{child.name} exited (status {child.popen.returncode}) "
                                       f"while waiting for {what}:\n{child.tail()}")
            if time.monotonic() >= deadline:
                return False
            rclpy.spin_once(node, timeout_sec=0.05)
        return True

    def sample_now() -> float:
        return from_time(watch.estimates[-1].header.stamp) if watch.estimates else 0.0

    try:
        if not args.no_record:
            children.append(NodeProcess("recorder", node_command("recorder") + [
                "--ros-args", "-p", f"output:={bag}", "-r", f"__ns:={ns}"], env,
                logs / "recorder.log"))
        # all at once; the excitation starts when the simulator, the identifier (and the
        # recorder) listen, so no block is lost
        listeners = 1 if args.no_record else 2
        sweep = {"min_subscribers": listeners, "min_response_subscribers": listeners}
        if args.real_time_factor is not None:
            sweep["real_time_factor"] = float(args.real_time_factor)
        overrides = write_overrides(run_dir / "overrides.yaml", {"sweep_excitation": sweep})
        for name in NODES:
            children.append(NodeProcess(name, node_command(name) + ros_args
                                   + ["--params-file", str(overrides)], env,
                                   logs / f"{name}.log"))
        say(f"  graph started ({', '.join(c.name for c in children)}); learning the healthy "
            f"baseline from {n_baseline} estimates")
        if not spin_until(lambda: len(watch.estimates) >= n_baseline, args.timeout,
                          "the baseline"):
            raise RuntimeError(f"no baseline within {args.timeout} s")
        baseline = [e.dominant_order for e in watch.estimates[:n_baseline]]
        baseline_order = sum(baseline) / len(baseline)
        baseline_time = from_time(watch.estimates[n_baseline - 1].header.stamp)
        period = watch.plan_period
        say(f"  baseline: dominant order {format_order(baseline_order, digits=3)} at t = "
            f"{baseline_time:.1f} s (excitation period {period:.6g} s)")
        if damage:
            def caught_up() -> bool:
                lag = _number(watch.identifier.get("lag_sample_s"))
                return lag is not None and lag <= period

            if not spin_until(caught_up, args.catch_up, "the identifier to catch up"):
                say(f"  the identifier is still more than one period behind after "
                    f"{args.catch_up:.0f} s (lag {watch.identifier.get('lag_sample_s')} s); "
                    "injecting anyway")
            lag_at_injection = _number(watch.identifier.get("lag_sample_s"))
            client = AsyncParameterClient(node, f"{ns}/network_sim")
            if not client.wait_for_services(10.0):
                raise RuntimeError(f"parameter service of {ns}/network_sim not available")
            say(f"  injecting {', '.join(damage)} through {ns}/network_sim's parameter service")
            injected_wall = time.monotonic()
            future = client.set_parameters([Parameter("damage", Parameter.Type.STRING_ARRAY,
                                                      list(damage))])
            rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
            result = future.result()
            if result is None or not result.results[0].successful:
                reason = result.results[0].reason if result is not None else "no answer"
                raise RuntimeError(f"network_sim refused damage {damage}: {reason}")
            expected_kind = scenario.kind if args.damage is None else None
            got = spin_until(lambda: any(a.level > 0 for a in watch.alerts), args.timeout,
                             "the alert")
            if not got:
                outcome = "no alert"
            elif expected_kind is not None and watch.alerts[0].kind_name != expected_kind:
                outcome = f"alert kind {watch.alerts[0].kind_name}, expected {expected_kind}"
            first = next((a for a in watch.alerts if a.level > 0), None)
            if first is not None and first.preliminary:
                # the identifier localises again on the first window after the change and
                # publishes an update of the alert: wait up to two periods for it
                until = from_time(first.header.stamp) + 2 * (
                    watch.plan_period if math.isfinite(watch.plan_period) else 100.0)
                spin_until(lambda: sample_now() >= until or any(
                    a.update_of == first.alert_id for a in watch.alerts),
                    30.0, "the localisation update")
            spin_until(lambda: watch.applied_at is not None, 3.0, "damage_applied_at")
            spin(0.3)
        else:
            # watch as long as a detection would take (3 periods), expecting silence
            until = baseline_time + 3 * (period if math.isfinite(period) else 100.0)
            spin_until(lambda: sample_now() >= until, args.timeout, "the end of the run")
            if any(a.level > 0 for a in watch.alerts):
                outcome = "false alarm"
    except KeyboardInterrupt:
        outcome = "interrupted"
    except RuntimeError as exc:
        outcome = f"failed: {exc}"
    finally:
        def settle() -> None:  # take what the stopping nodes still publish
            try:
                spin(0.3)
            except Exception:
                pass

        codes = stop_nodes(children, ("sweep_excitation", "network_sim", "identifier"), settle)
        node.destroy_node()
        rclpy.try_shutdown()

    wall = time.monotonic() - wall0
    spectrum_png = _draw_order_spectrum(watch.estimates, n_baseline, run_dir / "order_spectrum.png")
    alerts = [a for a in watch.alerts if a.level > 0]
    first = alerts[0] if alerts else None
    delay = (from_time(first.header.stamp) - watch.applied_at
             if first is not None and watch.applied_at is not None else None)
    summary = {
        "scenario": args.scenario,
        "outcome": outcome,
        "bag": None if args.no_record else str(bag),
        "run_dir": str(run_dir),
        "baseline_order": (sum(e.dominant_order for e in watch.estimates[:n_baseline])
                           / n_baseline if len(watch.estimates) >= n_baseline else None),
        "damage": list(damage),
        "injected_at": watch.applied_at,
        "alerts": [{"kind": a.kind_name, "order": a.current_order,
                    "sample_time": from_time(a.header.stamp), "level": int(a.level),
                    "order_shift": a.order_shift, "magnitude_shift_db": a.magnitude_shift_db,
                    "severity": a.severity, "message": a.message,
                    "suspected_components": list(a.suspected_components),
                    "estimated_factors": list(a.estimated_factors),
                    "likelihoods": list(a.likelihoods),
                    "update": a.update_of > 0} for a in alerts],
        "detection_delay_s": delay,
        "detection_delay_periods": (delay / watch.plan_period
                                    if delay is not None and watch.plan_period > 0 else None),
        "detection_wall_delay_s": (watch.alert_wall - injected_wall
                                   if watch.alert_wall is not None and injected_wall else None),
        "period_s": watch.plan_period if math.isfinite(watch.plan_period) else None,
        "identifier_lag_at_injection_s": lag_at_injection if damage else None,
        "identifier_max_latency_s": _number(watch.identifier.get("latency_max_s")),
        "identifier_skipped_windows": _number(watch.identifier.get("skipped_windows")),
        "identifier_dropped_blocks": _number(watch.identifier.get("dropped_blocks")),
        "estimates": len(watch.estimates),
        "final_order": watch.estimates[-1].dominant_order if watch.estimates else None,
        "exit_codes": codes,
        "order_spectrum_png": None if spectrum_png is None else str(spectrum_png),
        "wall_time_s": wall,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print()
        print(f"summary ({args.scenario}): {outcome}")
        if summary["baseline_order"] is not None:
            print(f"  baseline order      {format_order(summary['baseline_order'], digits=3)}")
        if damage:
            at = "n/a" if watch.applied_at is None else f"{watch.applied_at:.1f} s"
            print(f"  damage              {', '.join(damage)} applied at sample time {at}")
        for a, msg in zip(summary["alerts"], alerts, strict=True):
            print(f"  {'update' if a['update'] else 'alert':<20}{a['kind']} at t = "
                  f"{a['sample_time']:.1f} s, order {format_order(a['order'], digits=3)}, |G| "
                  f"{a['magnitude_shift_db']:+.2f} dB, severity {a['severity']:.2f}")
            if a["suspected_components"]:
                print(f"  {'':<20}suspected {_suspects(msg)}")
        if not alerts:
            print("  alerts              none")
        if delay is not None:
            print(f"  detection delay     {delay:.1f} s sample time "
                  f"({summary['detection_delay_periods']:.2f} excitation periods), "
                  f"{summary['detection_wall_delay_s']:.2f} s wall time")
        lat, skipped = summary["identifier_max_latency_s"], summary["identifier_skipped_windows"]
        if lat is not None:
            print(f"  identifier          latency ≤ {lat:.2f} s wall, "
                  f"{int(skipped or 0)} stale windows skipped")
        if summary["bag"]:
            print(f"  bag                 {bag}")
        if spectrum_png is not None:
            print(f"  order spectrum      {spectrum_png} (baseline vs last estimate)")
        print(f"  node logs           {logs}")
        print(f"  wall time           {wall:.1f} s")
    return 0 if outcome == "ok" else 1
