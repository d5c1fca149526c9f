"""Chapter 3 of the report: the coverage formation (binary tree) — Leyden (2018), ch. 3.

Parts: ``ch3-bode`` (Bode plot, half-order band growing with layers), ``ch3-band`` (band width
against layers with a power-law fit), ``ch3-time`` (half-order Grünwald–Letnikov model against
the full tree for the root-acceleration input), ``ch3-damage`` (k₁₁ and b₁₁ at 10 %),
``ch3-infinite`` (infinite tree with its first layer changed), ``ch3-progression`` (damage along
the critical components of a 7-layer tree).

Time-domain set-up (our reading of the dissertation's eq. 3.5; docs/science.md).  The half-order
model ``m ẍ_last + √(kb) D^½ x_last = √(kb) D^½ x₁₁`` describes a mass ``m`` joined to the moving
input node through the tree's admittance ``Y(s) ≈ √(kb) s^½``.  We therefore take the tree of
``n`` layers, replace the ground its last layer's branches end on by **one rigid end mass** ``m``
(the last layer of robots holding one payload), prescribe the input node's motion ``x₁₁(t)``
(acceleration 1 on [0, 1), −1 on [1, 2), 0 after) and compare the end mass's displacement with
the model.  Intermediate nodes (layers 2 … n) may carry mass; the model neglects it.  The full
network is simulated exactly (:mod:`~fracmon_ros.core.simulation.simulator` with the input node's
acceleration as input, zero-order hold, exact here because its steps fall on samples); the
model is stepped by Grünwald–Letnikov
(:func:`~fracmon_ros.core.fractional.models.solve_fractional_model`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import curve_fit

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.fractional.models import (
    half_order_tree_model_gain,
    root_acceleration_test_input,
    solve_fractional_model,
)
from fracmon_ros.core.identification.formatting import format_order
from fracmon_ros.core.networks.admittance import element_admittance, series
from fracmon_ros.core.networks.limits import half_order_band, half_order_band_widths
from fracmon_ros.core.networks.network import rewire_ground
from fracmon_ros.core.networks.tree import (
    TreeSpec,
    critical_components,
    tree_compliance,
    tree_network,
)
from fracmon_ros.core.simulation.simulator import simulate

from .chapter4 import TREE_BAND, identify, tree_case
from .chapter5 import local_order
from .report import PartWriter, bode_axes, bode_grid, db, fmt, part, phase_deg, plt

__all__ = ["TREE_BAND", "tree_band_table", "band_width_fit", "RootMotionRun",
           "root_motion_run", "time_domain_cases", "damaged_model_gain",
           "infinite_tree_admittance", "progression_study", "part_bode", "part_band",
           "part_time", "part_damage", "part_infinite", "part_progression"]

DISSERTATION_BAND_FIT = {"c": 1.07, "p": 0.41}


# ---------------------------------------------------------------------------------- ch3-bode
def tree_band_table(layers: Sequence[int], k: float = 2.0, b: float = 1.0,
                    tolerance_deg: float = 2.5) -> list[dict]:
    """Half-order band (phase within ±tolerance of −45°) of massless trees of given sizes."""
    half = 3.0 + 0.35 * max(layers)
    centre = np.log10(k / b)
    log_w = np.linspace(centre - half, centre + half, int(2 * half * 200) + 1)
    rows = []
    for n in layers:
        g = tree_compliance(TreeSpec(n, k, b), 10**log_w)
        low, high = half_order_band(np.degrees(np.angle(g)), log_w, tolerance_deg)
        rows.append({"layers": n, "low": low, "high": high, "width": high - low})
    return rows


@part("ch3-bode", "Tree Bode plot and the half-order band")
def part_bode(out: PartWriter) -> None:
    """Bode plot of the tree with the half-order band; the band growing with layers."""
    k, b = 2.0, 1.0
    w = np.logspace(-3, 4, 701)
    out.paragraph(
        "The massless tree's compliance from the recursion (3.1) (`tree_compliance`). The "
        "infinite tree is `G∞ = (kbs)^(−1/2)`: magnitude falling at −10 dB/decade and phase −45°. "
        "A finite tree follows it over a band that widens with every layer; we mark the band "
        "where the phase is within ±2.5° of −45° (`core.limits.half_order_band`).")
    n_main = 7
    band = tree_band_table([n_main], k, b)[0]
    ax = bode_axes(f"{n_main}-layer massless tree, k = {k:g} N/m, b = {b:g} N·s/m",
                   phase_ylim=(-95, 5))
    for n, style in ((4, ":"), (n_main, "-")):
        g = tree_compliance(TreeSpec(n, k, b), w)
        ax.mag.plot(w, db(g), style, label=f"{n} layers")
        ax.phase.plot(w, phase_deg(g), style, label=f"{n} layers")
    ax.mag.plot(w, db((k * b * 1j * w) ** -0.5), "k--", lw=0.8, label="(kbs)^(−1/2), −10 dB/dec")
    ax.phase.axhline(-45, color="k", ls="--", lw=0.8, label="−45°")
    for a in (ax.mag, ax.phase):
        a.axvspan(10 ** band["low"], 10 ** band["high"], color="tab:green", alpha=0.12,
                  label=f"band, {n_main} layers")
    ax.mag.legend(fontsize=8)
    out.figure(ax.fig, "tree7", (
        f"Bode plot of the massless binary tree, k = {k:g} N/m, b = {b:g} N·s/m, 4 and 7 layers "
        "(compliance X/F at the input node, exact recursion). Dashed: the infinite tree "
        "(kbs)^(−1/2), −10 dB/decade and −45°. Shaded: the 7-layer tree's half-order band, "
        f"phase within ±2.5° of −45°: 10^{band['low']:.2f} … 10^{band['high']:.2f} rad/s "
        f"({band['width']:.2f} decades)."))

    sizes = [1, 2, 4, 7, 10, 15, 20]
    rows = tree_band_table(sizes, k, b)
    w_wide = np.logspace(-6, 8, 1401)
    fig, axes = bode_grid(1, (7.5, 8.0), title=f"The half-order band grows with layers "
                          f"(k = {k:g}, b = {b:g}, massless)", height_ratios=(3, 3, 1.6))
    a_m, a_p, a_band = axes[:, 0]
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(sizes)))
    for i, (n, row, col) in enumerate(zip(sizes, rows, colors, strict=True)):
        g = tree_compliance(TreeSpec(n, k, b), w_wide)
        a_m.plot(w_wide, db(g), color=col, label=f"n = {n}")
        a_p.plot(w_wide, phase_deg(g), color=col)
        if np.isfinite(row["low"]):
            a_band.plot([10 ** row["low"], 10 ** row["high"]], [i, i], "|-", color=col,
                        lw=2.5, ms=7)
    a_m.plot(w_wide, db((k * b * 1j * w_wide) ** -0.5), "k--", lw=0.8, label="(kbs)^(−1/2)")
    a_p.axhline(-47.5, color="k", lw=0.5, ls=":")
    a_p.axhline(-42.5, color="k", lw=0.5, ls=":")
    a_m.legend(fontsize=7, ncol=2)
    a_band.set_yticks(range(len(sizes)))
    a_band.set_yticklabels([str(n) for n in sizes], fontsize=7)
    a_band.set_ylim(-0.7, len(sizes) - 0.3)
    a_band.set_ylabel("layers n")
    out.figure(fig, "growth", (
        f"Massless trees of {', '.join(map(str, sizes))} layers, k = {k:g} N/m, b = {b:g} N·s/m. "
        "Top: magnitude with the infinite tree (dashed). Middle: phase, dotted at −45° ± 2.5°. "
        "Bottom: each tree's half-order band, where its phase stays within those lines."))
    out.table(["layers", "band low (rad/s)", "band high (rad/s)", "width (decades)"],
              [[r["layers"], fmt(10 ** r["low"], 3), fmt(10 ** r["high"], 3), fmt(r["width"], 3)]
               for r in rows], caption="Half-order band (phase within ±2.5° of −45°).")
    out.numbers["bands"] = rows


# ---------------------------------------------------------------------------------- ch3-band
def _r_squared(y: np.ndarray, fitted: np.ndarray) -> float:
    return float(1.0 - np.sum((y - fitted) ** 2) / np.sum((y - y.mean()) ** 2))


@lru_cache(maxsize=4)
def band_width_fit(max_layers: int = 100, k: float = 2.0, b: float = 1.0) -> dict:
    """Band width (decades) of trees with 1 … ``max_layers`` layers and a fit ``w = c n^p``.

    ``c``, ``p`` and ``r2`` are from nonlinear least squares on the widths themselves (the
    curve-fitting-tool power fit the dissertation used, we assume), r² in linear space;
    ``c_log``, ``p_log``, ``r2_log`` from a straight line in log–log coordinates.
    """
    data = half_order_band_widths(max_layers, k, b)
    n = data["layers"].astype(float)
    width = data["width"]
    ok = np.isfinite(width) & (width > 0)
    (c, p), _ = curve_fit(lambda x, c, p: c * x**p, n[ok], width[ok], p0=(1.0, 0.5))
    r2 = _r_squared(width[ok], c * n[ok] ** p)
    p_log, log_c = np.polyfit(np.log(n[ok]), np.log(width[ok]), 1)
    r2_log = _r_squared(np.log(width[ok]), log_c + p_log * np.log(n[ok]))
    return {"layers": data["layers"], "width": width, "low": data["low"], "high": data["high"],
            "c": float(c), "p": float(p), "r2": r2, "c_log": float(np.exp(log_c)),
            "p_log": float(p_log), "r2_log": r2_log, "k": k, "b": b}


@part("ch3-band", "Half-order band width against layers")
def part_band(out: PartWriter) -> None:
    """Band width against layers 1 … 100 with the power-law fit."""
    fit = band_width_fit(100, 2.0, 1.0)
    n, width = fit["layers"], fit["width"]
    fig, (a_lin, a_log) = plt.subplots(1, 2, figsize=(10, 4.2))
    for a in (a_lin, a_log):
        a.plot(n, width, "o", ms=3, label="width (phase within ±2.5° of −45°)")
        a.plot(n, fit["c"] * n ** fit["p"], "-",
               label=f"c·n^p, c = {fit['c']:.3f}, p = {fit['p']:.3f}, r² = {fit['r2']:.3f}")
        a.plot(n, fit["c_log"] * n ** fit["p_log"], "--",
               label=f"log–log line: c = {fit['c_log']:.3f}, p = {fit['p_log']:.3f}")
        a.set_xlabel("layers n")
        a.set_ylabel("band width (decades)")
        a.grid(True, which="both", alpha=0.3)
    a_log.set_xscale("log")
    a_log.set_yscale("log")
    a_lin.legend(fontsize=7)
    fig.suptitle("Half-order band width against tree size (k = 2, b = 1, massless)", fontsize=10)
    out.figure(fig, "width", (
        "Width in decades of the band where the phase of the massless tree (k = 2 N/m, "
        "b = 1 N·s/m) stays within ±2.5° of −45°, for 1 … 100 layers (one sweep of recursion 3.1 "
        "on 200 points per decade, band edges interpolated), with the power law c·n^p fitted by "
        "nonlinear least squares (solid) and by a straight line in log–log axes (dashed). "
        "Left linear, right logarithmic axes."))
    out.table(["fit", "c", "p", "r²"], [
        ["nonlinear least squares on the widths", fmt(fit["c"], 4), fmt(fit["p"], 4),
         fmt(fit["r2"], 4)],
        ["straight line in log–log axes (r² of log width)", fmt(fit["c_log"], 4),
         fmt(fit["p_log"], 4), fmt(fit["r2_log"], 4)],
        ["dissertation", fmt(DISSERTATION_BAND_FIT["c"]), fmt(DISSERTATION_BAND_FIT["p"]),
         "reported poor"],
    ], caption="Power-law fit of band width against layers, n = 1 … 100.")
    tail = float(np.diff(width[-20:]).mean())
    head = float(np.diff(width[:10]).mean())
    out.paragraph(
        f"Nonlinear least squares gives c = {fit['c']:.3f}, p = {fit['p']:.3f} (dissertation: "
        f"c ≈ {DISSERTATION_BAND_FIT['c']}, p ≈ {DISSERTATION_BAND_FIT['p']}), r² = "
        f"{fit['r2']:.3f}. The residuals are systematic: the width is {width[0]:.3f} decades at "
        f"n = 1, grows by {head:.3f} decades per layer over the first ten layers and by "
        f"{tail:.4f} per layer near n = 100; the straight line in log–log axes, which weights "
        f"the small trees more, gives p = {fit['p_log']:.3f} instead. One power law does not "
        "describe both regimes, which is the poor fit the dissertation reports.")
    out.numbers.update({key: fit[key] for key in ("c", "p", "r2", "c_log", "p_log", "r2_log")})
    out.numbers["width"] = fit["width"]


# ---------------------------------------------------------------------------------- ch3-time
@dataclass
class RootMotionRun:
    """One root-acceleration experiment: the end mass of the full tree and of the model."""

    label: str
    spec: TreeSpec
    end_mass: float
    order: float
    gain: float
    t: np.ndarray
    root: np.ndarray
    tree: np.ndarray
    model: np.ndarray

    @property
    def rms_error(self) -> float:
        """RMS of (tree − model) over the run, relative to the unit final displacement."""
        return float(np.sqrt(np.mean((self.tree - self.model) ** 2)))

    @property
    def peak_error(self) -> float:
        """Largest |tree − model| (m) over the run."""
        return float(np.max(np.abs(self.tree - self.model)))


def damaged_model_gain(spec: TreeSpec, w: float = 1.0) -> float:
    """Magnitude factor ``M = |Y(jω)|`` of the (damaged) massless tree, so that ``M s^q`` has
    the tree's admittance magnitude at ``ω`` (1 rad/s: ``|(j1)^q| = 1``)."""
    massless = TreeSpec(spec.layers, spec.k, spec.b, 0.0, spec.damage)
    return float(np.abs(1.0 / tree_compliance(massless, np.array([w])))[0])


