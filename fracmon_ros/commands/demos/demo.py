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

``--formations N`` runs N formations ``/f1 … /fN`` at once instead, their networks and damage
schedules from one params file (default ``config/fleet.yaml``; :mod:`.formations` says how it
is read and how formations beyond those it lists cycle through them), with one recorder (in
the global namespace) for all; each formation's schedule runs on its own (its baseline, its
injection, its alert, :mod:`.demo_formation`), and the summary gives each formation's network,
baseline, damage, alerts, detection delay and outcome (ok, missed, false alarm, wrong kind,
failed — e.g. a formation that never came up), and the fleet's verdict: exit status 0 only if
every formation's outcome is ok.  Each node is started with ``<run>/params.yaml``: exactly the
parameters planned for it (the params file's entries resolved for its namespace, plus the
demo's overrides), so a cycled copy gets its formation's settings.

``--attach`` starts no node: the schedules run against formations already running (e.g.
``ros2 launch fracmon_ros fleet.launch.xml``, which starts them with ``config/fleet.yaml``),
the baseline being the first estimates the demo hears; the fleet_monitor's summary is in the
result if one runs.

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
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from fracmon_ros.core.errors import FracmonError
from fracmon_ros.core.identification.formatting import format_order

from ...errors import UsageError
from .demo_formation import FormationRun, draw_order_spectrum, suspects
from .discovery import DISCOVERY_MODES, DiscoveryServer, discovery_env
from .formations import (
    FORMATION_NODES,
    FormationPlan,
    plan_formation,
    plan_formations,
    read_params_file,
    resolved_entries,
)
from .processes import (
    NodeProcess,
    config_dir,
    new_run_dir,
    node_command,
    stop_nodes,
    stop_on_termination,
)

__all__ = ["LOCALHOST_PARTICIPANTS", "SCENARIOS", "Scenario", "discovery_warning",
           "formation_count", "register", "run"]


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

NODES = FORMATION_NODES

LOCALHOST_PARTICIPANTS = 32
"""ROS processes of one domain that find each other with ``ROS_AUTOMATIC_DISCOVERY_RANGE``
``LOCALHOST`` on one machine (rmw_fastrtps announces to the first 32 participant ports of
127.0.0.1, without multicast)."""


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "demo", help="run the monitoring graph, inject damage, show the alert",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", choices=sorted([*SCENARIOS, "walker"]),
                        default=None,
                        help="what to run (default tree_spring: " +
                             SCENARIOS["tree_spring"].description.replace("%", "%%") +
                             "; walker: the two-link PD^q walker kicked mid-stride, "
                             "config/walker.yaml)")
    parser.add_argument("--formations", default=None, metavar="N",
                        help="run N formations /f1 … /fN instead, with their networks and "
                             "damage schedules from one params file (default "
                             "config/fleet.yaml; formations beyond those it lists cycle "
                             "through them), one recorder for all; a summary per formation")
    parser.add_argument("--hosts", default="auto", metavar="K",
                        help="with --formations: run the formations' nodes in K formation "
                             "host processes (formation_host; dealt round-robin, largest "
                             "networks first); auto (default) = the number of CPU cores this "
                             "process may use, at most N; 0 = every node its own process")
    parser.add_argument("--discovery", choices=DISCOVERY_MODES, default=None,
                        help="how the processes find each other: localhost (the default "
                             "unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise), subnet "
                             "(multicast) or server (a Fast DDS Discovery Server the demo "
                             "starts, ROS_DISCOVERY_SERVER for every process)")
    parser.add_argument("--attach", action="store_true",
                        help="start no node: run the schedules against formations already "
                             "running with the same params file (e.g. ros2 launch fracmon_ros "
                             "fleet.launch.xml); the baseline is the first estimates heard")
    parser.add_argument("--params-file", type=Path, default=None,
                        help="ROS params file instead of the scenario's config/*.yaml (or "
                             "of config/fleet.yaml with --formations)")
    parser.add_argument("--damage", action="append", default=None, metavar="SPEC",
                        help="damage to inject instead of the scenario's (repeatable)")
    parser.add_argument("--json", action="store_true", help="print only the summary, as JSON")
    parser.add_argument("--out", type=Path, default=Path("runs"),
                        help="directory for the run (default runs/)")
    parser.add_argument("--no-record", action="store_true", help="do not start the recorder")
    parser.add_argument("--real-time-factor", type=float, default=None,
                        help="override the sample-time speed-up of the scenario (of every "
                             "formation)")
    parser.add_argument("--timeout", type=float, default=None,
                        help="give up after this many wall seconds (default 90 + 30 per "
                             "formation: 120 for one)")
    parser.add_argument("--catch-up", type=float, default=20.0,
                        help="wall seconds to wait, after the baseline, for the identifier to "
                             "lag less than one period behind the stream (default 20)")
    parser.set_defaults(func=run)


