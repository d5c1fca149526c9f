"""Beyond the dissertation (its §7.2 outlook): order spectrum, localisation, detection rates.

The dissertation detects that the order moved; these parts show what the project adds on top
of it: where in the band the order moved (order spectrum), which component and how badly
(localisation by fitting the network model), and how reliably a shift is detected against the
noise (ROC).  Noise is the frequency-domain model of
:mod:`fracmon_ros.core.identification.uncertainty`:
``Ĝ = G (1 + σ ξ₁ + j σ ξ₂)`` with σ from a time-domain SNR over one 154.7 s, 100 Hz
multisine period (flat output spectrum).
"""

from __future__ import annotations

import numpy as np

from fracmon_ros.core.diagnosis.localization import candidate_set, localize
from fracmon_ros.core.diagnosis.roc import roc_table
from fracmon_ros.core.identification.order_spectrum import order_spectrum
from fracmon_ros.core.identification.uncertainty import add_line_noise, line_noise_std
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance
from fracmon_ros.figures.roc import plot_roc
from fracmon_ros.figures.spectrum import plot_order_spectrum

from .report import PartWriter, part

__all__ = ["part_order_spectrum", "part_localization", "part_roc", "localization_trials"]

TREE_W = 10 ** np.linspace(-0.8, 1.6, 25)
SPECTRUM_W = 10 ** np.linspace(-2.0, 2.0, 41)
SNR_DB = 40.0


@part("ch7-order-spectrum", "Order spectrum: which band moved")
def part_order_spectrum(out: PartWriter) -> None:
    """Local order across a wide band for damage at the input and deeper in the tree."""
    spec = TreeSpec(7, 2.0, 1.0)
    cases = [("healthy", ()), ("k₁,₁ × 0.1", ("spring:1:1=0.1",)),
             ("k₃,₁ × 0.1", ("spring:3:1=0.1",)), ("k₆,₁ × 0.1", ("spring:6:1=0.1",)),
             ("b₁,₁ × 0.1", ("damper:1:1=0.1",))]
    sigma = line_noise_std(SNR_DB, SPECTRUM_W.size)
    spectra = []
    rows = []
    for label, damage in cases:
        g = tree_compliance(spec.with_damage(damage), SPECTRUM_W)
        sp = order_spectrum(SPECTRUM_W, g, sigma, sigma)
        spectra.append((label, sp))
        moved = np.abs(sp.phase_order - spectra[0][1].phase_order) > 0.02
        band = (f"{SPECTRUM_W[moved].min():.3g} … {SPECTRUM_W[moved].max():.3g}"
                if moved.any() else "—")
        rows.append([label, f"{np.nanmax(sp.phase_order):.3f}", f"{np.nanmin(sp.phase_order):.3f}",
                     band, int(moved.sum())])
    out.figure_file(lambda path: plot_order_spectrum(spectra, path), "spectrum", (
        "Local order of the 7-layer tree (k = 2, b = 1) across 10^-2 … 10^2 rad/s, 41 lines: from "
        "the phase (−∠G/90°, solid, ±1σ band at 40 dB) and from the magnitude slope (−slope/20 dB "
        "per decade, dashed). A weakened spring at the input lifts the order over the whole band; "
        "the same damage deeper in the tree (layers 3 and 6) moves it only at low frequency, in "
        "a band that narrows with depth — the signature the order spectrum makes visible."))
    out.table(["case", "largest local order", "smallest local order",
               "band where it moved > 0.02 (rad/s)", "lines moved"], rows,
              caption="Where the phase-implied order differs from the healthy tree's.")
    out.numbers["order_spectrum"] = rows


def localization_trials(components: list[str], factors: list[float], trials: int,
                        seed: int = 0) -> list[dict]:
    """Seeded localisation trials on the 7-layer tree at 40 dB: for each damaged component and
    factor, the rate at which the truth is in the top three and the median factor error."""
    spec = TreeSpec(7, 2.0, 1.0)
    sigma = line_noise_std(SNR_DB, TREE_W.size)
    cands = candidate_set(spec, TREE_W)
    rng = np.random.default_rng(seed)
    results = []
    for comp in components:
        for factor in factors:
            g = tree_compliance(spec.with_damage([f"{comp}={factor}"]), TREE_W)
            top3 = 0
            errors = []
            for _ in range(trials):
                noisy = add_line_noise(g, sigma, sigma, rng)
                loc = localize(TREE_W, noisy, sigma, sigma, candidates=cands)
                names = [c.component for c in loc.top(3)]
                if comp in names:
                    top3 += 1
                    hit = loc.top(3)[names.index(comp)]
                    errors.append(abs(hit.factor / factor - 1))
            results.append({"component": comp, "factor": factor, "top3": top3 / trials,
                            "median_factor_error": float(np.median(errors)) if errors
                            else float("nan")})
    return results


@part("ch7-localization", "Localisation: which component, how badly")
def part_localization(out: PartWriter) -> None:
    """Top-three rate and factor error of the model-based localisation on critical parts."""
    comps = ["spring:1:1", "spring:3:1", "spring:6:1", "damper:1:1", "damper:3:4", "damper:6:32"]
    results = localization_trials(comps, [0.5, 0.1], trials=20)
    out.table(["component", "factor", "true component in top 3", "median factor error"],
              [[r["component"], r["factor"], f"{r['top3']:.0%}",
                f"{r['median_factor_error']:.1%}"] for r in results],
              caption=("Localisation on the 7-layer tree (k = 2, b = 1, 25 lines 10^-0.8 … "
                       "10^1.6 rad/s) at 40 dB: every one of the 254 components is a candidate, "
                       "its factor fitted by a bounded 1-D search on the exact response, ranked "
                       "by the noise-weighted χ² of log-magnitude and phase; 20 seeded trials "
                       "per row."))
    out.numbers["localization"] = results


@part("ch7-roc", "Detection and false-alarm rates")
def part_roc(out: PartWriter) -> None:
    """ROC of the order-shift test against SNR and severity (reduced trial count)."""
    table = roc_table(snr_db=(20.0, 30.0, 40.0, 60.0), factors=(0.98, 0.95, 0.9, 0.5),
                      trials=20, n_boot=40, rng=0,
                      progress=lambda text: out.step(0, 1, text))
    out.figure_file(lambda path: plot_roc(table, path), "roc", (
        "Probability of detecting damage of the first spring (left) and first damper (right) "
        "within two estimates, against the SNR, for factors 0.98 … 0.5; dashed: false-alarm rate "
        "on the healthy tree. 7-layer tree, 25 lines, one 154.7 s period per estimate, shift "
        "test on dominant, mean and continuous order with a 10⁻⁴ per-estimate false-alarm "
        "design, 20 trials per point (`fracmon roc` runs more)."))
    out.paragraph(table.to_markdown())
    out.numbers["roc"] = table.as_dict()
