"""Damage specifications: a factor on the nominal constant of one named component.

Syntax (shared by the command line, the ROS parameters and the damage alerts):

* tree:   ``spring:LAYER:INDEX=FACTOR`` or ``damper:LAYER:INDEX=FACTOR`` — layer 1 at the input,
  index 1…2^(LAYER−1) counted top to bottom (Leyden 2018, fig. 3.1 conventions);
* ladder: ``spring:P=FACTOR`` or ``damper:P=FACTOR`` — pair ``P`` counted from the input vehicle.

``FACTOR`` multiplies the nominal constant: 0.1 is a spring at 10 % stiffness, 10 a damper ten
times stronger, ``0`` removes the component and ``inf`` makes it rigid.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from fracmon_ros.core.errors import ConfigurationError

__all__ = ["Damage", "damage_map", "merge_damages", "parse_damage", "parse_damages"]

_ELEMENTS = ("spring", "damper")


@dataclass(frozen=True)
class Damage:
    """One damaged component.

    Attributes
    ----------
    element
        ``"spring"`` or ``"damper"``.
    address
        Tree ``(layer, index)`` or ladder ``(pair,)``.
    factor
        Factor on the nominal constant (0 removes, ∞ makes rigid).
    """

    element: str
    address: tuple[int, ...]
    factor: float

    @property
    def component(self) -> str:
        """The component in damage syntax without the factor, e.g. ``spring:1:1``."""
        return ":".join([self.element, *map(str, self.address)])

    def __str__(self) -> str:
        return f"{self.component}={self.factor:g}"


def parse_damage(spec: str) -> Damage:
    """Parse one ``ELEMENT:ADDR[:ADDR]=FACTOR`` string.

    Parameters
    ----------
    spec
        The damage, e.g. ``spring:1:1=0.1`` (tree) or ``damper:25=5`` (ladder).

    Returns
    -------
    Damage

    Raises
    ------
    ConfigurationError
        Naming the fault: brackets, no ``=``, an unknown element, a missing or non-integer
        address, or a factor that is not a number ≥ 0.
    """
    text = spec.strip()
    if "[" in text or "]" in text:
        raise ConfigurationError(
            f"damage {spec!r}: brackets are not part of the damage syntax; give "
            "several damages comma-separated (spring:1:1=0.1,damper:2:1=0.5) or as "
            "a list of strings (a YAML list such as [spring:1:1=0.1] is one for "
            "fracmon param set and ros2 param set)")
    if "=" not in text:
        raise ConfigurationError(f"damage {spec!r}: expected ELEMENT:ADDRESS=FACTOR, "
                                 "e.g. spring:1:1=0.1 (tree) or damper:25=5 (ladder)")
    target, _, factor_text = text.partition("=")
    parts = target.strip().split(":")
    element = parts[0].strip().lower()
    if element not in _ELEMENTS:
        raise ConfigurationError(f"damage {spec!r}: unknown element {parts[0]!r}, "
                                 f"use one of {', '.join(_ELEMENTS)}")
    if len(parts) < 2:
        raise ConfigurationError(f"damage {spec!r}: missing address after {element!r}")
    try:
        address = tuple(int(p) for p in parts[1:])
    except ValueError:
        raise ConfigurationError(f"damage {spec!r}: address {':'.join(parts[1:])!r} must be "
                                 "whole numbers") from None
    try:
        factor = float(factor_text)
    except ValueError:
        raise ConfigurationError(
            f"damage {spec!r}: factor {factor_text!r} is not a number") from None
    if math.isnan(factor) or factor < 0:
        raise ConfigurationError(
            f"damage {spec!r}: factor must be ≥ 0 (0 removes, inf makes rigid)")
    return Damage(element, address, factor)


def parse_damages(specs: Iterable[str | Damage] | str | None) -> list[Damage]:
    """Parse several damages (a list, or one comma-separated string); repeats multiply.

    Parameters
    ----------
    specs
        Damage strings or :class:`Damage` records, one comma-separated string, or None (none).

    Returns
    -------
    list of Damage
        One per component (:func:`merge_damages`).

    Raises
    ------
    ConfigurationError
        A string :func:`parse_damage` refuses.
    """
    if specs is None:
        return []
    if isinstance(specs, str):
        specs = [s for s in specs.split(",") if s.strip()]
    return merge_damages(s if isinstance(s, Damage) else parse_damage(s) for s in specs)


def merge_damages(damages: Iterable[Damage]) -> list[Damage]:
    """Combine damages on the same component by multiplying their factors (order kept).

    Parameters
    ----------
    damages
        The damages.

    Returns
    -------
    list of Damage
        One per component, in order of first appearance.
    """
    merged: dict[tuple[str, tuple[int, ...]], float] = {}
    for d in damages:
        key = (d.element, d.address)
        merged[key] = merged.get(key, 1.0) * d.factor
    return [Damage(e, a, f) for (e, a), f in merged.items()]


def damage_map(damages: Iterable[Damage]) -> Mapping[tuple[str, tuple[int, ...]], float]:
    """Damages as a mapping ``(element, address) → factor``.

    Parameters
    ----------
    damages
        The damages (repeats multiply, :func:`merge_damages`).

    Returns
    -------
    Mapping
        ``(element, address) → factor``.
    """
    return {(d.element, d.address): d.factor for d in merge_damages(damages)}
