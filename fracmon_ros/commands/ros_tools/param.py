"""``fracmon param get | set | list | describe | dump | load`` — the standard parameter services
of a running node (``/NODE/get_parameters`` etc.), like ``ros2 param``, with its output: ``get``
prints ``Double value is: 2.5`` (``--hide-type``: the value alone), ``set`` prints
``Set parameter successful``, ``list`` without a node lists every node's parameters under
``/node:`` headers, ``describe`` prints the descriptor's ``Constraints:`` block, ``load`` one
``Set parameter NAME successful`` line a parameter of the file.

As ``ros2 param``: ``set`` prints ``Setting parameter failed: <the node's reason>`` on stderr when
the node refuses the value (out of range, wrong type, read-only, ...) and still exits 0; an absent
node is ``Node not found`` on stderr with exit status 1 (``test/data/ros2cli`` holds the recorded
answers these are diffed against).
"""

from __future__ import annotations

import argparse
import re
import sys

import yaml
from rcl_interfaces.msg import ParameterType

from ...errors import ToolAnswer, UsageError
from .options import command_group, spin_time_option

__all__ = ["NEGATIVE_NUMBER", "register"]

NEGATIVE_NUMBER = re.compile(r"^-((\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|\.?inf)$", re.IGNORECASE)
"""What ``fracmon param set`` reads as a (negative number) value, not an option: -1, -2.5, -.5,
-1e308, -1E-5, -.inf."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``param`` with its sub-commands."""
    psub = command_group(sub, "param", "get and set parameters of running nodes",
                         "Read and change node parameters through the standard parameter "
                         "services.")

    get = psub.add_parser("get", help="print a parameter's value")
    get.add_argument("node", help="node name, e.g. /coverage/network_sim")
    get.add_argument("name")
    get.add_argument("--hide-type", action="store_true", help="print the value alone")
    _timeout(get)
    get.set_defaults(func=run_get)

    set_ = psub.add_parser("set", help="set a parameter (value parsed as YAML)")
    set_.add_argument("node")
    set_.add_argument("name")
    set_.add_argument("value", help="e.g. 2.5, -1e-3, true, '[1, 2]', spring:1:1=0.1")
    # argparse takes only -1 and -1.5 for negative numbers, not -1e308 or -.inf: widen it
    set_._negative_number_matcher = NEGATIVE_NUMBER
    _timeout(set_)
    set_.set_defaults(func=run_set)

    lst = psub.add_parser("list", help="names of a node's parameters (every node's without one)")
    lst.add_argument("node", nargs="?", help="node name; omitted: every node on the graph")
    lst.add_argument("--param-type", action="store_true", help="also print each type")
    lst.add_argument("--filter", type=_regex, default=None, metavar="REGEX",
                     help="only names matching REGEX (from their start)")
    lst.add_argument("--include-hidden-nodes", action="store_true",
                     help="also nodes whose name starts with '_'")
    spin_time_option(lst, without="without a node")
    _timeout(lst)
    lst.set_defaults(func=run_list)

    desc = psub.add_parser("describe", help="type, description and constraints of a parameter")
    desc.add_argument("node")
    desc.add_argument("name")
    _timeout(desc)
    desc.set_defaults(func=run_describe)

    dump = psub.add_parser("dump", help="all parameters as a params-file YAML")
    dump.add_argument("node")
    _timeout(dump)
    dump.set_defaults(func=run_dump)

    load = psub.add_parser("load", help="set a node's parameters from a params file "
                                        "(e.g. a dump)")
    load.add_argument("node")
    load.add_argument("parameter_file", help="params-file YAML")
    load.add_argument("--no-use-wildcard", action="store_true",
                      help="do not load the parameters under '/**' into the node")
    _timeout(load)
    load.set_defaults(func=run_load)


def _regex(text: str) -> re.Pattern:
    try:
        return re.compile(text)
    except re.error as exc:
        raise argparse.ArgumentTypeError(f"invalid regular expression {text!r}: {exc}") from None


