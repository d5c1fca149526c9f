"""Reading a measured frequency response from a CSV file (``fracmon identify --frf FILE``).

The format: a header line naming the columns ``omega,real,imag`` (any order), then one line per
frequency: ω in rad/s and the real and imaginary parts of the complex response X/F there (m/N
for a compliance).  Lines starting with ``#`` and blank lines are skipped; a UTF-8 byte-order
mark (spreadsheet exports) is dropped.  Every defect is a :class:`~fracmon_ros.errors.UsageError`
of one line, ``FILE:LINE: what``; so is a file beyond the limits of :mod:`fracmon_ros.limits`
(:data:`~fracmon_ros.limits.CSV_MAX_BYTES`, :data:`~fracmon_ros.limits.CSV_MAX_LINES`,
:data:`~fracmon_ros.limits.READ_SECONDS`), found before it is read whole.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from ...errors import UsageError
from ...limits import CSV_MAX_BYTES, CSV_MAX_LINES, Deadline, read_text

__all__ = ["COLUMNS", "read_frf_csv"]

COLUMNS = ("omega", "real", "imag")


def read_frf_csv(path: str | Path, unknowns: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(ω in rad/s, complex response) of the CSV file at ``path``, in file order; at least
    ``unknowns``/2 points (each gives two real equations for the fit's ``unknowns``
    coefficients), else the error names the end of the file."""
    text = read_text(path, CSV_MAX_BYTES, "CSV file", UsageError, label=f"--frf {path}")
    deadline = Deadline(path, error=UsageError)
    columns: list[str] | None = None
    omega: list[float] = []
    response: list[complex] = []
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
        if len(fields) != len(COLUMNS):
            raise UsageError(f"{where}: {len(fields)} values, expected {len(COLUMNS)} "
                             f"({','.join(columns)})")
        row = dict(zip(columns, (_number(f, name, where)
                                 for f, name in zip(fields, columns, strict=True)), strict=True))
        w, g = row["omega"], complex(row["real"], row["imag"])
        if w <= 0:
            raise UsageError(f"{where}: omega {w:g} must be positive (rad/s)")
        if g == 0:
            raise UsageError(f"{where}: response 0 at omega {w:g}; J divides by |G|")
        if w in seen:
            raise UsageError(f"{where}: omega {w:g} already on line {seen[w]}")
        seen[w] = number
        omega.append(w)
        response.append(g)
    if columns is None:
        raise UsageError(f"{path}:{number}: no header line '{','.join(COLUMNS)}'")
    if 2 * len(omega) < unknowns:
        raise UsageError(f"{path}:{number}: end of file after {len(omega)} frequencies, which "
                         f"give {2 * len(omega)} real equations for {unknowns} coefficients; "
                         f"need {math.ceil(unknowns / 2)} frequencies or more, or a coarser "
                         "--resolution")
    return np.array(omega, dtype=float), np.array(response, dtype=complex)


def _header(fields: list[str], where: str) -> list[str]:
    names = [f.lower() for f in fields]
    missing = [c for c in COLUMNS if c not in names]
    if missing or len(names) != len(COLUMNS):
        what = f"missing column(s) {', '.join(missing)}" if missing else "unexpected columns"
        raise UsageError(f"{where}: header {','.join(fields)!r}: {what}; expected the header "
                         f"line '{','.join(COLUMNS)}'")
    return names


def _number(field: str, name: str, where: str) -> float:
    try:
        value = float(field)
    except ValueError:
        raise UsageError(f"{where}: {name} {field!r} is not a number") from None
    if not math.isfinite(value):
        raise UsageError(f"{where}: {name} is {field}; every value must be finite")
    return value
