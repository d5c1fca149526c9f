"""Large-network limits (Leyden 2018, ch. 5) and the width of the tree's half-order band (ch. 3).

Ladder.  With node mass ``m``, branch ``Y1`` between neighbours and ``Y2`` to the reference, the
dissertation's implicit operator for the large ladder is

    Y_eq = ½ ( m s² + 2Y1 + Y2 + ((m s² + 2Y1 + Y2)² − 4 Y1²)^½ ),                         (5.1)

the root of ``Y² − (a + 2Y1) Y + Y1² = 0`` with ``a = m s² + Y2``.  It counts a ``Y1`` branch from
the input node itself: the input admittance of this package's ladder (spring ``p`` joins vehicle
``p`` and ``p+1``, nothing before vehicle 1), the fixed point of ``Y = a + Y1 Y/(Y1 + Y)``, is
``Y_eq − Y1`` — see :func:`ladder_input_admittance_limit`.

Tree.  The infinite tree with branches ``Y1`` (upper) and ``Y2`` (lower) and node mass ``m`` is the
fixed point of ``Y = m s² + Y1 Y/(Y1 + Y) + Y2 Y/(Y2 + Y)``, a cubic

    Y³ − a Y² − (a (Y1 + Y2) + Y1 Y2) Y − a Y1 Y2 = 0,   a = m s²,                           (5.2)

which without mass reduces to ``Y_eq = (Y1 Y2)^½``.  Of the three roots we take the one a deep
finite tree converges to (checked against the recursion in the tests).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.networks.admittance import series

__all__ = ["ladder_limit_admittance", "ladder_input_admittance_limit", "tree_limit_admittance",
           "half_order_band", "half_order_band_widths", "tree_compliances_up_to"]


def ladder_limit_admittance(s: np.ndarray, y1: np.ndarray | complex, y2: np.ndarray | complex,
                            mass: float = 0.0) -> np.ndarray:
    """The large ladder's operator ``Y_eq``, eq. (5.1) (Leyden 2018, ch. 5).

    Parameters
    ----------
    s
        Laplace variable (e.g. ``jω``).
    y1, y2
        Branch admittances: ``Y1`` between neighbours and ``Y2`` to the reference.
    mass
        Node mass ``m`` (kg).

    Returns
    -------
    ndarray of complex
        ``Y_eq`` at ``s``.

    Notes
    -----
    ``Y_eq = ½ (a + 2Y1 + ((a + 2Y1)² − 4 Y1²)^½)``, ``a = m s² + Y2``, with the sign of the
    root that makes ``Y_eq`` the passive branch (``Re Y_eq ≥ 0`` for ``s = jω``).
    """
    s = np.asarray(s, dtype=complex)
    a = mass * s**2 + y2
    t = a + 2 * y1
    root = np.sqrt(t * t - 4 * np.asarray(y1) ** 2)
    # pick the sign of the root that makes Y_eq the larger (passive) solution
    root = np.where(np.real(np.conj(t) * root) < 0, -root, root)
    return 0.5 * (t + root)


def ladder_input_admittance_limit(s: np.ndarray, y1: np.ndarray | complex,
                                  y2: np.ndarray | complex, mass: float = 0.0) -> np.ndarray:
    """Input admittance of a semi-infinite ladder of this package's layout: ``Y_eq − Y1``.

    Parameters
    ----------
    s
        Laplace variable (e.g. ``jω``).
    y1, y2
        Branch admittances: ``Y1`` between neighbours and ``Y2`` to the reference.
    mass
        Node mass ``m`` (kg).

    Returns
    -------
    ndarray of complex
        ``Y_eq − Y1``, the fixed point of ``Y = a + Y1 Y/(Y1 + Y)`` (module docstring).
    """
    return ladder_limit_admittance(s, y1, y2, mass) - y1


def tree_limit_admittance(s: np.ndarray, y1: np.ndarray | complex, y2: np.ndarray | complex,
                          mass: float = 0.0) -> np.ndarray:
    """The infinite tree's input admittance: ``(Y1 Y2)^½`` without mass, root of (5.2) with.

    Parameters
    ----------
    s
        Laplace variable (e.g. ``jω``).
    y1, y2
        Upper and lower branch admittances.
    mass
        Node mass ``m`` (kg).

    Returns
    -------
    ndarray of complex
        ``Y_eq`` at ``s`` (at least 1-D).

    Notes
    -----
    With mass, among the roots of the cubic (5.2) (Leyden 2018, ch. 5) we choose the one
    closest to the admittance of a deep finite tree, computed by iterating the fixed-point map
    ``Y = m s² + Y1 Y/(Y1 + Y) + Y2 Y/(Y2 + Y)`` 200 times from ``(Y1 Y2)^½``.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    y1 = np.broadcast_to(np.asarray(y1, dtype=complex), s.shape)
    y2 = np.broadcast_to(np.asarray(y2, dtype=complex), s.shape)
    massless = np.sqrt(y1 * y2)
    massless = np.where(np.real(massless) < 0, -massless, massless)
    if mass == 0:
        return massless
    a = mass * s**2
    deep = massless.copy()
    for _ in range(200):
        deep = a + series(y1, deep) + series(y2, deep)
    out = np.empty(s.shape, dtype=complex)
    for i in range(s.size):
        coeffs = [1.0, -a[i], -(a[i] * (y1[i] + y2[i]) + y1[i] * y2[i]), -a[i] * y1[i] * y2[i]]
        roots = np.roots(coeffs)
        out[i] = roots[np.argmin(np.abs(roots - deep[i]))]
    return out


