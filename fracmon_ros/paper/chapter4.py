"""Chapter 4 of the report: identification of the fractional order — Leyden (2018), ch. 4.

Every identification in the report goes through :func:`identify` (our fit,
:func:`~fracmon_ros.core.identification.fit.fit_fractional_model`) and :func:`compare` (our fit and
the baselines of :mod:`.baselines`) on a :class:`Case` — a network, its damage and its frequency
band — so the tables and the tests read the same numbers.  Both are cached per process: a full
report fits each case once.

Parts: ``ch4-ladder`` (driving formation), ``ch4-tree`` (coverage formation), ``ch4-shares``
(coefficient shares across damage, dissertation figs. 4.27–4.28), ``ch4-resolution`` (order grid
resolution), ``ch4-comparison`` (J and dominant order of every method on every case).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.identification.fit import FitResult, fit_fractional_model
from fracmon_ros.core.identification.formatting import (
    TABLE_DENOMINATOR,
    format_order,
    format_transfer_function,
)
from fracmon_ros.core.networks.ladder import LadderSpec
from fracmon_ros.core.networks.model import NETWORK_KINDS, NetworkModel, parse_network
from fracmon_ros.core.networks.tree import TreeSpec

from ..core.identification.baselines import (
    METHODS,
    LinearFit,
    from_fit_result,
    integer_order_fit,
    levy_fit,
    minimax_lp_fit,
    normalised_dominant,
    vinagre_fit,
)
from .report import PartWriter, bode_axes, db, fmt, part, phase_deg, plt

__all__ = ["Case", "tree_case", "ladder_case", "identify", "compare", "REFERENCE",
           "LADDER_SETTINGS", "ladder_setting_cases", "ladder_first_spring_cases",
           "ladder_pair_cases", "tree_reference_cases", "tree_factor_cases", "resolution_case",
           "comparison_cases", "shares_sweep", "resolution_study", "orders_text",
           "extended_check", "tf_text",
           "part_ladder", "part_tree", "part_shares", "part_resolution", "part_comparison",
           "FACTORS", "RESOLUTIONS"]


@dataclass(frozen=True)
class Case:
    """An identification case: network, damage and band (decades, end points included)."""

    kind: str
    size: int
    k: float
    b: float
    damage: tuple[str, ...]
    band: tuple[float, float]
    nf: int
    label: str

    def __post_init__(self) -> None:
        if self.kind not in NETWORK_KINDS:
            raise ConfigurationError(f"case kind {self.kind!r} is not 'tree' or 'ladder'")
        if self.nf < 2 or self.band[1] <= self.band[0]:
            raise ConfigurationError(f"case {self.label!r}: need nf ≥ 2 and band[1] > band[0]")

    @property
    def model(self) -> NetworkModel:
        """The network."""
        return parse_network(self.kind, self.size, self.size, self.k, self.b, damage=self.damage)

    @property
    def spec(self) -> TreeSpec | LadderSpec:
        """The network specification."""
        return self.model.spec

    def frequencies(self) -> np.ndarray:
        """The case's log-spaced frequencies (rad/s)."""
        return 10.0 ** np.linspace(self.band[0], self.band[1], self.nf)

    @property
    def omega0(self) -> float:
        """Geometric centre of the frequencies (rad/s), the ω₀ our fit normalises by."""
        return float(np.exp(np.mean(np.log(self.frequencies()))))

    def response(self, w: np.ndarray | None = None) -> np.ndarray:
        """Exact compliance ``G(jω)`` at ``w`` (default: the case's frequencies)."""
        w = self.frequencies() if w is None else np.asarray(w, dtype=float)
        return self.model.compliance(w)

    @property
    def network_text(self) -> str:
        """E.g. ``7-layer tree, k = 2, b = 1``."""
        return self.model.description

    @property
    def band_text(self) -> str:
        """E.g. ``25 frequencies 10^-0.8 … 10^1.6 rad/s``."""
        return f"{self.nf} frequencies 10^{self.band[0]:g} … 10^{self.band[1]:g} rad/s"


TREE_BAND = (-0.8, 1.6)
"""The dissertation's identification band for the 7-layer tree (decades, log10 rad/s)."""

LADDER_SETTINGS: dict[str, tuple[float, float, tuple[float, float]]] = {
    "k = 1, b = 1": (1.0, 1.0, (-5.4, -1.4)),
    "k = 100, b = 1": (100.0, 1.0, (-3.4, 0.6)),
}
"""The dissertation's two ladder settings: (k, b, band in decades), 41 frequencies each."""

