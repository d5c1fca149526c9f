"""Tests for fracmon_ros.core.measurement.broadband (H1 by Welch averaging, line selection)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TREE
from scipy import signal

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.measurement.broadband import (
    StreamingWelchFRF,
    estimate_welch_frf,
    select_lines,
)
from fracmon_ros.core.networks.tree import tree_compliance, tree_network
from fracmon_ros.core.simulation.simulator import NetworkSimulator

DT = 0.01
SEGMENT = 8192  # Δω = 2π/(8192·0.01) ≈ 0.077 rad/s
BAND = (10 ** -0.8, 10 ** 1.6)  # the tree's half-order band used by the offline monitor tests


def _band_limited_noise(n: int, seed: int) -> np.ndarray:
    """Gaussian noise through a 4th-order Butterworth band-pass on BAND (rad/s)."""
    nyquist = np.pi / DT
    sos = signal.butter(4, [BAND[0] / 2 / nyquist, BAND[1] * 2 / nyquist], btype="bandpass",
                        output="sos")
    return signal.sosfilt(sos, np.random.default_rng(seed).standard_normal(n))


@pytest.fixture(scope="module")
def runs():
    """Force and healthy / damaged (spring:1:1 = 0.1) displacement, 15 half-overlapped segments."""
    n = 8 * SEGMENT
    force = _band_limited_noise(n, 1)
    healthy = NetworkSimulator(tree_network(TREE), DT).step_block(force)
    damaged = NetworkSimulator(tree_network(TREE.with_damage(["spring:1:1=0.1"])), DT
                               ).step_block(force)
    return force, healthy, damaged


def test_noise_free_estimate_matches_the_compliance(runs):
    force, healthy, _ = runs
    est = estimate_welch_frf(force, healthy, DT, SEGMENT, hold="foh")
    assert est.frf.periods == 15  # (8·8192 − 8192) / 4096 + 1
    sel = select_lines(est, band=BAND, lines_per_decade=None)
    g = tree_compliance(TREE, est.frf.frequencies[sel.mask])
    err = np.abs(est.frf.response[sel.mask] / g - 1)
    # random excitation leaks through the Hann window; the tree's response is smooth, so the
    # leakage bias stays at the per-cent level (measured: median 0.03 %, max 2.5 % at the
    # lowest lines, where the coherence is lowest too: 0.983)
    assert np.median(err) < 0.005 and err.max() < 0.05
    assert np.all(est.frf.coherence[sel.mask] > 0.95)
    assert np.quantile(est.frf.coherence[sel.mask], 0.05) > 0.999
    assert sel.count > 300


def test_error_estimate_is_calibrated_with_displacement_noise(runs):
    force, healthy, _ = runs
    noise = 0.2 * np.std(healthy) * np.random.default_rng(7).standard_normal(healthy.size)
    est = estimate_welch_frf(force, healthy + noise, DT, SEGMENT, hold="foh")
    sel = select_lines(est, band=BAND, lines_per_decade=None, min_coherence=0.5)
    g = tree_compliance(TREE, est.frf.frequencies[sel.mask])
    ratio = np.abs(est.frf.response[sel.mask] / g - 1) / est.frf.magnitude_std[sel.mask]
    # |Ĝ/G − 1| is the modulus of a complex error whose parts each have std ε: its median is
    # sqrt(2 ln 2)·ε ≈ 1.18 ε for a circular Gaussian; allow for leakage bias and the few dozen
    # effective lines per octave
    assert 0.8 < np.median(ratio) < 1.8
    assert est.frf.coherence[sel.mask].min() >= 0.5


def test_selection_keeps_the_excited_band_and_thins_it(runs):
    force, healthy, _ = runs
    rng = np.random.default_rng(3)
    x = healthy + 0.05 * np.std(healthy) * rng.standard_normal(healthy.size)
    f = force + 0.01 * np.std(force) * rng.standard_normal(force.size)  # force-sensor noise
    est = estimate_welch_frf(f, x, DT, SEGMENT, hold="foh")
    sel = select_lines(est, lines_per_decade=10)
    # the filter passes BAND (−3 dB at its edges); the kept band lies around it, nothing far out
    assert BAND[0] / 3 < sel.low < BAND[0] * 3 and BAND[1] / 3 < sel.high < BAND[1] * 3
    decades = np.log10(sel.high / sel.low)
    assert sel.count <= 10 * decades + 2
    assert sel.failed_coherence + sel.failed_level > 0
    assert sel.thinned > 0


@pytest.mark.parametrize(("which", "dominant"), [("healthy", 0.5), ("damaged", 2 / 3)])
def test_fit_on_selected_lines_gives_the_order(runs, which, dominant):
    force, healthy, damaged = runs
    x = healthy if which == "healthy" else damaged
    x = x + 0.02 * np.std(x) * np.random.default_rng(5).standard_normal(x.size)
    est = estimate_welch_frf(force, x, DT, SEGMENT, hold="foh")
    sel = select_lines(est, band=BAND, lines_per_decade=10)
    fit = fit_fractional_model(est.frf.frequencies[sel.mask], est.frf.response[sel.mask])
    assert fit.dominant_order == pytest.approx(dominant, abs=1e-9)


def test_refusals_name_the_input():
    x = np.zeros(1000)
    with pytest.raises(InputDataError, match="shapes"):
        estimate_welch_frf(x, x[:-1], DT, 64)
    with pytest.raises(InputDataError, match="finite"):
        estimate_welch_frf(np.full(1000, np.nan), x, DT, 64)
    with pytest.raises(InputDataError, match="at least 2"):
        estimate_welch_frf(x, x, DT, 800)
    with pytest.raises(ConfigurationError, match="segment_samples"):
        estimate_welch_frf(x, x, DT, 4)
    with pytest.raises(ConfigurationError, match="overlap"):
        estimate_welch_frf(x, x, DT, 64, overlap=1.0)
    with pytest.raises(ConfigurationError, match="sample_period"):
        estimate_welch_frf(x, x, -1.0, 64)
    est = estimate_welch_frf(np.random.default_rng(0).standard_normal(1000), x + 1.0, DT, 64)
    with pytest.raises(ConfigurationError, match="band"):
        select_lines(est, band=(2.0, 1.0))
    # a displacement that does not follow the force at all: no line passes, band is NaN
    sel = select_lines(est)
    assert sel.count == 0 and np.isnan(sel.low)


def test_streaming_windows_equal_the_batch_estimate_and_restart_at_a_gap(runs):
    force, healthy, _ = runs
    window, hop, block = 4 * SEGMENT, SEGMENT, 500
    stream = StreamingWelchFRF(DT, window, SEGMENT, hop, hold="foh", band=BAND)
    windows = []
    for i in range(0, 6 * SEGMENT, block):
        windows += stream.push(force[i:i + block], healthy[i:i + block], i)
    assert [w.end_index for w in windows] == [4 * SEGMENT, 5 * SEGMENT, 6 * SEGMENT]
    last = windows[-1]
    batch = estimate_welch_frf(force[2 * SEGMENT:6 * SEGMENT], healthy[2 * SEGMENT:6 * SEGMENT],
                               DT, SEGMENT, hold="foh")
    assert np.array_equal(last.estimate.frf.response, batch.frf.response)
    assert np.array_equal(last.selection.mask, select_lines(batch, band=BAND).mask)
    assert last.response.frequencies.size == last.selection.count > 10
    # a gap: accumulation restarts, the next window ends a whole window after the gap
    gap_at = 6 * SEGMENT + 1000
    after = []
    for i in range(gap_at, 8 * SEGMENT - block, block):
        after += stream.push(force[i:i + block], healthy[i:i + block], i)
    assert stream.restarts == 1
    assert all(w.start_index >= gap_at for w in after)


def test_streaming_refuses_impossible_windows():
    with pytest.raises(ConfigurationError, match="segment"):
        StreamingWelchFRF(DT, 100, 200, 10)
    with pytest.raises(ConfigurationError, match="fewer than 2 segments"):
        StreamingWelchFRF(DT, 300, 256, 10)
    with pytest.raises(ConfigurationError, match="min_coherence"):
        StreamingWelchFRF(DT, 1024, 256, 10, min_coherence=2.0)


def test_an_open_band_selects_as_no_band(runs):
    force, healthy, _ = runs
    est = estimate_welch_frf(force, healthy, DT, SEGMENT)
    assert np.array_equal(select_lines(est, band=(0.0, np.inf)).mask, select_lines(est).mask)
    assert np.array_equal(select_lines(est, band=(BAND[0], np.inf)).mask,
                          select_lines(est, band=(BAND[0], 1e9)).mask)