def root_motion_run(spec: TreeSpec, end_mass: float, order: float = 0.5,
                    gain: float | None = None, t_end: float = 20.0, dt: float = 0.004,
                    label: str = "") -> RootMotionRun:
    """Move the tree's input node with the root-acceleration test input; simulate the end mass
    of the full network (exact) and of ``m ẍ + g D^q x = g D^q x₁₁`` (Grünwald–Letnikov).

    ``gain`` defaults to √(kb) for order 1/2 and to the matched ``M`` of
    :func:`damaged_model_gain` otherwise.
    """
    if end_mass <= 0:
        raise ConfigurationError(f"end_mass = {end_mass} must be positive: the model needs a mass")
    if gain is None:
        gain = (half_order_tree_model_gain(spec.k, spec.b) if order == 0.5 and not spec.damage
                else damaged_model_gain(spec))
    net = rewire_ground(tree_network(spec), end_mass)
    t = np.arange(int(round(t_end / dt)) + 1) * dt
    acc, disp = root_acceleration_test_input(t)
    tree = simulate(net, acc, dt, hold="zoh", outputs=[net.n_nodes - 1], drive="acceleration")[:, 0]
    model = solve_fractional_model(disp, dt, order, gain, end_mass)
    return RootMotionRun(label or f"{spec.layers} layers", spec, end_mass, order, gain, t, disp,
                         tree, model)


