"""Options shared by the commands that build a network and a frequency band."""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fracmon_ros.core.networks.model import NETWORK_KINDS, NetworkModel, parse_network

from ..errors import UsageError

__all__ = ["NetworkChoice", "add_network_arguments", "add_band_arguments", "network_from_args",
           "frequencies_from_args", "check_output_file", "check_output_dir", "check_seed",
           "check_snr", "BAND_LIMIT", "MAX_FREQUENCIES"]

BAND_LIMIT = 12.0
"""``--band`` ends must lie within ±BAND_LIMIT decades (1e-12 … 1e12 rad/s, the range the nodes
accept for k and b) and span at most BAND_LIMIT decades; the fit already fails (J ≈ number of
frequencies) on bands much wider than 8 decades."""

MAX_FREQUENCIES = 10_000
"""Most frequencies ``--nf``/``--step`` may ask for (a fit on more takes minutes and tells no
more)."""

SNR_RANGE = (-60.0, 300.0)
"""Accepted ``--snr`` values (dB): far below -60 dB the noise model is meaningless, 300 dB is
noise-free in double precision (the network_sim node's limit)."""


@dataclass(frozen=True)
class NetworkChoice:
    """The network a command works on (damage included) and its description for the output."""

    model: NetworkModel
    label: str


def add_network_arguments(parser: argparse.ArgumentParser) -> None:
    """``--network tree|ladder``, sizes, constants, masses and ``--damage`` (repeatable)."""
    group = parser.add_argument_group("network")
    group.add_argument("--network", choices=NETWORK_KINDS, default="tree",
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
    k = args.k if args.k is not None else 2.0 if args.network == "tree" else 100.0
    model = parse_network(args.network, args.layers, args.vehicles, k, args.b, args.mass,
                          args.damage)
    spec = model.spec
    label = model.description
    if args.mass:
        label += f", m = {args.mass:g}"
    if spec.damage:
        label += ", damage " + ", ".join(map(str, spec.damage))
    return NetworkChoice(model, label)


def frequencies_from_args(args: argparse.Namespace) -> np.ndarray:
    """Log-spaced frequencies (rad/s) from ``--band`` and ``--step``/``--nf`` (default step 0.1)."""
    if args.band is None:
        low, high = (-0.8, 1.6) if args.network == "tree" else (-3.4, 0.6)
    else:
        low, high = args.band
    if not (np.isfinite(low) and np.isfinite(high)) or high <= low:
        raise UsageError(f"--band {low:g} {high:g}: HIGH must be greater than LOW "
                         "(both in decades, log10 rad/s)")
    if max(abs(low), abs(high)) > BAND_LIMIT or high - low > BAND_LIMIT:
        raise UsageError(f"--band {low:g} {high:g}: both ends must lie within ±{BAND_LIMIT:g} "
                         f"decades (log10 rad/s) and span at most {BAND_LIMIT:g} decades")
    if args.nf is not None:
        if not 2 <= args.nf <= MAX_FREQUENCIES:
            raise UsageError(f"--nf {args.nf}: need 2 … {MAX_FREQUENCIES} frequencies")
        count = args.nf
    else:
        step = 0.1 if args.step is None else args.step
        if not (math.isfinite(step) and step > 0):
            raise UsageError(f"--step {step:g}: must be positive")
        steps = (high - low) / step
        if steps >= MAX_FREQUENCIES:
            raise UsageError(f"--step {step:g}: {steps:.4g} steps over the band; at most "
                             f"{MAX_FREQUENCIES} frequencies")
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise UsageError(f"--step {step:g} does not divide the band {low:g}…{high:g} "
                             f"({steps:.4g} steps); choose a step that does, or use --nf")
        count = int(round(steps)) + 1
    return 10.0 ** np.linspace(low, high, count)


def check_seed(seed: int, option: str = "--seed") -> int:
    """``seed`` if numpy accepts it as a seed (a whole number ≥ 0)."""
    if seed < 0:
        raise UsageError(f"{option} {seed}: must be a whole number ≥ 0")
    return seed


def check_snr(values: float | Sequence[float], option: str = "--snr") -> None:
    """Every SNR (dB) finite and within :data:`SNR_RANGE`."""
    low, high = SNR_RANGE
    for value in np.atleast_1d(values):
        if not (math.isfinite(value) and low <= value <= high):
            raise UsageError(f"{option} {value:g}: must be a finite SNR in dB within "
                             f"{low:g} … {high:g}")


def _probe_writable(directory: Path, what: str) -> None:
    """Raise UsageError naming ``what`` unless a file can be created in ``directory`` (tried,
    not guessed from permission bits: root may write anywhere except /proc and the like)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".fracmon-write-test-", dir=directory)
    except OSError as exc:
        raise UsageError(f"{what}: cannot write in {directory}: "
                         f"{exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def check_output_file(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a Path once its directory exists and is writable and it is not a directory,
    so a command fails in one line before its work, not with a traceback after it."""
    out = Path(path)
    what = f"{option} {path}"
    if out.is_dir():
        raise UsageError(f"{what}: is a directory; give a file name")
    parent = out.parent
    if not parent.is_dir():
        raise UsageError(f"{what}: directory {parent} does not exist")
    _probe_writable(parent, what)
    return out


def check_output_dir(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a Path once it is a writable directory or can be created (its nearest
    existing ancestor is a writable directory); nothing is created here."""
    out = Path(path)
    what = f"{option} {path}"
    existing = out
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"{what}: {existing} is not a directory")
    _probe_writable(existing, what)
    return out