FACTORS = (0.5, 0.25, 0.1, 0.01, 0.001, 0.0, 10.0, 100.0, 1000.0)
"""First-spring / first-damper factors of the coverage-formation table."""

RESOLUTIONS = ("1/4", "1/6", "1/8", "1/10", "1/12", "0.01")

REFERENCE = {
    "tree healthy": {"J": 0.3951, "dominant": [1 / 2],
                     "tf": "562 / (s^{11/6} + 11 s^{2/3} + 776 s^{1/2} + 10)"},
    "tree spring:1:1=0.1": {"J": 1.3219, "dominant": [2 / 3],
                            "tf": "3905 / (s^{13/6} + 2741 s^{2/3} + 225)"},
    "tree damper:1:1=0.1": {"J": 0.9120, "dominant": [1 / 3],
                            "tf": "143 / (s^{4/3} + s^{7/6} + 130 s^{1/3})"},
    "ladder k = 100, b = 1 healthy": {
        "J": 0.3495, "dominant": [1 / 2],
        "tf": "≈ 7 / (s^{7/6} + 2s + s^{2/3} + 74 s^{1/2} + 0.03)"},
    "ladder spring:1=0.1 @0.01": {"dominant": [0.44]},
    "ladder spring:1=0.01 @0.01": {"dominant": [0.22]},
}
"""Results the dissertation reports (J, dominant order, transfer function; ch. 4)."""


def tree_case(damage: Sequence[str] = (), layers: int = 7, k: float = 2.0, b: float = 1.0,
              band: tuple[float, float] = TREE_BAND, nf: int = 25, label: str = "") -> Case:
    """A coverage-formation case (default: the dissertation's 7-layer tree and band)."""
    damage = tuple(damage)
    return Case("tree", layers, k, b, damage, band, nf,
                label or ("tree " + (", ".join(damage) if damage else "healthy")))


def ladder_case(setting: str = "k = 100, b = 1", damage: Sequence[str] = (),
                vehicles: int = 1000, label: str = "") -> Case:
    """A driving-formation case in one of :data:`LADDER_SETTINGS`."""
    if setting not in LADDER_SETTINGS:
        raise ConfigurationError(
            f"ladder setting {setting!r} is not one of {list(LADDER_SETTINGS)}")
    k, b, band = LADDER_SETTINGS[setting]
    damage = tuple(damage)
    return Case("ladder", vehicles, k, b, damage, band, 41,
                label or (f"ladder {setting} " + (", ".join(damage) if damage else "healthy")))


def _default_max_order(resolution: str) -> str:
    return "2.2" if resolution.strip() in ("0.01", "1/100") else "13/6"


@lru_cache(maxsize=512)
def identify(case: Case, resolution: str = "1/6", max_order: str | None = None) -> FitResult:
    """Our fit of ``case`` on the order grid ``resolution`` (max order 13/6, or 2.2 at 0.01)."""
    w = case.frequencies()
    return fit_fractional_model(w, case.response(w), resolution=resolution,
                                max_order=max_order or _default_max_order(resolution))


def tf_text(fit: FitResult) -> str:
    """Our fit written as ``N / (D)`` (orders of the 0.01 grid as decimals)."""
    return format_transfer_function(fit, TABLE_DENOMINATOR, 4)


@lru_cache(maxsize=256)
def compare(case: Case) -> dict[str, LinearFit]:
    """Every method of :data:`~.baselines.METHODS` on ``case`` (commensurate order 1/6 up to
    13/6 for ours, Levy, Vinagre and the LP; integer orders 0 … 4)."""
    w = case.frequencies()
    g = case.response(w)
    return {"ours": from_fit_result(identify(case)), "levy": levy_fit(w, g),
            "vinagre": vinagre_fit(w, g), "minimax": minimax_lp_fit(w, g),
            "integer": integer_order_fit(w, g)}


def orders_text(orders: Sequence[float]) -> str:
    """Dominant orders as ``1/2`` or ``0.22, 0.23``."""
    return ", ".join(format_order(float(a)) for a in orders)


def ladder_setting_cases() -> list[Case]:
    """The two healthy 1000-vehicle ladders."""
    return [ladder_case(s) for s in LADDER_SETTINGS]


def ladder_first_spring_cases() -> list[Case]:
    """First spring at 10 % and 1 % (k = 100 setting)."""
    return [ladder_case("k = 100, b = 1", (f"spring:1={f:g}",)) for f in (0.1, 0.01)]