def _intermediate(layers: int, per_node: float) -> list[float]:
    """Per-layer masses: 0 on the (prescribed) input node, ``per_node`` on layers 2 … n."""
    return [0.0] + [per_node] * (layers - 1)


def time_domain_cases() -> dict[str, list[tuple[str, TreeSpec, float]]]:
    """The five families of chapter-3 time-domain runs: (label, tree, end mass)."""
    families: dict[str, list[tuple[str, TreeSpec, float]]] = {}
    total, end_share = 1.0, 0.9
    rows = []
    for n in (2, 3, 4, 6, 8):
        per_node = (1 - end_share) * total / (2**n - 2)
        rows.append((f"n = {n}, {per_node:.2g} kg per intermediate node",
                     TreeSpec(n, 2.0, 1.0, _intermediate(n, per_node)), end_share * total))
    families["(a) layers varied, total mass 1 kg (0.9 kg end mass, 0.1 kg intermediate)"] = rows
    families["(b) intermediate mass varied (7 layers, end mass 1 kg)"] = [
        (f"{mi:g} kg per intermediate node ({126 * mi:.3g} kg in all)",
         TreeSpec(7, 2.0, 1.0, _intermediate(7, mi)), 1.0) for mi in (0.0, 1e-3, 1e-2, 5e-2)]
    families["(c) zero intermediate mass (7 layers), end mass varied"] = [
        (f"m = {m:g} kg", TreeSpec(7, 2.0, 1.0), m) for m in (0.1, 1.0, 10.0)]
    families["(d) k and b varied (7 layers, massless, m = 1 kg)"] = [
        (f"k = {k:g}, b = {b:g}", TreeSpec(7, k, b), 1.0)
        for k, b in ((2.0, 1.0), (8.0, 1.0), (2.0, 4.0), (0.5, 0.25))]
    families["(e) pairs with kb = 1 (7 layers, massless, m = 1 kg)"] = [
        (f"k = {k:g}, b = {b:g}", TreeSpec(7, k, b), 1.0)
        for k, b in ((0.1, 10.0), (1.0, 1.0), (10.0, 0.1))]
    return families