# --------------------------------------------------------------------------------------------
def formation_count(text: str) -> int:
    """``--formations``: a whole number ≥ 1 (else one error line)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise UsageError(f"--formations {text}: expected a whole number of formations ≥ 1")
    return value


def host_count(text: str, formations: int) -> int:
    """``--hosts``: ``auto`` (the usable cores, at most ``formations``), 0 (a process per
    node) or a whole number ≥ 1 (at most ``formations``), else one error line."""
    if text == "auto":
        return max(1, min(formations, len(os.sched_getaffinity(0))))
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise UsageError(f"--hosts {text}: expected auto, 0 or a whole number of host "
                         "processes")
    return min(value, formations)


def host_formations(runs: list, hosts: int) -> list[list]:
    """The formations (:class:`FormationRun`, or anything with a ``.plan``) of each of ``hosts``
    hosts: dealt round-robin in order of network size, largest first (the formation order
    among equals), so that every host gets as many formations as another ±1 and the large
    networks are spread over the hosts; each host's in formation order.

    Round-robin by number would put a params file's cycled copies of one formation on one host
    (``config/fleet.yaml``'s four listed formations and two hosts: every 1000-vehicle ladder on
    host 2), and a ladder's damage costs its host a re-discretisation while every formation's
    estimates wait on that host."""
    order = sorted(range(len(runs)), key=lambda i: -getattr(runs[i], "plan", runs[i]).model.n_nodes)
    return [[runs[i] for i in sorted(order[k::hosts])] for k in range(hosts)]


def discovery_warning(processes: int, discovery_range: str) -> str | None:
    """Why ``processes`` ROS processes may not all find each other, or None."""
    if discovery_range != "LOCALHOST" or processes <= LOCALHOST_PARTICIPANTS:
        return None
    return (f"{processes} ROS processes with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, which "
            f"finds only about {LOCALHOST_PARTICIPANTS} on one machine: some formations may "
            "never come up (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET finds them all)")


def _plans(args: argparse.Namespace) -> tuple[str, Path, list[FormationPlan]]:
    """The run's title, params file and formations, from the command line."""
    if args.formations is not None:
        count = formation_count(args.formations)
        if args.scenario is not None or args.damage is not None:
            raise UsageError("--formations takes the formations and their damage from the "
                             "params file (config/fleet.yaml): no --scenario or --damage")
        params_file = args.params_file or (config_dir() / "fleet.yaml")
        if not params_file.is_file():
            raise UsageError(f"params file {params_file} not found")
        return (f"{count} formation{'s' if count > 1 else ''} from {params_file.name}",
                params_file, plan_formations(params_file, count))
    scenario = SCENARIOS[args.scenario or "tree_spring"]
    params_file = args.params_file or (config_dir() / scenario.config)
    if not params_file.is_file():
        raise UsageError(f"params file {params_file} not found")
    damage = tuple(args.damage) if args.damage is not None else scenario.damage
    expect = ("alert" if args.damage is not None else scenario.kind) if damage else "none"
    plan = plan_formation(read_params_file(params_file), scenario.namespace,
                          where=str(params_file), damage=damage, expect=expect)
    return scenario.description, params_file, [plan]