def ladder_pair_cases(pairs: Sequence[int] = (1, 10, 25, 50)) -> list[Case]:
    """Spring–damper pair ``p`` damaged to k → 1, b → 5 (factors 0.01 and 5, k = 100 setting)."""
    return [ladder_case("k = 100, b = 1", (f"spring:{p}=0.01", f"damper:{p}=5")) for p in pairs]


def tree_reference_cases() -> list[Case]:
    """The dissertation's three reference trees."""
    return [tree_case(), tree_case(("spring:1:1=0.1",)), tree_case(("damper:1:1=0.1",))]


def tree_factor_cases(element: str) -> list[Case]:
    """First spring or first damper at each of :data:`FACTORS`."""
    if element not in ("spring", "damper"):
        raise ConfigurationError(f"element {element!r} is not 'spring' or 'damper'")
    return [tree_case((f"{element}:1:1={f:g}",)) for f in FACTORS]


def resolution_case() -> Case:
    """The 100× stiffer first spring of the resolution study."""
    return tree_case(("spring:1:1=100",))


def comparison_cases() -> list[Case]:
    """Every distinct case of chapter 4 (the shares sweep excepted)."""
    cases = (ladder_setting_cases() + ladder_first_spring_cases() + ladder_pair_cases()
             + tree_reference_cases() + tree_factor_cases("spring") + tree_factor_cases("damper")
             + [resolution_case()])
    unique: list[Case] = []
    for c in cases:
        if c not in unique:
            unique.append(c)
    return unique


# -------------------------------------------------------------------------------- plotting
def _bode_overlay(out: PartWriter, stem: str, caption: str, title: str,
                  entries: Sequence[tuple[str, Case, dict[str, object]]],
                  styles: dict[str, object] | None = None, pad: float = 0.3) -> None:
    """Data (markers) and fitted models (lines) for several cases on one Bode plot.

    ``entries`` are ``(label, case, {model name: fit})``.
    """
    ax = bode_axes(title, figsize=(8, 6.5))
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(entries))) if len(entries) > 1 else ["C0"]
    styles = styles or {}
    for (label, case, models), col in zip(entries, colors, strict=True):
        w = case.frequencies()
        g = case.response(w)
        dense = np.logspace(case.band[0] - pad, case.band[1] + pad, 300)
        if len(entries) == 1:
            exact = case.response(dense)
            ax.mag.plot(dense, db(exact), color="0.7", lw=2.5, zorder=0, label="network, exact")
            ax.phase.plot(dense, phase_deg(exact), color="0.7", lw=2.5, zorder=0)
        ax.mag.plot(w, db(g), "o", ms=3, color=col, label=f"{label}" if len(entries) > 1
                    else "fitted points")
        ax.phase.plot(w, np.degrees(np.angle(g)), "o", ms=3, color=col)
        for name, fit in models.items():
            style = styles.get(name, "-")
            with np.errstate(all="ignore"):
                f = fit.evaluate(dense)
            ok = np.isfinite(f) & (f != 0)
            kw = {"label": name} if len(entries) == 1 else {}
            ax.mag.plot(dense[ok], db(f[ok]), ls=style, color=col if len(entries) > 1 else None,
                        lw=1.0, **kw)
            ax.phase.plot(dense[ok], phase_deg(f[ok]), ls=style,
                          color=col if len(entries) > 1 else None, lw=1.0)
    if len(entries) > 1:   # the models' line styles, drawn in each case's colour
        for name in entries[0][2]:
            ax.mag.plot([], [], ls=styles.get(name, "-"), color="k", lw=1.0, label=name)
    ax.mag.legend(fontsize=7, ncol=2)
    out.figure(ax.fig, stem, caption)


_GRID_TEXT = {"1/6": "the 1/6 grid up to 13/6", "0.01": "the 0.01 grid up to 2.2"}


def _ladder_damage_section(out: PartWriter, stem: str, title: str, cases: Sequence[Case],
                           labels: Sequence[str], damage_text: str,
                           plotted: Sequence[str]) -> None:
    """Our fits of damaged ladders (``damage_text``) on the 1/6 and 0.01 grids: a table of both,
    and a Bode overlay of the fits on the grids ``plotted`` (solid, then dashed)."""
    rows = []
    entries = []
    for case, label in zip(cases, labels, strict=True):
        for res in ("1/6", "0.01"):
            rows.append(_fit_row(f"{label}, resolution {res}", identify(case, res),
                                 REFERENCE.get(f"ladder {', '.join(case.damage)} @{res}")))
        entries.append((label, case, {f"ours, {res}": from_fit_result(identify(case, res))
                                      for res in plotted}))
    case = cases[0]
    out.table(_FIT_HEADERS, rows, caption=f"{case.network_text} with {damage_text}: our fits on "
                                          "the 1/6 and the 0.01 grid.")
    styles = dict(zip(plotted, ("solid", "dashed"), strict=False))
    grids = (" and ".join(f"{_GRID_TEXT[res]} ({style})" for res, style in styles.items())
             if len(plotted) > 1 else f"{_GRID_TEXT[plotted[0]]} (lines)")
    _bode_overlay(out, stem, f"{case.network_text}, {damage_text}, {case.band_text}: exact "
                  f"response (markers) and our fits on {grids}.", title, entries,
                  styles={f"ours, {res}": style for res, style in styles.items()})


