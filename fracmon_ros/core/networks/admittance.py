"""Admittance algebra for two-terminal elements, with removed (0) and rigid (∞) elements.

In the force/displacement convention a spring is ``Y = k`` and a damper ``Y = c s``.  Elements in
parallel add their admittances; in series their compliances ``1/Y`` add:

    Y_series = Y₁ Y₂ / (Y₁ + Y₂),                                                         (1)

evaluated so that ``Y = 0`` (element removed) gives 0 and ``Y = ∞`` (rigid element, or a branch to
the immobile ground) passes the other admittance through.
"""

from __future__ import annotations

import numpy as np

from fracmon_ros.core.errors import ConfigurationError

__all__ = ["series", "element_admittance", "check_network_constants", "per_node"]


def series(y1: np.ndarray | complex, y2: np.ndarray | complex) -> np.ndarray:
    """Admittance of ``y1`` and ``y2`` in series, eq. (1), exact for 0 and ∞ entries.

    Parameters
    ----------
    y1, y2
        Admittances (broadcast against each other); 0 is a removed element, ∞ a rigid one.

    Returns
    -------
    ndarray of complex
        ``y1 y2 / (y1 + y2)``; 0 where the sum is 0, the other admittance where one is ∞.
    """
    y1, y2 = np.broadcast_arrays(np.asarray(y1, dtype=complex), np.asarray(y2, dtype=complex))
    out = np.empty(y1.shape, dtype=complex)
    inf1 = np.isinf(y1)
    inf2 = np.isinf(y2)
    finite = ~(inf1 | inf2)
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = y1[finite] + y2[finite]
        prod = y1[finite] * y2[finite]
        out[finite] = np.where(denom == 0, 0.0, prod / np.where(denom == 0, 1.0, denom))
    out[inf1 & ~inf2] = y2[inf1 & ~inf2]
    out[inf2] = y1[inf2]
    return out


def element_admittance(element: str, constant: float, s: np.ndarray) -> np.ndarray:
    """Admittance of one element at ``s``: ``k`` for a spring, ``c·s`` for a damper.

    Parameters
    ----------
    element
        ``"spring"`` or ``"damper"``.
    constant
        ``k`` (N/m) or ``c`` (N·s/m); ∞ is a rigid element.
    s
        Laplace variable (e.g. ``jω``).

    Returns
    -------
    ndarray of complex
        The admittance, shaped like ``s`` (∞ everywhere when the constant is ∞).

    Raises
    ------
    ConfigurationError
        ``element`` is neither ``"spring"`` nor ``"damper"``.
    """
    s = np.asarray(s, dtype=complex)
    if np.isinf(constant):
        return np.full(s.shape, np.inf, dtype=complex)
    if element == "spring":
        return np.full(s.shape, constant, dtype=complex)
    if element == "damper":
        return constant * s
    raise ConfigurationError(f"element {element!r} is not 'spring' or 'damper'")


def per_node(values: float | np.ndarray, count: int, what: str) -> np.ndarray:
    """One value per node from a scalar or a sequence of ``count`` values, checked ≥ 0.

    Parameters
    ----------
    values
        One number for every node, or ``count`` numbers.
    count
        Number of nodes.
    what
        Name of the quantity, for the error message.

    Returns
    -------
    ndarray
        ``count`` values.

    Raises
    ------
    ConfigurationError
        Neither one nor ``count`` values, or a value negative or non-finite.
    """
    arr = np.asarray(values, dtype=float)
    arr = np.full(count, float(arr)) if arr.ndim == 0 else arr
    if arr.shape != (count,):
        raise ConfigurationError(f"{what} must be one number or {count} numbers, got {arr.size}")
    if np.any(~np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigurationError(f"{what} must be finite and non-negative")
    return arr


def check_network_constants(size_label: str, size: int, k: float, b: float) -> None:
    """Validate a builder's size (whole, ≥ 1) and nominal constants (finite, > 0).

    Parameters
    ----------
    size_label
        Name of the size, for the error message (``layers``, ``vehicles``).
    size
        The size.
    k, b
        Nominal spring and damper constants.

    Raises
    ------
    ConfigurationError
        The size is not a whole number ≥ 1, or ``k`` or ``b`` is not finite and positive.
    """
    if int(size) != size or size < 1:
        raise ConfigurationError(f"{size_label} = {size} must be a whole number ≥ 1")
    for label, value in (("k", k), ("b", b)):
        if not np.isfinite(value) or value <= 0:
            raise ConfigurationError(f"{label} = {value} must be finite and positive")
