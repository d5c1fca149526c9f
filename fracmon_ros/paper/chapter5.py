"""Chapter 5 of the report: large and infinite networks — Leyden (2018), ch. 5.

Parts: ``ch5-ladder`` (finite ladders against the large-ladder implicit operator; a 1000-vehicle
ladder driven at 20π and π/2 rad/s against fractional models) and ``ch5-tree`` (finite trees
against ``(Y1 Y2)^½``; a 5-layer tree driven at π/2 and 20π rad/s).

Sinusoidal experiments.  A force ``F = sin(ω_d t)`` acts on the input node from rest.  The full
network is simulated exactly (:mod:`~fracmon_ros.core.simulation.simulator`, first-order hold —
exact to O(Δt²) for a sine); the fractional model ``g D^q x = F`` is stepped by Grünwald–Letnikov
(:func:`~fracmon_ros.core.fractional.models.solve_fractional_force_model` with no mass).  The
model gain is ``g = 1/(|G(jω_d)| ω_d^q)``, so that the model has the magnitude the network's
frequency response shows at the drive frequency ("magnitudes attenuated as the frequency
responses suggest").  The phase-implied
order ``q_local = −∠G(jω_d)/90°`` is shown beside the dissertation's orders.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.fractional.models import solve_fractional_force_model
from fracmon_ros.core.identification.formatting import format_order
from fracmon_ros.core.networks.admittance import series
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance, ladder_network
from fracmon_ros.core.networks.limits import (
    ladder_input_admittance_limit,
    ladder_limit_admittance,
    tree_limit_admittance,
)
from fracmon_ros.core.networks.network import Network
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance, tree_network
from fracmon_ros.core.simulation.simulator import simulate

from .report import PartWriter, bode_grid, db, fmt, part, phase_deg, plt

__all__ = ["finite_tree_admittance", "SineRun", "sine_run", "local_order", "part_ladder",
           "part_tree", "LADDER_K", "LADDER_B", "TREE_K", "TREE_B"]

LADDER_K, LADDER_B = 20.0, 1.0
"""Ladder of the sinusoidal experiment (the dissertation's constants are not available here; with
these the phase at 20π rad/s corresponds to order ≈ 0.84, close to the quoted 0.85)."""

TREE_K, TREE_B = 1.0, 1.0
"""Tree of the sinusoidal experiment (with k = b = 1 the 5-layer tree's phase at 20π rad/s is
−80°, order 8/9, the dissertation's adjusted order)."""


def finite_tree_admittance(y1: np.ndarray, y2: np.ndarray, layers: int,
                           mass_term: np.ndarray | float = 0.0) -> np.ndarray:
    """Input admittance of an n-layer tree with upper branch ``y1``, lower branch ``y2`` and node
    term ``mass_term`` (``m s²``): ``Y_0 = ∞`` (ground), ``Y_i = m s² + series(y1, Y_{i−1}) +
    series(y2, Y_{i−1})``."""
    if int(layers) != layers or layers < 1:
        raise ConfigurationError(f"layers = {layers} must be a whole number ≥ 1")
    y1 = np.asarray(y1, dtype=complex)
    y2 = np.asarray(y2, dtype=complex)
    y = np.full(np.broadcast(y1, y2).shape, np.inf, dtype=complex)
    for _ in range(int(layers)):
        y = mass_term + series(y1, y) + series(y2, y)
    return y


def local_order(g: np.ndarray) -> np.ndarray:
    """Phase-implied order ``−∠G/90°`` of a compliance."""
    return -np.degrees(np.angle(g)) / 90.0


@dataclass
class SineRun:
    """A sinusoidal drive: network response and fractional models of several orders."""

    omega: float
    t: np.ndarray
    force: np.ndarray
    network: np.ndarray
    models: dict[float, np.ndarray]
    gains: dict[float, float]
    g_drive: complex

    def rms_errors(self, fraction: float = 0.5, detrend: bool = False) -> dict[float, float]:
        """RMS of (model − network) over the last ``fraction`` of the run, relative to the RMS
        of the network response there; ``detrend`` removes each signal's mean over that window
        first (compares the oscillations, not the slowly decaying offsets of the start from
        rest)."""
        start = int((1 - fraction) * self.t.size)
        net = self.network[start:]
        out = {}
        for q, x in self.models.items():
            mod = x[start:]
            if detrend:
                net_d, mod = net - net.mean(), mod - mod.mean()
            else:
                net_d = net
            out[q] = float(np.sqrt(np.mean((mod - net_d) ** 2)) / np.sqrt(np.mean(net_d**2)))
        return out


def sine_run(network: Network, g_drive: complex, omega: float, orders: Sequence[float],
             periods: float = 10.0, samples_per_period: int = 1000) -> SineRun:
    """Drive ``network`` at its input node with ``sin(ω t)`` and compare with ``g D^q x = F``
    for each order, ``g = 1/(|G(jω)| ω^q)`` so that ``|1/(g (jω)^q)| = |G(jω)|``
    (``g_drive`` = the network's ``G(jω)``)."""
    if omega <= 0:
        raise ConfigurationError(f"omega = {omega} must be positive")
    dt = 2 * np.pi / omega / samples_per_period
    t = np.arange(int(round(periods * samples_per_period)) + 1) * dt
    force = np.sin(omega * t)
    x = simulate(network, force, dt, hold="foh")
    gains = {float(q): 1.0 / (abs(g_drive) * omega**q) for q in orders}
    models = {q: solve_fractional_force_model(force, dt, q, gain, 0.0)
              for q, gain in gains.items()}
    return SineRun(omega, t, force, x, models, gains, g_drive)


def _sine_experiments(out: PartWriter, network: Network,
                      compliance: Callable[[np.ndarray], np.ndarray],
                      drives: Sequence[tuple[float, tuple[float, ...]]], network_label: str,
                      output_label: str, figure_caption: str, table_caption: str) -> list[list]:
    """One panel per drive ``(ω, model orders)``: the network from :func:`sine_run` against the
    models of the given orders and of the phase-implied order; the figure and its table."""
    fig, axes = plt.subplots(len(drives), 1, figsize=(11, 3.5 * len(drives)))
    trows = []
    for i, ((omega, orders), ax) in enumerate(zip(drives, axes, strict=True)):
        g_d = complex(compliance(np.array([omega]))[0])
        q_loc = float(local_order(np.array([g_d]))[0])
        run = sine_run(network, g_d, omega, tuple(orders) + (round(q_loc, 3),))
        out.step(i + 1, len(drives), f"ω = {omega:.4g} rad/s")
        errs = run.rms_errors()
        osc = run.rms_errors(detrend=True)
        ax.plot(run.t, run.network, "k", lw=1.6, label=network_label)
        for j, q in enumerate(run.models):
            tag = " (phase-implied)" if j == len(run.models) - 1 else ""
            ax.plot(run.t, run.models[q], ls=("--", ":", "-.")[j % 3], lw=1.2,
                    label=f"order {format_order(q)}{tag}, RMS err {errs[q]:.1%}")
            trows.append([f"{omega:.4g}", f"{format_order(q)}{tag}", fmt(run.gains[q], 4),
                          fmt(errs[q], 3), fmt(osc[q], 3)])
        ax.set_title(f"F = sin({omega:.4g} t): |G| = {abs(g_d):.3g} m/N, "
                     f"∠G = {np.degrees(np.angle(g_d)):.1f}°", fontsize=9)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(output_label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    out.figure(fig, "sines", figure_caption)
    out.table(["ω (rad/s)", "model order q", "gain g = 1/(|G(jω)| ω^q)", "relative RMS error",
               "relative RMS error, means removed"], trows, caption=table_caption)
    return trows


# ------------------------------------------------------------------------------ ch5-ladder
@part("ch5-ladder", "Large ladders against the implicit operator")
def part_ladder(out: PartWriter) -> None:
    """Finite ladders against the implicit operator; the 1000-vehicle ladder driven by sines."""
    k, b = 1.0, 1.0
    w = np.logspace(-8, 3, 881)
    s = 1j * w
    sizes = (1, 2, 5, 10, 100, 1000, 10000)
    limit = 1.0 / ladder_input_admittance_limit(s, k, b * s)
    dissertation = 1.0 / ladder_limit_admittance(s, k, b * s)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(sizes)))
    rows = []
    for n, col in zip(sizes, colors, strict=True):
        g = ladder_compliance(LadderSpec(n, k, b), w)
        err = np.abs(g - limit) / np.abs(limit)
        axes[0].semilogx(w, db(g), color=col, label=f"N = {n}")
        axes[1].semilogx(w, phase_deg(g), color=col)
        axes[2].loglog(w, err, color=col)
        below = w[err > 0.01]
        rows.append([n, fmt(below.max() if below.size else float("nan"), 3)])
    axes[0].semilogx(w, db(limit), "k--", lw=1.0, label="1/(Y_eq − Y1), implicit operator")
    axes[0].semilogx(w, db(dissertation), "r:", lw=1.0, label="1/Y_eq (operator as printed)")
    axes[1].semilogx(w, phase_deg(limit), "k--", lw=1.0)
    axes[1].semilogx(w, phase_deg(dissertation), "r:", lw=1.0)
    axes[0].set_ylabel("|G| (dB re 1 m/N)")
    axes[1].set_ylabel("phase (deg)")
    axes[2].set_ylabel("|G_N − G_lim| / |G_lim|")
    axes[2].set_xlabel("ω (rad/s)")
    axes[0].legend(fontsize=7, ncol=2)
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    out.figure(fig, "operator", (
        f"Massless ladders of N vehicles (Y1 = k = {k:g} N/m between vehicles, Y2 = bs, "
        f"b = {b:g} N·s/m, to ground) against the large-ladder implicit operator "
        "Y_eq = ½(2Y1 + Y2 + ((2Y1 + Y2)² − 4Y1²)^½) with mass neglected. Our ladder has no "
        "branch before vehicle 1, so its limit input admittance is Y_eq − Y1 (black dashed); "
        "1/Y_eq as printed (red dotted) counts one more Y1 branch at the input. Bottom: relative "
        "difference of each finite ladder from the limit."))
    out.table(["vehicles N", "largest ω with > 1 % difference from the limit (rad/s)"], rows,
              caption="Finite ladders converge to the operator from high frequency down: the "
                      "frequency below which the finite length shows.")

    out.paragraph(
        "Sinusoidal drive. We do not have the constants of the dissertation's "
        f"1000-layer ladder; we use k = {LADDER_K:g} N/m, b = {LADDER_B:g} N·s/m, massless, for "
        "which the phase at 20π rad/s corresponds to order 0.84, next to the quoted 0.85 (the "
        "chapter-4 ladder, k = 100, would give 0.67 there; see the last figure). The model gain "
        "g = 1/(|G(jω)| ω^q) makes |1/(g(jω)^q)| equal to the ladder's |G(jω)|. Both start from "
        "rest, so the first periods carry slowly decaying offsets that differ between network and "
        "model; the last column compares the oscillations with those offsets removed.")
    spec = LadderSpec(1000, LADDER_K, LADDER_B)
    net = ladder_network(spec)
    drives = [(20 * np.pi, (0.85,)), (np.pi / 2, (0.5, 0.65))]
    trows = _sine_experiments(
        out, net, lambda w: ladder_compliance(spec, w), drives, "1000-vehicle ladder", "x₁ (m)",
        f"1000-vehicle massless ladder (k = {LADDER_K:g} N/m, b = {LADDER_B:g} N·s/m) driven at "
        "vehicle 1 by F = sin(ω t) from rest, ω = 20π rad/s (top, 10 periods) and π/2 rad/s "
        "(bottom, 10 periods): displacement of vehicle 1 from the exact simulation (black) and "
        "from fractional models g D^q x = F with g = 1/(|G(jω)| ω^q) (magnitude matched to the "
        "frequency response at the drive frequency) for the dissertation's orders 0.85 (20π), "
        "0.5 and adjusted 0.65 (π/2) and the order implied by the phase of G at ω. "
        "Grünwald–Letnikov with 1000 samples per period. RMS errors over the last 5 periods, "
        "relative to the ladder's RMS.",
        "Ladder under sinusoidal force: fractional models against the network.")

    w_band = np.logspace(-5, 3, 400)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for kk, style in ((LADDER_K, "-"), (100.0, "--"), (1.0, ":")):
        ax.semilogx(w_band, local_order(ladder_compliance(LadderSpec(1000, kk, 1.0), w_band)),
                    style, label=f"k = {kk:g}, b = 1")
    for omega, orders in drives:
        ax.axvline(omega, color="0.5", lw=0.8)
        for q in orders:
            ax.plot([omega], [q], "rx")
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("−∠G/90°")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    out.figure(fig, "local-order", (
        "Phase-implied order −∠G/90° of 1000-vehicle massless ladders (b = 1) with "
        f"k = {LADDER_K:g} (used above), 100 and 1 N/m; vertical lines: the drive frequencies "
        "π/2 and 20π rad/s; red crosses: the dissertation's model orders there."))
    out.numbers["operator"] = rows
    out.numbers["sines"] = trows