def run(args: argparse.Namespace) -> int:
    if args.scenario == "walker" and args.formations is None:
        if args.attach:
            raise UsageError("--attach runs damage schedules: not the walker's")
        from .walker_demo import run_walker_demo

        return run_walker_demo(args)
    title, params_file, plans = _plans(args)
    fleet = args.formations is not None
    attach = bool(args.attach)
    if attach and args.real_time_factor is not None:
        raise UsageError("--attach starts no node: the running ones keep their "
                         "real_time_factor")
    record = not (args.no_record or attach)
    timeout = args.timeout if args.timeout is not None else 90.0 + 30.0 * len(plans)
    out = sys.stdout if not args.json else None

    def say(text: str) -> None:
        if out is not None:
            print(text, file=out, flush=True)

    hosts = host_count(args.hosts, len(plans)) if fleet and not attach else 0
    wall0 = time.monotonic()
    run_dir = new_run_dir(args.out)
    logs, bag = run_dir / "logs", run_dir / "bag"
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    server = None
    if args.discovery is not None:
        if args.discovery == "server":
            server = DiscoveryServer(log=logs / "discovery_server.log").start()
        env = discovery_env(env, args.discovery, server)
    for name in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DISCOVERY_SERVER"):
        if name in env:  # this demo's own participant discovers the same way
            os.environ[name] = env[name]
    # the formations' nodes (started here or, with --attach, by a launch file), the recorder,
    # the fleet_monitor and this demo
    nodes = hosts if hosts else len(plans) * len(NODES)
    warning = None if server else discovery_warning(
        nodes + (not args.no_record) + fleet + 1, env["ROS_AUTOMATIC_DISCOVERY_RANGE"])
    if warning:
        print(f"fracmon demo: warning: {warning}", file=sys.stderr)
    # the excitation starts when the simulator, the identifier (and the recorder) listen, so
    # no block is lost; each node gets exactly its planned parameters from one file
    listeners = 2 if record else 1
    sweep = {"min_subscribers": listeners, "min_response_subscribers": listeners}
    if args.real_time_factor is not None:
        sweep["real_time_factor"] = float(args.real_time_factor)
    node_file = None if attach else run_dir / "params.yaml"
    if node_file is not None:
        # (formation hosts stagger their sweeps themselves: their spread_starts)
        entries = resolved_entries(plans, {"sweep_excitation": sweep})
        node_file.write_text(yaml.safe_dump(entries, sort_keys=False), encoding="utf-8")

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from ...nodes.formation_host import STATUS as HOST_STATUS
    from ...ros.diagnostics import ERROR
    from ...ros.topics import DIAGNOSTICS_QOS

    say(f"fracmon demo: {title}")
    where = plans[0].namespace if not fleet else f"{plans[0].namespace} … {plans[-1].namespace}"
    given = f" (as each node gets them: {node_file})" if node_file else ""
    say(f"  params {params_file}{given}, namespace{'s' * fleet} "
        f"{where}, ROS_DOMAIN_ID {env.get('ROS_DOMAIN_ID', '0 (default)')}, run directory "
        f"{run_dir}")
    found = f"server {server.locator}" if server else env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    say(f"  discovery: {found}"
        + (f"; {hosts} formation host{'s' * (hosts > 1)} (dealt largest network first)"
           if hosts else ""))
    if fleet:
        for plan in plans:
            copy = f" (settings of {plan.source})" if plan.source != plan.namespace else ""
            what = ", ".join(plan.damage) or "no damage"
            say(f"  {plan.namespace}: {plan.network}{copy}; {what}, expect {plan.expect}")

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor()
    runs: list[FormationRun] = []
    for plan in plans:
        node = rclpy.create_node("fracmon_demo", namespace=plan.namespace)
        executor.add_node(node)
        prefix = f"  {plan.namespace:<5} " if fleet else "  "
        runs.append(FormationRun(node, plan, lambda text, p=prefix: say(p + text),
                                 verbose=not fleet, catch_up=args.catch_up))
    by_namespace = {r.plan.namespace: r for r in runs}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            ns, _, name = st.name.rpartition("/")
            if ns not in by_namespace:
                continue
            if name.endswith(f": {HOST_STATUS}") and st.level == bytes([ERROR]):
                # a formation host says one of this formation's nodes failed
                by_namespace[ns].fail(f"{ns.strip('/')}/{name.split(':')[0]}: {st.message}")
            else:
                by_namespace[ns].on_status(name, {kv.key: kv.value for kv in st.values})

    runs[0].node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, DIAGNOSTICS_QOS)
    aggregated: list = []  # the fleet_monitor's summaries
    if fleet:
        from ...ros.fleet import AGG_TOPIC, FLEET_QOS

        runs[0].node.create_subscription(DiagnosticArray, AGG_TOPIC, aggregated.append,
                                         FLEET_QOS)

    children: list[NodeProcess] = []
    owner: dict[str, list[FormationRun]] = {}
    fleet_view = None
    stop_on_termination()  # SIGTERM/SIGHUP: stop the nodes as on a Ctrl-C
    try:
        if node_file is not None:
            _start_graph(runs, children, owner, node_file, env, logs,
                         bag if record else None, fleet, hosts)
        started = (", ".join(c.name for c in children) if not fleet else
                   ", ".join(c.name for c in children if c.name not in owner)
                   + f", {len(runs)} × ({', '.join(NODES)})"
                   + (f" in {hosts} formation host{'s' * (hosts > 1)}" if hosts else ""))
        say((f"  graph started ({started})" if children else
             "  attached to the running formations (no node started)")
            + f"; learning the healthy baseline{'s' * fleet} from "
            f"{plans[0].baseline_estimates} estimates")
        _drive(runs, children, owner, executor, wall0 + timeout, timeout)
        if aggregated:
            from ...ros.fleet import fleet_rows

            fleet_view = fleet_rows(aggregated[-1])
    except KeyboardInterrupt:
        for r in runs:
            r.finish("interrupted")
    finally:
        def settle() -> None:  # take what the stopping nodes still publish
            try:
                _spin(executor, 0.3)
            except Exception:
                pass

        codes = stop_nodes(children, ("sweep_excitation", "network_sim", "identifier"), settle)
        for r in runs:
            r.node.destroy_node()
        rclpy.try_shutdown()
        if server is not None:
            server.stop()

    wall = time.monotonic() - wall0
    summaries = []
    for r in runs:
        name = f"{r.plan.namespace.strip('/')}_" * fleet + "order_spectrum.png"
        png = draw_order_spectrum(r.seen.estimates, r.plan.baseline_estimates, run_dir / name)
        summaries.append(r.summary(png))
    common = {"bag": str(bag) if record else None, "run_dir": str(run_dir),
              "hosts": hosts,
              "discovery": ("server" if server else
                            env["ROS_AUTOMATIC_DISCOVERY_RANGE"].lower()),
              "params_file": str(params_file),
              "node_params_file": None if node_file is None else str(node_file),
              "exit_codes": codes, "wall_time_s": wall}
    if fleet:
        failed = [s for s in summaries if s["outcome"] != "ok"]
        verdict = "ok" if not failed else ", ".join(f"{s['namespace']} {s['outcome']}"
                                                    for s in failed)
        summary = {"formations": summaries, "outcome": verdict,
                   "formations_ok": len(summaries) - len(failed),
                   "fleet_monitor": None if fleet_view is None else {
                       "level": fleet_view[0].get("level"),
                       "message": fleet_view[0].get("message"),
                       "formations": {f["formation"]: f["level"] for f in fleet_view[1]}},
                   "fleet_timeline_png": (_fleet_timeline(bag, run_dir / "fleet_timeline.png")
                                          if record else None),
                   **common}
    else:
        summary = {"scenario": args.scenario or "tree_spring", **summaries[0], **common}
    if args.json:
        print(json.dumps(summary, indent=2))
    elif fleet:
        _print_fleet(summary, logs)
    else:
        _print_formation(summary, runs[0].alerts(), logs)
    return 0 if summary["outcome"] == "ok" else 1


