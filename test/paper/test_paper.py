"""``fracmon paper``: the reference results through the report's own code path, the time-domain
machinery it builds on, and the report itself (a subset of parts, every figure written)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from fracmon_ros.core.fractional.models import root_acceleration_test_input
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance, tree_network
from fracmon_ros.paper import PARTS, chapter3, chapter4, chapter5, part_names, run_report
from fracmon_ros.paper.report import Progress

# ---------------------------------------------------------- dissertation reference results


@pytest.mark.parametrize("case", chapter4.tree_reference_cases(), ids=lambda c: c.label)
def test_tree_reference_results_through_the_report(case):
    ref = chapter4.REFERENCE[case.label]
    fit = chapter4.identify(case)
    assert case.nf == 25 and case.frequencies()[0] == pytest.approx(10**-0.8)
    assert fit.J <= ref["J"] + 0.5e-4
    assert fit.J == pytest.approx(ref["J"], abs=5e-4)
    assert fit.dominant_orders == pytest.approx(ref["dominant"])


def test_ladder_reference_and_rescaled_setting():
    k100, k1 = (chapter4.identify(chapter4.ladder_case(s)) for s in ("k = 100, b = 1",
                                                                     "k = 1, b = 1"))
    ref = chapter4.REFERENCE["ladder k = 100, b = 1 healthy"]
    assert k100.J <= ref["J"] + 0.5e-4 and k100.dominant_orders == pytest.approx([0.5])
    # the k = 1 ladder is an exact rescaling of the k = 100 one: the same best J
    assert k1.J == pytest.approx(k100.J, abs=1e-4) and k1.dominant_order == 0.5


@pytest.mark.parametrize("factor, order", [(0.1, 0.44), (0.01, 0.22)])
def test_ladder_first_spring_at_fine_resolution(factor, order):
    case = chapter4.ladder_case("k = 100, b = 1", (f"spring:1={factor:g}",))
    fit = chapter4.identify(case, "0.01")
    assert fit.dominant_orders[0] == pytest.approx(order, abs=1e-9)
    assert chapter4.REFERENCE[f"ladder spring:1={factor:g} @0.01"]["dominant"] == [order]


def test_comparison_of_methods_on_a_reference_case():
    fits = chapter4.compare(chapter4.tree_case(("spring:1:1=0.1",)))
    assert set(fits) == {"ours", "levy", "vinagre", "minimax", "integer"}
    assert fits["ours"].J == pytest.approx(1.3219, abs=5e-4)
    assert fits["ours"].dominant_order == pytest.approx(2 / 3)
    for fit in fits.values():
        assert np.isfinite(fit.J) and fit.J >= 0
    check = chapter4.extended_check(chapter4.tree_case(("spring:1:1=0.1",)), fits["minimax"])
    assert np.isfinite(check["error"])


def test_comparison_cases_are_distinct_and_cover_chapter_4():
    cases = chapter4.comparison_cases()
    assert len(cases) == len(set(cases)) == 2 + 2 + 4 + 3 + 2 * len(chapter4.FACTORS) - 2
    assert chapter4.resolution_case() in cases


def test_band_width_power_law():
    fit = chapter3.band_width_fit(100, 2.0, 1.0)
    assert fit["width"].shape == (100,) and np.all(np.diff(fit["width"]) > 0)
    # the dissertation reports c ≈ 1.07, p ≈ 0.41
    assert fit["c"] == pytest.approx(1.07, abs=0.03)
    assert fit["p"] == pytest.approx(0.41, abs=0.01)
    assert 0 < fit["r2"] < 1


# ------------------------------------------------------------------- time-domain machinery


def test_root_motion_run_healthy_tree_follows_the_half_order_model():
    run = chapter3.root_motion_run(TreeSpec(7, 2.0, 1.0), 1.0, t_end=10.0, dt=0.005)
    _, disp = root_acceleration_test_input(run.t)
    np.testing.assert_allclose(run.root, disp)
    assert run.gain == pytest.approx(np.sqrt(2.0))
    assert run.rms_error < 0.01 and run.tree.max() > 1.1     # overshoot, model within 1 cm
    heavy = chapter3.root_motion_run(TreeSpec(7, 2.0, 1.0, [0.0] + [0.05] * 6), 1.0,
                                     t_end=10.0, dt=0.005)
    assert heavy.rms_error > 10 * run.rms_error


def test_infinite_and_finite_tree_admittances():
    s = 1j * np.logspace(-3, 3, 31)
    y_inf = np.sqrt(2.0 * s)
    np.testing.assert_allclose(chapter3.infinite_tree_admittance(s, 2.0, 1.0), y_inf, rtol=1e-12)
    removed = chapter3.infinite_tree_admittance(s, 2.0, 1.0, spring_factor=0.0)
    np.testing.assert_allclose(removed, s * y_inf / (s + y_inf), rtol=1e-12)
    y = chapter5.finite_tree_admittance(2.0 + 0 * s, 1.0 * s, 6)
    np.testing.assert_allclose(1 / y, tree_compliance(TreeSpec(6), s.imag), rtol=1e-12)


def test_sine_run_matches_magnitude_and_phase_at_the_drive_frequency():
    spec = TreeSpec(5, 1.0, 1.0)
    omega = np.pi / 2
    g = complex(tree_compliance(spec, np.array([omega]))[0])
    q = float(chapter5.local_order(np.array([g]))[0])
    run = chapter5.sine_run(tree_network(spec), g, omega, (q,), periods=6,
                            samples_per_period=400)
    assert run.gains[q] == pytest.approx(1 / (abs(g) * omega**q))
    assert run.rms_errors(detrend=True)[q] < 0.02


# ------------------------------------------------------------------------------ the report

QUICK_PARTS = ["ch3-bode", "ch3-band", "ch3-infinite", "ch4-tree", "ch5-tree"]


@pytest.mark.slow
def test_report_subset_writes_every_figure(tmp_path):
    result = run_report(tmp_path, QUICK_PARTS, Progress(enabled=False))
    report = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert result["figures"]
    for name in QUICK_PARTS:
        meta = json.loads((tmp_path / "parts" / f"{name}.json").read_text(encoding="utf-8"))
        assert meta["figures"], name
        for fig in meta["figures"]:
            path = tmp_path / fig["file"]
            assert path.stat().st_size > 1000
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert fig["caption"] and fig["caption"] in report
            assert fig["file"] in report
        assert f"--only {name}" in report
    assert "Not generated yet" in report
    # the ch4-tree table carries the reference numbers from the same code path
    tree = json.loads((tmp_path / "parts" / "ch4-tree.json").read_text(encoding="utf-8"))
    assert tree["numbers"]["factors"]["tree spring:1:1=0.1"]["J"] == pytest.approx(1.3219,
                                                                                     abs=5e-4)
    assert "0.3951" in report and "1.3219" in report and "0.912" in report
    # regenerating one part keeps the others
    before = {p.name for p in PARTS if (tmp_path / "parts" / f"{p.name}.md").exists()}
    run_report(tmp_path, ["ch3-band"], Progress(enabled=False))
    assert before <= {p.name for p in PARTS if (tmp_path / "parts" / f"{p.name}.md").exists()}
    assert "Tree Bode plot" in (tmp_path / "report.md").read_text(encoding="utf-8")


def _fracmon(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fracmon_ros.cli", "paper", *args],
                          capture_output=True, text=True, timeout=120)


def test_parts_are_registered_in_report_order():
    assert part_names() == [
        "ch3-bode", "ch3-band", "ch3-time", "ch3-damage", "ch3-infinite", "ch3-progression",
        "ch4-ladder", "ch4-tree", "ch4-shares", "ch4-resolution", "ch4-comparison",
        "ch5-ladder", "ch5-tree", "ch7-order-spectrum", "ch7-localization", "ch7-roc"]
    assert [p.chapter for p in PARTS] == ["3"] * 6 + ["4"] * 5 + ["5"] * 2 + ["7"] * 3
    assert all(p.build.__name__ == "part_" + p.name.split("-", 1)[1].replace("-", "_")
               for p in PARTS)


def test_order_spectrum_part_shows_the_band_narrowing_with_depth(tmp_path):
    run_report(tmp_path, ["ch7-order-spectrum"], Progress(enabled=False))
    meta = json.loads((tmp_path / "parts" / "ch7-order-spectrum.json").read_text("utf-8"))
    rows = {r[0]: r for r in meta["numbers"]["order_spectrum"]}
    assert rows["healthy"][4] == 0
    # damage at the input moves the order over most of the band, deeper damage over less
    assert rows["k₁,₁ × 0.1"][4] > rows["k₃,₁ × 0.1"][4] > rows["k₆,₁ × 0.1"][4] > 0
    assert (tmp_path / "figures" / "ch7-order-spectrum-spectrum.png").stat().st_size > 10_000


def test_localization_trials_find_the_true_component():
    from fracmon_ros.paper.chapter7 import localization_trials
    result = localization_trials(["spring:2:1", "damper:4:8"], [0.3], trials=5, seed=1)
    for row in result:
        assert row["top3"] == 1.0
        assert row["median_factor_error"] < 0.2


@pytest.mark.slow
def test_cli_list_and_errors(tmp_path):
    proc = _fracmon("--list")
    assert proc.returncode == 0, proc.stderr
    listed = [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]
    assert listed == part_names()
    for name in ("ch3-bode", "ch3-time", "ch3-damage", "ch3-infinite", "ch4-ladder", "ch4-tree",
                 "ch4-shares", "ch4-resolution", "ch4-comparison", "ch5-ladder", "ch5-tree"):
        assert name in listed
    proc = _fracmon()
    assert proc.returncode == 2 and "--out" in proc.stderr
    proc = _fracmon("--out", str(tmp_path), "--only", "ch9-nothing")
    assert proc.returncode == 2 and "unknown part" in proc.stderr


@pytest.mark.slow
def test_cli_progress_for_one_part(tmp_path):
    proc = _fracmon("--out", str(tmp_path), "--only", "ch3-band")
    assert proc.returncode == 0, proc.stderr
    assert "[ 1/1] ch3-band" in proc.stderr and "done in" in proc.stderr
    assert (tmp_path / "report.md").exists()
    assert (tmp_path / "figures" / "ch3-band-width.png").stat().st_size > 1000
