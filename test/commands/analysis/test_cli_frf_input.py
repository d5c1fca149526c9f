"""``fracmon identify --frf``: input as people have it (Hz, coherence, fractions), values the fit
cannot use refused in one line, and the chosen structure reported."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fracmon_ros.cli import main
from fracmon_ros.core.identification.frf_fit import identify_frf

W = np.logspace(-0.8, 1.6, 25)
G = 1.0 / ((1j * W) ** 0.5 + 1.0)


def write(path: Path, header: str, rows: list[str]) -> str:
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return str(path)


def rows(w: np.ndarray, g: np.ndarray, extra: list[str] | None = None) -> list[str]:
    tail = extra or [""] * w.size
    return [f"{float(a)!r},{float(b.real)!r},{float(b.imag)!r}{t}"
            for a, b, t in zip(w, g, tail, strict=True)]


def run_json(capsys, *args: str) -> dict:
    assert main(["identify", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def error_line(capsys, *args: str) -> str:
    assert main(["identify", *args]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and captured.out == "", captured.err
    return lines[0]


def test_hertz_header_gives_the_same_fit_as_omega(tmp_path, capsys):
    f_hz = W / (2 * math.pi)
    omega = run_json(capsys, "--frf", write(tmp_path / "w.csv", "omega,real,imag", rows(W, G)))
    hertz = run_json(capsys, "--frf", write(tmp_path / "f.csv", "frequency_hz,real,imag",
                                            rows(f_hz, G)))
    assert hertz["frequencies"] == pytest.approx(W, rel=1e-14)
    assert hertz["orders"] == omega["orders"] == pytest.approx([0.0, 0.5])
    assert hertz["J"] < 1e-6 and omega["J"] < 1e-6


def test_json_names_the_chosen_structure_and_the_runners_up(tmp_path, capsys):
    out = run_json(capsys, "--frf", write(tmp_path / "w.csv", "omega,real,imag", rows(W, G)))
    structure = out["structure"]
    assert structure["chosen"]["numerator_orders"] == [0.0]
    assert len(structure["candidates"]) == 5
    assert all({"numerator_orders", "J", "terms", "bic"} <= c.keys()
               for c in structure["candidates"])
    assert out["down_weighted"] == []
    # a given numerator is the plain fit: no structure chosen, nothing re-weighted
    fixed = run_json(capsys, "--frf", write(tmp_path / "w.csv", "omega,real,imag", rows(W, G)),
                     "--numerator-orders", "0")
    assert "structure" not in fixed and "down_weighted" not in fixed


def test_fractions_in_numerator_orders_and_resolution(tmp_path, capsys):
    csv = write(tmp_path / "w.csv", "omega,real,imag", rows(W, G))
    frac = run_json(capsys, "--frf", csv, "--numerator-orders", "0,1/2,1")
    dec = run_json(capsys, "--frf", csv, "--numerator-orders", "0,0.5,1")
    assert frac["numerator_orders"] == dec["numerator_orders"] == [0.0, 0.5, 1.0]
    sixth = run_json(capsys, "--frf", csv, "--resolution", "1/6", "--numerator-orders", "0")
    rounded = run_json(capsys, "--frf", csv, "--resolution", "0.1666666667",
                       "--numerator-orders", "0")
    assert rounded["grid"] == sixth["grid"] and rounded["J"] == sixth["J"]
    assert "resolution 0.16667 does not divide" in error_line(
        capsys, "--frf", csv, "--resolution", "0.16667")
    assert "--numerator-orders '0,x': not a comma-separated list" in error_line(
        capsys, "--frf", csv, "--numerator-orders", "0,x")


def test_coherence_column_weights_lines(tmp_path, capsys):
    g = G.copy()
    g[::5] *= 1.5                                       # corrupted lines, coherence 0.05
    coherence = [",0.05" if i % 5 == 0 else ",0.99" for i in range(W.size)]
    out = run_json(capsys, "--frf", write(tmp_path / "c.csv", "omega,real,imag,coherence",
                                          rows(W, g, coherence)))
    plain = identify_frf(W, g)
    assert out["orders"] == pytest.approx([0.0, 0.5])
    true = 1.0 / ((1j * W) ** 0.5 + 1.0)
    fit_err = np.abs(np.array(out["coefficients"]) - [1.0, 1.0]).max()
    assert fit_err < 0.01, out["coefficients"]
    assert np.max(np.abs(plain.evaluate(W) - true) / np.abs(true)) > 0  # sanity: same data
    assert "coherence 1.5 must lie in [0, 1]" in error_line(
        capsys, "--frf", write(tmp_path / "d.csv", "omega,real,imag,coherence",
                               rows(W[:1], G[:1], [",1.5"])))


@pytest.mark.parametrize("row, message", [
    ("0.501187,1e308,1e308", "response magnitude 1e+308 is outside [1e-150, 1e+150]"),
    ("0.501187,1e200,-1", "response magnitude 1e+200 is outside"),
    ("0.501187,1e-320,-1e-320", "response magnitude 9.99989e-321 is outside"),
    ("1e300,1,-1", "frequency 1e+300 rad/s is outside"),
    ("1e40,1,-1", "frequencies span 41 decades"),
    ("0.501187,1e120,-1", "response magnitudes span 121 decades"),
])
def test_extreme_finite_values_are_one_line(tmp_path, capsys, row, message):
    lines = rows(W[1:], G[1:])
    csv = write(tmp_path / "x.csv", "omega,real,imag", lines[:3] + [row] + lines[3:])
    text = error_line(capsys, "--frf", csv)
    assert text.startswith(f"fracmon identify: error: {csv}:5: ") and message in text, text
