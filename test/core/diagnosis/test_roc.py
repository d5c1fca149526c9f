"""``roc_table`` and ``fracmon roc``: structure, monotone trends, files."""

import json

import numpy as np
import pytest

from fracmon_ros.cli import main
from fracmon_ros.core.diagnosis.roc import roc_table
from fracmon_ros.figures.roc import plot_roc


@pytest.fixture(scope="module")
def small_table():
    return roc_table(snr_db=(20.0, 60.0), factors=(0.99, 0.5), trials=12, n_boot=20, rng=1)


@pytest.mark.slow
def test_table_rows_and_trends(small_table):
    t = small_table
    assert t.snrs() == [20.0, 60.0]
    assert t.components() == ["spring:1:1", "damper:1:1"]
    assert len(t.rows) == 2 * (1 + 2 * 2)
    for snr in t.snrs():
        assert t.false_alarm(snr).detection_within_two == 0.0
    for comp in t.components():
        strong = [r for r in t.rows if r.component == comp and r.factor == 0.5]
        assert all(r.detection_within_two == 1.0 for r in strong)
        weak = {r.snr_db: r for r in t.rows if r.component == comp and r.factor == 0.99}
        # a 1 % change is harder to see in more noise
        assert weak[20.0].detection <= weak[60.0].detection
    lows = {r.snr_db: r.line_std for r in t.rows}
    assert lows[20.0] == pytest.approx(100 * lows[60.0])
    for r in t.rows:
        assert r.detection <= r.detection_within_two
        assert set(r.by_statistic) == {"dominant", "mean", "continuous"}


@pytest.mark.slow
def test_markdown_json_and_figure(small_table, tmp_path):
    md = small_table.to_markdown()
    assert "**spring:1:1**" in md and "| ×0.5 |" in md and "false alarm" in md
    json.dumps(small_table.as_dict())
    png = plot_roc(small_table, tmp_path / "roc.png")
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_errors():
    with pytest.raises(ValueError, match="factor"):
        roc_table(factors=(1.0,), trials=1)
    with pytest.raises(ValueError, match="trials"):
        roc_table(trials=0)


@pytest.mark.slow
def test_cli_roc_writes_files(tmp_path, capsys):
    out = tmp_path / "roc"
    assert main(["roc", "--snr", "40", "--factors", "0.5", "--trials", "3", "--n-boot", "10",
                 "--out", str(out), "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {r["component"] for r in data["rows"]} == {"healthy", "spring:1:1", "damper:1:1"}
    assert (out / "roc.png").stat().st_size > 0
    assert "detection within two" in (out / "roc.md").read_text()
    assert json.loads((out / "roc.json").read_text())["settings"]["trials"] == 3
    assert main(["roc", "--damage", "spring:1:1=0.5", "--trials", "1"]) == 2
    assert main(["roc", "--components", "spring:9:1", "--trials", "1"]) == 2
    assert np.isfinite(data["rows"][0]["line_std"])