T_END, DT = 20.0, 0.004


@part("ch3-time", "Time domain: half-order model against the tree")
def part_time(out: PartWriter) -> None:
    """Half-order GL model against the full tree for the root-acceleration input."""
    out.paragraph(
        "Set-up (our reading of dissertation eq. 3.5): the tree's last-layer branches end on "
        "**one rigid end mass m** instead of the ground, the input node x₁₁ is moved with "
        "acceleration 1 m/s² on [0, 1) s, −1 on [1, 2) s and 0 after (so it ends 1 m away), and "
        "the end mass's displacement is compared with the half-order model "
        "`m ẍ + √(kb) D^½ x = √(kb) D^½ x₁₁`. The full network (every node and branch; "
        "intermediate nodes with the masses stated, layer-1 mass irrelevant since its motion is "
        "prescribed) is simulated exactly by its state-space model (zero-order hold on the "
        f"acceleration, exact here); the model by Grünwald–Letnikov, Δt = {DT:g} s. "
        "The model always uses the end mass m and neglects intermediate mass.")
    families = time_domain_cases()
    total = sum(len(v) for v in families.values())
    done = 0
    fig, axes = plt.subplots(len(families), 1, figsize=(8, 3.0 * len(families)), sharex=True)
    rows = []
    runs: list[tuple[str, RootMotionRun]] = []
    for ax, (family, cases) in zip(axes, families.items(), strict=True):
        colors = plt.cm.tab10(np.arange(len(cases)))
        for (label, spec, m), col in zip(cases, colors, strict=True):
            run = root_motion_run(spec, m, t_end=T_END, dt=DT, label=label)
            done += 1
            runs.append((family.split(")")[0] + ")", run))
            out.step(done, total, label)
            ax.plot(run.t, run.tree, color=col, lw=1.4, label=f"{label}")
            ax.plot(run.t, run.model, color=col, lw=1.0, ls="--")
            rows.append([family.split(")")[0] + ")", label, spec.layers, fmt(spec.k, 3),
                         fmt(spec.b, 3), fmt(m, 3), fmt(run.gain, 4), fmt(run.rms_error, 3),
                         fmt(run.peak_error, 3)])
        ax.plot(run.t, run.root, color="0.6", lw=0.8, label="x₁₁ (input)")
        ax.set_title(family, fontsize=9)
        ax.set_ylabel("displacement (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    axes[-1].set_xlabel("t (s)")
    out.figure(fig, "families", (
        "Root-acceleration test: displacement of the end mass of the full tree (solid) and of "
        "the half-order model m ẍ + √(kb) D^½ x = √(kb) D^½ x₁₁ (dashed, same colour); grey: "
        "the prescribed input-node motion x₁₁. (a) 2, 3, 4, 6, 8 layers with 1 kg in all: 0.9 kg "
        "end mass and 0.1 kg spread evenly over the intermediate nodes (layers 2 … n), k = 2, "
        "b = 1; (b) 7 layers, end mass 1 kg, 0 … 0.05 kg on each of the 126 intermediate nodes; "
        "(c) 7 massless layers, end mass 0.1, 1, 10 kg; (d) 7 massless layers, m = 1 kg, k and b "
        "varied; (e) the same with kb = 1 (the model is then identical for all three). "
        f"Exact state-space simulation vs Grünwald–Letnikov, Δt = {DT:g} s, 0 … {T_END:g} s."))
    out.table(["family", "case", "layers", "k", "b", "end mass (kg)", "model gain √(kb)",
               "RMS error (m)", "peak error (m)"], rows,
              caption="End-mass displacement: full tree minus half-order model (input moves 1 m).")
    errors = sorted(runs, key=lambda r: r[1].rms_error)
    good = [f"{fam} {r.label}" for fam, r in errors if r.rms_error < 0.01]
    bad = [f"{fam} {r.label} ({r.rms_error:.3f} m)" for fam, r in errors[::-1]
           if r.rms_error >= 0.05]
    out.paragraph(
        f"RMS error below 1 cm (1 % of the 1 m move): {'; '.join(good) or 'none'}. "
        f"RMS error of 5 cm or more: {'; '.join(bad) or 'none'}. The response's frequencies are "
        "about (√(kb)/m)^(2/3) rad/s; the model holds where they fall inside the tree's half-order "
        "band (centred on k/b, ch3-bode) and the intermediate nodes are light.")
    out.numbers["runs"] = rows


# -------------------------------------------------------------------------------- ch3-damage
@part("ch3-damage", "Damaged first spring and damper")
def part_damage(out: PartWriter) -> None:
    """k₁₁ = 0.1k and b₁₁ = 0.1b: Bode plots and time responses against the 2/3 and 1/3 models."""
    k, b, n = 2.0, 1.0, 7
    cases = [("healthy", (), 0.5), ("k₁₁ = 0.1k", ("spring:1:1=0.1",), 2 / 3),
             ("b₁₁ = 0.1b", ("damper:1:1=0.1",), 1 / 3)]
    w = np.logspace(-3, 4, 701)
    lo, hi = 10 ** TREE_BAND[0], 10 ** TREE_BAND[1]
    in_band = (w >= lo) & (w <= hi)
    ax = bode_axes(f"{n}-layer massless tree, k = {k:g}, b = {b:g}: damage of the first layer",
                   phase_ylim=(-95, 5))
    rows = []
    for (label, damage, q), col in zip(cases, ("k", "tab:red", "tab:blue"), strict=True):
        spec = TreeSpec(n, k, b, damage=damage)
        g = tree_compliance(spec, w)
        ph = phase_deg(g)
        ax.mag.plot(w, db(g), color=col, label=label)
        ax.phase.plot(w, ph, color=col, label=label)
        ax.phase.axhline(-90 * q, color=col, ls=":", lw=0.8)
        rows.append([label, format_order(q), fmt(-90 * q, 3), fmt(float(np.mean(ph[in_band])), 3),
                     fmt(float(ph[np.argmin(np.abs(w - 1.0))]), 3),
                     fmt(damaged_model_gain(spec), 4)])
    for a in (ax.mag, ax.phase):
        a.axvspan(lo, hi, color="0.5", alpha=0.1)
    ax.mag.legend(fontsize=8)
    out.figure(ax.fig, "bode", (
        f"Bode plots of the {n}-layer massless tree (k = {k:g} N/m, b = {b:g} N·s/m): healthy, "
        "first spring k₁₁ at 10 %, first damper b₁₁ at 10 %. Dotted: −45°, −60° and −30° (orders "
        "1/2, 2/3, 1/3). Shaded: the identification band 10^−0.8 … 10^1.6 rad/s."))
    out.table(["tree", "model order q", "−90q (deg)", "mean phase in band (deg)",
               "phase at 1 rad/s (deg)", "M = |Y(j1)|"], rows,
              caption="Phase of the damaged trees and the magnitude factor of their models.")

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    trows = []
    for a, (label, damage, q) in zip(axes, cases[1:], strict=True):
        spec = TreeSpec(n, k, b, damage=damage)
        run = root_motion_run(spec, 1.0, order=q, t_end=T_END, dt=DT, label=label)
        half = root_motion_run(spec, 1.0, order=0.5, gain=half_order_tree_model_gain(k, b),
                               t_end=T_END, dt=DT)
        healthy = root_motion_run(TreeSpec(n, k, b), 1.0, t_end=T_END, dt=DT)
        a.plot(run.t, run.tree, "k", lw=1.5, label=f"tree, {label}")
        a.plot(run.t, run.model, "tab:red", ls="--",
               label=f"order {format_order(q)} model, M = {run.gain:.3f}")
        a.plot(half.t, half.model, "tab:blue", ls=":", label="order 1/2 model, √(kb)")
        a.plot(healthy.t, healthy.tree, color="0.6", lw=1.0, label="healthy tree")
        a.set_title(f"{label}", fontsize=9)
        a.set_xlabel("t (s)")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="lower right")
        trows.append([label, format_order(q), fmt(run.gain, 4), fmt(run.rms_error, 3),
                      fmt(half.rms_error, 3)])
        out.step(len(trows), 2, label)
    axes[0].set_ylabel("end-mass displacement (m)")
    out.figure(fig, "time", (
        f"Root-acceleration test on the damaged {n}-layer massless trees (k = {k:g}, b = {b:g}) "
        "with a 1 kg end mass: full tree (black), the damaged-order model "
        "m ẍ + M D^q x = M D^q x₁₁ with q = 2/3 (k₁₁ at 10 %) or 1/3 (b₁₁ at 10 %) and "
        "M = |Y(j·1)| matched at 1 rad/s (red dashed), the healthy half-order model (blue "
        "dotted) and the "
        f"healthy tree (grey). Exact simulation vs Grünwald–Letnikov, Δt = {DT:g} s."))
    out.table(["damage", "order q", "M", "RMS error, order-q model (m)",
               "RMS error, order-1/2 model (m)"], trows,
              caption="Time-domain fit of the damaged-order models.")
    out.numbers.update({"bode": rows, "time": trows})