def _dominant_text(fit: LinearFit, case: Case) -> str:
    """Dominant order(s) by the shares and, in brackets, by the term sizes at the band centre."""
    centre = normalised_dominant(fit.orders, fit.coefficients, case.omega0)
    return f"{orders_text(fit.dominant_orders)} [{orders_text(centre)}]"


def _fit_row(label: str, fit: FitResult, reference: dict | None = None) -> list[str]:
    ref = reference or {}
    return [label, tf_text(fit), fmt(fit.J, 5), orders_text(fit.dominant_orders),
            fmt(fit.mean_order, 3), fmt(ref.get("J"), 5) if "J" in ref else "—",
            orders_text(ref["dominant"]) if "dominant" in ref else "—"]


_FIT_HEADERS = ["case", "identified F(s)", "J", "dominant order(s)", "mean order",
                "dissertation J", "dissertation order"]


# ------------------------------------------------------------------------------ ch4-ladder
@part("ch4-ladder", "Driving formation (ladder) identification")
def part_ladder(out: PartWriter) -> None:
    """Driving formation: both settings with three methods; first spring; damaged pairs."""
    out.paragraph(
        "1000-vehicle massless ladder (spring p between vehicles p and p+1, damper p to the "
        "moving ground, force and displacement at vehicle 1), exact response by Möbius powers of "
        "the recursion. Our fit: SQP on J over orders 0 … 13/6 in steps of 1/6 (or 0 … 2.2 in "
        "steps of 0.01). Integer-order fit: the same SQP on orders 0 … 4. Minimax LP: "
        "Oustaloup's linearised minimax on the 1/6 grid (`core.identification.baselines`).")
    rows = []
    done = 0
    for case in ladder_setting_cases():
        fits = compare(case)
        ref = REFERENCE.get(case.label)
        for name in ("ours", "integer", "minimax"):
            fit = fits[name]
            rows.append([case.label, name, fit.transfer_function(), fmt(fit.J, 5),
                         _dominant_text(fit, case),
                         fmt(ref["J"], 5) if (ref and name == "ours") else "—"])
        done += 1
        out.step(done, 4, case.label)
        _bode_overlay(
            out, "setting-" + ("k1" if case.k == 1 else "k100"),
            f"{case.network_text} (massless), {case.band_text}: exact response at the fitted "
            "points (markers) and over the plotted range (grey), and "
            "the models fitted to it — ours (SQP on J, orders 0 … 13/6 step 1/6), integer orders "
            "0 … 4 (same SQP), Oustaloup's minimax LP (1/6 grid). The lines extend 0.3 decade "
            "beyond the band.",
            f"{case.network_text}", [(case.label, case, {"ours": fits["ours"],
                                                          "integer": fits["integer"],
                                                          "minimax": fits["minimax"]})],
            styles={"ours": "-", "integer": "--", "minimax": ":"})
    out.table(["case", "method", "F(s)", "J", "dominant order(s) [at ω₀]", "dissertation J"],
              rows, caption="Healthy driving formation, three methods on the same data. Dominant "
                            "order by the dissertation's shares (coefficients in rad/s units) "
                            "and, in brackets, by the term sizes at the band centre ω₀.")
    settings = {c.label.removeprefix("ladder ").removesuffix(" healthy"): compare(c)
                for c in ladder_setting_cases()}
    first, second = settings.values()
    same = [m for m in METHODS if abs(first[m].J - second[m].J) <= 1e-6 * first[m].J]
    differ = [m for m in METHODS if m not in same]
    text = (
        "The two massless settings are exact rescalings of each other "
        "(G_{k,b}(s) = G_{1,1}(bs/k)/k, same band relative to k/b), and no method depends on the "
        "scale of the frequency or of the response, so every method should reach the same J on "
        f"both. Methods that do (to 1 part in 10^6): {', '.join(same) or 'none'} (ours: "
        f"J = {first['ours'].J:.4f}).")
    for m in differ:
        text += (f" The {m} fit does not: J = "
                 + " and ".join(f"{fits[m].J:.4f} ({name})" for name, fits in settings.items())
                 + ".")
    if "integer" in differ:
        text += (" On orders 0 … 4 the SQP of `fit_fractional_model` ends at different points "
                 "for data that differ only by rounding (ŝ⁴ spans 16 decades over the band); "
                 "the best of its starts is not a reproducible minimum there.")
    out.paragraph(text)

    spring_cases, pair_cases = ladder_first_spring_cases(), ladder_pair_cases()
    for stem, title, cases, labels, damage_text, plotted in (
            ("first-spring", "Ladder, first spring damaged", spring_cases,
             [c.damage[0] for c in spring_cases], "the first spring at 10 % and 1 % of k",
             ("1/6", "0.01")),
            ("pairs", "Ladder, damaged spring–damper pair", pair_cases,
             [f"pair {c.damage[0].split(':')[1].split('=')[0]}" for c in pair_cases],
             "spring p at 1 N/m and damper p at 5 N·s/m (factors 0.01 and 5) for pair "
             "p = 1, 10, 25, 50", ("0.01",))):
        _ladder_damage_section(out, stem, title, cases, labels, damage_text, plotted)
        done += 1
        out.step(done, 4, title)


