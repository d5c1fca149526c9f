"""General linear mechanical networks: nodes with mass, branches with admittance, one ground.

A network is described in the force/displacement (nodal) form used throughout Leyden's
dissertation: a branch between nodes ``a`` and ``b`` with admittance ``Y(s)`` carries the force
``Y(s) (X_a − X_b)``; a spring has ``Y = k``, a damper ``Y = c s``, a spring in parallel with a
damper ``Y = k + c s``, a node mass contributes ``m s²`` to its own diagonal entry.  The nodal
admittance matrix is therefore

    𝒴(s) = M s² + C s + K + Σ_general Y_e(s) A_e,                                       (1)

with ``M``, ``C``, ``K`` the mass, damping and stiffness matrices (weighted graph Laplacians with
the ground row and column removed) and ``A_e`` the incidence outer products of the branches given as
arbitrary admittance functions.  The compliance at the input node is ``G(s) = [𝒴(s)⁻¹]_{ii}``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fracmon_ros.core.errors import ConfigurationError

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["GROUND", "Branch", "Network", "rewire_ground"]

GROUND = -1
"""Node index of the (immobile) ground reference."""

AdmittanceFunction = Callable[[np.ndarray], np.ndarray]

_KINDS = ("spring", "damper", "spring_damper", "admittance")


@dataclass(frozen=True)
class Branch:
    """One two-terminal element between node ``a`` and node ``b``.

    Attributes
    ----------
    a, b
        The nodes it joins (``b`` may be :data:`GROUND`).
    kind
        ``"spring"`` (uses ``k``), ``"damper"`` (uses ``c``), ``"spring_damper"`` (both, in
        parallel) or ``"admittance"`` (uses ``admittance``).
    k, c
        Spring (N/m) and damper (N·s/m) constants, finite and ≥ 0.
    admittance
        ``Y(s)``, a vectorised function of complex ``s`` (kind ``"admittance"``).
    name
        The component address in the builder's damage syntax (e.g. ``"spring:1:1"``).

    Raises
    ------
    ConfigurationError
        On construction: an unknown kind, a branch from a node to itself, a missing admittance
        function, or a constant negative or non-finite.
    """

    a: int
    b: int
    kind: str
    k: float = 0.0
    c: float = 0.0
    admittance: AdmittanceFunction | None = None
    name: str = ""

    def __post_init__(self) -> None:
        label = self.name or str((self.a, self.b))
        if self.kind not in _KINDS:
            raise ConfigurationError(f"branch {self.name or (self.a, self.b)}: kind {self.kind!r} "
                                     f"is not one of {', '.join(_KINDS)}")
        if self.a == self.b:
            raise ConfigurationError(f"branch {label} joins node {self.a} to itself")
        if self.kind == "admittance" and self.admittance is None:
            raise ConfigurationError(
                f"branch {self.name or (self.a, self.b)}: kind 'admittance' needs an "
                "admittance function")
        for const, value in (("k", self.k), ("c", self.c)):
            if not np.isfinite(value) or value < 0:
                raise ConfigurationError(f"branch {label}: {const} = {value} must be finite and "
                                         "non-negative")

    def value(self, s: np.ndarray) -> np.ndarray:
        """Admittance ``Y(s)`` of this branch at the complex frequencies ``s``.

        Parameters
        ----------
        s
            Complex frequencies.

        Returns
        -------
        ndarray of complex
            ``k + c s``, or ``admittance(s)``, shaped like ``s``.
        """
        s = np.asarray(s, dtype=complex)
        if self.kind == "admittance":
            assert self.admittance is not None
            return np.broadcast_to(np.asarray(self.admittance(s), dtype=complex), s.shape)
        return self.k + self.c * s


@dataclass
class Network:
    """A mechanical network: a mass for each non-ground node, and branches.

    Attributes
    ----------
    masses
        ``masses[i]`` (kg, may be 0) of each non-ground node.
    branches
        The branches.
    input_node
        The node where the force is applied and the displacement measured.
    name
        A label.

    Raises
    ------
    ConfigurationError
        On construction: masses not a non-empty 1-D array of finite values ≥ 0, or an input
        node or branch end outside the nodes.
    """

    masses: np.ndarray
    branches: list[Branch] = field(default_factory=list)
    input_node: int = 0
    name: str = "network"

    def __post_init__(self) -> None:
        self.masses = np.asarray(self.masses, dtype=float)
        if self.masses.ndim != 1 or self.masses.size == 0:
            raise ConfigurationError("masses must be a non-empty 1-D array, one entry per node")
        if np.any(~np.isfinite(self.masses)) or np.any(self.masses < 0):
            raise ConfigurationError("masses must be finite and non-negative")
        n = self.n_nodes
        if not 0 <= self.input_node < n:
            raise ConfigurationError(f"input_node {self.input_node} is outside 0…{n - 1}")
        for br in self.branches:
            for end in (br.a, br.b):
                if end != GROUND and not 0 <= end < n:
                    raise ConfigurationError(f"branch {br.name or (br.a, br.b)} names node {end}, "
                                             f"valid nodes are 0…{n - 1} and GROUND")

    @property
    def n_nodes(self) -> int:
        """Number of non-ground nodes."""
        return int(self.masses.size)

    def component_names(self) -> list[str]:
        """Names of all branches, in order.

        Returns
        -------
        list of str
        """
        return [br.name for br in self.branches]

    # --- matrices -----------------------------------------------------------------------------
    # scipy.sparse is imported by the methods that build matrices, not by the module: most users
    # of a Network only build it or take its exact compliance (0.25 s CPU per process saved).
    def _laplacian(self, weights: Sequence[float]) -> sp.csr_matrix:
        import scipy.sparse as sp

        n = self.n_nodes
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []
        for br, w in zip(self.branches, weights, strict=True):
            if w == 0:
                continue
            _stamp(rows, cols, vals, br.a, br.b, w)
        return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))

    def mass_matrix(self) -> sp.csr_matrix:
        """Diagonal mass matrix ``M`` (kg).

        Returns
        -------
        scipy.sparse.csr_matrix
        """
        import scipy.sparse as sp

        return sp.diags(self.masses).tocsr()

    def stiffness_matrix(self) -> sp.csr_matrix:
        """Grounded stiffness Laplacian ``K`` (N/m) of the spring parts of the branches.

        Returns
        -------
        scipy.sparse.csr_matrix

        Raises
        ------
        ConfigurationError
            A branch is a general admittance.
        """
        self._require_lumped()
        return self._laplacian([br.k for br in self.branches])

    def damping_matrix(self) -> sp.csr_matrix:
        """Grounded damping Laplacian ``C`` (N·s/m) of the damper parts of the branches.

        Returns
        -------
        scipy.sparse.csr_matrix

        Raises
        ------
        ConfigurationError
            A branch is a general admittance.
        """
        self._require_lumped()
        return self._laplacian([br.c for br in self.branches])

    def _require_lumped(self) -> None:
        general = [br.name or str((br.a, br.b)) for br in self.branches if br.kind == "admittance"]
        if general:
            raise ConfigurationError(
                f"branches {general} are general admittances; mass, damping and "
                "stiffness matrices exist only for spring/damper networks")

    def admittance_matrix(self, s: complex) -> sp.csc_matrix:
        """Nodal admittance matrix 𝒴(s) of eq. (1) at one complex frequency.

        Parameters
        ----------
        s
            The complex frequency.

        Returns
        -------
        scipy.sparse.csc_matrix
            ``M s² + Σ_branches Y_e(s) A_e``.
        """
        import scipy.sparse as sp

        n = self.n_nodes
        rows: list[int] = list(range(n))
        cols: list[int] = list(range(n))
        vals: list[complex] = list(self.masses * s**2)
        for br in self.branches:
            _stamp(rows, cols, vals, br.a, br.b, complex(br.value(np.asarray(s))))
        return sp.csc_matrix((vals, (rows, cols)), shape=(n, n), dtype=complex)

    # --- frequency response ---------------------------------------------------------------------
    def compliance(self, w: np.ndarray | float, method: str = "sparse") -> np.ndarray:
        """Compliance ``G(jω) = X/F`` (m/N) at the input node, by a nodal solve of eq. (1).

        Parameters
        ----------
        w
            Angular frequencies (rad/s).
        method
            ``"sparse"`` (SuperLU factorisation per frequency) or ``"dense"``.

        Returns
        -------
        ndarray of complex
            ``G(jω) = [𝒴(jω)⁻¹]_{ii}``, at least 1-D.

        Raises
        ------
        ConfigurationError
            An unknown ``method``.
        """
        from scipy.sparse.linalg import spsolve

        w_arr = np.atleast_1d(np.asarray(w, dtype=float))
        out = np.empty(w_arr.shape, dtype=complex)
        rhs = np.zeros(self.n_nodes, dtype=complex)
        rhs[self.input_node] = 1.0
        for idx, wi in np.ndenumerate(w_arr):
            mat = self.admittance_matrix(1j * wi)
            if method == "sparse":
                x = spsolve(mat, rhs)
            elif method == "dense":
                x = np.linalg.solve(mat.toarray(), rhs)
            else:
                raise ConfigurationError(f"method {method!r} is not 'sparse' or 'dense'")
            out[idx] = x[self.input_node]
        return out


def rewire_ground(network: Network, node_mass: float, name: str = "") -> Network:
    """The network with every branch to :data:`GROUND` ending on one new node of ``node_mass``.

    Parameters
    ----------
    network
        The network.
    node_mass
        Mass of the new node (kg), finite and ≥ 0.
    name
        Name of the new network (default: the old name with ``+end``).

    Returns
    -------
    Network

    Raises
    ------
    ConfigurationError
        ``node_mass`` negative or non-finite.

    Notes
    -----
    For the tree this turns the last layer's ground into a single rigid end mass: the tree is
    then the two-terminal element between its input node and that mass.
    """
    if not np.isfinite(node_mass) or node_mass < 0:
        raise ConfigurationError(f"node_mass = {node_mass} must be finite and non-negative")
    new = network.n_nodes
    branches = [Branch(br.a if br.a != GROUND else new, br.b if br.b != GROUND else new,
                       br.kind, br.k, br.c, br.admittance, br.name) for br in network.branches]
    return Network(masses=np.append(network.masses, node_mass), branches=branches,
                   input_node=network.input_node, name=name or f"{network.name}+end")


def _stamp(rows: list[int], cols: list[int], vals: list, a: int, b: int, w: complex) -> None:
    """Add the Laplacian stamp of a branch of weight ``w`` between ``a`` and ``b``."""
    if a != GROUND:
        rows.append(a)
        cols.append(a)
        vals.append(w)
    if b != GROUND:
        rows.append(b)
        cols.append(b)
        vals.append(w)
    if a != GROUND and b != GROUND:
        rows += [a, b]
        cols += [b, a]
        vals += [-w, -w]
