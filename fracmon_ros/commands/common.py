"""Options shared by the commands that build a network and a frequency band."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..core.damage import parse_damages
from ..core.ladder import LadderSpec, ladder_compliance
from ..core.tree import TreeSpec, tree_compliance
from ..errors import UsageError

__all__ = ["NetworkChoice", "add_network_arguments", "add_band_arguments", "network_from_args",
           "frequencies_from_args"]


@dataclass(frozen=True)
class NetworkChoice:
    """The network a command works on and its exact compliance ``G(jω)``."""

    spec: TreeSpec | LadderSpec
    compliance: Callable[[np.ndarray], np.ndarray]
    label: str


def add_network_arguments(parser: argparse.ArgumentParser) -> None:
    """``--network tree|ladder``, sizes, constants, masses and ``--damage`` (repeatable)."""
    group = parser.add_argument_group("network")
    group.add_argument("--network", choices=("tree", "ladder"), default="tree",
                       help="binary tree (coverage formation) or ladder (driving formation)")
    group.add_argument("--layers", type=int, default=7, help="tree layers (default 7)")
    group.add_argument("--vehicles", type=int, default=1000, help="ladder vehicles (default 1000)")
    group.add_argument("--k", type=float, default=None,
                       help="nominal spring constant, N/m (default 2 tree, 100 ladder)")
    group.add_argument("--b", type=float, default=1.0, help="nominal damper constant, N·s/m")
    group.add_argument("--mass", type=float, default=0.0, help="mass of every node, kg")
    group.add_argument("--damage", action="append", default=[], metavar="SPEC",
                       help="damaged component: tree spring:LAYER:INDEX=FACTOR or "
                            "damper:LAYER:INDEX=FACTOR, ladder spring:P=FACTOR; repeatable")


def add_band_arguments(parser: argparse.ArgumentParser) -> None:
    """``--band LOW HIGH`` in decades with ``--step`` or ``--nf``."""
    group = parser.add_argument_group("frequencies")
    group.add_argument("--band", type=float, nargs=2, metavar=("LOW", "HIGH"), default=None,
                       help="band in decades (log10 rad/s), end points included "
                            "(default -0.8 1.6 tree, -3.4 0.6 ladder)")
    spacing = group.add_mutually_exclusive_group()
    spacing.add_argument("--step", type=float, default=None, help="spacing in decades")
    spacing.add_argument("--nf", type=int, default=None, help="number of frequencies")


def network_from_args(args: argparse.Namespace) -> NetworkChoice:
    """Build the tree or ladder the options describe; errors name the option to fix."""
    damage = parse_damages(args.damage)
    if args.network == "tree":
        spec = TreeSpec(layers=args.layers, k=2.0 if args.k is None else args.k, b=args.b,
                        masses=args.mass, damage=tuple(damage))
        label = f"{spec.layers}-layer tree, k = {spec.k:g}, b = {spec.b:g}"

        def compliance(w: np.ndarray) -> np.ndarray:
            return tree_compliance(spec, w)
    else:
        spec = LadderSpec(vehicles=args.vehicles, k=100.0 if args.k is None else args.k,
                          b=args.b, masses=args.mass, damage=tuple(damage))
        label = f"{spec.vehicles}-vehicle ladder, k = {spec.k:g}, b = {spec.b:g}"

        def compliance(w: np.ndarray) -> np.ndarray:
            return ladder_compliance(spec, w)
    if args.mass:
        label += f", m = {args.mass:g}"
    if damage:
        label += ", damage " + ", ".join(map(str, damage))
    return NetworkChoice(spec, compliance, label)


def frequencies_from_args(args: argparse.Namespace) -> np.ndarray:
    """Log-spaced frequencies (rad/s) from ``--band`` and ``--step``/``--nf`` (default step 0.1)."""
    if args.band is None:
        low, high = (-0.8, 1.6) if args.network == "tree" else (-3.4, 0.6)
    else:
        low, high = args.band
    if not (np.isfinite(low) and np.isfinite(high)) or high <= low:
        raise UsageError(f"--band {low:g} {high:g}: HIGH must be greater than LOW "
                         "(both in decades, log10 rad/s)")
    if args.nf is not None:
        if args.nf < 2:
            raise UsageError(f"--nf {args.nf}: need at least 2 frequencies")
        count = args.nf
    else:
        step = 0.1 if args.step is None else args.step
        if step <= 0:
            raise UsageError(f"--step {step:g}: must be positive")
        steps = (high - low) / step
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise UsageError(f"--step {step:g} does not divide the band {low:g}…{high:g} "
                             f"({steps:.4g} steps); choose a step that does, or use --nf")
        count = int(round(steps)) + 1
    return 10.0 ** np.linspace(low, high, count)
