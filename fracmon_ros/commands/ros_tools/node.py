"""``fracmon node list | info`` — the nodes of the running graph, as ``ros2 node`` prints them.

``list`` prints one full node name a line (``-a``: also hidden nodes, whose name starts with
``_``; ``-c``: only their number). ``info NODE`` prints the node's name and its
``Subscribers:``, ``Publishers:``, ``Service Servers:``, ``Service Clients:``, ``Action Servers:``
and ``Action Clients:``, each ``    name: type`` a line. A node that is not on the graph is a usage
error (exit 2).
"""

from __future__ import annotations

import argparse

from ...errors import ToolAnswer
from .options import command_group, spin_time_option

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``node`` with its sub-commands."""
    nsub = command_group(sub, "node", "list the graph's nodes, show one node's endpoints",
                         "Inspect the nodes of the running ROS 2 graph.")

    lst = nsub.add_parser("list", help="full names of the nodes on the graph")
    lst.add_argument("-a", "--all", action="store_true", help="also hidden nodes")
    lst.add_argument("-c", "--count-nodes", action="store_true", help="only count them")
    spin_time_option(lst)
    lst.set_defaults(func=run_list)

    info = nsub.add_parser("info", help="topics, services and actions of one node")
    info.add_argument("node", help="node name, e.g. /coverage/identifier")
    info.add_argument("--include-hidden", action="store_true",
                      help="also hidden topics and services (e.g. the parameter events)")
    spin_time_option(info)
    info.set_defaults(func=run_info)


def run_list(args: argparse.Namespace) -> int:
    """``fracmon node list``."""
    from ...ros_cli.graph import cli_node, discover, node_names

    with cli_node("node") as node:
        discover(node, args.spin_time)
        names = node_names(node, include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
    elif names:
        print(*names, sep="\n")
    return 0


def _hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/"))


def _section(title: str, names_and_types: list[tuple[str, list[str]]],
             include_hidden: bool) -> None:
    print(f"  {title}:")
    shown = [(n, t) for n, t in names_and_types if include_hidden or not _hidden(n)]
    print(*[f"    {name}: {', '.join(types)}" for name, types in shown], sep="\n")


def run_info(args: argparse.Namespace) -> int:
    """``fracmon node info NODE``."""
    from rclpy.action.graph import (
        get_action_client_names_and_types_by_node,
        get_action_server_names_and_types_by_node,
    )

    from ...ros_cli.graph import cli_node, discover, node_names, resolve_node_name

    target = resolve_node_name(args.node)
    namespace, _, name = target.rpartition("/")
    namespace = namespace or "/"
    with cli_node("node") as node:
        discover(node, args.spin_time)
        present = node_names(node, include_hidden=True)
        if target not in present:
            raise ToolAnswer(f"Unable to find node '{args.node}'")
        sections = [
            ("Subscribers", node.get_subscriber_names_and_types_by_node(name, namespace)),
            ("Publishers", node.get_publisher_names_and_types_by_node(name, namespace)),
            ("Service Servers", node.get_service_names_and_types_by_node(name, namespace)),
            ("Service Clients", node.get_client_names_and_types_by_node(name, namespace)),
            ("Action Servers", get_action_server_names_and_types_by_node(node, name, namespace)),
            ("Action Clients", get_action_client_names_and_types_by_node(node, name, namespace)),
        ]
    print(target)
    for title, entries in sections:
        _section(title, entries, args.include_hidden)
    return 0
