"""``fracmon fleet`` — every formation's health at a glance, live or from a bag.

Live: the summaries a ``fleet_monitor`` node publishes on ``/diagnostics_agg`` as a table, one
line per formation, worst first, redrawn in place on a terminal (each one after the other when
piped; on a terminal as many lines as fit, then one line naming the rest, so 100 formations
stay one screen); ``--once`` prints one and exits, ``--json`` prints one JSON object per summary,
``--timeout`` gives up (exit status 1) without a summary in that time.

``--bag PATH --out timeline.png``: the dominant orders and the alerts of every formation in a
bag (``<formation>/order_estimate`` and ``<formation>/damage_alert``) against sample time: a
panel per formation for up to eight, else one heat map of formations × time, worst first
(:mod:`fracmon_ros.figures.fleet`).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time

from ...errors import UsageError
from ..common import check_output_file
from ..ros_tools.topic import positive_float

__all__ = ["register", "format_table", "read_timelines"]

COLUMNS = (("formation", "FORMATION"), ("level", "LEVEL"), ("order", "ORDER"),
           ("baseline", "BASELINE"), ("alerts", "ALERTS"), ("worst_node", "WORST NODE"),
           ("age_s", "AGE (s)"), ("message", "MESSAGE"))
_CLEAR = "\x1b[H\x1b[2J"
"""ANSI: cursor home, clear screen (the live table redraws in place on a terminal)."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet``."""
    p = sub.add_parser(
        "fleet", help="health of every formation (live from /diagnostics_agg, or from a bag)",
        description="Print the fleet_monitor's summary of all formations (worst first) as a "
                    "live table, or draw a bag's orders and alerts per formation.")
    p.add_argument("--once", action="store_true", help="print one summary and exit")
    p.add_argument("--json", action="store_true", help="one JSON object per summary")
    p.add_argument("--timeout", type=positive_float, default=None, metavar="S",
                   help="give up after S seconds without a summary (exit 1)")
    p.add_argument("--bag", default=None, metavar="PATH",
                   help="draw the timeline of this bag instead (with --out)")
    p.add_argument("--out", default=None, metavar="PNG",
                   help="timeline file of --bag (default fleet_timeline.png)")
    p.set_defaults(func=run)


def format_table(fleet: dict[str, str], formations: list[dict[str, str]],
                 max_rows: int | None = None) -> str:
    """The summary as text: the fleet's line, then one aligned line per formation (worst first,
    as the summary lists them).  ``max_rows``: at most that many formation lines (a terminal's
    height): the worst ones, then one line counting the rest by level with their names."""
    head = f"fleet: {fleet.get('level', '?')} — {fleet.get('message', 'no summary')}"
    shown, rest = formations, []
    if max_rows is not None and len(formations) > max(1, max_rows):
        shown, rest = formations[:max(1, max_rows) - 1], formations[max(1, max_rows) - 1:]
    rows = [[title for _, title in COLUMNS]]
    rows += [[str(f.get(key, "")) for key, _ in COLUMNS] for f in shown]
    widths = [max(len(r[i]) for r in rows) for i in range(len(COLUMNS) - 1)]
    lines = ["  ".join([*(c.ljust(w) for c, w in zip(r[:-1], widths, strict=True)), r[-1]])
             .rstrip() for r in rows]
    return "\n".join([head, *lines, *([_more(rest)] if rest else [])])


def _more(rest: list[dict[str, str]], names: int = 12) -> str:
    """``… 87 more (85 OK, 2 WARN): f3, f4, … f100`` for the formations not shown."""
    levels: dict[str, int] = {}
    for f in rest:
        levels[str(f.get("level", "?"))] = levels.get(str(f.get("level", "?")), 0) + 1
    counts = ", ".join(f"{n} {level}" for level, n in levels.items())
    listed = [str(f.get("formation", "")) for f in rest]
    text = ", ".join(listed[:names]) + (f", … {listed[-1]}" if len(listed) > names else "")
    return f"… {len(rest)} more ({counts}): {text}"