# -------------------------------------------------------------------------------- ch4-tree
@part("ch4-tree", "Coverage formation (tree) identification")
def part_tree(out: PartWriter) -> None:
    """Coverage formation: reference cases and first spring/damper factors."""
    out.paragraph(
        "7-layer massless tree, k = 2 N/m, b = 1 N·s/m, 25 frequencies 10^−0.8 … 10^1.6 rad/s "
        "(step 0.1 decade), orders 0 … 13/6 in steps of 1/6 — the dissertation's set-up.")
    refs = tree_reference_cases()
    rows = [_fit_row(c.label, identify(c), REFERENCE.get(c.label)) for c in refs]
    rows = [r[:-2] + [REFERENCE[c.label]["tf"]] + r[-2:] for r, c in zip(rows, refs, strict=True)]
    out.table(_FIT_HEADERS[:-2] + ["dissertation F(s)"] + _FIT_HEADERS[-2:], rows,
              caption="The three reference cases (dissertation ch. 4).")
    _bode_overlay(out, "reference",
                  "7-layer massless tree (k = 2, b = 1): healthy, first spring at 10 %, first "
                  "damper at 10 %; exact response at the 25 identification frequencies (markers) "
                  "and our identified models (lines).",
                  "Coverage formation: reference cases",
                  [(c.label, c, {"identified": from_fit_result(identify(c))}) for c in refs])
    total = 2 * len(FACTORS)
    done = 0
    numbers = {}
    for element in ("spring", "damper"):
        cases = tree_factor_cases(element)
        rows = []
        entries = []
        for case in cases:
            fit = identify(case)
            done += 1
            out.step(done, total, case.damage[0])
            factor = case.damage[0].split("=")[1]
            rows.append([f"{element} × {factor}", tf_text(fit), fmt(fit.J, 5),
                         orders_text(fit.dominant_orders), fmt(fit.mean_order, 3)])
            entries.append((f"× {factor}", case, {"identified": from_fit_result(fit)}))
            numbers[case.label] = {"J": fit.J, "dominant": fit.dominant_orders,
                                   "tf": tf_text(fit)}
        out.table(["first " + element, "identified F(s)", "J", "dominant order(s)",
                   "mean order"], rows,
                  caption=f"7-layer tree, first {element} k₁₁/b₁₁ scaled (0 removes it).")
        _bode_overlay(out, f"{element}-factors",
                      f"7-layer massless tree (k = 2, b = 1) with the first {element} scaled by "
                      f"{', '.join(f'{f:g}' for f in FACTORS)} (0: removed): exact response at "
                      "the 25 identification frequencies (markers) and the identified models "
                      "(lines, same colour).",
                      f"Coverage formation: first {element} scaled", entries)
    out.numbers["factors"] = numbers


# ------------------------------------------------------------------------------ ch4-shares
def shares_sweep(element: str, factors: Sequence[float], nf: int = 13,
                 band: tuple[float, float] = (-2.0, 2.0),
                 progress: Callable[[int, int, str], None] | None = None) -> dict:
    """Our fit of the 7-layer tree with the first ``element`` at each factor, on ``nf``
    frequencies over ``band``: shares (factor × order), J and dominant orders."""
    rows = []
    for i, f in enumerate(factors, start=1):
        fit = identify(tree_case((f"{element}:1:1={f:g}",), band=band, nf=nf))
        rows.append(fit)
        if progress is not None:
            progress(i, len(factors), f"{element} × {f:.3g}")
    return {"factors": np.asarray(factors, float), "orders": rows[0].orders,
            "shares": np.array([r.shares for r in rows]), "J": np.array([r.J for r in rows]),
            "dominant": [r.dominant_orders for r in rows]}


