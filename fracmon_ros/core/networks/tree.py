"""The coverage formation: a binary tree of springs and dampers (Leyden 2018, ch. 3).

A tree of ``n`` layers: node (i, j) — layer ``i`` = 1 … n from the input, index j = 1 … 2^(i−1)
top to bottom — has a spring ``k_{i,j}`` to its upper child (i+1, 2j−1) and a damper ``b_{i,j}``
to its lower child (i+1, 2j); the children of the last layer are the ground.  With node
admittance ``Y_node = m s² + Σ_branches Y_series(Y_element, Y_child)`` the massless recursion is
the dissertation's

    G_1 = 1/(k + b s),   G_n = 1 / ( 1/(1/k + G_{n−1}) + 1/(1/(b s) + G_{n−1}) ),            (3.1)

whose limit is ``G_∞ = (k b s)^(−1/2)`` — order 1/2.  Every healthy subtree rooted at layer ``i``
is the same, so the compliance costs O(layers); a damaged component makes only the subtrees on
its root path differ, so each damage adds O(layers) more work.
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

__all__ = ["TreeSpec", "tree_network", "tree_compliance", "tree_node_id", "critical_components"]


@dataclass(frozen=True)
class TreeSpec:
    """A binary tree of springs and dampers.

    Attributes
    ----------
    layers
        Number of node layers, ≥ 1.
    k, b
        Nominal spring (N/m) and damper (N·s/m) constants, > 0.
    masses
        Node masses (kg): one value for every node, or one per node layer (length ``layers``,
        layer 1 is the input node).
    damage
        Damaged components (``spring:LAYER:INDEX=FACTOR`` …; strings are parsed).

    Raises
    ------
    ConfigurationError
        On construction: a size, constant, mass or damage address out of range.
    """

    layers: int
    k: float = 2.0
    b: float = 1.0
    masses: float | Sequence[float] = 0.0
    damage: tuple[Damage, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        check_network_constants("layers", self.layers, self.k, self.b)
        self.layer_masses  # noqa: B018 — validates the masses
        object.__setattr__(self, "damage", tuple(parse_damages(self.damage)))
        for d in self.damage:
            _check_tree_address(d, self.layers)

    @property
    def layer_masses(self) -> np.ndarray:
        """Node mass of each node layer 1 … layers."""
        return per_node(self.masses, self.layers, "masses (one per node layer)")

    def with_damage(self, damage: Iterable[str | Damage]) -> TreeSpec:
        """The same tree with ``damage`` (replacing any damage it had).

        Parameters
        ----------
        damage
            Damage strings or records.

        Returns
        -------
        TreeSpec

        Raises
        ------
        ConfigurationError
            A damage that does not parse or names no component of the tree.
        """
        return TreeSpec(self.layers, self.k, self.b, self.masses, tuple(parse_damages(damage)))

    def constant(self, element: str, layer: int, index: int) -> float:
        """The (possibly damaged) constant of one component.

        Parameters
        ----------
        element
            ``"spring"`` or ``"damper"``.
        layer, index
            The node's address.

        Returns
        -------
        float
            The nominal ``k`` or ``b`` times the damage factor.
        """
        nominal = self.k if element == "spring" else self.b
        for d in self.damage:
            if d.element == element and d.address == (layer, index):
                return nominal * d.factor
        return nominal


def _check_tree_address(d: Damage, layers: int) -> None:
    if len(d.address) != 2:
        raise ConfigurationError(f"damage {d}: a tree component is {d.element}:LAYER:INDEX")
    layer, index = d.address
    if not 1 <= layer <= layers:
        raise ConfigurationError(f"damage {d}: layer {layer} is outside 1…{layers}")
    if not 1 <= index <= 2 ** (layer - 1):
        raise ConfigurationError(f"damage {d}: index {index} is outside 1…{2 ** (layer - 1)} "
                                 f"for layer {layer}")


def tree_node_id(layer: int, index: int) -> int:
    """Heap index of node (layer, index): the input is 0, children of node p are 2p+1, 2p+2.

    Parameters
    ----------
    layer, index
        The node's address (1-based).

    Returns
    -------
    int
        ``2^(layer−1) − 1 + index − 1``.
    """
    return 2 ** (layer - 1) - 1 + (index - 1)


def critical_components(layers: int) -> list[str]:
    """Upper-edge springs ``k_{i,1}`` and lower-edge dampers ``b_{i,2^(i−1)}`` (Leyden §3.4).

    Parameters
    ----------
    layers
        Number of layers of the tree.

    Returns
    -------
    list of str
        The components in damage syntax, springs first.
    """
    springs = [f"spring:{i}:1" for i in range(1, layers + 1)]
    dampers = [f"damper:{i}:{2 ** (i - 1)}" for i in range(1, layers + 1)]
    return springs + dampers


def tree_network(spec: TreeSpec) -> Network:
    """The tree as a general :class:`Network` (2^layers − 1 nodes, 2^(layers+1) − 2 branches).

    Parameters
    ----------
    spec
        The tree.

    Returns
    -------
    Network

    Raises
    ------
    ConfigurationError
        A rigid (factor ∞) component, which has no finite network matrix.
    """
    masses = np.repeat(spec.layer_masses, [2 ** (i - 1) for i in range(1, spec.layers + 1)])
    branches: list[Branch] = []
    for layer in range(1, spec.layers + 1):
        for index in range(1, 2 ** (layer - 1) + 1):
            parent = tree_node_id(layer, index)
            if layer < spec.layers:
                upper = tree_node_id(layer + 1, 2 * index - 1)
                lower = tree_node_id(layer + 1, 2 * index)
            else:
                upper = lower = GROUND
            branches.append(Branch(parent, upper, "spring", k=spec.constant("spring", layer, index),
                                   name=f"spring:{layer}:{index}"))
            branches.append(Branch(parent, lower, "damper", c=spec.constant("damper", layer, index),
                                   name=f"damper:{layer}:{index}"))
    if any(np.isinf(br.k) or np.isinf(br.c) for br in branches):
        raise ConfigurationError("a rigid (factor inf) component has no finite network matrix; "
                                 "use tree_compliance for it")
    return Network(masses=masses, branches=branches, input_node=0, name=f"tree{spec.layers}")


def tree_compliance(spec: TreeSpec, w: np.ndarray | float) -> np.ndarray:
    """Exact ``G(jω) = X/F`` at the input node by the recursion (3.1), O(layers) per damage.

    Parameters
    ----------
    spec
        The tree.
    w
        Angular frequencies (rad/s).

    Returns
    -------
    ndarray of complex
        ``G(jω)`` (m/N), shaped like ``w``.

    Notes
    -----
    Leyden 2018, ch. 3, eq. 3.1 (module docstring), with node admittance
    ``Y_node = m s² + Σ_branches Y_series(Y_element, Y_child)``; the healthy subtrees of one
    layer are computed once, only the nodes on the root path of a damage are recomputed.
    """
    w_arr = np.atleast_1d(np.asarray(w, dtype=float))
    s = 1j * w_arr
    spring_y = element_admittance("spring", spec.k, s)
    damper_y = element_admittance("damper", spec.b, s)
    masses = spec.layer_masses

    # healthy[i] = admittance at a healthy node of layer i+1 (index 0 ↔ layer 1); ground = ∞.
    healthy: list[np.ndarray] = [np.empty(0)] * (spec.layers + 1)
    healthy[spec.layers] = np.full(s.shape, np.inf, dtype=complex)
    for i in range(spec.layers - 1, -1, -1):
        child = healthy[i + 1]
        healthy[i] = masses[i] * s**2 + series(spring_y, child) + series(damper_y, child)

    damaged = {(d.element, *d.address): d.factor for d in spec.damage}
    # Nodes that have a damaged component in their subtree: all ancestors of damaged parents.
    on_path: set[tuple[int, int]] = set()
    for _, layer, index in damaged:
        while layer >= 1:
            on_path.add((layer, index))
            layer, index = layer - 1, (index + 1) // 2

    def node_admittance(layer: int, index: int) -> np.ndarray:
        if layer > spec.layers:
            return healthy[spec.layers]
        if (layer, index) not in on_path:
            return healthy[layer - 1]
        total = masses[layer - 1] * s**2
        for element, child_index, nominal in (("spring", 2 * index - 1, spring_y),
                                              ("damper", 2 * index, damper_y)):
            factor = damaged.get((element, layer, index), 1.0)
            y = nominal if factor == 1.0 else element_admittance(
                element, (spec.k if element == "spring" else spec.b) * factor, s)
            total = total + series(y, node_admittance(layer + 1, child_index))
        return total

    y_in = node_admittance(1, 1)
    with np.errstate(divide="ignore"):
        g = 1.0 / y_in
    return g.reshape(np.shape(w)) if np.ndim(w) else g