# ------------------------------------------------------------------------------ ch3-infinite
def infinite_tree_admittance(s: np.ndarray, k: float = 2.0, b: float = 1.0,
                             spring_factor: float = 1.0, damper_factor: float = 1.0) -> np.ndarray:
    """Input admittance of the infinite tree whose first spring and damper are scaled.

    The first layer sits on two infinite half-order subtrees, ``Y∞ = (k b s)^½``:
    ``Y = series(k₁, Y∞) + series(b₁ s, Y∞)`` with ``k₁ = spring_factor·k``,
    ``b₁ = damper_factor·b`` (0 removes the component, ``inf`` makes it rigid).
    """
    s = np.asarray(s, dtype=complex)
    y_inf = np.sqrt(k * b * s)
    k1 = element_admittance("spring", k * spring_factor, s)
    b1 = element_admittance("damper", b * damper_factor, s)
    return series(k1, y_inf) + series(b1, y_inf)


@part("ch3-infinite", "Infinite tree with its first layer changed")
def part_infinite(out: PartWriter) -> None:
    """The infinite tree with its first spring or damper sent to 0 or ∞ and swept."""
    k, b = 2.0, 1.0
    w = np.logspace(-4, 4, 801)
    s = 1j * w
    limits = [("healthy", 1.0, 1.0), ("k₁ → 0", 0.0, 1.0), ("k₁ → ∞", np.inf, 1.0),
              ("b₁ → 0", 1.0, 0.0), ("b₁ → ∞", 1.0, np.inf)]
    ax = bode_axes(f"Infinite tree (k = {k:g}, b = {b:g}) with its first layer changed")
    rows = []
    for label, fk, fb in limits:
        y = infinite_tree_admittance(s, k, b, fk, fb)
        ax.mag.plot(w, db(1 / y), label=label)
        ax.phase.plot(w, phase_deg(1 / y), label=label)
        order = local_order(1.0 / y)
        rows.append([label, fmt(order[0], 3), fmt(order[np.argmin(np.abs(w - k / b))], 3),
                     fmt(order[-1], 3)])
    ax.mag.legend(fontsize=8)
    out.figure(ax.fig, "limits", (
        f"Compliance of the infinite tree (k = {k:g} N/m, b = {b:g} N·s/m) whose first spring or "
        "first damper is removed (→ 0) or made rigid (→ ∞); the first layer sits on two half-order "
        "subtrees, Y = series(k₁, √(kbs)) + series(b₁s, √(kbs)), over 10^−4 … 10^4 rad/s."))
    out.table(["first layer", "order at 10^−4 rad/s", f"order at k/b = {k / b:g} rad/s",
               "order at 10^4 rad/s"], rows,
              caption="Phase-implied order −∠G/90° of the infinite tree with its first layer "
                      "changed.")
    factors = 10.0 ** np.arange(-4, 5)
    w_wide = np.logspace(-10, 10, 1001)
    fig, axes = bode_grid(2, (11, 6.5), lower_label="order −∠G/90°")
    colors = plt.cm.coolwarm(np.linspace(0, 1, factors.size))
    for col_idx, element in enumerate(("spring", "damper")):
        for f, col in zip(factors, colors, strict=True):
            fk, fb = (f, 1.0) if element == "spring" else (1.0, f)
            y = infinite_tree_admittance(1j * w_wide, k, b, fk, fb)
            axes[0, col_idx].plot(w_wide, db(1 / y), color=col, label=f"×{f:g}")
            axes[1, col_idx].plot(w_wide, local_order(1.0 / y), color=col)
        axes[0, col_idx].set_title(f"first {element} × 10^−4 … 10^4", fontsize=9)
        axes[1, col_idx].axhline(0.5, color="k", lw=0.6, ls=":")
    axes[0, 1].legend(fontsize=7, ncol=3)
    out.figure(fig, "sweep", (
        f"Infinite tree (k = {k:g}, b = {b:g}) with the first spring (left) or first damper "
        "(right) scaled by 10^−4 … 10^4 (blue → red): magnitude of the compliance and the "
        "phase-implied order −∠G/90° over 10^−10 … 10^10 rad/s; dotted: order 1/2."))
    out.numbers["limits"] = rows


