"""``fracmon identify`` and ``fracmon bode``: fit the fractional model to a network's exact
response, to a measured one from a CSV file (``--frf``) or to a window of a recorded bag
(``--bag``)."""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.identification.fit import FitResult, parse_order
from fracmon_ros.core.identification.formatting import (
    MODEL_DENOMINATOR,
    format_order,
    format_transfer_function,
)
from fracmon_ros.core.identification.frf_fit import (
    coefficient_count,
    default_max_order,
    identify_frf,
)

from ...errors import UsageError
from ..common import (
    NetworkChoice,
    add_band_arguments,
    add_network_arguments,
    check_output_file,
    frequencies_from_args,
    network_from_args,
)
from .frf_csv import read_frf_csv

__all__ = ["register"]

_NETWORK_OPTIONS = ("network", "layers", "vehicles", "k", "b", "mass", "damage")
_BAND_OPTIONS = ("band", "step", "nf")

_DATA_HELP = """measured data instead of --network: --frf FILE is a CSV file with the header line
'omega,real,imag' or 'frequency_hz,real,imag' (omega in rad/s or f in Hz, the real and imaginary
parts of the complex response X/F there; an optional fourth column 'coherence' (0…1) weights the
lines; lines starting with # and blank lines are skipped). With --frf the numerator orders are
chosen by an information criterion and wild lines are down-weighted unless --numerator-orders
is given (see docs/science.md, "Structure selection"). --bag PATH estimates the response
from the bag's <namespace>/excitation/plan and <namespace>/response messages exactly as the
identifier node does (its window settings from --params-file, else its defaults) and fits one
window: the last complete one unless --window or --window-end picks another; --resolution,
--max-order and the tie ratio default to the identifier's there, so the fit repeats the
recorded estimate."""


def _add_fit_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("model")
    group.add_argument("--resolution", default=None,
                       help="spacing of the order grid, e.g. 1/6 or 0.01 (default 1/6; with "
                            "--bag the identifier's)")
    group.add_argument("--max-order", default=None,
                       help="highest order on the grid (default 13/6, or 2.2 at resolution 0.01; "
                            "with --bag and no --resolution the identifier's)")
    group.add_argument("--numerator-orders", default=None,
                       help="comma-separated numerator orders starting at 0, e.g. 0,1/2,1, or "
                            "'auto' (default: auto with --frf, else 0)")


def _add_data_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("measured data", _DATA_HELP)
    source = group.add_mutually_exclusive_group()
    source.add_argument("--frf", metavar="FILE", default=None,
                        help="CSV file omega,real,imag of a measured frequency response")
    source.add_argument("--bag", metavar="PATH", default=None,
                        help="recorded bag (directory or .mcap) with response blocks")
    group.add_argument("--namespace", default=None,
                       help="--bag: the formation (e.g. /coverage) when the bag holds several")
    which = group.add_mutually_exclusive_group()
    which.add_argument("--window", type=int, default=None, metavar="N",
                       help="--bag: window N of the bag, from 0 (negative: from the end; "
                            "default -1, the last complete one)")
    which.add_argument("--window-end", type=float, default=None, metavar="SAMPLE_TIME",
                       help="--bag: the window whose estimate has this sample time (s), as in "
                            "the order_estimate header stamp")
    group.add_argument("--params-file", default=None, metavar="FILE",
                       help="--bag: the ROS params file the identifier ran with (its "
                            "/**/identifier window and fit settings)")


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    add_network_arguments(parser)
    add_band_arguments(parser)
    _add_data_arguments(parser)
    _add_fit_arguments(parser)
    parser.set_defaults(network_defaults={d: parser.get_default(d) for d in _NETWORK_OPTIONS})


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``identify`` and ``bode``."""
    ident = sub.add_parser("identify", help="identify the fractional order of a network",
                           description="Fit F(s) = N / Σ a_k s^α_k to the exact frequency "
                                       "response of a tree or ladder, or to measured data "
                                       "(--frf, --bag) (Leyden 2018, ch. 4).")
    _add_arguments(ident)
    ident.add_argument("--json", action="store_true", help="print one JSON object")
    ident.set_defaults(func=run_identify)

    bode = sub.add_parser("bode", help="Bode plot of a network and its identified model",
                          description="Bode plot of a tree or ladder, or of measured data "
                                      "(--frf, --bag), and the model identified from it.")
    _add_arguments(bode)
    bode.add_argument("--out", required=True, help="PNG file to write")
    bode.set_defaults(func=run_bode)


@dataclass(frozen=True)
class _Fitted:
    """A fit and what it was fitted to: a network (its exact response) or measured data."""

    fit: FitResult
    label: str
    network: NetworkChoice | None


def _numerator_orders(args: argparse.Namespace, default: str) -> tuple[float, ...] | None:
    """The orders of --numerator-orders (fractions allowed), None for 'auto'."""
    text = args.numerator_orders or default
    if text.strip().lower() == "auto":
        return None
    try:
        return tuple(float(parse_order(x)) for x in text.split(","))
    except ConfigurationError:
        raise UsageError(f"--numerator-orders {text!r}: not a comma-separated list of numbers "
                         "or fractions like 1/2") from None


def _only_data_options(args: argparse.Namespace, option: str) -> None:
    """UsageError naming a --network or band option given with ``option`` (--frf, --bag)."""
    given = [d for d in _NETWORK_OPTIONS if getattr(args, d) != args.network_defaults[d]]
    given += [d for d in _BAND_OPTIONS if getattr(args, d) is not None]
    if given:
        raise UsageError(f"--{given[0].replace('_', '-')} applies to --network; {option} "
                         "brings its own frequencies and response")


def _fit(args: argparse.Namespace) -> _Fitted:
    numerator = _numerator_orders(args, "auto" if args.frf is not None else "0")
    if args.bag is not None:
        return _fit_bag(args, numerator or (0.0,))
    if args.namespace is not None or args.window is not None or args.window_end is not None \
            or args.params_file is not None:
        raise UsageError("--namespace, --window, --window-end and --params-file apply to --bag")
    resolution = args.resolution or "1/6"
    max_order = args.max_order or default_max_order(resolution)
    unknowns = coefficient_count(resolution, max_order, numerator or (0.0,))
    if args.frf is not None:
        _only_data_options(args, "--frf")
        data = read_frf_csv(args.frf, unknowns)
        fit = identify_frf(data.omega, data.response, resolution=resolution,
                           max_order=max_order, numerator_orders=numerator,
                           coherence=data.coherence)
        return _Fitted(fit, f"{args.frf}", None)
    numerator = numerator or (0.0,)
    choice = network_from_args(args)
    w = frequencies_from_args(args)
    # every frequency gives two real equations (real and imaginary part); fewer equations than
    # coefficients solved for at once interpolate the points instead of identifying an order
    if 2 * w.size < unknowns:
        raise UsageError(f"{w.size} frequencies give {2 * w.size} real equations for {unknowns} "
                         f"coefficients (grid {resolution} up to {max_order}, "
                         f"{len(numerator)} numerator order(s)); use --nf {(unknowns + 1) // 2} "
                         "or more, or a coarser --resolution")
    fit = identify_frf(w, choice.model.compliance(w), resolution=resolution,
                       max_order=max_order, numerator_orders=numerator)
    return _Fitted(fit, choice.label, choice)


def _fit_bag(args: argparse.Namespace, numerator: tuple[float, ...]) -> _Fitted:
    """The chosen window of the bag, fitted with the identifier's settings unless overridden."""
    from .frf_bag import bag_windows, identifier_params, pick_window

    _only_data_options(args, "--bag")
    params = identifier_params(args.params_file)
    resolution = args.resolution or str(params.resolution)
    max_order = args.max_order or (str(params.max_order) if args.resolution is None
                                   else default_max_order(resolution))
    ns, windows = bag_windows(Path(args.bag), params, args.namespace)
    win = pick_window(windows, args.window, args.window_end)
    fit = identify_frf(win.frequencies, win.response, resolution=resolution,
                       max_order=max_order, numerator_orders=numerator,
                       tie_ratio=float(params.tie_ratio))
    label = (f"{args.bag} {ns}, window {win.number} of {len(windows)} (samples {win.start}…"
             f"{win.end}, sample time {win.sample_time:.6g} s)")
    return _Fitted(fit, label, None)