@part("ch4-shares", "Coefficient shares across damage")
def part_shares(out: PartWriter) -> None:
    """Coefficient shares across k_d/k and b_d/b from 10^-5 to 10^4 (stacked bars)."""
    factors = 10.0 ** np.arange(-5, 4.01, 0.5)
    fig, axes = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True)
    cmap = plt.cm.tab20
    numbers = {}
    for element, ax in zip(("spring", "damper"), axes, strict=True):
        sweep = shares_sweep(element, factors, progress=out.step)
        orders = sweep["orders"]
        shares = sweep["shares"]
        x = np.arange(factors.size)
        bottom = np.zeros(factors.size)
        for j, alpha in enumerate(orders):
            if shares[:, j].max() < 0.005:
                continue
            ax.bar(x, shares[:, j], bottom=bottom, color=cmap(j % 20), width=0.8,
                   label=format_order(float(alpha)))
            bottom += shares[:, j]
        ax.set_ylabel("coefficient share")
        ax.set_title(f"first {element}: {'k_d/k' if element == 'spring' else 'b_d/b'} "
                     "= 10^−5 … 10^4", fontsize=9)
        ax.legend(fontsize=7, title="order", title_fontsize=7, loc="upper left",
                  bbox_to_anchor=(1.01, 1.0))
        ax.set_ylim(0, 1.0)
        numbers[element] = {"factors": factors, "dominant": sweep["dominant"], "J": sweep["J"]}
    axes[-1].set_xticks(np.arange(factors.size))
    axes[-1].set_xticklabels([f"$10^{{{np.log10(f):g}}}$" for f in factors], fontsize=8)
    axes[-1].set_xlabel("damage ratio")
    out.figure(fig, "bars", (
        "Coefficient shares a_k / Σa of the model identified for the 7-layer massless tree "
        "(k = 2, b = 1) whose first spring (top) or first damper (bottom) is scaled by "
        "10^−5 … 10^4 (half-decade steps), stacked by order (orders with less than 0.5 % share "
        "everywhere omitted); 13 frequencies 10^−2 … 10^2 rad/s, orders 0 … 13/6 step 1/6 (after "
        "dissertation figs. 4.27–4.28)."))
    out.table(["ratio"] + [f"{e}: dominant (J)" for e in ("spring", "damper")],
              [[f"10^{np.log10(f):g}"] + [f"{orders_text(numbers[e]['dominant'][i])} "
                             f"({numbers[e]['J'][i]:.3f})" for e in ("spring", "damper")]
               for i, f in enumerate(factors)],
              caption="Dominant order(s) and J of the shares sweep.")
    out.numbers.update(numbers)


# -------------------------------------------------------------------------- ch4-resolution
def resolution_study(resolutions: Sequence[str] = RESOLUTIONS, max_order: str = "2") -> dict:
    """Our fit of the 100× stiffer first spring on each order grid up to ``max_order``."""
    case = resolution_case()
    return {res: identify(case, res, max_order) for res in resolutions}


