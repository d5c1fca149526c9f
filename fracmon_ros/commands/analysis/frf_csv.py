"""Reading a measured frequency response from a CSV file (``fracmon identify --frf FILE``).

The format: a header line naming the columns ``omega,real,imag`` or ``frequency_hz,real,imag``
(any order), optionally a fourth column ``coherence`` (γ², in [0, 1]; it weights the lines),
then one line per frequency: ω in rad/s (or f in Hz, ω = 2πf) and the real and imaginary parts
of the complex response X/F there (m/N for a compliance).  Lines starting with ``#`` and blank
lines are skipped; a UTF-8 byte-order mark (spreadsheet exports) is dropped.  Every defect is a
:class:`~fracmon_ros.errors.UsageError` of one line, ``FILE:LINE: what`` — also finite values
the fit cannot use (``1e308``, ``1e-320``, a band of 300 decades:
:func:`~fracmon_ros.core.identification.fit.value_range_problem`), and a file beyond the limits
of :mod:`fracmon_ros.limits` (:data:`~fracmon_ros.limits.CSV_MAX_BYTES`,
:data:`~fracmon_ros.limits.CSV_MAX_LINES`, :data:`~fracmon_ros.limits.READ_SECONDS`), found
before it is read whole.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from fracmon_ros.core.identification.fit import value_range_problem

from ...errors import UsageError
from ...limits import CSV_MAX_BYTES, CSV_MAX_LINES, Deadline, read_text

__all__ = ["COLUMNS", "FREQUENCY_COLUMNS", "FrfData", "read_frf_csv"]

COLUMNS = ("omega", "real", "imag")
FREQUENCY_COLUMNS = {"omega": 1.0, "frequency_hz": 2 * math.pi}
"""Accepted frequency columns and the factor to rad/s."""
COHERENCE = "coherence"


class FrfData(NamedTuple):
    """A CSV file's points in file order: ω (rad/s), the complex response, coherence or None."""

    omega: np.ndarray
    response: np.ndarray
    coherence: np.ndarray | None


def read_frf_csv(path: str | Path, unknowns: int = 0) -> FrfData:
    """The points of the CSV file at ``path``, in file order; at least ``unknowns``/2 points
    (each gives two real equations for the fit's ``unknowns`` coefficients), else the error
    names the end of the file."""
    text = read_text(path, CSV_MAX_BYTES, "CSV file", UsageError, label=f"--frf {path}")
    deadline = Deadline(path, error=UsageError)
    columns: list[str] | None = None
    omega: list[float] = []
    response: list[complex] = []
    coherence: list[float] = []
    lines: list[int] = []
    seen: dict[float, int] = {}
    number = 0
    for number, line in enumerate(io.StringIO(text, newline=None), start=1):
        if number > CSV_MAX_LINES:
            raise UsageError(f"{path}: more than {CSV_MAX_LINES} lines, the limit of a CSV file")
        if number % 4096 == 0:
            deadline.check()
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        where = f"{path}:{number}"
        if columns is None:
            columns = _header(fields, where)
            continue
        if len(fields) != len(columns):
            raise UsageError(f"{where}: {len(fields)} values, expected {len(columns)} "
                             f"({','.join(columns)})")
        row = dict(zip(columns, (_number(f, name, where)
                                 for f, name in zip(fields, columns, strict=True)), strict=True))
        unit = next(c for c in columns if c in FREQUENCY_COLUMNS)
        w, g = row[unit] * FREQUENCY_COLUMNS[unit], complex(row["real"], row["imag"])
        if w <= 0:
            raise UsageError(f"{where}: {unit} {row[unit]:g} must be positive")
        if g == 0:
            raise UsageError(f"{where}: response 0 at {unit} {row[unit]:g}; J divides by |G|")
        if w in seen:
            raise UsageError(f"{where}: {unit} {row[unit]:g} already on line {seen[w]}")
        if COHERENCE in row:
            if not 0.0 <= row[COHERENCE] <= 1.0:
                raise UsageError(f"{where}: coherence {row[COHERENCE]:g} must lie in [0, 1]")
            coherence.append(row[COHERENCE])
        seen[w] = number
        omega.append(w)
        response.append(g)
        lines.append(number)
    if columns is None:
        raise UsageError(f"{path}:{number}: no header line '{','.join(COLUMNS)}'")
    if 2 * len(omega) < unknowns:
        raise UsageError(f"{path}:{number}: end of file after {len(omega)} frequencies, which "
                         f"give {2 * len(omega)} real equations for {unknowns} coefficients; "
                         f"need {math.ceil(unknowns / 2)} frequencies or more, or a coarser "
                         "--resolution")
    w_all, g_all = np.array(omega, dtype=float), np.array(response, dtype=complex)
    problem = value_range_problem(w_all, g_all)
    if problem is not None:
        index, reason = problem
        raise UsageError(f"{path}:{lines[index]}: {reason.split(': ', 1)[1]}")
    return FrfData(w_all, g_all, np.array(coherence) if coherence else None)


def _header(fields: list[str], where: str) -> list[str]:
    names = [f.lower() for f in fields]
    units = [n for n in names if n in FREQUENCY_COLUMNS]
    wanted = [units[0] if len(units) == 1 else "omega", "real", "imag"]
    missing = [c for c in wanted if c not in names]
    extra = [n for n in names if n not in wanted and n != COHERENCE]
    if missing or extra or len(set(names)) != len(names):
        what = f"missing column(s) {', '.join(missing)}" if missing else \
            f"unexpected column(s) {', '.join(extra) or 'repeated'}"
        raise UsageError(f"{where}: header {','.join(fields)!r}: {what}; expected the header "
                         f"line '{','.join(COLUMNS)}' or 'frequency_hz,real,imag' "
                         "(optionally ',coherence')")
    return names


def _number(field: str, name: str, where: str) -> float:
    try:
        value = float(field)
    except ValueError:
        raise UsageError(f"{where}: {name} {field!r} is not a number") from None
    if not math.isfinite(value):
        raise UsageError(f"{where}: {name} is {field}; every value must be finite")
    return value