# --------------------------------------------------------------------------- ch3-progression
def progression_study(layers: int = 7, k: float = 2.0, b: float = 1.0,
                      factor: float = 0.1) -> list[dict]:
    """Damage ``factor`` at each critical spring k_{i,1} and damper b_{i,2^(i−1)} in turn;
    each tree is identified on the dissertation's band (1/6 grid, :func:`.chapter4.identify`)."""
    rows = []
    for component in critical_components(layers):
        case = tree_case((f"{component}={factor:g}",), layers, k, b)
        spec = case.spec
        fit = identify(case)
        element, layer, _ = component.split(":")
        rows.append({"component": component, "element": element, "layer": int(layer),
                     "J": fit.J, "dominant": fit.dominant_orders, "mean_order": fit.mean_order,
                     "phase_centre": float(np.degrees(np.angle(
                         tree_compliance(spec, np.array([k / b]))[0]))),
                     "gain_centre_db": float(db(tree_compliance(spec, np.array([k / b])))[0])})
    return rows


@part("ch3-progression", "Damage progression along the critical components")
def part_progression(out: PartWriter) -> None:
    """Damage progression along the critical springs and dampers of a 7-layer tree."""
    layers, k, b, factor = 7, 2.0, 1.0, 0.1
    rows = progression_study(layers, k, b, factor)
    w = np.logspace(-3, 4, 601)
    fig, axes = bode_grid(2, (11, 6.5), sharex="col")
    colors = plt.cm.viridis(np.linspace(0, 0.9, layers))
    for col_idx, element in enumerate(("spring", "damper")):
        g0 = tree_compliance(TreeSpec(layers, k, b), w)
        axes[0, col_idx].plot(w, db(g0), "k--", lw=0.8, label="healthy")
        axes[1, col_idx].plot(w, phase_deg(g0), "k--", lw=0.8)
        for r in [r for r in rows if r["element"] == element]:
            g = tree_compliance(TreeSpec(layers, k, b, damage=(f"{r['component']}={factor:g}",)),
                                w)
            col = colors[r["layer"] - 1]
            axes[0, col_idx].plot(w, db(g), color=col, label=f"layer {r['layer']}")
            axes[1, col_idx].plot(w, phase_deg(g), color=col)
        name = "k_{i,1}" if element == "spring" else "b_{i,2^(i−1)}"
        axes[0, col_idx].set_title(f"critical {element}s {name} at {factor:.0%}", fontsize=9)
        for a in axes[:, col_idx]:
            a.axvspan(10 ** TREE_BAND[0], 10 ** TREE_BAND[1], color="0.5", alpha=0.08)
    axes[0, 0].legend(fontsize=7, ncol=2)
    out.figure(fig, "bode", (
        f"{layers}-layer massless tree (k = {k:g}, b = {b:g}) with one critical component at "
        f"{factor:.0%}: the upper-edge spring k_(i,1) (left) or lower-edge damper b_(i,2^(i−1)) "
        "(right) of layer i = 1 … 7 (dark → light); dashed: healthy. Shaded: identification band."))
    fig, (a_o, a_j) = plt.subplots(1, 2, figsize=(10, 3.8))
    for element, marker, col in (("spring", "o-", "C0"), ("damper", "s-", "C1")):
        sel = [r for r in rows if r["element"] == element]
        a_o.plot([r["layer"] for r in sel], [r["dominant"][0] for r in sel], marker, color=col,
                 label=f"critical {element}")
        a_o.plot([r["layer"] for r in sel], [r["mean_order"] for r in sel], marker[0] + ":",
                 color=col, alpha=0.6, label=f"{element}: share-weighted mean order")
        a_j.plot([r["layer"] for r in sel], [r["J"] for r in sel], marker, color=col,
                 label=element)
    a_o.axhline(0.5, color="k", lw=0.6, ls="--")
    a_o.set_xlabel("damaged layer i")
    a_o.set_ylabel("identified order")
    a_j.set_xlabel("damaged layer i")
    a_j.set_ylabel("J")
    for a in (a_o, a_j):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    out.figure(fig, "orders", (
        f"Identified dominant order (left, solid; dotted: share-weighted mean order) and J (right) "
        f"of the {layers}-layer tree with one critical component at {factor:.0%}, against the "
        "damaged layer; 25 frequencies 10^−0.8 … 10^1.6 rad/s, orders 0 … 13/6 in steps of 1/6."))
    out.table(["component", "dominant order(s)", "mean order", "J", "phase at k/b (deg)",
               "|G| at k/b (dB)"],
              [[r["component"], ", ".join(format_order(a) for a in r["dominant"]),
                fmt(r["mean_order"], 3), fmt(r["J"], 4), fmt(r["phase_centre"], 3),
                fmt(r["gain_centre_db"], 3)] for r in rows],
              caption="Damage progression along the critical components (factor 0.1).")
    out.numbers["rows"] = rows