@part("ch4-resolution", "Order-resolution study")
def part_resolution(out: PartWriter) -> None:
    """Order-resolution study on the 100× stiffer first spring."""
    case = resolution_case()
    fits = {}
    for i, res in enumerate(RESOLUTIONS, start=1):
        fits[res] = identify(case, res, "2")
        out.step(i, len(RESOLUTIONS), f"resolution {res}")
    out.table(["resolution", "identified F(s)", "J", "dominant order(s)", "mean order"],
              [[res, tf_text(f), fmt(f.J, 5), orders_text(f.dominant_orders),
                fmt(f.mean_order, 3)] for res, f in fits.items()],
              caption="7-layer tree (k = 2, b = 1), first spring 100× stiffer, orders 0 … 2.")
    _bode_overlay(out, "bode",
                  "7-layer massless tree (k = 2, b = 1) with the first spring 100× stiffer: exact "
                  "response at the 25 frequencies 10^−0.8 … 10^1.6 rad/s (markers; grey: over the "
                  "plotted range) and the models "
                  f"identified on order grids of resolution {', '.join(RESOLUTIONS)} up to order "
                  "2 (lines).", "Order-resolution study",
                  [(case.label, case, {f"res {r}": from_fit_result(f) for r, f in fits.items()})],
                  styles={f"res {r}": s for r, s in zip(RESOLUTIONS, ("-", "--", "-.", ":",
                                                                      (0, (3, 1, 1, 1)),
                                                                      (0, (1, 1))),
                                                         strict=True)})
    fig, ax = plt.subplots(figsize=(8, 3.8))
    top = max(float(f.orders[f.coefficients > 0].max()) for f in fits.values())
    for i, f in enumerate(fits.values()):
        present = f.coefficients > 0
        ax.vlines(f.orders[present], i - 0.35 + 0 * f.shares[present],
                  i - 0.35 + 0.7 * f.shares[present] / f.shares.max(), lw=3, color=f"C{i}")
        ax.plot(f.orders[present], np.full(int(present.sum()), i - 0.35), "o", ms=2.5,
                color=f"C{i}")   # marks the orders whose share is too small for a visible bar
        ax.text(1.01, i, f"J = {f.J:.3f}", va="center", fontsize=8,
                transform=ax.get_yaxis_transform())
    ax.set_yticks(range(len(fits)))
    ax.set_yticklabels([f"res {r}" for r in fits])
    ax.set_xlabel("order")
    ax.set_xlim(-0.05, top + 0.1)
    ax.grid(True, axis="x", alpha=0.3)
    out.figure(fig, "orders", (
        "Orders present in the identified models of the 100×-stiffer-first-spring tree for each "
        "grid resolution (dots); bar height ∝ coefficient share (normalised per grid), J at the "
        "right."))
    out.numbers["fits"] = {r: {"J": f.J, "dominant": f.dominant_orders, "tf": tf_text(f)}
                           for r, f in fits.items()}


# ---------------------------------------------------------------------------- ch4-comparison
def _short_label(case: Case) -> str:
    """A tick label: ``L100 k10×0.01 b10×5`` (ladder, k = 100), ``T k1,1×0.1`` (tree)."""
    head = f"L{case.k:g}" if case.kind == "ladder" else "T"
    damage = [d.replace("spring:", "k").replace("damper:", "b").replace(":", ",")
              .replace("=", "×") for d in case.damage]
    return " ".join([head] + (damage or ["healthy"]))


def extended_check(case: Case, fit: LinearFit, pad: float = 1.0, count: int = 400) -> dict:
    """Mean relative error ``|F − G|/|G|`` of ``fit`` from ``pad`` decades below to ``pad``
    above the case's band, and whether ``Re(jω F) ≥ 0`` there (passivity of a compliance)."""
    w = np.logspace(case.band[0] - pad, case.band[1] + pad, count)
    g = case.response(w)
    with np.errstate(all="ignore"):
        f = fit.evaluate(w)
    finite = np.all(np.isfinite(f))
    error = float(np.mean(np.abs(f - g) / np.abs(g))) if finite else float("inf")
    passive = bool(finite and np.all(np.real(1j * w * f) >= -1e-12 * np.abs(w * f)))
    return {"error": error, "passive": passive}


