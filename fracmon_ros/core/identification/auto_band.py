"""Automatic band: the window of excited lines in which the dominant order is most clearly resolved.

The dissertation (Leyden 2018, §7.2.1) suggests looking for the frequency window where one order
dominates most clearly.  We make that an outer search: every contiguous window of the *excited*
lines with at least ``min_lines`` lines spanning at least ``min_decades`` decades (edges on every
``edge_step``-th line) is fitted with the grid model, and scored by the dominant share's margin
over the runner-up, less the fit's cost per line:

    score = (share₁ − share₂) − penalty · J / n_lines,                                      (1)

``share₁ ≥ share₂`` the two largest coefficient shares and ``J`` eq. (4.2) of the fit.  A margin
near 1 means one order carries nearly all the weight; the cost term keeps a window whose model
fits badly from winning on a spurious share.  Windows whose score is within ``tie_tolerance`` of
the best are tied; among them the widest (then the lowest ``J`` per line) wins, so the band is
narrowed only when that resolves the order better.

Only lines flagged excited (``excited`` mask, or coherence ≥ ``min_coherence``) are ever used, so
the chosen band never reaches outside the excited lines.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass, field

import numpy as np

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.identification.fit import FitResult, fit_fractional_model

__all__ = ["BandChoice", "WindowScore", "choose_band", "band_search", "band_windows"]


@dataclass(frozen=True)
class WindowScore:
    """One evaluated window: line indices ``[start, stop)`` into the excited lines.

    Attributes
    ----------
    start, stop
        The window's lines ``[start, stop)`` among the excited lines, sorted by frequency.
    low, high
        Its first and last frequency (rad/s).
    margin
        ``share₁ − share₂`` of its fit.
    j_per_line
        ``J / n_lines`` of its fit.
    score
        Eq. (1) of the module docstring.
    dominant_order
        Dominant order of its fit.
    """

    start: int
    stop: int
    low: float
    high: float
    margin: float
    j_per_line: float
    score: float
    dominant_order: float

    def as_dict(self) -> dict:
        """Plain JSON-serialisable summary.

        Returns
        -------
        dict
            Every field by name.
        """
        return {"start": self.start, "stop": self.stop, "low": self.low, "high": self.high,
                "margin": self.margin, "j_per_line": self.j_per_line, "score": self.score,
                "dominant_order": self.dominant_order}


@dataclass
class BandChoice:
    """The chosen band, its fit and every window evaluated.

    Attributes
    ----------
    low, high
        The band's first and last line (rad/s).
    indices
        Indices of the chosen lines into the frequencies given to :func:`choose_band`.
    fit
        The fit on the chosen lines.
    best
        The chosen window's score.
    windows
        Every window evaluated, in the order fitted.
    """

    low: float
    high: float
    indices: np.ndarray
    """Indices of the chosen lines into the frequencies given to :func:`choose_band`."""
    fit: FitResult
    best: WindowScore
    windows: list[WindowScore] = field(default_factory=list)

    @property
    def frequencies(self) -> np.ndarray:
        """The chosen lines (rad/s), as fitted."""
        return self.fit.frequencies

    def as_dict(self) -> dict:
        """Plain JSON-serialisable summary.

        Returns
        -------
        dict
            The band, its lines, the best window's margin, score and cost per line, the fit's
            dominant and mean orders, and the number of windows evaluated.
        """
        return {"band_low": self.low, "band_high": self.high, "lines": int(self.indices.size),
                "indices": self.indices.tolist(), "margin": self.best.margin,
                "score": self.best.score, "j_per_line": self.best.j_per_line,
                "dominant_order": self.fit.dominant_order,
                "dominant_orders": self.fit.dominant_orders, "mean_order": self.fit.mean_order,
                "windows_evaluated": len(self.windows)}


def band_windows(w: np.ndarray, min_lines: int = 8, min_decades: float = 1.0,
                 edge_step: int = 1) -> list[tuple[int, int]]:
    """Contiguous windows ``[start, stop)`` of the sorted lines ``w`` that are at least
    ``min_lines`` long and span at least ``min_decades`` (the full band always included).

    Parameters
    ----------
    w
        The lines, sorted (rad/s).
    min_lines
        Shortest window (lines, ≥ 2).
    min_decades
        Least span ``log10(w[stop−1]) − log10(w[start])``.
    edge_step
        Starts on every ``edge_step``-th line from the first, stops from the last (≥ 1).

    Returns
    -------
    list of tuple of int
        ``(start, stop)`` pairs; ``(0, len(w))`` always among them.

    Raises
    ------
    InputDataError
        Fewer than two lines.
    ConfigurationError
        ``min_lines`` below 2 or ``edge_step`` below 1.
    """
    n = w.size
    if n < 2:
        raise InputDataError("need at least two lines")
    if min_lines < 2 or edge_step < 1:
        raise ConfigurationError(f"min_lines {min_lines} must be ≥ 2 and edge_step {edge_step} ≥ 1")
    span = np.log10(w)
    out = []
    starts = list(range(0, n, edge_step))
    stops = sorted(set(range(n, 0, -edge_step)))
    for a in starts:
        for b in stops:
            if b - a >= min_lines and span[b - 1] - span[a] >= min_decades - 1e-9:
                out.append((a, b))
    if (0, n) not in out:
        out.append((0, n))  # the full band is always a candidate (even if narrow)
    return out


def choose_band(w: np.ndarray, g: np.ndarray, **options) -> BandChoice:
    """Pick the band by score (1) of the module docstring.

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.
    **options
        Those of :func:`band_search`: ``excited``, ``coherence``, ``min_coherence``,
        ``min_lines``, ``min_decades``, ``edge_step``, ``penalty``, ``tie_tolerance``, ``fit``.

    Returns
    -------
    BandChoice
        The widest window among those tied for the best score (then the lowest ``J`` per
        line).

    Raises
    ------
    InputDataError
        Frequencies and response (or the flags, coherences) of different shapes, or fewer
        than two usable excited lines.
    ConfigurationError
        ``min_lines`` below 2 or ``edge_step`` below 1.
    """
    search = band_search(w, g, **options)
    while True:
        try:
            next(search)
        except StopIteration as done:
            return done.value


def band_search(w: np.ndarray, g: np.ndarray, excited: np.ndarray | None = None,
                coherence: np.ndarray | None = None, min_coherence: float = 0.5,
                min_lines: int = 8, min_decades: float = 1.0, edge_step: int = 2,
                penalty: float = 1.0, tie_tolerance: float = 0.005,
                fit: Callable[[np.ndarray, np.ndarray], FitResult] | None = None
                ) -> Generator[None, None, BandChoice]:
    """:func:`choose_band` one window fit at a time.

    A consumer that must stay responsive (the identifier) spreads the search over its
    estimates with it.

    Parameters
    ----------
    w, g
        Frequencies (rad/s) and frequency response.
    excited
        One flag per line: the excited lines (None: all).
    coherence, min_coherence
        One coherence per line, and the least a line needs to be used (None: not checked).
    min_lines, min_decades
        Shortest window, in lines and in decades.
    edge_step
        Window edges on every ``edge_step``-th line (2: every other line — about a quarter of
        the fits of ``edge_step=1``).
    penalty
        Weight of the cost per line in the score (1).
    tie_tolerance
        Windows within this of the best score are tied (the widest wins).
    fit
        ``fit(w, g) -> FitResult``; default :func:`fit_fractional_model` with its defaults.

    Yields
    ------
    None
        After each window fit; the generator's return value (``StopIteration.value``) is the
        :class:`BandChoice`.  The checks below run at the first ``next``.

    Raises
    ------
    InputDataError
        Frequencies and response (or the flags, coherences) of different shapes, or fewer
        than two usable excited lines.
    ConfigurationError
        ``min_lines`` below 2 or ``edge_step`` below 1.

    Notes
    -----
    Eq. (1) of the module docstring, ``score = (share₁ − share₂) − penalty · J / n_lines``,
    over every window of :func:`band_windows` of the usable excited lines (flagged, coherent
    enough, finite and non-zero), after Leyden 2018, §7.2.1.
    """
    w = np.asarray(w, dtype=float)
    g = np.asarray(g, dtype=complex)
    if w.ndim != 1 or w.shape != g.shape:
        raise InputDataError("frequencies and response must be 1-D and the same length")
    mask = np.ones(w.shape, bool) if excited is None else np.asarray(excited, bool)
    if mask.shape != w.shape:
        raise InputDataError("excited must be one flag per line")
    if coherence is not None:
        coh = np.asarray(coherence, float)
        if coh.shape != w.shape:
            raise InputDataError("coherence must be one value per line")
        mask = mask & (coh >= min_coherence)
    mask = mask & np.isfinite(g) & (g != 0)
    idx = np.flatnonzero(mask)
    if idx.size < 2:
        raise InputDataError("fewer than two excited lines: no band to choose")
    idx = idx[np.argsort(w[idx])]
    we, ge = w[idx], g[idx]
    fitter = fit or fit_fractional_model
    scored: list[tuple[WindowScore, FitResult]] = []
    for a, b in band_windows(we, min(min_lines, we.size), min_decades, edge_step):
        f = fitter(we[a:b], ge[a:b])
        shares = np.sort(f.shares)[::-1]
        margin = float(shares[0] - (shares[1] if shares.size > 1 else 0.0))
        jpl = float(f.J / (b - a))
        scored.append((WindowScore(a, b, float(we[a]), float(we[b - 1]), margin, jpl,
                                   margin - penalty * jpl, float(f.dominant_order)), f))
        yield
    top = max(s.score for s, _ in scored)
    tied = [(s, f) for s, f in scored if s.score >= top - tie_tolerance]
    best, best_fit = min(tied, key=lambda t: (-(t[0].stop - t[0].start), t[0].j_per_line))
    return BandChoice(best.low, best.high, idx[best.start:best.stop], best_fit, best,
                      [s for s, _ in scored])