# -------------------------------------------------------------------------------- ch5-tree
@part("ch5-tree", "Large trees against (Y1 Y2)^(1/2)")
def part_tree(out: PartWriter) -> None:
    """Finite trees against (Y1 Y2)^½; the 5-layer tree driven by sines."""
    w = np.logspace(-6, 6, 961)
    s = 1j * w
    sizes = (1, 2, 3, 5, 7, 10, 15)
    configs = [
        ("Y1 = k, Y2 = bs (k = b = 1)", 1.0 + 0 * s, 1.0 * s, 0.0),
        ("Y1 = k + 0.1s, Y2 = 0.01 + bs (Kelvin–Voigt branches)", 1.0 + 0.1 * s, 0.01 + s, 0.0),
        ("Y1 = k, Y2 = bs, node mass m = 0.01 (cubic root, eq. 5.2)", 1.0 + 0 * s, 1.0 * s, 0.01),
    ]
    fig, axes = bode_grid(len(configs), (13, 6.5))
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(sizes)))
    for c, (title, y1, y2, m) in enumerate(configs):
        limit = tree_limit_admittance(s, y1, y2, m)
        for n, col in zip(sizes, colors, strict=True):
            g = 1.0 / finite_tree_admittance(y1, y2, n, m * s**2)
            axes[0, c].plot(w, db(g), color=col, label=f"n = {n}")
            axes[1, c].plot(w, phase_deg(g), color=col)
        axes[0, c].plot(w, db(1 / limit), "r--", lw=1.0, label="1/Y_eq (limit)")
        axes[1, c].plot(w, phase_deg(1 / limit), "r--", lw=1.0)
        axes[0, c].set_title(title, fontsize=8)
    axes[0, 0].legend(fontsize=7, ncol=2)
    out.figure(fig, "operator", (
        f"Finite trees of {', '.join(map(str, sizes))} layers (recursion "
        "Y_i = m s² + series(Y1, Y_(i−1)) + series(Y2, Y_(i−1)), last layer to ground) against "
        "the infinite tree (red dashed): (Y1 Y2)^½ for massless spring/damper branches (left) "
        "and Kelvin–Voigt branches (middle), and the root of the cubic (5.2) with node mass "
        "0.01 kg (right)."))

    out.paragraph(
        f"Sinusoidal drive of a 5-layer massless tree with k = {TREE_K:g} N/m, "
        f"b = {TREE_B:g} N·s/m (our choice: with it the phase at 20π rad/s is −80°, i.e. the "
        "dissertation's adjusted order 8/9; with k = 2, b = 1 it would be 0.80). Gains and "
        "error measures as for the ladder.")
    layers = 5
    spec = TreeSpec(layers, TREE_K, TREE_B)
    net = tree_network(spec)
    drives = [(np.pi / 2, (0.5,)), (20 * np.pi, (8 / 9, 0.5))]
    trows = _sine_experiments(
        out, net, lambda w: tree_compliance(spec, w), drives, f"{layers}-layer tree", "x₁₁ (m)",
        f"{layers}-layer massless tree (k = {TREE_K:g} N/m, b = {TREE_B:g} N·s/m) driven at the "
        "input node by F = sin(ω t) from rest, ω = π/2 rad/s (top) and 20π rad/s (bottom), "
        "10 periods each: exact simulation (black) against g D^q x = F with g = 1/(|G(jω)| ω^q), "
        "for order 1/2, the dissertation's adjusted 8/9 at 20π, and the phase-implied order. "
        "Grünwald–Letnikov with 1000 samples per period; relative RMS errors over the last "
        "5 periods.",
        "Tree under sinusoidal force: fractional models against the network.")
    out.numbers["sines"] = trows