@part("ch4-comparison", "Comparison with Levy, Vinagre, minimax LP and integer orders")
def part_comparison(out: PartWriter) -> None:
    """J and dominant order of every method on every chapter-4 case."""
    cases = comparison_cases()
    results = []
    for i, case in enumerate(cases, start=1):
        out.step(i, len(cases), case.label)
        results.append((case, compare(case)))
    out.paragraph(
        "All methods see the same exact frequency response of each case and are scored by the "
        "same J = Σ|F − G|/|G|. Ours: SQP on J, orders 0 … 13/6 step 1/6, bounds a_k ≥ 0. Levy "
        "and Vinagre: FOMCON `ffid` 'l' and 'v' (NINTEGER), commensurate order q = 1/6, n = 13, "
        "constant numerator (the same model set as ours, but unconstrained coefficients and the "
        "linearised error N − G·D; Vinagre weights each frequency by Δω/(2ω²)). Minimax LP: "
        "Oustaloup's linear minimax of max(|Re e|, |Im e|), e = 1 − D·G, same grid, a_k ≥ 0. "
        "Integer: our SQP on orders 0 … 4. Dominant order = largest |coefficient| share.")
    rows = []
    order_rows = []
    for case, fits in results:
        rows.append([case.label] + [fmt(fits[m].J, 4) for m in METHODS]
                    + [int(np.sum(fits["levy"].coefficients < 0)),
                       int(np.sum(fits["vinagre"].coefficients < 0))])
        order_rows.append([case.label] + [_dominant_text(fits[m], case) for m in METHODS])
    out.table(["case"] + [f"J {m}" for m in METHODS] + ["Levy neg.", "Vinagre neg."], rows,
              caption="J per method on every case (“neg.”: negative denominator coefficients).")
    out.table(["case"] + list(METHODS), order_rows,
              caption="Dominant order(s) per method: by the dissertation's shares (coefficients "
                      "in rad/s units, i.e. term sizes at 1 rad/s) and, in brackets, by the term "
                      "sizes |a_k| ω₀^α_k at the band centre ω₀.")
    summary = []
    checks = {case.label: {m: extended_check(case, fits[m]) for m in METHODS}
              for case, fits in results}
    for m in METHODS:
        js = np.array([fits[m].J for _, fits in results])
        ext = np.array([checks[c.label][m]["error"] for c, _ in results])
        active = sum(not checks[c.label][m]["passive"] for c, _ in results)
        agree = sum(np.isclose(fits[m].dominant_order, fits["ours"].dominant_order, atol=1e-9)
                    for _, fits in results)
        best = sum(fits[m].J <= min(f.J for f in fits.values()) + 1e-12 for _, fits in results)
        neg = sum(bool(np.any(fits[m].coefficients < 0)) for _, fits in results)
        summary.append([m, fmt(float(np.median(js)), 4), fmt(float(js.max()), 4),
                        f"{best}/{len(results)}", f"{agree}/{len(results)}",
                        f"{neg}/{len(results)}", fmt(float(np.median(ext)), 3),
                        fmt(float(ext.max()), 3), f"{active}/{len(results)}"])
    out.table(["method", "median J", "largest J", "lowest J on", "same dominant order as ours",
               "has negative coefficients", "median mean error, band ± 1 decade",
               "largest mean error, band ± 1 decade", "not passive"], summary,
              caption=f"Summary over the {len(results)} cases. “Mean error, band ± 1 decade”: "
                      "mean of |F − G|/|G| on 400 frequencies from 1 decade below to 1 decade "
                      "above the band; “not passive”: Re(jωF(jω)) < 0 somewhere there (a "
                      "passive network's compliance has Re(jωG) ≥ 0; any term of order above 2 "
                      "that dominates at high frequency breaks it, so the 1/6 grid up to 13/6 "
                      "and integer orders 3 and 4 can be non-passive).")
    fig, ax = plt.subplots(figsize=(11, 4.5))
    x = np.arange(len(results))
    markers = {"ours": "o", "levy": "v", "vinagre": "^", "minimax": "s", "integer": "x"}
    for m in METHODS:
        ax.semilogy(x, [max(fits[m].J, 1e-6) for _, fits in results], markers[m], label=m,
                    ms=5, alpha=0.85)
    ax.set_xticks(x)
    ax.set_xticklabels([_short_label(c) for c, _ in results], rotation=60, ha="right",
                       rotation_mode="anchor", fontsize=7)
    ax.set_ylabel("J (on the fitted frequencies)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=5, loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    out.figure(fig, "J", (
        f"J = Σ|F − G|/|G| of the five methods on each of the {len(results)} chapter-4 cases "
        "(ladders: 1000 vehicles, 41 frequencies; trees: 7 layers, k = 2, b = 1, 25 frequencies "
        "10^−0.8 … 10^1.6 rad/s). Ours, Levy, Vinagre and the LP use orders 0 … 13/6 in steps of "
        "1/6, the integer fit orders 0 … 4."))
    example = tree_case(("spring:1:1=0.1",))
    fits = compare(example)
    signs = {m: int(np.sum(np.diff(np.sign(fits[m].coefficients[fits[m].coefficients != 0]))
                           != 0)) for m in ("levy", "vinagre")}
    _bode_overlay(out, "example",
                  "7-layer tree (k = 2, b = 1), first spring at 10 %: exact response (markers at "
                  "the fitted points, grey over the plotted range) and "
                  "the five methods' models, drawn 1 decade beyond the 25 fitted frequencies "
                  f"10^−0.8 … 10^1.6 rad/s. Levy's and Vinagre's unconstrained coefficients "
                  f"change sign {signs['levy']} and {signs['vinagre']} times along the order "
                  "grid.",
                  "Five methods on the same data", [(example.label, example, fits)],
                  styles={"ours": "-", "levy": "--", "vinagre": "-.", "minimax": ":",
                          "integer": (0, (1, 1))}, pad=1.0)
    out.numbers["cases"] = {case.label: {m: {"J": fits[m].J, "dominant": fits[m].dominant_orders}
                                         for m in METHODS} for case, fits in results}