def _spin(executor, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while (left := deadline - time.monotonic()) > 0:
        executor.spin_once(timeout_sec=min(0.05, left))


def _start_graph(runs: list[FormationRun], children: list[NodeProcess],
                 owner: dict[str, list[FormationRun]], node_file: Path, env: dict, logs: Path,
                 bag: Path | None, fleet: bool, hosts: int = 0) -> None:
    """Start the recorder (into ``bag``, unless None), the fleet_monitor of a fleet, and each
    formation's nodes with ``node_file`` (in ``hosts`` formation hosts, :func:`host_formations`;
    0: a process each); ``children`` and ``owner`` (process → its formations) are filled in
    as they start, so that a failure part-way still stops what has started."""
    if bag is not None:  # (a super client of a discovery server: it records every topic)
        children.append(NodeProcess("recorder", node_command("recorder") + [
            "--ros-args", "-p", f"output:={bag}"]
            + ([] if fleet else ["-r", f"__ns:={runs[0].plan.namespace}"]),
            {**env, "ROS_SUPER_CLIENT": "TRUE"} if "ROS_DISCOVERY_SERVER" in env else env,
            logs / "recorder.log"))
    if fleet:  # `fracmon fleet` shows the fleet live meanwhile
        children.append(NodeProcess("fleet_monitor", node_command("fleet_monitor"), env,
                                    logs / "fleet_monitor.log"))
    for k, hosted in enumerate(host_formations(runs, hosts) if hosts else [], start=1):
        label = f"host{k}"
        spaces = ",".join(r.plan.namespace for r in hosted)
        children.append(NodeProcess(label, node_command("formation_host") + [
            "--ros-args", "--params-file", str(node_file), "-r", f"__node:={label}",
            "-p", f"formations:=[{spaces}]"], env, logs / f"{label}.log"))
        owner[label] = hosted
    for r in runs if not hosts else []:
        ns = r.plan.namespace
        for name in NODES:
            label = f"{ns.strip('/')}/{name}" if fleet else name
            children.append(NodeProcess(label, node_command(name) + [
                "--ros-args", "--params-file", str(node_file), "-r", f"__ns:={ns}"], env,
                logs / f"{label.replace('/', '_')}.log"))
            owner[label] = [r]


def _fleet_timeline(bag: Path, png: Path) -> str | None:
    """``fracmon fleet --bag``'s timeline of the run's bag (None if the bag has no estimates)."""
    from ...figures.fleet import plot_fleet_timeline
    from .fleet import read_timelines

    try:
        timelines = read_timelines(str(bag))
    except (OSError, FracmonError):
        return None
    if not timelines:
        return None
    plot_fleet_timeline(timelines, png)
    return str(png)


def _drive(runs: list[FormationRun], children: list[NodeProcess],
           owner: dict[str, FormationRun], executor, deadline: float, timeout: float) -> None:
    """Spin until every formation has its verdict: each one's schedule stepped, a node that
    exits fails its formation (the recorder: all of them; the fleet_monitor: none), the
    deadline times out the rest."""
    dead: set[str] = set()
    while not all(r.done for r in runs):
        executor.spin_once(timeout_sec=0.05)
        now = time.monotonic()
        for child in children:
            if child.name in dead or child.alive():
                continue
            dead.add(child.name)
            affected = runs if child.kind == "recorder" else owner.get(child.name, [])
            for r in affected:
                r.fail(f"{child.name} exited (status {child.popen.returncode})", child.tail())
        for r in runs:
            r.step(now)
        if now >= deadline:
            for r in runs:
                r.timed_out(timeout)
    _spin(executor, 0.3)


def _print_formation(summary: dict, alerts: list, logs: Path) -> None:
    """The summary of a single-formation run, as text."""
    print()
    print(f"summary ({summary['scenario']}): {summary['outcome']}")
    if summary["failure_details"]:
        print("\n".join("    " + line for line in summary["failure_details"].splitlines()))
    if summary["baseline_order"] is not None:
        print(f"  baseline order      {format_order(summary['baseline_order'], digits=3)}")
    if summary["damage"]:
        at = summary["injected_at"]
        print(f"  damage              {', '.join(summary['damage'])} applied at sample time "
              f"{'n/a' if at is None else f'{at:.1f} s'}")
    for a, msg in zip(summary["alerts"], alerts, strict=True):
        print(f"  {'update' if a['update'] else 'alert':<20}{a['kind']} at t = "
              f"{a['sample_time']:.1f} s, order {format_order(a['order'], digits=3)}, |G| "
              f"{a['magnitude_shift_db']:+.2f} dB, severity {a['severity']:.2f}")
        if a["suspected_components"]:
            print(f"  {'':<20}suspected {suspects(msg)}")
    if not alerts:
        print("  alerts              none")
    delay = summary["detection_delay_s"]
    if delay is not None:
        wall = summary["detection_wall_delay_s"]
        print(f"  detection delay     {delay:.1f} s sample time "
              f"({summary['detection_delay_periods']:.2f} excitation periods)"
              + (f", {wall:.2f} s wall time" if wall is not None else ""))
    lat, skipped = summary["identifier_max_latency_s"], summary["identifier_skipped_windows"]
    if lat is not None:
        print(f"  identifier          latency ≤ {lat:.2f} s wall, "
              f"{int(skipped or 0)} stale windows skipped")
    if summary["bag"]:
        print(f"  bag                 {summary['bag']}")
    if summary["order_spectrum_png"] is not None:
        print(f"  order spectrum      {summary['order_spectrum_png']} (baseline vs last "
              "estimate)")
    print(f"  node logs           {logs}")
    print(f"  wall time           {summary['wall_time_s']:.1f} s")


def _print_fleet(summary: dict, logs: Path) -> None:
    """The summary of a fleet run: one row per formation, then the verdict."""
    rows = [("formation", "network", "baseline", "damage", "alerts (kind, order)", "delay",
             "outcome")]
    for s in summary["formations"]:
        alerts = s["alerts"]
        kinds = (f"{alerts[0]['kind']} {format_order(alerts[-1]['order'], digits=3)}"
                 + (f" (+{len(alerts) - 1})" if len(alerts) > 1 else "")) if alerts else "none"
        delay, periods = s["detection_delay_s"], s["detection_delay_periods"]
        rows.append((s["namespace"], s["network"],
                     "-" if s["baseline_order"] is None else
                     format_order(s["baseline_order"], digits=3),
                     ", ".join(s["damage"]) or "none", kinds,
                     "-" if delay is None else f"{delay:.0f} s ({periods:.2f} periods)",
                     s["outcome"]))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    print()
    n, ok = len(summary["formations"]), summary["formations_ok"]
    print(f"fleet summary: {ok} of {n} formations as expected"
          + ("" if ok == n else f" — {summary['outcome']}"))
    for row in rows:
        print("  " + "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True))
              .rstrip())
    for s in summary["formations"]:
        if s["failure_details"]:
            print(f"  {s['namespace']}: {s['outcome']}:")
            print("\n".join("    " + line for line in s["failure_details"].splitlines()))
    monitor = summary["fleet_monitor"]
    if monitor is not None:
        print(f"  fleet_monitor       {monitor['level']} — {monitor['message']} "
              "(/diagnostics_agg; live: fracmon fleet)")
    if summary["bag"]:
        print(f"  bag                 {summary['bag']} (every formation)")
    if summary["fleet_timeline_png"]:
        print(f"  fleet timeline      {summary['fleet_timeline_png']} (orders and alerts "
              "per formation)")
    print(f"  node logs           {logs}")
    print(f"  wall time           {summary['wall_time_s']:.1f} s")