def run(args: argparse.Namespace) -> int:
    if args.bag is not None:
        if args.once or args.json or args.timeout is not None:
            raise UsageError("--once, --json and --timeout are for the live table, not --bag")
        return run_bag(args)
    if args.out is not None:
        raise UsageError("--out is the timeline of --bag")
    return run_live(args)


def run_live(args: argparse.Namespace) -> int:
    """The live table (module docstring)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from ...ros.fleet import AGG_TOPIC, FLEET_QOS, fleet_rows
    from ...ros.runtime import StopSignals
    from ...ros_cli.graph import cli_node

    redraw = sys.stdout.isatty() and not args.json and not args.once
    shown = 0

    def show(msg: DiagnosticArray) -> None:
        nonlocal shown
        if args.once and shown:
            return
        shown += 1
        fleet, formations = fleet_rows(msg)
        if args.json:
            print(json.dumps({"fleet": fleet, "formations": formations}), flush=True)
        else:
            rows = shutil.get_terminal_size((100, 40)).lines - 4 if redraw else None
            text = format_table(fleet, formations, rows)
            print(_CLEAR + text if redraw else text + ("" if args.once else "\n"), flush=True)

    started = time.monotonic()
    with cli_node("fleet") as node:
        stop = StopSignals()
        try:
            node.create_subscription(DiagnosticArray, AGG_TOPIC, show, FLEET_QOS)
            while stop.requested is None and not (args.once and shown):
                if (args.timeout is not None and not shown
                        and time.monotonic() - started > args.timeout):
                    print(f"fracmon fleet: no summary on {AGG_TOPIC} within {args.timeout:g} s "
                          "(is a fleet_monitor running?)", file=sys.stderr)
                    return 1
                rclpy.spin_once(node, timeout_sec=0.1)
        finally:
            stop.restore()
    return 0


def read_timelines(path: str) -> dict:
    """Every formation's :class:`~fracmon_ros.core.fleet.summary.FormationTimeline` in the bag
    at ``path``, by formation name (sorted)."""
    from fracmon_msgs.msg import DamageAlert, OrderEstimate
    from rclpy.serialization import deserialize_message

    from fracmon_ros.bagio import BagReader
    from fracmon_ros.core.fleet.summary import FormationTimeline, TimelineAlert, formation_of_topic

    from ...ros.topics import ALERT_TOPIC, ESTIMATE_TOPIC, from_time

    timelines: dict[str, FormationTimeline] = {}
    with BagReader(path) as bag:
        leaves = {t.name: leaf for t in bag.topics for leaf in (ESTIMATE_TOPIC, ALERT_TOPIC)
                  if formation_of_topic(t.name, leaf) is not None}
        for topic, _, data in bag.messages(set(leaves)):
            formation = formation_of_topic(topic.name, leaves[topic.name])
            tl = timelines.setdefault(formation, FormationTimeline())
            if leaves[topic.name] == ESTIMATE_TOPIC:
                m = deserialize_message(data, OrderEstimate)
                tl.add_estimate(from_time(m.header.stamp), m.dominant_order,
                                m.dominant_order_ci_low, m.dominant_order_ci_high)
            else:
                a = deserialize_message(data, DamageAlert)
                time_ = a.detection_sample_time if math.isfinite(a.detection_sample_time) \
                    else from_time(a.header.stamp)
                tl.add_alert(TimelineAlert(time_, int(a.level), a.kind_name,
                                           bool(a.preliminary), int(a.update_of)),
                             a.baseline_order)
    return dict(sorted(timelines.items()))


def run_bag(args: argparse.Namespace) -> int:
    """``--bag``: the timeline PNG and one line per formation."""
    out = check_output_file(args.out or "fleet_timeline.png")
    timelines = read_timelines(args.bag)
    if not timelines:
        raise UsageError(f"{args.bag}: no <formation>/order_estimate or damage_alert topics")
    from ...figures.fleet import plot_fleet

    plot_fleet(timelines, out)
    for name, tl in timelines.items():
        last = f"{tl.orders[-1]:.4g}" if tl.orders else "-"
        print(f"{name}: {len(tl.times)} estimates (last order {last}), "
              f"{tl.detections} alert(s), {len(tl.alerts)} alert message(s)")
    print(f"wrote {out}")
    return 0
