"""The two formations behind one interface: a tree (coverage) or ladder (driving) specification,
its exact compliance, the spring/damper network, the damage candidates and the critical ones.

Everything that must treat a tree and a ladder alike (nodes, commands, the ROC study, the
localisation) takes a :class:`NetworkModel`, built from a spec by :func:`network_model` or from
the network parameters (``network``, ``layers``/``vehicles``, ``k``, ``b``, ``masses``) by
:func:`parse_network`.  The compliances are the exact ones of
:func:`~fracmon_ros.core.networks.tree.tree_compliance` (Leyden 2018, ch. 3, eq. 3.1) and
:func:`~fracmon_ros.core.networks.ladder.ladder_compliance` (ch. 4).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.networks.damage import parse_damages
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance, ladder_network
from fracmon_ros.core.networks.network import Network
from fracmon_ros.core.networks.tree import (
    TreeSpec,
    critical_components,
    tree_compliance,
    tree_network,
)

__all__ = ["NetworkKind", "NetworkModel", "network_model", "parse_network", "NETWORK_KINDS"]

NetworkKind = Literal["tree", "ladder"]
NETWORK_KINDS: tuple[str, ...] = ("tree", "ladder")


@dataclass(frozen=True)
class NetworkModel:
    """A tree or ladder formation.

    ``damage`` arguments of the methods replace the spec's own damage (``()`` is the healthy
    network); None keeps the spec's damage.

    Attributes
    ----------
    spec
        The formation's :class:`~.tree.TreeSpec` or :class:`~.ladder.LadderSpec`.
    """

    spec: TreeSpec | LadderSpec

    @property
    def kind(self) -> NetworkKind:
        """``"tree"`` or ``"ladder"``."""
        return "tree" if isinstance(self.spec, TreeSpec) else "ladder"

    @property
    def name(self) -> str:
        """Short name, ``tree7`` or ``ladder1000``."""
        spec = self.spec
        return f"tree{spec.layers}" if isinstance(spec, TreeSpec) else f"ladder{spec.vehicles}"

    @property
    def description(self) -> str:
        """Size and nominal constants, e.g. ``7-layer tree, k = 2, b = 1``."""
        spec = self.spec
        size = f"{spec.layers}-layer tree" if isinstance(spec, TreeSpec) else \
            f"{spec.vehicles}-vehicle ladder"
        return f"{size}, k = {spec.k:g}, b = {spec.b:g}"

    @property
    def n_nodes(self) -> int:
        """Node count: ``2^L − 1`` for an L-layer binary tree, one per vehicle of a ladder."""
        spec = self.spec
        return 2 ** spec.layers - 1 if isinstance(spec, TreeSpec) else spec.vehicles

    @property
    def input_address(self) -> str:
        """Address of the spring and damper at the input node: ``1:1`` (tree layer 1) or ``1``
        (ladder pair 1)."""
        return "1:1" if isinstance(self.spec, TreeSpec) else "1"

    def _spec(self, damage: Sequence[str] | None) -> TreeSpec | LadderSpec:
        return self.spec if damage is None else self.spec.with_damage(list(damage))

    def network(self, damage: Sequence[str] | None = None) -> Network:
        """The spring/damper network.

        Parameters
        ----------
        damage
            Damage strings replacing the spec's damage; None: the spec's.

        Returns
        -------
        Network

        Raises
        ------
        ConfigurationError
            A damage the network refuses.
        """
        spec = self._spec(damage)
        return tree_network(spec) if isinstance(spec, TreeSpec) else ladder_network(spec)

    def compliance(self, w: np.ndarray, damage: Sequence[str] | None = None) -> np.ndarray:
        """Exact compliance ``G(jω)`` at ``w`` (rad/s).

        Parameters
        ----------
        w
            Angular frequencies (rad/s).
        damage
            Damage strings replacing the spec's damage; None: the spec's.

        Returns
        -------
        ndarray of complex
            ``G(jω)`` (m/N), :func:`~.tree.tree_compliance` (Leyden 2018, eq. 3.1) or
            :func:`~.ladder.ladder_compliance` (ch. 4).

        Raises
        ------
        ConfigurationError
            A damage the network refuses.
        """
        spec = self._spec(damage)
        if isinstance(spec, TreeSpec):
            return tree_compliance(spec, w)
        return ladder_compliance(spec, w)

    def check_damage(self, damage: Sequence[str]) -> str | None:
        """Why ``damage`` is not valid for this network, or None.

        Parameters
        ----------
        damage
            Damage strings.

        Returns
        -------
        str or None
            The ConfigurationError's message, or None when the damage is valid.
        """
        try:
            self.spec.with_damage(parse_damages(list(damage)))
        except ConfigurationError as exc:
            return str(exc)
        return None

    def candidates(self, pairs: int = 50) -> list[str]:
        """The damage candidates, in damage syntax without factor.

        Parameters
        ----------
        pairs
            Ladder only: the pairs 1 … ``pairs`` (at most the ladder's length).

        Returns
        -------
        list of str
            Every tree component (spring and damper of every node, layer by layer, top to
            bottom), or the ladder's springs and dampers of pairs 1 … ``pairs``.
        """
        spec = self.spec
        out: list[str] = []
        if isinstance(spec, TreeSpec):
            for layer in range(1, spec.layers + 1):
                for index in range(1, 2 ** (layer - 1) + 1):
                    out += [f"spring:{layer}:{index}", f"damper:{layer}:{index}"]
            return out
        for p in range(1, min(int(pairs), spec.vehicles) + 1):
            if p < spec.vehicles:
                out.append(f"spring:{p}")
            out.append(f"damper:{p}")
        return out

    def critical(self) -> set[str]:
        """The components whose damage moves the order.

        Returns
        -------
        set of str
            The tree's critical path (:func:`~fracmon_ros.core.networks.tree.critical_components`);
            on the ladder every component, as every one lies on the force path.
        """
        if isinstance(self.spec, TreeSpec):
            return set(critical_components(self.spec.layers))
        return set(self.candidates(self.spec.vehicles))


def network_model(spec: TreeSpec | LadderSpec) -> NetworkModel:
    """The model of ``spec``.

    Parameters
    ----------
    spec
        A tree or ladder specification.

    Returns
    -------
    NetworkModel

    Raises
    ------
    ConfigurationError
        ``spec`` is neither a TreeSpec nor a LadderSpec.
    """
    if not isinstance(spec, TreeSpec | LadderSpec):
        raise ConfigurationError(f"need a TreeSpec or LadderSpec, got {type(spec).__name__}")
    return NetworkModel(spec)


def parse_network(kind: str, layers: int, vehicles: int, k: float, b: float,
                  masses: float | Sequence[float] = 0.0,
                  damage: Sequence[str] = ()) -> NetworkModel:
    """The network the parameters describe.

    Parameters
    ----------
    kind
        ``"tree"`` or ``"ladder"``.
    layers
        Tree layers (used for a tree).
    vehicles
        Ladder vehicles (used for a ladder).
    k, b
        Nominal spring (N/m) and damper (N·s/m) constants.
    masses
        Node masses (kg), one for all or one per node.
    damage
        Damage strings.

    Returns
    -------
    NetworkModel

    Raises
    ------
    ConfigurationError
        An unknown ``kind``, a damage string :func:`~.damage.parse_damage` refuses, or a
        specification the spec refuses.
    """
    if kind == "tree":
        return NetworkModel(TreeSpec(int(layers), float(k), float(b), masses,
                                     tuple(parse_damages(list(damage)))))
    if kind == "ladder":
        return NetworkModel(LadderSpec(int(vehicles), float(k), float(b), masses,
                                       tuple(parse_damages(list(damage)))))
    raise ConfigurationError(f"network {kind!r} is not one of {', '.join(NETWORK_KINDS)}")
