"""``fracmon paper``: write the report reproducing the dissertation's chapters 3–5."""

from __future__ import annotations

import argparse

from ...errors import UsageError
from ..common import check_output_dir

__all__ = ["register", "run_paper"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``paper``."""
    parser = sub.add_parser(
        "paper", help="reproduce the dissertation's figures and tables (Markdown + PNG)",
        description="Regenerate chapters 3–5 of Leyden (2018) from the project's models and "
                    "compare our identification with Levy, Vinagre, minimax LP and integer-order "
                    "fits. Writes DIR/report.md, DIR/figures/*.png and DIR/parts/*.")
    parser.add_argument("--out", metavar="DIR", help="output directory (created if missing)")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help="regenerate only this part (repeatable, or comma-separated); "
                             "the other parts already in DIR are kept")
    parser.add_argument("--list", action="store_true", help="list the parts and exit")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.set_defaults(func=run_paper)


def run_paper(args: argparse.Namespace) -> int:
    """List the parts, or build the report."""
    from ...paper import PARTS, run_report
    from ...paper.report import Progress
    from ...paper.runner import get_part

    if args.list:
        width = max(len(p.name) for p in PARTS)
        for p in PARTS:
            print(f"{p.name:<{width}}  {p.title}")
        return 0
    if not args.out:
        raise UsageError("--out DIR is required (or --list to see the parts)")
    only = [n.strip() for item in args.only for n in item.split(",") if n.strip()]
    for name in only:
        get_part(name)  # an unknown part is refused before DIR is created
    check_output_dir(args.out)
    run_report(args.out, only or None, Progress(enabled=not args.quiet))
    return 0