def _timeout(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--timeout", type=float, default=5.0, metavar="S",
                        help="seconds to wait for the node (default 5)")


def _client(node: object, args: argparse.Namespace) -> object:
    from ...ros_cli.param_client import NodeNotFound, ParameterClient, ParameterServiceError

    try:
        return ParameterClient(node, args.node, timeout=args.timeout)
    except NodeNotFound:
        raise ToolAnswer("Node not found") from None
    except ParameterServiceError as exc:
        raise UsageError(str(exc)) from None


def _call(func: object, *call_args: object) -> object:
    from ...ros_cli.param_client import ParameterServiceError

    try:
        return func(*call_args)
    except ParameterServiceError as exc:
        raise UsageError(str(exc)) from None


_VALUE_LABELS = {
    ParameterType.PARAMETER_BOOL: ("Boolean value is:", "bool_value"),
    ParameterType.PARAMETER_INTEGER: ("Integer value is:", "integer_value"),
    ParameterType.PARAMETER_DOUBLE: ("Double value is:", "double_value"),
    ParameterType.PARAMETER_STRING: ("String value is:", "string_value"),
    ParameterType.PARAMETER_BYTE_ARRAY: ("Byte values are:", "byte_array_value"),
    ParameterType.PARAMETER_BOOL_ARRAY: ("Boolean values are:", "bool_array_value"),
    ParameterType.PARAMETER_INTEGER_ARRAY: ("Integer values are:", "integer_array_value"),
    ParameterType.PARAMETER_DOUBLE_ARRAY: ("Double values are:", "double_array_value"),
    ParameterType.PARAMETER_STRING_ARRAY: ("String values are:", "string_array_value"),
}
"""``ParameterType`` → (``ros2 param get``'s label, the ``ParameterValue`` field)."""


def value_line(pvalue: object | None, hide_type: bool = False) -> str:
    """What ``ros2 param get`` prints for the ``ParameterValue`` ``pvalue`` (None: not set):
    ``Double value is: 2.5``, ``String values are: ['a', 'b']``; ``hide_type``: the value as
    Python prints it."""
    if pvalue is None or pvalue.type == ParameterType.PARAMETER_NOT_SET:
        return "None" if hide_type else "Parameter not set."
    if pvalue.type not in _VALUE_LABELS:
        raise UsageError(f"unknown parameter type {pvalue.type}")
    label, field = _VALUE_LABELS[pvalue.type]
    value = getattr(pvalue, field)
    if hasattr(value, "tolist"):  # integer and double arrays arrive as array.array
        value = value.tolist()
    elif not isinstance(value, (bool, int, float, str)):
        value = list(value)
    return str(value) if hide_type else f"{label} {value}"


def run_get(args: argparse.Namespace) -> int:
    """``fracmon param get NODE NAME``."""
    from ...ros_cli.graph import cli_node
    from ...ros_cli.param_client import ParameterNotDeclared, ParameterServiceError

    with cli_node("param") as node:
        client = _client(node, args)
        try:
            pvalue = client.get_messages([args.name])[args.name]
        except ParameterNotDeclared:
            raise ToolAnswer("Parameter not set") from None  # ros2 param get's answer
        except ParameterServiceError as exc:
            raise UsageError(str(exc)) from None
    print(value_line(pvalue, args.hide_type))
    return 0


def run_set(args: argparse.Namespace) -> int:
    """``fracmon param set NODE NAME VALUE``."""
    from ...ros_cli.graph import cli_node

    with cli_node("param") as node:
        outcome = _call(_client(node, args).set, args.name, args.value)
    if outcome.successful:
        print("Set parameter successful" + (f": {outcome.reason}" if outcome.reason else ""))
        return 0
    print("Setting parameter failed" + (f": {outcome.reason}" if outcome.reason else ""),
          file=sys.stderr)
    return 0  # as ros2 param set