def _widest_run(mask: np.ndarray) -> tuple[int, int]:
    """Start and end (inclusive) indices of the longest run of True in ``mask`` (−1, −1 if none)."""
    best = (-1, -1)
    start = None
    for i, flag in enumerate(np.append(mask, False)):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            if i - 1 - start > best[1] - best[0] or best[0] < 0:
                best = (start, i - 1)
            start = None
    return best


def half_order_band(phase_deg: np.ndarray, log_w: np.ndarray,
                    tolerance_deg: float = 2.5) -> tuple[float, float]:
    """Edges of the widest band where the phase stays within ``±tolerance`` of −45°.

    Parameters
    ----------
    phase_deg
        Phase of the compliance (degrees) on the grid ``log_w``.
    log_w
        log10 of the angular frequencies (rad/s), increasing.
    tolerance_deg
        Half-width of the accepted phase band (degrees).

    Returns
    -------
    tuple of float
        ``(low, high)`` edges (log10 rad/s), interpolated linearly between the grid points where
        the phase crosses −45° ± tolerance; NaN, NaN when no point is inside.
    """
    inside = np.abs(phase_deg + 45.0) <= tolerance_deg
    i0, i1 = _widest_run(inside)
    if i0 < 0:
        return float("nan"), float("nan")

    def edge(i_in: int, i_out: int) -> float:
        if i_out < 0 or i_out >= phase_deg.size:
            return float(log_w[i_in])
        p_in, p_out = phase_deg[i_in], phase_deg[i_out]
        target = -45.0 + np.sign(p_out + 45.0) * tolerance_deg
        frac = (target - p_in) / (p_out - p_in)
        return float(log_w[i_in] + frac * (log_w[i_out] - log_w[i_in]))

    return edge(i0, i0 - 1), edge(i1, i1 + 1)


def half_order_band_widths(max_layers: int = 100, k: float = 2.0, b: float = 1.0,
                           tolerance_deg: float = 2.5, decades: tuple[float, float] | None = None,
                           points_per_decade: int = 200) -> dict[str, np.ndarray]:
    """Width in decades of the half-order band of trees with 1 … ``max_layers`` layers.

    Parameters
    ----------
    max_layers
        The largest tree, ≥ 1.
    k, b
        Nominal spring and damper constants.
    tolerance_deg
        Phase band, as in :func:`half_order_band`.
    decades
        The frequency range (log10 rad/s); None: centred on ``log10(k/b)``, wide enough for
        ``max_layers``.
    points_per_decade
        Grid density.

    Returns
    -------
    dict of str to ndarray
        ``layers``, ``low``, ``high`` (band edges, log10 rad/s) and ``width`` (decades).

    Raises
    ------
    ConfigurationError
        ``max_layers < 1``.

    Notes
    -----
    One sweep of the recursion ``G_n = f(G_{n−1})`` (eq. 3.1 of :mod:`.tree`, Leyden 2018,
    ch. 3) gives every tree size at once.
    """
    if max_layers < 1:
        raise ConfigurationError(f"max_layers = {max_layers} must be ≥ 1")
    centre = np.log10(k / b)
    if decades is None:
        half = 3.0 + 0.35 * max_layers  # the band grows ~n·log10(2)/2 each side; keep margin
        decades = (centre - half, centre + half)
    log_w = np.linspace(decades[0], decades[1],
                        int((decades[1] - decades[0]) * points_per_decade) + 1)
    layers = np.arange(1, max_layers + 1)
    low = np.empty(max_layers)
    high = np.empty(max_layers)
    for n, g in enumerate(tree_compliances_up_to(max_layers, k, b, 10**log_w), start=1):
        low[n - 1], high[n - 1] = half_order_band(np.degrees(np.angle(g)), log_w, tolerance_deg)
    return {"layers": layers, "low": low, "high": high, "width": high - low}


def tree_compliances_up_to(max_layers: int, k: float, b: float,
                           w: np.ndarray) -> Iterator[np.ndarray]:
    """``G_n(jω)`` of the massless healthy tree for n = 1 … max_layers (eq. 3.1).

    Parameters
    ----------
    max_layers
        The largest tree.
    k, b
        Nominal spring and damper constants.
    w
        Angular frequencies (rad/s).

    Yields
    ------
    ndarray of complex
        ``G_1``, ``G_2``, … ``G_max_layers`` at ``w``.
    """
    s = 1j * np.asarray(w, dtype=float)
    g = 1.0 / (k + b * s)
    yield g
    for _ in range(max_layers - 1):
        g = 1.0 / (1.0 / (1.0 / k + g) + 1.0 / (1.0 / (b * s) + g))
        yield g