def run_identify(args: argparse.Namespace) -> int:
    """Print the identified model as a table (or JSON)."""
    fitted = _fit(args)
    fit = fitted.fit
    if args.json:
        out = fit.as_dict()
        out["network"] = fitted.label
        for key in ("structure", "down_weighted", "J_weighted"):
            if key in fit.extra:
                out[key] = fit.extra[key]
        print(json.dumps(out))
        return 0
    w = fit.frequencies
    print(f"{'network' if fitted.network is not None else 'data':<9} {fitted.label}")
    print(f"band      10^{math.log10(w[0]):.3g} … 10^{math.log10(w[-1]):.3g} rad/s, "
          f"{w.size} frequencies")
    print(f"model     {format_transfer_function(fit)}")
    print(f"J         {fit.J:.4f}")
    dominant = ", ".join(format_order(a, MODEL_DENOMINATOR, 6) for a in fit.dominant_orders)
    print(f"dominant  {dominant}   (share-weighted mean order {fit.mean_order:.3f})")
    _print_selection(fit)
    print()
    print(f"{'order':>8}  {'coefficient':>12}  {'share':>7}")
    for alpha, c, share in zip(fit.orders, fit.coefficients, fit.shares, strict=True):
        if c > 0:
            print(f"{format_order(alpha, MODEL_DENOMINATOR, 6):>8}  {c:12.5g}  {share:7.1%}")
    return 0


def _print_selection(fit: FitResult) -> None:
    """The structures tried (chosen one marked) and the down-weighted lines, if any."""
    structure = fit.extra.get("structure")
    if structure is not None:
        print(f"structure numerator orders chosen by {structure['rule']}:")
        for c in structure["candidates"]:
            mark = "*" if c is structure["chosen"] or c == structure["chosen"] else " "
            top = format_order(c["numerator_orders"][-1], MODEL_DENOMINATOR, 6)
            print(f"  {mark} 0…{top:<6} J {c['J']:.4g}  terms {c['terms']:>2}  "
                  f"BIC {c['bic']:.1f}")
    down = fit.extra.get("down_weighted")
    if down:
        lines = ", ".join(f"{d['omega']:.4g} rad/s ({d['weight']:.2f})" for d in down)
        print(f"down-weighted lines (robust weights): {lines}")


def run_bode(args: argparse.Namespace) -> int:
    """Write a Bode plot of the network and the identified model."""
    check_output_file(args.out)
    fitted = _fit(args)
    from fracmon_ros.figures.bode import plot_bode  # matplotlib only when drawing (start-up)

    w = fitted.fit.frequencies
    dense = np.logspace(np.log10(w[0]) - 0.5, np.log10(w[-1]) + 0.5, 400)
    exact = fitted.network.model.compliance(dense) if fitted.network is not None else None
    plot_bode(fitted.fit, dense, exact, fitted.label, args.out)
    print(f"wrote {args.out}")
    return 0