def run_load(args: argparse.Namespace) -> int:
    """``fracmon param load NODE FILE``, as ``ros2 param load`` answers: ``Set parameter NAME
    successful`` on stdout or ``Set parameter NAME failed: <the node's reason>`` on stderr, one
    line a parameter of the file, exit status 0 either way. The file is read within the YAML
    limits first (:func:`~fracmon_ros.limits.load_yaml`)."""
    from ...limits import load_yaml
    from ...ros_cli.graph import cli_node

    if not isinstance(load_yaml(args.parameter_file, UsageError), dict):
        raise UsageError(f"{args.parameter_file}: not a params file (a YAML mapping of node "
                         "names to ros__parameters)")
    with cli_node("param") as node:
        outcomes = _call(_client(node, args).load_file, args.parameter_file,
                         not args.no_use_wildcard)
    for outcome in outcomes:
        verdict = "successful" if outcome.successful else "failed"
        print(f"Set parameter {outcome.name} {verdict}"
              + (f": {outcome.reason}" if outcome.reason else ""),
              file=sys.stdout if outcome.successful else sys.stderr)
    return 0


def run_list(args: argparse.Namespace) -> int:
    """``fracmon param list [NODE]``: ``  name`` lines (``  name (type: double)`` with
    ``--param-type``); without a node one ``/node:`` block per node on the graph."""
    from ...ros_cli.graph import cli_node, discover, node_names
    from ...ros_cli.param_client import type_name

    with cli_node("param") as node:
        if args.node:
            targets = [args.node]
        else:
            discover(node, args.spin_time)
            targets = node_names(node, args.include_hidden_nodes)
        for target in targets:
            client = _client(node, argparse.Namespace(node=target, timeout=args.timeout))
            names = _call(client.list)
            if args.filter is not None:
                names = [n for n in names if args.filter.match(n)]
            if not names:
                continue
            types = ({d.name: type_name(d.type) for d in _call(client.describe_many, names)}
                     if args.param_type else {})
            if not args.node:
                print(f"{client.target}:")
            for name in names:
                print(f"  {name} (type: {types[name]})" if types else f"  {name}")
    return 0


def run_describe(args: argparse.Namespace) -> int:
    """``fracmon param describe NODE NAME``, in ``ros2 param describe``'s layout."""
    from ...ros_cli.graph import cli_node
    from ...ros_cli.param_client import type_name

    with cli_node("param") as node:
        desc = _call(_client(node, args).describe, args.name)
    print("Parameter name:", args.name)
    print("  Type:", type_name(desc.type))
    if desc.description:
        print("  Description:", desc.description)
    print("  Constraints:")
    if desc.read_only:
        print("    Read only: true")
    ranges = list(desc.floating_point_range) + list(desc.integer_range)
    if ranges:
        print("    Min value:", ranges[0].from_value)
        print("    Max value:", ranges[0].to_value)
        if ranges[0].step:
            print("    Step:", ranges[0].step)
    if desc.additional_constraints:
        print("    Additional constraints:", desc.additional_constraints)
    return 0


def run_dump(args: argparse.Namespace) -> int:
    """``fracmon param dump NODE``: ``{node: {ros__parameters: {...}}}``."""
    from ...ros_cli.graph import cli_node

    with cli_node("param") as node:
        client = _client(node, args)
        names = _call(client.list)
        values = _call(client.get_many, names) if names else {}
    tree: dict[str, object] = {}
    for name, value in values.items():
        if value is None:
            continue
        level = tree
        *parents, leaf = name.split(".")
        for part in parents:
            level = level.setdefault(part, {})
        level[leaf] = value
    # ros2 param dump prints the YAML and an empty line after it
    print(yaml.safe_dump({client.target: {"ros__parameters": tree}}, sort_keys=True,
                         default_flow_style=False))
    return 0
