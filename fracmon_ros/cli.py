"""The ``fracmon`` command: one entry point, one module per sub-command in ``commands/``.

Each module named in :data:`COMMANDS` provides ``register(subparsers)``, which adds its parser and
sets ``func`` (called with the parsed arguments, returning the exit status).  Errors a user can fix
(a :class:`~fracmon_ros.core.errors.FracmonError`: a :class:`UsageError`, or bad input data, a
bad setting or a failed computation named by the core) end the command with one line on stderr
and exit status 2; any other exception is a bug and ends it with its traceback (exit status 1).
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import argparse
import importlib
import sys
from collections.abc import Sequence

from fracmon_ros.core.errors import FracmonError
from fracmon_ros.errors import ToolAnswer, UsageError

__all__ = ["COMMANDS", "UsageError", "build_parser", "main"]

COMMANDS: dict[str, str] = {
    "identify": "fracmon_ros.commands.analysis.identify",
    "bode": "fracmon_ros.commands.analysis.identify",
    "localize": "fracmon_ros.commands.analysis.localize",
    "roc": "fracmon_ros.commands.analysis.roc",
    "demo": "fracmon_ros.commands.demos.demo",
    "topic": "fracmon_ros.commands.ros_tools.topic",
    "fleet": "fracmon_ros.commands.demos.fleet",
    "param": "fracmon_ros.commands.ros_tools.param",
    "node": "fracmon_ros.commands.ros_tools.node",
    "interface": "fracmon_ros.commands.ros_tools.interface",
    "bag": "fracmon_ros.commands.ros_tools.bag",
    "walker-study": "fracmon_ros.commands.analysis.walker_study",
    "paper": "fracmon_ros.commands.analysis.paper",
}
"""Sub-command name → module whose ``register`` adds it."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser; with ``command`` only that sub-command's module is imported (the
    science modules pull in scipy, which ``fracmon topic list`` should not wait for)."""
    parser = argparse.ArgumentParser(
        prog="fracmon",
        description="Monitor mechanical networks by tracking their fractional order.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    modules = [COMMANDS[command]] if command in COMMANDS else list(dict.fromkeys(COMMANDS.values()))
    for name in modules:
        importlib.import_module(name).register(sub)
    return parser


def _command_name(argv: Sequence[str]) -> str | None:
    """The sub-command named on the command line (first word that is not an option)."""
    for word in argv:
        if not word.startswith("-"):
            return word
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``fracmon``; returns the exit status (also used as the console-script entry)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_command_name(argv))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ToolAnswer as exc:
        print(exc, file=sys.stderr)
        return 1
    except FracmonError as exc:
        print(f"fracmon {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # rcl refusing DDS security it cannot provide: one line
        from fracmon_ros.ros.security import security_failure

        if (line := security_failure(exc)) is None:
            raise
        print(f"fracmon {args.command}: error: {line}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
