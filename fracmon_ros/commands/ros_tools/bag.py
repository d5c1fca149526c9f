"""``fracmon bag info | play | recover`` — like ``ros2 bag``, for rosbag2 bags with MCAP storage.

``info`` checks the bag first: a truncated or unreadable bag is reported in one line naming the
file and the defect (exit status 2). ``play`` runs the ``bag_player`` node in this process.
``recover`` rebuilds a complete bag from one whose recorder was killed (or whose file was cut).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ...errors import UsageError
from .options import command_group

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``bag`` with its sub-commands."""
    bsub = command_group(sub, "bag", "inspect, replay and repair recorded bags",
                         "Work with rosbag2 bags (MCAP storage).")

    info = bsub.add_parser("info", help="topics, types, counts, duration, definitions")
    info.add_argument("path", type=Path, help="bag directory or .mcap file")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument("--definitions", action="store_true",
                      help="also print the embedded message definitions")
    info.set_defaults(func=run_info)

    play = bsub.add_parser("play", help="replay a bag onto the graph")
    play.add_argument("path", type=Path)
    play.add_argument("--rate", "-r", type=float, default=1.0,
                      help="speed factor, 0 = as fast as possible (default 1)")
    play.add_argument("--loop", "-l", action="store_true", help="start over at the end")
    play.add_argument("--topics", nargs="+", default=[], metavar="TOPIC",
                      help="play only these topics")
    play.add_argument("--exclude", default="", metavar="REGEX", help="do not play these topics")
    play.add_argument("--start-paused", action="store_true",
                      help="wait for 'fracmon param set /bag_player paused false'")
    play.add_argument("--delay", type=float, default=1.0, metavar="S",
                      help="seconds for subscribers to match before playing (default 1)")
    play.add_argument("--wait-for", nargs="+", default=[], metavar="TOPIC",
                      help="first wait until these topics have a subscriber")
    play.add_argument("--wait-timeout", type=float, default=10.0, metavar="S",
                      help="seconds to wait for --wait-for (default 10)")
    play.add_argument("--node-name", default="bag_player", help="player node name")
    play.set_defaults(func=run_play)

    rec = bsub.add_parser("recover", help="rebuild a complete bag from a killed recording")
    rec.add_argument("path", type=Path)
    rec.add_argument("--output", "-o", type=Path, default=None,
                     help="new bag directory (default PATH-recovered)")
    rec.set_defaults(func=run_recover)


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return str(n)


def _time(ns: int) -> str:
    seconds, frac = divmod(ns, 10**9)
    return (time.strftime("%b %d %Y %H:%M:%S", time.localtime(seconds))
            + f".{frac // 10**6:03d} ({seconds}.{frac:09d})")


def _qos_text(qos: tuple) -> str:
    if not qos:
        return "unknown"
    return "; ".join(sorted({f"{q.reliability.name.lower()}, {q.durability.name.lower()}"
                             for q in qos}))


def _definition_text(topic: object) -> str:
    if not topic.has_definition:
        return "MISSING"
    check = {True: ", hash ok", False: ", HASH MISMATCH", None: ""}[topic.definition_hash_ok]
    return f"{topic.schema_encoding}{check}"


def summary_dict(summary: object) -> dict[str, object]:
    """A :class:`~fracmon_ros.bagio.BagSummary` as JSON-ready data."""
    return {
        "path": str(summary.path),
        "storage": summary.storage,
        "files": [{"path": str(p), "size": s} for p, s in summary.files],
        "ros_distro": summary.ros_distro,
        "start_ns": summary.start_ns,
        "end_ns": summary.end_ns,
        "duration_s": summary.duration_ns / 1e9,
        "message_count": summary.message_count,
        "topics": [
            {
                "name": t.name, "type": t.typename, "count": t.count,
                "serialization_format": t.serialization_format, "type_hash": t.type_hash,
                "qos": [{"reliability": q.reliability.name.lower(),
                         "durability": q.durability.name.lower(),
                         "history": q.history.name.lower(), "depth": q.depth} for q in t.qos],
                "definition": {"present": t.has_definition, "encoding": t.schema_encoding,
                               "hash_ok": t.definition_hash_ok, "length": len(t.definition)},
            }
            for t in summary.topics
        ],
        "custom_data": summary.custom_data,
        "problems": list(summary.problems),
    }


