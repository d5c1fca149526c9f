"""Argument types and options the ``fracmon`` stand-ins for ``ros2 topic | node | param`` share."""

from __future__ import annotations

import argparse

__all__ = ["at_least", "command_group", "positive_float", "spin_time_option"]


def positive_float(text: str) -> float:
    """An argparse type: a number of seconds (or other quantity) that must be > 0."""
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def at_least(low: int):
    """An argparse type: an integer ``>= low``."""

    def parse(text: str) -> int:
        value = int(text)
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        return value

    return parse


def spin_time_option(parser: argparse.ArgumentParser, without: str = "") -> None:
    """``--spin-time S``: how long a command discovers the graph before answering
    (:func:`~fracmon_ros.ros_cli.graph.discover`); ``without``: when it applies (``"without a
    node"`` for ``param list``)."""
    when = f"{without}: at least" if without else "at least"
    parser.add_argument("--spin-time", type=positive_float, default=0.5, metavar="S",
                        help=f"{when} S seconds of discovery, then until the graph is "
                             "unchanged for 3.5 s (at most 15 s; default 0.5)")


def command_group(sub: argparse._SubParsersAction, name: str, help: str,
                  description: str) -> argparse._SubParsersAction:
    """Add the command ``name`` (``fracmon topic``, ``fracmon bag`` …) and return its
    sub-command parsers (``args.<name>_command`` names the one chosen; one is required)."""
    parser = sub.add_parser(name, help=help, description=description)
    return parser.add_subparsers(dest=f"{name}_command", metavar="SUBCOMMAND", required=True)
