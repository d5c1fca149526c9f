"""The driving formation: a ladder of vehicles (Leyden 2018, ch. 4).

``N`` vehicles in a line.  Spring ``p`` (p = 1 … N−1) joins vehicle ``p`` and ``p+1``; damper ``p``
(p = 1 … N) joins vehicle ``p`` to the moving ground; the force acts on, and the displacement is
measured at, vehicle 1.  With ``a_p = m_p s² + b_p s`` the admittance looking into vehicle ``p`` is

    Y_N = a_N,   Y_p = a_p + k_p Y_{p+1} / (k_p + Y_{p+1}),                                 (1)

and ``G = 1/Y_1``.  Each step of (1) is the Möbius map ``Y ↦ ((a+k) Y + a k)/(Y + k)``, i.e. the
2×2 matrix ``[[a+k, a k], [1, k]]`` acting projectively, so a run of ``L`` identical vehicles is
that matrix to the power ``L``: repeated squaring makes the exact response O(log N) per healthy
run and O(#damages · log N) in all.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.networks.admittance import (
    check_network_constants,
    element_admittance,
    per_node,
    series,
)
from fracmon_ros.core.networks.damage import Damage, parse_damages
from fracmon_ros.core.networks.network import GROUND, Branch, Network

__all__ = ["LadderSpec", "ladder_network", "ladder_compliance", "ladder_compliance_recursive"]


@dataclass(frozen=True)
class LadderSpec:
    """A ladder of vehicles.

    Attributes
    ----------
    vehicles
        Number of vehicles ``N``, ≥ 1.
    k, b
        Nominal spring (N/m) and damper (N·s/m) constants, > 0.
    masses
        Vehicle masses (kg), one for all or one per vehicle.
    damage
        Damaged components (``spring:P=FACTOR``, ``damper:P=FACTOR``; strings are parsed).

    Raises
    ------
    ConfigurationError
        On construction: a size, constant, mass or damage address out of range.
    """

    vehicles: int
    k: float = 100.0
    b: float = 1.0
    masses: float | Sequence[float] = 0.0
    damage: tuple[Damage, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        check_network_constants("vehicles", self.vehicles, self.k, self.b)
        self.vehicle_masses  # noqa: B018 — validates the masses
        object.__setattr__(self, "damage", tuple(parse_damages(self.damage)))
        for d in self.damage:
            if len(d.address) != 1:
                raise ConfigurationError(f"damage {d}: a ladder component is {d.element}:P")
            top = self.vehicles - 1 if d.element == "spring" else self.vehicles
            if not 1 <= d.address[0] <= top:
                raise ConfigurationError(
                    f"damage {d}: {d.element} {d.address[0]} is outside 1…{top}")

    @property
    def vehicle_masses(self) -> np.ndarray:
        """Mass of each vehicle 1 … N."""
        return per_node(self.masses, self.vehicles, "masses")

    def with_damage(self, damage: Iterable[str | Damage]) -> LadderSpec:
        """The same ladder with ``damage`` (replacing any damage it had).

        Parameters
        ----------
        damage
            Damage strings or records.

        Returns
        -------
        LadderSpec

        Raises
        ------
        ConfigurationError
            A damage that does not parse or names no component of the ladder.
        """
        return LadderSpec(self.vehicles, self.k, self.b, self.masses, tuple(parse_damages(damage)))

    def factor(self, element: str, p: int) -> float:
        """Damage factor of spring or damper ``p`` (1 when healthy).

        Parameters
        ----------
        element
            ``"spring"`` or ``"damper"``.
        p
            The pair.

        Returns
        -------
        float
        """
        for d in self.damage:
            if d.element == element and d.address == (p,):
                return d.factor
        return 1.0


def ladder_network(spec: LadderSpec) -> Network:
    """The ladder as a general :class:`Network` (N nodes, 2N − 1 branches).

    Parameters
    ----------
    spec
        The ladder.

    Returns
    -------
    Network

    Raises
    ------
    ConfigurationError
        A rigid (factor ∞) component, which has no finite network matrix.
    """
    branches: list[Branch] = []
    for p in range(1, spec.vehicles + 1):
        if p < spec.vehicles:
            branches.append(Branch(p - 1, p, "spring", k=spec.k * spec.factor("spring", p),
                                   name=f"spring:{p}"))
        branches.append(Branch(p - 1, GROUND, "damper", c=spec.b * spec.factor("damper", p),
                               name=f"damper:{p}"))
    if any(np.isinf(br.k) or np.isinf(br.c) for br in branches):
        raise ConfigurationError("a rigid (factor inf) component has no finite network matrix; "
                                 "use ladder_compliance for it")
    return Network(masses=spec.vehicle_masses, branches=branches, input_node=0,
                   name=f"ladder{spec.vehicles}")


def _special_vehicles(spec: LadderSpec) -> set[int]:
    """Vehicles whose step of (1) differs from the nominal one (damage, or a different mass)."""
    special = {d.address[0] for d in spec.damage}
    m = spec.vehicle_masses
    special |= {int(p) + 1 for p in np.flatnonzero(m != m[0])}
    special.add(spec.vehicles)  # the last vehicle has no spring
    return special


def _mobius_power(a: np.ndarray, k: np.ndarray, power: int) -> np.ndarray:
    """``[[a+k, a k], [1, k]]^power`` per frequency, shape (nf, 2, 2), rescaled to stay finite."""
    step = np.empty(a.shape + (2, 2), dtype=complex)
    step[..., 0, 0] = a + k
    step[..., 0, 1] = a * k
    step[..., 1, 0] = 1.0
    step[..., 1, 1] = k
    result = np.broadcast_to(np.eye(2, dtype=complex), step.shape).copy()
    base = step / np.abs(step).max(axis=(-2, -1), keepdims=True)
    while power:
        if power & 1:
            result = result @ base
            result /= np.abs(result).max(axis=(-2, -1), keepdims=True)
        power >>= 1
        if power:
            base = base @ base
            base /= np.abs(base).max(axis=(-2, -1), keepdims=True)
    return result


def ladder_compliance(spec: LadderSpec, w: np.ndarray | float) -> np.ndarray:
    """Exact ``G(jω)`` at vehicle 1: recursion (1) with healthy runs done by Möbius powers.

    Parameters
    ----------
    spec
        The ladder.
    w
        Angular frequencies (rad/s).

    Returns
    -------
    ndarray of complex
        ``G(jω)`` (m/N), shaped like ``w``.

    Notes
    -----
    Recursion (1) of the module docstring (Leyden 2018, ch. 4); a run of ``L`` identical
    vehicles is the matrix ``[[a+k, a k], [1, k]]`` to the power ``L`` by repeated squaring.
    """
    w_arr = np.atleast_1d(np.asarray(w, dtype=float))
    s = 1j * w_arr
    m = spec.vehicle_masses
    special = _special_vehicles(spec)
    nominal_a = m[0] * s**2 + spec.b * s
    nominal_k = element_admittance("spring", spec.k, s)

    y = None  # admittance looking into the vehicle after the current one
    p = spec.vehicles
    while p >= 1:
        if p in special:
            a = m[p - 1] * s**2 + element_admittance("damper", spec.b * spec.factor("damper", p), s)
            if p == spec.vehicles:
                y = a
            else:
                k = element_admittance("spring", spec.k * spec.factor("spring", p), s)
                y = a + series(k, y)
            p -= 1
            continue
        run_end = p
        while p >= 1 and p not in special:
            p -= 1
        length = run_end - p
        mat = _mobius_power(nominal_a, nominal_k, length)
        y = (mat[..., 0, 0] * y + mat[..., 0, 1]) / (mat[..., 1, 0] * y + mat[..., 1, 1])
    assert y is not None
    with np.errstate(divide="ignore"):
        g = 1.0 / y
    return g.reshape(np.shape(w)) if np.ndim(w) else g


def ladder_compliance_recursive(spec: LadderSpec, w: np.ndarray | float) -> np.ndarray:
    """Reference: recursion (1) one vehicle at a time, O(N) per frequency.

    Parameters
    ----------
    spec
        The ladder.
    w
        Angular frequencies (rad/s).

    Returns
    -------
    ndarray of complex
        ``G(jω)`` (m/N), shaped like ``w``.
    """
    w_arr = np.atleast_1d(np.asarray(w, dtype=float))
    s = 1j * w_arr
    m = spec.vehicle_masses
    last_damper = spec.b * spec.factor("damper", spec.vehicles)
    y = m[-1] * s**2 + element_admittance("damper", last_damper, s)
    for p in range(spec.vehicles - 1, 0, -1):
        a = m[p - 1] * s**2 + element_admittance("damper", spec.b * spec.factor("damper", p), s)
        y = a + series(element_admittance("spring", spec.k * spec.factor("spring", p), s), y)
    with np.errstate(divide="ignore"):
        g = 1.0 / y
    return g.reshape(np.shape(w)) if np.ndim(w) else g
