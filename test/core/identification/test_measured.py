"""The default fit on committed real measured spectra (``benchmarks/data/measured``) stays within
1.1× the relative RMS error of impedance.py's best CPE circuit, as recorded by
``benchmarks/bench_measured.py`` (BENCHMARKS.md, "Identification on measured data").

The peer's errors are constants here (impedance.py is not a dependency); the bound is 1.1× them,
the benchmark's acceptance.  Our errors on these files are 8×–20× below the bound, so rounding
differences between CPUs cannot cross it, while a fit that falls back to the dissertation's
constant numerator (errors 4–48 %) or to a poor local minimum does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fracmon_ros.commands.analysis.frf_csv import read_frf_csv
from fracmon_ros.core.identification.frf_fit import identify_frf

DATA = Path(__file__).resolve().parents[3] / "benchmarks" / "data" / "measured"

PEER_REL_RMS = {
    "impedance_circuit1_eis_1.csv": 0.003925,   # R0-p(R1,CPE1)-p(R2,CPE2), bench_measured.py
    "impedance_zplot.csv": 0.01353,             # R0-p(R1,CPE1), the same multi-start, 2026-12-23
}
"""The peer's relative RMS complex error per file (impedance.py 1.7.1)."""


@pytest.mark.parametrize("name", sorted(PEER_REL_RMS))
def test_default_fit_within_the_peer_error(name):
    data = read_frf_csv(DATA / name)
    fit = identify_frf(data.omega, data.response)
    g = fit.response
    rel_rms = float(np.sqrt(np.mean(np.abs(fit.evaluate(fit.frequencies) - g) ** 2
                                    / np.abs(g) ** 2)))
    assert rel_rms <= 1.1 * PEER_REL_RMS[name], rel_rms
    assert fit.extra["structure"]["chosen"]["numerator_orders"] != [0.0]
