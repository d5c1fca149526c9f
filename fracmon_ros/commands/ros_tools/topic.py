"""``fracmon topic list | info | echo | hz`` — what ``ros2 topic`` does, on top of rclpy.

They see the same graph ``ros2 topic`` would (same ``ROS_DOMAIN_ID``, same discovery range).
Discovery on a fresh node takes a moment: ``list`` and ``info`` spin until the graph has settled
(:func:`~fracmon_ros.ros_cli.graph.discover`; an unknown topic is ``Unknown topic '/x'`` with exit
status 1, as ``ros2 topic info`` says it), ``echo``
and ``hz`` wait for the topic to have a publisher (``--timeout`` to give up, exit status 1).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from contextlib import contextmanager

from ...errors import ToolAnswer, UsageError
from .options import at_least, command_group, positive_float, spin_time_option

__all__ = ["register", "positive_float"]

_positive_int = at_least(1)
_window = at_least(2)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``topic`` with its sub-commands."""
    tsub = command_group(sub, "topic", "list, inspect, echo and time the graph's topics",
                         "Inspect the topics of the running ROS 2 graph.")

    lst = tsub.add_parser("list", help="topics on the graph")
    lst.add_argument("-t", "--show-types", action="store_true", help="also print the types")
    lst.add_argument("-c", "--count-topics", action="store_true", help="only count them")
    spin_time_option(lst)
    lst.set_defaults(func=run_list)

    info = tsub.add_parser("info", help="type, publishers and subscribers of a topic")
    info.add_argument("topic")
    info.add_argument("-v", "--verbose", action="store_true",
                      help="every endpoint: node, GID, QoS (as ros2 topic info -v)")
    spin_time_option(info)
    info.set_defaults(func=run_info)

    echo = tsub.add_parser("echo", help="print the messages of a topic")
    echo.add_argument("topic")
    echo.add_argument("--once", action="store_true", help="print one message and exit")
    echo.add_argument("--count", type=_positive_int, default=None, metavar="N",
                      help="exit after N messages")
    echo.add_argument("--timeout", type=positive_float, default=None, metavar="S",
                      help="give up after S seconds without the wanted messages (exit 1)")
    echo.add_argument("--json", action="store_true", help="one JSON object per line")
    echo.add_argument("--csv", action="store_true",
                      help="every field of a message, comma-separated, one line per message")
    echo.add_argument("--field", default=None, metavar="A.B",
                      help="print only this (sub-)field, e.g. header.stamp or dominant_order")
    echo.add_argument("--no-arr", action="store_true",
                      help="print array fields as their type and length only")
    echo.add_argument("--no-str", action="store_true",
                      help="print string fields as their length only")
    echo.add_argument("--truncate-length", type=_positive_int, default=128, metavar="N",
                      help="show at most N array elements / string characters (default 128)")
    echo.add_argument("--full-length", action="store_true", help="do not truncate")
    echo.set_defaults(func=run_echo)

    hz = tsub.add_parser("hz", help="publishing rate of a topic")
    hz.add_argument("topic")
    hz.add_argument("--window", "-w", type=_window, default=10000, metavar="N",
                    help="statistics over the last N messages (default 10000)")
    hz.add_argument("--count", type=_window, default=None, metavar="N",
                    help="exit after N messages")
    hz.add_argument("--duration", type=positive_float, default=None, metavar="S",
                    help="exit after S seconds of measuring")
    hz.add_argument("--timeout", type=positive_float, default=None, metavar="S",
                    help="give up when the topic has no publisher after S seconds (exit 1)")
    hz.add_argument("--json", action="store_true", help="print reports as JSON lines")
    hz.set_defaults(func=run_hz)


def _absolute(topic: str) -> str:
    """``topic`` as an absolute name; a one-line error naming it when it is not a valid ROS
    topic name (it could never be on the graph)."""
    from rclpy.exceptions import NameValidationException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    from ...ros_cli.param_client import name_error_reason

    name = topic.strip()
    if not name:
        raise UsageError("empty topic name")
    name = name if name.startswith("/") else "/" + name
    try:
        validate_full_topic_name(name)
    except NameValidationException as exc:
        raise UsageError(f"{topic!r} is not a valid topic name: "
                         f"{name_error_reason(exc)}") from None
    return name


def run_list(args: argparse.Namespace) -> int:
    """``fracmon topic list``."""
    from ...ros_cli.graph import cli_node, discover, topic_types

    with cli_node("topic") as node:
        discover(node, args.spin_time)
        topics = sorted(topic_types(node).items())
    if args.count_topics:
        print(len(topics))
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def run_info(args: argparse.Namespace) -> int:
    """``fracmon topic info``."""
    from ...ros_cli.graph import cli_node, discover, topic_types

    topic = _absolute(args.topic)
    with cli_node("topic") as node:
        discover(node, args.spin_time)
        types = topic_types(node).get(topic)
        if not types:
            raise ToolAnswer(f"Unknown topic '{topic}'")
        pubs = node.get_publishers_info_by_topic(topic)
        subs = node.get_subscriptions_info_by_topic(topic)
    # ros2 topic info's layout; -v: each endpoint as rclpy's TopicEndpointInfo prints it (node,
    # type and its hash, GID, QoS: reliability, history (depth), durability, lifespan, deadline,
    # liveliness and its lease), blank-line separated
    end = "\n\n" if args.verbose else "\n"
    print(f"Type: {types[0] if len(types) == 1 else types}", end=end)
    print(f"Publisher count: {len(pubs)}", end=end)
    for ep in pubs if args.verbose else ():
        print(ep, end=end)
    print(f"Subscription count: {len(subs)}", end=end)
    for ep in subs if args.verbose else ():
        print(ep, end=end)
    return 0