def _existing(path: Path) -> Path:
    """``path`` if it exists; a one-line error naming it otherwise (the bag readers would call a
    missing path "not a bag")."""
    if not path.exists():
        raise UsageError(f"{path}: no such file or directory")
    return path


def run_info(args: argparse.Namespace) -> int:
    """``fracmon bag info PATH``."""
    from ...bagio import inspect_bag

    summary = inspect_bag(_existing(args.path))
    if args.json:
        data = summary_dict(summary)
        if args.definitions:
            for entry, topic in zip(data["topics"], summary.topics, strict=True):
                entry["definition"]["text"] = topic.definition
        print(json.dumps(data))
        return 0
    files = ", ".join(p.name for p, _ in summary.files)
    print(f"Files:             {files}")
    print(f"Bag size:          {_size(sum(s for _, s in summary.files))}")
    print(f"Storage id:        {summary.storage}")
    print(f"ROS distro:        {summary.ros_distro or 'unknown'}")
    print(f"Duration:          {summary.duration_ns / 1e9:.3f}s")
    if summary.message_count:
        print(f"Start:             {_time(summary.start_ns)}")
        print(f"End:               {_time(summary.end_ns)}")
    print(f"Messages:          {summary.message_count}")
    width = max((len(t.name) for t in summary.topics), default=0)
    twidth = max((len(t.typename) for t in summary.topics), default=0)
    cwidth = max((len(str(t.count)) for t in summary.topics), default=0)
    for i, t in enumerate(summary.topics):
        label = "Topic information: " if i == 0 else " " * 19
        print(f"{label}Topic: {t.name:<{width}} | Type: {t.typename:<{twidth}} | "
              f"Count: {t.count:>{cwidth}} | Serialization Format: {t.serialization_format} | "
              f"QoS: {_qos_text(t.qos)} | Definition: {_definition_text(t)}")
    for i, problem in enumerate(summary.problems):
        print(f"{'Warnings:' if i == 0 else '':<19}{problem}")
    if args.definitions:
        shown: set[str] = set()
        for t in summary.topics:
            if t.typename in shown or not t.has_definition:
                continue
            shown.add(t.typename)
            print(f"\n=== {t.typename} ({t.schema_encoding}, {t.type_hash})")
            print(t.definition.rstrip())
    return 0


def run_play(args: argparse.Namespace) -> int:
    """``fracmon bag play PATH``: the bag_player node with these parameters."""
    from rclpy.exceptions import NameValidationException
    from rclpy.parameter import Parameter
    from rclpy.validate_node_name import validate_node_name

    from ...bagio import inspect_bag
    from ...nodes import bag_player
    from ...ros_cli.param_client import name_error_reason

    inspect_bag(_existing(args.path))  # a bad bag is a one-line error before any ROS set-up
    try:
        validate_node_name(args.node_name)
    except NameValidationException as exc:
        raise UsageError(f"--node-name {args.node_name!r}: {name_error_reason(exc)}") from None
    overrides = [
        Parameter("bag", value=str(args.path)),
        Parameter("rate", value=float(args.rate)),
        Parameter("loop", value=bool(args.loop)),
        Parameter("exclude", value=args.exclude),
        Parameter("paused", value=bool(args.start_paused)),
        Parameter("start_delay", value=float(args.delay)),
        Parameter("wait_timeout", value=float(args.wait_timeout)),
    ]
    if args.topics:
        overrides.append(Parameter("topics", value=list(args.topics)))
    if args.wait_for:
        overrides.append(Parameter("wait_for_topics", value=list(args.wait_for)))
    return bag_player.main([], parameter_overrides=overrides,
                           **({"node_name": args.node_name}
                              if args.node_name != "bag_player" else {}))


def run_recover(args: argparse.Namespace) -> int:
    """``fracmon bag recover PATH``."""
    from ...bagio import recover_bag

    report = recover_bag(_existing(args.path), args.output)
    for line in report.damaged:
        print(f"damaged: {line}")
    print(f"recovered {report.message_count} messages on {len(report.counts)} topics "
          f"into {report.output}")
    for name, count in sorted(report.counts.items()):
        print(f"  {name}: {count}")
    return 0
