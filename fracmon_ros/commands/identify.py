"""``fracmon identify`` and ``fracmon bode``: fit the fractional model to a network's response."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from fracmon_ros.core.identification.fit import FitResult, fit_fractional_model, order_grid
from fracmon_ros.core.identification.formatting import (
    MODEL_DENOMINATOR,
    format_order,
    format_transfer_function,
)

from ..errors import UsageError
from .common import (
    add_band_arguments,
    add_network_arguments,
    check_output_file,
    frequencies_from_args,
    network_from_args,
)

WORKING_SET = 40
"""Grids with more orders are fitted on a working set (``fit_fractional_model``'s
``working_set_above``): at most this many denominator coefficients are solved for at once."""

__all__ = ["register"]


def _add_fit_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("model")
    group.add_argument("--resolution", default="1/6",
                       help="spacing of the order grid, e.g. 1/6 or 0.01 (default 1/6)")
    group.add_argument("--max-order", default=None,
                       help="highest order on the grid (default 13/6, or 2.2 at resolution 0.01)")
    group.add_argument("--numerator-orders", default="0",
                       help="comma-separated numerator orders, starting at 0 (default 0)")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``identify`` and ``bode``."""
    ident = sub.add_parser("identify", help="identify the fractional order of a network",
                           description="Fit F(s) = N / Σ a_k s^α_k to the exact frequency "
                                       "response of a tree or ladder (Leyden 2018, ch. 4).")
    add_network_arguments(ident)
    add_band_arguments(ident)
    _add_fit_arguments(ident)
    ident.add_argument("--json", action="store_true", help="print one JSON object")
    ident.set_defaults(func=run_identify)

    bode = sub.add_parser("bode", help="Bode plot of a network and its identified model")
    add_network_arguments(bode)
    add_band_arguments(bode)
    _add_fit_arguments(bode)
    bode.add_argument("--out", required=True, help="PNG file to write")
    bode.set_defaults(func=run_bode)


def _fit(args: argparse.Namespace) -> tuple[FitResult, str]:
    choice = network_from_args(args)
    w = frequencies_from_args(args)
    max_order = args.max_order
    if max_order is None:
        max_order = "2.2" if args.resolution.strip() in ("0.01", "1/100") else "13/6"
    try:
        numerator = tuple(float(x) for x in args.numerator_orders.split(","))
    except ValueError:
        raise UsageError(f"--numerator-orders {args.numerator_orders!r}: not a comma-separated "
                         "list of numbers") from None
    # every frequency gives two real equations (real and imaginary part); fewer equations than
    # coefficients solved for at once interpolate the points instead of identifying an order
    unknowns = len(numerator) + min(order_grid(args.resolution, max_order).size, WORKING_SET)
    if 2 * w.size < unknowns:
        raise UsageError(f"{w.size} frequencies give {2 * w.size} real equations for {unknowns} "
                         f"coefficients (grid {args.resolution} up to {max_order}, "
                         f"{len(numerator)} numerator order(s)); use --nf {(unknowns + 1) // 2} "
                         "or more, or a coarser --resolution")
    fit = fit_fractional_model(w, choice.model.compliance(w), resolution=args.resolution,
                               max_order=max_order, numerator_orders=numerator)
    return fit, choice.label


def run_identify(args: argparse.Namespace) -> int:
    """Print the identified model as a table (or JSON)."""
    fit, label = _fit(args)
    if args.json:
        out = fit.as_dict()
        out["network"] = label
        print(json.dumps(out))
        return 0
    w = fit.frequencies
    print(f"network   {label}")
    print(f"band      10^{math.log10(w[0]):.3g} … 10^{math.log10(w[-1]):.3g} rad/s, "
          f"{w.size} frequencies")
    print(f"model     {format_transfer_function(fit)}")
    print(f"J         {fit.J:.4f}")
    dominant = ", ".join(format_order(a, MODEL_DENOMINATOR, 6) for a in fit.dominant_orders)
    print(f"dominant  {dominant}   (share-weighted mean order {fit.mean_order:.3f})")
    print()
    print(f"{'order':>8}  {'coefficient':>12}  {'share':>7}")
    for alpha, c, share in zip(fit.orders, fit.coefficients, fit.shares, strict=True):
        if c > 0:
            print(f"{format_order(alpha, MODEL_DENOMINATOR, 6):>8}  {c:12.5g}  {share:7.1%}")
    return 0


def run_bode(args: argparse.Namespace) -> int:
    """Write a Bode plot of the network and the identified model."""
    check_output_file(args.out)
    fit, label = _fit(args)
    from fracmon_ros.figures.bode import plot_bode  # matplotlib only when drawing (start-up)

    choice = network_from_args(args)
    w = fit.frequencies
    dense = np.logspace(np.log10(w[0]) - 0.5, np.log10(w[-1]) + 0.5, 400)
    plot_bode(fit, dense, choice.model.compliance(dense), label, args.out)
    print(f"wrote {args.out}")
    return 0