def _wait_for_publisher(node: object, topic: str, timeout: float | None, verb: str
                        ) -> list[str]:
    """The types of ``topic`` once it has a publisher; ToolAnswer (exit 1) naming ``fracmon
    topic VERB`` when it has none after ``timeout`` seconds."""
    from ...ros_cli.graph import wait_for_topic

    types = wait_for_topic(node, topic, min(2.0, timeout) if timeout else 2.0)
    if types is None and not (timeout is not None and timeout <= 2.0):
        print(f"waiting for a publisher on {topic} ...", file=sys.stderr, flush=True)
        types = wait_for_topic(node, topic, None if timeout is None else timeout - 2.0)
    if types is None:
        raise ToolAnswer(f"fracmon topic {verb}: topic {topic} has no publisher after "
                         f"{timeout:g} s")
    return types


@contextmanager
def _listening(verb: str, topic: str, timeout: float | None, depth: int):
    """What ``echo`` and ``hz`` start with: a command-line node, SIGINT/SIGTERM caught (they end
    the listening loop), a publisher of ``topic`` waited for; yields ``(node, stop, message
    class, QoS)`` — a keep-last ``depth`` profile matching the topic's publishers. A type that
    is not installed here is a usage error."""
    from ...ros.runtime import StopSignals, import_message_type, subscription_qos
    from ...ros_cli.graph import cli_node

    with cli_node(verb) as node:
        stop = StopSignals()
        try:
            types = _wait_for_publisher(node, topic, timeout, verb)
            try:
                cls = import_message_type(types[0])
            except ValueError as exc:
                raise UsageError(str(exc)) from None
            yield node, stop, cls, subscription_qos(node.get_publishers_info_by_topic(topic),
                                                     depth)
        finally:
            stop.restore()


def run_echo(args: argparse.Namespace) -> int:
    """``fracmon topic echo``."""
    from fracmon_ros.ros_cli.introspection import (
        format_json,
        format_yaml,
        message_to_csv,
        message_to_data,
        plain_field_text,
        select_field,
    )

    topic = _absolute(args.topic)
    if args.csv and args.json:
        raise UsageError("--csv and --json exclude each other")
    wanted = 1 if args.once else args.count
    limit = None if args.full_length else args.truncate_length
    started = time.monotonic()
    with _listening("echo", topic, args.timeout, 100) as (node, stop, cls, qos):
        if args.field is not None:
            select_field(cls(), args.field)  # a bad field: one line now, not per message
        seen = 0

        def show(msg: object) -> None:
            nonlocal seen
            if wanted is not None and seen >= wanted:
                return
            seen += 1
            print(_echo_text(msg), flush=True)

        def _echo_text(msg: object) -> str:
            """One message as ros2 topic echo prints it (YAML + ---, --csv, --field)."""
            if args.field is not None:
                msg = select_field(msg, args.field)
            if not hasattr(msg, "get_fields_and_field_types"):  # a selected plain field
                return plain_field_text(msg, args.json)
            if args.csv:
                return message_to_csv(msg, limit, args.no_arr, args.no_str)
            data = message_to_data(msg, limit, args.no_arr, args.no_str)
            return format_json(data) if args.json else format_yaml(data) + "---"

        node.create_subscription(cls, topic, show, qos)
        import rclpy

        while stop.requested is None and (wanted is None or seen < wanted):
            if args.timeout is not None and time.monotonic() - started > args.timeout:
                raise ToolAnswer(f"fracmon topic echo: {seen} message(s) on {topic} within "
                                 f"{args.timeout:g} s")
            rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def run_hz(args: argparse.Namespace) -> int:
    """``fracmon topic hz``."""
    from fracmon_ros.ros_cli.introspection import RateWindow, format_hz

    topic = _absolute(args.topic)
    window = RateWindow(args.window)
    received = 0

    def report(final: bool = False) -> None:
        stats = window.stats()
        if args.json:
            payload = {"topic": topic, "messages": received, "final": final}
            if stats is not None:
                payload |= {"rate": stats.rate, "min": stats.min_interval,
                            "max": stats.max_interval, "std_dev": stats.std_interval,
                            "window": stats.window}
            print(json.dumps(payload), flush=True)
        elif stats is not None:
            print(format_hz(stats), flush=True)

    with _listening("hz", topic, args.timeout, 1000) as (node, stop, cls, qos):

        def arrived(_data: bytes, info: dict) -> None:
            nonlocal received
            if args.count is not None and received >= args.count:
                return
            received += 1
            stamp = info.get("received_timestamp")
            window.add(stamp / 1e9 if stamp else time.time())

        node.create_subscription(cls, topic, arrived, qos, raw=True)
        import rclpy

        start = time.monotonic()
        next_report = start + 1.0
        while stop.requested is None:
            if args.count is not None and received >= args.count:
                break
            if args.duration is not None and time.monotonic() - start >= args.duration:
                break
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() >= next_report:
                next_report += 1.0
                if window.stats() is None:
                    print("no new messages", file=sys.stderr, flush=True)
                else:
                    report()
    report(final=True)
    if window.stats() is None and (args.count is not None or args.duration is not None):
        print(f"fracmon topic hz: fewer than 2 messages on {topic}", file=sys.stderr)
        return 1
    return 0
