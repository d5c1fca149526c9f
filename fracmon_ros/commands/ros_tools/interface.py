"""``fracmon interface list | show`` — the message, service and action definitions installed in
the ROS prefixes (``AMENT_PREFIX_PATH``, else this interpreter's prefix), as ``ros2 interface``
prints them.

``list`` prints ``Messages:``, ``Services:`` and ``Actions:``, each ``    pkg/msg/Name`` a line
(``-m``/``-s``/``-a``: only those). ``show pkg/msg/Name`` prints the definition file with every
nested message type expanded below its field, one tab deeper; comments of the shown type are kept
(``--no-comments`` drops them), those of nested types only with ``--all-comments``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from ...errors import ToolAnswer, UsageError
from .options import command_group

__all__ = ["interface_file", "interfaces", "register", "show_lines"]

KINDS = (("msg", "Messages"), ("srv", "Services"), ("action", "Actions"))
INDEX = Path("share") / "ament_index" / "resource_index" / "rosidl_interfaces"


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``interface`` with its sub-commands."""
    isub = command_group(sub, "interface", "list and show message/service/action definitions",
                         "The ROS 2 interface definitions installed.")

    lst = isub.add_parser("list", help="every installed interface type")
    lst.add_argument("-m", "--only-msgs", action="store_true", help="only messages")
    lst.add_argument("-s", "--only-srvs", action="store_true", help="only services")
    lst.add_argument("-a", "--only-actions", action="store_true", help="only actions")
    lst.set_defaults(func=run_list)

    show = isub.add_parser("show", help="the definition of one type, nested types expanded")
    show.add_argument("type", help="e.g. fracmon_msgs/msg/DamageAlert")
    comments = show.add_mutually_exclusive_group()
    comments.add_argument("--all-comments", action="store_true",
                          help="also the comments of nested types")
    comments.add_argument("--no-comments", action="store_true", help="no comments at all")
    show.set_defaults(func=run_show)


def prefixes() -> list[Path]:
    """The install prefixes searched: ``AMENT_PREFIX_PATH``, else ``sys.prefix``."""
    value = os.environ.get("AMENT_PREFIX_PATH", "")
    return [Path(p) for p in value.split(os.pathsep) if p] or [Path(sys.prefix)]


def interfaces() -> dict[str, dict[str, list[str]]]:
    """{kind (msg/srv/action): {package: sorted names}} from the ament index
    (``rosidl_interfaces``); the first prefix listing a package wins, as in ament_index."""
    found: dict[str, dict[str, list[str]]] = {kind: {} for kind, _ in KINDS}
    seen: set[str] = set()
    for prefix in prefixes():
        index = prefix / INDEX
        if not index.is_dir():
            continue
        for entry in sorted(index.iterdir()):
            if entry.name in seen:
                continue
            seen.add(entry.name)
            for line in entry.read_text(encoding="utf-8").split():
                kind, _, file = line.partition("/")
                if kind in found and file:
                    names = found[kind].setdefault(entry.name, [])
                    stem = file.rsplit(".", 1)[0]
                    if stem not in names:
                        names.append(stem)
    return {kind: {pkg: sorted(names) for pkg, names in pkgs.items()}
            for kind, pkgs in found.items()}


def interface_file(type_name: str) -> Path:
    """``pkg/msg/Name`` → its ``.msg`` (``.srv``, ``.action``) file in the first prefix that has
    it; UsageError naming it otherwise."""
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] not in {k for k, _ in KINDS} or not all(parts):
        raise UsageError(f"invalid interface type {type_name!r} (expected pkg/msg/Name, "
                         "pkg/srv/Name or pkg/action/Name)")
    pkg, kind, name = parts
    for prefix in prefixes():
        path = prefix / "share" / pkg / kind / f"{name}.{kind}"
        if path.is_file():
            return path
    for prefix in prefixes():  # the package is there, the interface not: ros2's answer
        if (prefix / "share" / pkg / kind).is_dir():
            raise ToolAnswer("Could not find the interface "
                             f"'{prefix / 'share' / pkg / kind / name}.idl'")
    raise UsageError(f"unknown interface type {type_name} (no {pkg}/{kind}/{name}.{kind} in "
                     f"{', '.join(map(str, prefixes()))})")


def _nested(pkg: str, name: str, text: str) -> tuple[str | None, str | None, bool]:
    """(nested message type or None, trailing comment or None, whole line a comment) of one
    definition line, parsed as rosidl does."""
    from rosidl_adapter.parser import parse_message_string

    spec = parse_message_string(pkg_name=pkg, msg_name=name, message_string=text)
    if spec.fields:
        field = spec.fields[0]
        comment = (field.annotations.get("comment") or [None])[0]
        if field.type.pkg_name:  # a message type (builtin types have none)
            return f"{field.type.pkg_name}/msg/{field.type.type}", comment, False
        return None, comment, False
    if spec.constants:
        return None, (spec.constants[0].annotations.get("comment") or [None])[0], False
    return None, None, bool(spec.annotations.get("comment"))


def show_lines(type_name: str, comments: bool = True, nested_comments: bool = False,
               depth: int = 0) -> Iterator[str]:
    """The lines ``ros2 interface show`` prints for ``type_name``."""
    path = interface_file(type_name)
    pkg, _, name = type_name.split("/")
    for raw in path.read_text(encoding="utf-8").splitlines():
        text = raw.rstrip()
        nested, trailing, is_comment = (None, None, False) if text == "---" else _nested(
            pkg, name, text)
        if not comments:
            if not text or is_comment:
                continue
            if trailing:
                text = text[:text.find(trailing) - 1].strip()
                text = text.rstrip("#").rstrip()
        yield "\t" * depth + text if text else ""
        if nested:
            yield from show_lines(nested, nested_comments, nested_comments, depth + 1)


def run_list(args: argparse.Namespace) -> int:
    """``fracmon interface list``."""
    found = interfaces()
    chosen = {kind for kind, flag in (("msg", args.only_msgs), ("srv", args.only_srvs),
                                      ("action", args.only_actions)) if flag}
    for kind, title in KINDS:
        if chosen and kind not in chosen:
            continue
        print(f"{title}:")
        for pkg in sorted(found[kind]):
            for name in found[kind][pkg]:
                print(f"    {pkg}/{kind}/{name}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    """``fracmon interface show TYPE``."""
    for line in show_lines(args.type, comments=not args.no_comments,
                           nested_comments=args.all_comments):
        print(line)
    return 0
