"""State-space models of spring/damper networks and their exact discretisation.

**Continuous model.**  A network of nodes with masses ``m_i ≥ 0`` joined by springs and dampers
(:class:`~fracmon_ros.core.networks.network.Network`) obeys the nodal equations

    M ẍ + C ẋ + K x = e_in f,                                                              (1)

with ``M = diag(m)``, ``C`` and ``K`` the grounded damping and stiffness Laplacians and ``e_in`` the
unit vector of the input node.  ``M`` is singular as soon as a node is massless, so (1) is a
differential-algebraic system; it is reduced to an ordinary state-space model

    ż = A z + B f,     y = C_y z + D f                                                    (2)

as follows.  Split the massless nodes into the connected components of the graph of dampers
*between massless nodes*.  A component is **anchored** if one of its nodes has a damper to the
ground or to a node with mass, otherwise it is **floating** (a massless node with no damper at all
is a floating component of one node).  On massless nodes write ``x_m = W p + Z q_z`` with ``Z`` the
normalised indicator vectors of the floating components and ``W`` an orthonormal complement: unit
vectors of the nodes of anchored components, and an orthonormal basis of the zero-mean vectors on
each floating component of two or more nodes.  Then ``Zᵀ C = 0`` (the null space of the massless
block of ``C`` is exactly span ``Z``) and the ``Zᵀ`` rows of (1) are algebraic,

    Zᵀ (K x − e_in f) = 0   ⇒   q_z = −K_zz⁻¹ Zᵀ K T₀ q + K_zz⁻¹ Zᵀ e_in f,   K_zz = Zᵀ K Z,   (3)

the static condensation of the nodes that are held by springs only (Guyan reduction).  ``K_zz`` is
a grounded Laplacian of the floating components: it is non-singular unless a group of floating
components has no spring to the rest of the network — such a network has no unique response and
is rejected with the nodes named.  With the configuration ``q = [p; x_M]`` (``x_M`` = displacements
of the nodes with mass, ``T₀`` the injection of ``q`` into node space) the node displacements are
``x = P q + π f`` and the remaining rows of (1), projected on ``T₀``, give the reduced system

    M_q q̈ + C_q q̇ + K_q q = b_q f,   M_q = diag(0, M_M),  C_q = T₀ᵀ C T₀,
    K_q = T₀ᵀ K P  (a symmetric Schur complement),  b_q = T₀ᵀ (e_in − K π).                  (4)

Its ``p`` block is first order (``C_pp`` is positive definite by construction), its ``x_M`` block
second order, so the state is ``z = [p; x_M; v_M]`` and ``E ż = F z + G f`` with the block lower
triangular ``E = [[C_pp, 0, 0], [0, I, 0], [C_Mp, 0, M_M]]`` gives ``A = E⁻¹F``, ``B = E⁻¹G``.
For a network without masses ``A = −C_q⁻¹ K_q`` with ``C_q`` positive definite and ``K_q``
positive semi-definite: ``A`` is similar to a symmetric matrix, diagonalisable with real
eigenvalues ``≤ 0``, and the generalised symmetric eigenproblem ``K_q v = ω C_q v`` gives a
perfectly conditioned modal basis.  The 7-layer massless tree has 127 states (every node has a
damper path to ground), the massless N-vehicle ladder N states.

**Exact discretisation** at sample period ``Δt`` (e.g. Franklin, Powell & Workman, *Digital Control
of Dynamic Systems*, 3rd ed., §4.3.3 and §6.3.2).  With ``φ₁(X) = (e^X − I) X⁻¹`` and
``φ₂(X) = (e^X − I − X) X⁻²`` (entire functions),

    z[n+1] = Φ z[n] + Γ₀ f[n] + Γ₁ f[n+1],    Φ = e^{AΔt},                                  (5)

* zero-order hold (force constant ``f[n]`` on ``[t_n, t_{n+1})``):
  ``Γ₀ = Δt φ₁(AΔt) B``, ``Γ₁ = 0``;
* first-order (triangle) hold (force linear between the samples):
  ``Γ₀ = Δt (φ₁ − φ₂)(AΔt) B``, ``Γ₁ = Δt φ₂(AΔt) B``.

Both are exact for forces of the stated shape.  In modal coordinates (``A = V Λ V⁻¹``) every
function acts on the eigenvalues; otherwise (defective or ill-conditioned eigenvectors) ``Φ``,
``Δt φ₁ B`` and ``Δt φ₂ B`` are the blocks of one matrix exponential (Van Loan, IEEE TAC 23, 1978):

    expm([[AΔt, BΔt, 0], [0, 0, 1], [0, 0, 0]]) = [[Φ, Δt φ₁(AΔt)B, Δt φ₂(AΔt)B], …].         (6)

**Prescribed motion of the input node** (``drive="acceleration"``, e.g. a base excitation).  The
input node's displacement ``u`` and velocity ``u̇`` become states driven by its acceleration
``w = ü``: the node is treated like a node with mass (so dampers to it anchor massless nodes) and
its row of (1) is replaced by ``v̇_in = w``; the force vector ``e_in f`` is zero.  The other rows
then see the prescribed motion as the force ``−C_FP u̇ − K_FP u``.  A piecewise constant
acceleration is reproduced exactly by a zero-order hold whose steps fall on samples.  ``A`` has the
Jordan block of ``ü = w``, so its eigenvector basis is ill-conditioned and ``"auto"`` falls back
to the matrix exponential (6).

Zero-order hold delays the response by half a sample against ``G(jω)`` (it biases frequency
response estimates); the triangle hold does not, which is why it is the default for simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from fracmon_ros.core.errors import ConfigurationError, InputDataError, NumericalError
from fracmon_ros.core.networks.network import GROUND, Network

__all__ = [
    "Hold",
    "Drive",
    "DiscretizationMethod",
    "NodeMap",
    "StateSpace",
    "DiscreteStateSpace",
    "ModalForm",
    "network_state_space",
    "modal_form",
    "select_modal_form",
    "discretize",
    "phi_functions",
    "modal_gains",
    "expm_discretization",
    "check_dt",
    "check_hold",
]

Hold = Literal["zoh", "foh"]
Drive = Literal["force", "acceleration"]
DiscretizationMethod = Literal["auto", "modal", "expm"]
FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

_HOLDS: tuple[str, ...] = ("zoh", "foh")
_DRIVES: tuple[str, ...] = ("force", "acceleration")
_METHODS: tuple[str, ...] = ("auto", "modal", "expm")
_MAX_EIGVEC_COND = 1e8
"""Above this condition number of the (column-normalised) eigenvector matrix the modal form is
not trusted and the matrix exponential (6) is used instead."""


def check_dt(dt: float) -> float:
    """``dt`` as a float, checked finite and positive.

    Parameters
    ----------
    dt
        Sample period (s).

    Returns
    -------
    float

    Raises
    ------
    ConfigurationError
        ``dt`` not a finite positive real.
    """
    try:
        value = float(dt)
    except (TypeError, ValueError):
        raise ConfigurationError(f"dt must be a real number, got {dt!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise ConfigurationError(f"dt = {dt!r} must be finite and positive (sample period in s)")
    return value


def check_hold(hold: str) -> str:
    """``hold``, checked to be ``"zoh"`` or ``"foh"``.

    Parameters
    ----------
    hold
        The hold.

    Returns
    -------
    str

    Raises
    ------
    ConfigurationError
        Any other value.
    """
    if hold not in _HOLDS:
        raise ConfigurationError(f"hold must be one of {_HOLDS}, got {hold!r}")
    return hold


# ---------------------------------------------------------------------------------- node maps


@dataclass(frozen=True)
class NodeMap:
    """How the state ``z = [p; x_M; v_M]`` of a :class:`StateSpace` relates to the nodes.

    Attributes
    ----------
    n_nodes
        Number of nodes.
    massless_nodes
        The nodes without a state of their own.
    mass_nodes
        The nodes whose displacement and velocity are states.
    massless_basis
        ``W`` (rows: ``massless_nodes``, columns: ``p``).
    displacement, displacement_force
        ``P`` (n_nodes × n_config) and ``π`` (n_nodes): all node displacements
        ``x = P q + π f`` from the configuration ``q = z[:n_config] = [p; x_M]`` and the force,
        eq. (3).
    """

    n_nodes: int
    massless_nodes: npt.NDArray[np.intp]
    mass_nodes: npt.NDArray[np.intp]
    massless_basis: FloatArray
    displacement: FloatArray
    displacement_force: FloatArray

    @property
    def n_config(self) -> int:
        """Number of configuration coordinates ``[p; x_M]``."""
        return int(self.displacement.shape[1])

    @property
    def n_states(self) -> int:
        """Number of states ``[p; x_M; v_M]``."""
        return self.n_config + int(self.mass_nodes.size)


@dataclass(frozen=True)
class StateSpace:
    """Continuous LTI model (2) ``ż = A z + B f``, ``y = C z + D f`` of a network.

    The input is the force (N) at the network's input node (or, built with
    ``drive="acceleration"``, its prescribed acceleration in m/s²); output ``j`` is the
    displacement (m) of node ``output_nodes[j]``.

    Attributes
    ----------
    A, B, C, D
        Dense arrays, (n × n), (n × 1), (n_out × n), (n_out × 1).
    state_names
        Each state: ``"x[i]"`` displacement and ``"v[i]"`` velocity of node ``i``,
        ``"p[i,j,…]#k"`` the ``k``-th zero-mean coordinate of a floating group of massless nodes.
    output_nodes
        The output nodes.
    node_map
        How the state relates to the nodes.
    symmetric_pencil
        ``(K_q, C_q)`` when the network has no masses (then ``A = −C_q⁻¹ K_q``, both symmetric,
        ``C_q`` positive definite), else None.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    state_names: tuple[str, ...]
    output_nodes: tuple[int, ...]
    node_map: NodeMap
    symmetric_pencil: tuple[FloatArray, FloatArray] | None = None

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])

    def transfer(self, w: npt.ArrayLike) -> ComplexArray:
        """Frequency response ``C (jωI − A)⁻¹ B + D`` at ``w`` (rad/s).

        Parameters
        ----------
        w
            Angular frequencies (rad/s).

        Returns
        -------
        ndarray of complex
            Shape ``w.shape + (n_out,)`` (``w`` at least 1-D).
        """
        w_arr = np.atleast_1d(np.asarray(w, dtype=float))
        out = np.empty(w_arr.shape + (self.C.shape[0],), dtype=complex)
        eye = np.eye(self.n_states)
        for idx, wi in np.ndenumerate(w_arr):
            if self.n_states:
                x = np.linalg.solve(1j * wi * eye - self.A, self.B[:, 0])
                out[idx] = self.C @ x + self.D[:, 0]
            else:
                out[idx] = self.D[:, 0]
        return out

    # --- physical state ------------------------------------------------------------------------
    def _check_state(self, state: npt.ArrayLike, name: str = "state") -> FloatArray:
        z = np.asarray(state, dtype=float)
        if z.shape != (self.n_states,):
            raise InputDataError(f"{name} must have shape ({self.n_states},), got {z.shape}")
        if not np.all(np.isfinite(z)):
            raise InputDataError(f"{name} must be finite")
        return z

    def node_displacements(self, state: npt.ArrayLike, force: float = 0.0) -> FloatArray:
        """Displacement of every node for state ``z`` and current force ``f``: ``x = P q + π f``.

        Parameters
        ----------
        state
            ``z``.
        force
            ``f`` (N).

        Returns
        -------
        ndarray
            One displacement per node (m).
        """
        z = self._check_state(state)
        nm = self.node_map
        return nm.displacement @ z[: nm.n_config] + nm.displacement_force * float(force)

    def node_velocities(self, state: npt.ArrayLike, force: float = 0.0) -> FloatArray:
        """Velocity of every node, ``ẋ = P q̇`` with ``q̇`` from (2).

        Parameters
        ----------
        state
            ``z``.
        force
            ``f`` (N).

        Returns
        -------
        ndarray
            One velocity per node (m/s): exact for nodes with mass (their velocity is a
            state) and for massless nodes with a damper path; for spring-held massless nodes
            it omits the ``π ḟ`` term (the force rate is unknown).
        """
        z = self._check_state(state)
        nm = self.node_map
        qdot = (self.A @ z + self.B[:, 0] * float(force))[: nm.n_config]
        return nm.displacement @ qdot

    def state_from_nodes(
        self, displacements: npt.ArrayLike, velocities: npt.ArrayLike | None = None
    ) -> FloatArray:
        """State ``z`` whose node displacements/velocities best match the given ones.

        Parameters
        ----------
        displacements
            One per node.
        velocities
            One per node; None: 0.

        Returns
        -------
        ndarray
            ``z``: ``p = Wᵀ x_m`` (exact when ``x`` satisfies the constraints (3), a least-squares
            projection otherwise), ``x_M`` and ``v_M`` taken from the nodes with mass.

        Raises
        ------
        InputDataError
            An array not of one entry per node.
        """
        nm = self.node_map
        x = np.asarray(displacements, dtype=float)
        if x.shape != (nm.n_nodes,):
            raise InputDataError(f"displacements must have shape ({nm.n_nodes},), got {x.shape}")
        v = np.zeros(nm.n_nodes) if velocities is None else np.asarray(velocities, dtype=float)
        if v.shape != (nm.n_nodes,):
            raise InputDataError(f"velocities must have shape ({nm.n_nodes},), got {v.shape}")
        p = nm.massless_basis.T @ x[nm.massless_nodes]
        return np.concatenate([p, x[nm.mass_nodes], v[nm.mass_nodes]])


# ----------------------------------------------------------------------------- construction


def _resolve_outputs(network: Network, outputs: Sequence[int] | str | None) -> tuple[int, ...]:
    n = network.n_nodes
    if outputs is None:
        return (network.input_node,)
    if isinstance(outputs, str):
        if outputs == "all":
            return tuple(range(n))
        raise ConfigurationError("outputs must be None, 'all' or a sequence of node indices, "
                                 f"got {outputs!r}")
    nodes = tuple(int(o) for o in np.atleast_1d(np.asarray(outputs)))
    if not nodes:
        raise ConfigurationError("outputs is empty; give at least one node index")
    bad = [o for o in nodes if not 0 <= o < n]
    if bad:
        raise ConfigurationError(f"outputs {bad} are not nodes of {network.name} (valid 0…{n - 1})")
    return nodes


def _zero_mean_basis(size: int) -> FloatArray:
    """Orthonormal basis (size × size−1) of vectors orthogonal to the ones vector."""
    return sla.null_space(np.ones((1, size)))


def network_state_space(
    network: Network, outputs: Sequence[int] | str | None = None, drive: Drive = "force"
) -> StateSpace:
    """State-space model (2) of ``network``: input at its input node → displacement(s).

    Parameters
    ----------
    network
        The spring/damper network.
    outputs
        None (the input node, the compliance ``G(s)``), ``"all"`` (every node, in node order) or
        a sequence of node indices.
    drive
        ``"force"`` (the input is the force at the input node) or ``"acceleration"`` (the input
        node's motion is prescribed, the input is its acceleration).

    Returns
    -------
    StateSpace

    Raises
    ------
    ConfigurationError
        An unknown ``drive`` or output, a branch that is a general admittance, or a group of
        massless nodes held by nothing (the network has no unique response).
    NumericalError
        The condensed stiffness of spring-held massless nodes is singular.

    Notes
    -----
    Massless nodes are handled by eliminating the index-1 algebraic part, eqs. (3)–(4) of the
    module docstring (static condensation, Guyan reduction).
    """
    if drive not in _DRIVES:
        raise ConfigurationError(f"drive must be one of {_DRIVES}, got {drive!r}")
    n = network.n_nodes
    out_nodes = _resolve_outputs(network, outputs)
    masses = network.masses
    # sparse Laplacians and selection matrices: for a 1000-node ladder the dense products
    # were most of a second, the sparse ones are milliseconds
    K = network.stiffness_matrix()
    Cd = network.damping_matrix()
    e_in = np.zeros(n)
    carries_state = masses > 0  # displacement and velocity are states
    if drive == "force":
        e_in[network.input_node] = 1.0
    else:
        carries_state[network.input_node] = True

    mass_nodes = np.flatnonzero(carries_state)
    massless = np.flatnonzero(~carries_state)
    pos = np.full(n, -1)
    pos[massless] = np.arange(massless.size)

    # Damper graph between massless nodes; anchors = dampers to ground or to a node with mass.
    anchored = np.zeros(massless.size, dtype=bool)
    rows: list[int] = []
    cols: list[int] = []
    for br in network.branches:
        if br.c <= 0:
            continue
        ends = [e for e in (br.a, br.b) if e != GROUND and not carries_state[e]]
        if len(ends) == 2:
            rows.append(int(pos[ends[0]]))
            cols.append(int(pos[ends[1]]))
        elif len(ends) == 1:
            anchored[pos[ends[0]]] = True
    graph = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(massless.size,) * 2)
    n_comp, labels = connected_components(graph, directed=False)
    comp_anchored = np.zeros(n_comp, dtype=bool)
    np.logical_or.at(comp_anchored, labels, anchored)

    w_cols: list[FloatArray] = []
    names: list[str] = []
    z_cols: list[FloatArray] = []
    floating_groups: list[npt.NDArray[np.intp]] = []
    for mi in np.flatnonzero(comp_anchored[labels]):  # anchored nodes, in node order
        col = np.zeros(massless.size)
        col[mi] = 1.0
        w_cols.append(col)
        names.append(f"x[{massless[mi]}]")
    for comp in np.flatnonzero(~comp_anchored):
        members = np.flatnonzero(labels == comp)
        floating_groups.append(massless[members])
        zc = np.zeros(massless.size)
        zc[members] = 1.0 / np.sqrt(members.size)
        z_cols.append(zc)
        if members.size > 1:
            basis = _zero_mean_basis(members.size)
            label = ",".join(str(int(massless[mi])) for mi in members)
            for j in range(basis.shape[1]):
                col = np.zeros(massless.size)
                col[members] = basis[:, j]
                w_cols.append(col)
                names.append(f"p[{label}]#{j}")
    W = np.array(w_cols).T.reshape(massless.size, len(w_cols))
    Z = np.array(z_cols).T.reshape(massless.size, len(z_cols))
    n_p, n_M, n_z = W.shape[1], mass_nodes.size, Z.shape[1]
    n_cfg = n_p + n_M

    T0 = np.zeros((n, n_cfg))
    T0[massless, :n_p] = W
    T0[mass_nodes, n_p:] = np.eye(n_M)
    T0s = sp.csr_matrix(T0)
    Tz = np.zeros((n, n_z))
    Tz[massless, :] = Z

    if n_z:
        _check_floating_held(network, floating_groups, masses)
        Kzz = Tz.T @ (K @ Tz)
        try:
            cho = sla.cho_factor(Kzz)
        except np.linalg.LinAlgError:
            nodes = sorted(int(i) for g in floating_groups for i in g)
            raise NumericalError(
                f"{network.name}: the massless nodes {nodes} (held by springs only) "
                "have a singular condensed stiffness; the network cannot be "
                "reduced") from None
        P = T0 - Tz @ sla.cho_solve(cho, (T0s.T @ (K @ Tz)).T)
        pi_f = Tz @ sla.cho_solve(cho, Tz.T @ e_in)
    else:
        P = T0
        pi_f = np.zeros(n)

    Cq = (T0s.T @ Cd @ T0s).toarray()
    Kq = np.asarray(T0s.T @ (K @ P))
    Kq = 0.5 * (Kq + Kq.T)
    bq = T0s.T @ (e_in - K @ pi_f)

    n_st = n_cfg + n_M
    E = np.zeros((n_st, n_st))
    F = np.zeros((n_st, n_st))
    G = np.zeros(n_st)
    ip, iM, iv = slice(0, n_p), slice(n_p, n_cfg), slice(n_cfg, n_st)
    E[ip, ip] = Cq[ip, ip]
    E[iM, iM] = np.eye(n_M)
    E[iv, ip] = Cq[iM, ip]
    E[iv, iv] = np.diag(masses[mass_nodes])
    F[ip, :n_cfg] = -Kq[ip, :]
    F[ip, iv] = -Cq[ip, iM]
    F[iM, iv] = np.eye(n_M)
    F[iv, :n_cfg] = -Kq[iM, :]
    F[iv, iv] = -Cq[iM, iM]
    G[ip] = bq[ip]
    G[iv] = bq[iM]
    if drive == "acceleration":  # v̇_in = w replaces the input node's row of (1)
        row = n_cfg + int(np.flatnonzero(mass_nodes == network.input_node)[0])
        E[row] = 0.0
        E[row, row] = 1.0
        F[row] = 0.0
        G[row] = 1.0
    if n_st and (e := _diagonal(E)) is not None:  # e.g. every damper to the ground
        A = F / e[:, None]
        B = G / e
    elif n_st:
        A = np.linalg.solve(E, F)
        B = np.linalg.solve(E, G)
    else:
        A = np.zeros((0, 0))
        B = np.zeros(0)

    out_idx = np.asarray(out_nodes, dtype=int)
    Cy = np.zeros((out_idx.size, n_st))
    Cy[:, :n_cfg] = P[out_idx]
    Dy = pi_f[out_idx][:, None]
    names += [f"x[{i}]" for i in mass_nodes] + [f"v[{i}]" for i in mass_nodes]

    node_map = NodeMap(n_nodes=n, massless_nodes=massless, mass_nodes=mass_nodes,
                       massless_basis=W, displacement=P, displacement_force=pi_f)
    pencil = (Kq.copy(), 0.5 * (Cq + Cq.T)) if n_M == 0 else None
    return StateSpace(A=A, B=B[:, None], C=Cy, D=Dy, state_names=tuple(names),
                      output_nodes=out_nodes, node_map=node_map, symmetric_pencil=pencil)


def _check_floating_held(network: Network, groups: list[npt.NDArray[np.intp]],
                         masses: FloatArray) -> None:
    """Raise ConfigurationError naming floating massless groups that no spring ties to the rest."""
    group_of = {int(node): g for g, members in enumerate(groups) for node in members}
    n_g = len(groups)
    held = np.zeros(n_g, dtype=bool)
    rows: list[int] = []
    cols: list[int] = []
    for br in network.branches:
        if br.k <= 0:
            continue
        ga, gb = group_of.get(br.a), group_of.get(br.b)
        if ga is not None and gb is not None:
            if ga != gb:
                rows.append(ga)
                cols.append(gb)
        elif ga is not None:
            held[ga] = True
        elif gb is not None:
            held[gb] = True
    graph = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_g, n_g))
    n_comp, labels = connected_components(graph, directed=False)
    comp_held = np.zeros(n_comp, dtype=bool)
    np.logical_or.at(comp_held, labels, held)
    loose = np.flatnonzero(~comp_held[labels])
    if loose.size:
        nodes = sorted(int(i) for g in loose for i in groups[g])
        raise ConfigurationError(
            f"{network.name}: massless node(s) {nodes} have no damper to the ground or to a "
            "node with mass and no spring to the rest of the network, so their motion is "
            "undetermined; give them a mass, a damper path or a spring path")


# ------------------------------------------------------------------------- discretisation


def phi_functions(z: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``φ₁(z) = (e^z − 1)/z`` and ``φ₂(z) = (e^z − 1 − z)/z²``, elementwise, accurate near 0.

    Parameters
    ----------
    z
        Real or complex arguments.

    Returns
    -------
    tuple of ndarray
        ``(φ₁(z), φ₂(z))``.

    Notes
    -----
    Taylor series ``φ₁ = Σ z^k/(k+1)!``, ``φ₂ = Σ z^k/(k+2)!`` for ``|z| < 0.5`` (30 terms, error
    below 1e-40), closed forms with ``expm1`` elsewhere.  The switch point is set by accuracy:
    ``(e^z − 1 − z)/z²`` subtracts ``z`` from ``expm1(z) ≈ z`` and so loses about
    ``log₁₀(2/|z|)`` digits to cancellation (5 at ``|z| = 1e-5``), while at ``|z| ≥ 0.5`` the loss
    is under one digit; the series is accurate to rounding on the whole disc ``|z| < 0.5``.
    """
    z = np.asarray(z)
    dtype = np.complex128 if np.iscomplexobj(z) else np.float64
    z = z.astype(dtype)
    phi1 = np.empty_like(z)
    phi2 = np.empty_like(z)
    small = np.abs(z) < 0.5
    zs = z[small]
    s1 = np.zeros_like(zs)
    s2 = np.zeros_like(zs)
    for k in range(29, -1, -1):  # Horner: φ₁ = 1/1! + z/2! + …, φ₂ = 1/2! + z/3! + …
        s1 = s1 * zs / (k + 2) + 1.0
        s2 = s2 * zs / (k + 3) + 1.0
    phi1[small] = s1
    phi2[small] = s2 / 2.0
    zl = z[~small]
    em1 = np.expm1(zl)
    phi1[~small] = em1 / zl
    phi2[~small] = (em1 - zl) / zl**2
    return phi1, phi2


@dataclass(frozen=True)
class ModalForm:
    """``A = V diag(λ) V⁻¹`` with ``V⁻¹`` given explicitly.

    Real (``λ ≤ 0`` real, ``V`` real and ``Vᵀ C_q V = I``) for networks without masses; complex in
    general.

    Attributes
    ----------
    eigenvalues
        ``λ``.
    V
        Eigenvectors (unit-norm columns).
    Vinv
        ``V⁻¹`` (NaN when ``V`` is numerically singular).
    condition
        The 2-norm condition number of ``V``.
    """

    eigenvalues: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray
    condition: float


def _diagonal(M: np.ndarray) -> np.ndarray | None:
    """The diagonal of ``M`` if every entry off it is zero, else None."""
    d = np.diag(M)
    return None if np.any(M - np.diag(d)) else d


def _pencil_eigh(Kq: np.ndarray, Cq: np.ndarray, d: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``w, V`` of ``Kq v = w Cq v`` with ``Vᵀ Cq V = I`` (ascending ``w``), and the sorted
    eigenvalues of ``Cq``; ``d`` is ``Cq``'s diagonal if it is diagonal (:func:`_diagonal`).

    A diagonal ``Cq`` (every damper to the ground, as in a ladder) makes it the standard problem
    of ``S = Cq^(−1/2) Kq Cq^(−1/2)``, ``V = Cq^(−1/2) Q``; a tridiagonal ``S`` (a chain) is then
    solved by LAPACK's tridiagonal solver (``stemr``, O(n²)) instead of the dense generalised one
    (O(n³): 0.5 s for 1000 nodes, against some 0.05 s).
    """
    if d is None or not np.all(d > 0):
        return (*sla.eigh(Kq, Cq), np.linalg.eigvalsh(Cq))
    r = 1.0 / np.sqrt(d)
    S = (r[:, None] * Kq) * r[None, :]
    n = S.shape[0]
    if n > 2 and not np.any(np.triu(S, 2)):
        w, Q = sla.eigh_tridiagonal(np.diag(S).copy(), np.diag(S, 1).copy())
    else:
        w, Q = np.linalg.eigh(S)
    return w, r[:, None] * Q, np.sort(d)


def modal_form(ss: StateSpace) -> ModalForm:
    """Eigen-decomposition of ``ss.A``: symmetric-definite if possible, else ``scipy eig``.

    Parameters
    ----------
    ss
        The model.

    Returns
    -------
    ModalForm
    """
    n = ss.n_states
    if n == 0:
        empty = np.zeros((0, 0))
        return ModalForm(np.zeros(0), empty, empty, 1.0)
    if ss.symmetric_pencil is not None:
        Kq, Cq = ss.symmetric_pencil
        d = _diagonal(Cq)
        w, V, c_eig = _pencil_eigh(Kq, Cq, d)  # Kq v = w Cq v, Vᵀ Cq V = I
        # Scale columns to unit norm for a meaningful condition number; keep V⁻¹ = D⁻¹ Vᵀ Cq.
        scale = np.linalg.norm(V, axis=0)
        Vn = V / scale
        Vinv = (V.T * d if d is not None else V.T @ Cq) * scale[:, None]
        # V = Cq^(−1/2) Q with Q orthogonal, so cond(V) ≈ cond(Cq)^(1/2) (no SVD needed).
        cond = float(np.sqrt(c_eig[-1] / c_eig[0])) if c_eig[0] > 0 else np.inf
        return ModalForm(-w, Vn, Vinv, cond)
    lam, V = sla.eig(ss.A)
    V = V / np.linalg.norm(V, axis=0)
    cond = float(np.linalg.cond(V))
    if not np.isfinite(cond) or cond > 1e14:
        return ModalForm(lam, V, np.full_like(V, np.nan), cond)
    Vinv = np.linalg.inv(V)
    if np.all(lam.imag == 0) and np.all(V.imag == 0):
        lam, V, Vinv = lam.real, V.real, Vinv.real
    return ModalForm(lam, V, Vinv, cond)


@dataclass(frozen=True)
class DiscreteStateSpace:
    """Exact discretisation (5): ``z[n+1] = Φz[n] + Γ₀f[n] + Γ₁f[n+1]``, ``y[n] = Cz[n] + Df[n]``.

    Attributes
    ----------
    Phi, Gamma0, Gamma1
        ``Φ`` (n × n), ``Γ₀``, ``Γ₁`` (n × 1); ``Gamma1`` is zero for ``hold="zoh"``.
    C, D
        As in the continuous model.
    dt
        Sample period (s).
    hold
        ``"zoh"`` or ``"foh"``.
    method
        How it was computed (``"modal"`` or ``"expm"``).
    """

    Phi: FloatArray
    Gamma0: FloatArray
    Gamma1: FloatArray
    C: FloatArray
    D: FloatArray
    dt: float
    hold: str
    method: str


def select_modal_form(ss: StateSpace, method: str) -> ModalForm | None:
    """The modal form to discretise with, or None for the matrix exponential (6).

    Parameters
    ----------
    ss
        The model.
    method
        ``"modal"`` (raise if the eigenvectors are ill-conditioned), ``"expm"`` (None),
        ``"auto"`` (modal form if its eigenvector condition number is at most 1e8).

    Returns
    -------
    ModalForm or None

    Raises
    ------
    ConfigurationError
        An unknown ``method``.
    NumericalError
        ``"modal"`` with ill-conditioned eigenvectors.
    """
    if method not in _METHODS:
        raise ConfigurationError(f"method must be one of {_METHODS}, got {method!r}")
    if method == "expm":
        return None
    modal = modal_form(ss)
    ok = modal.condition <= _MAX_EIGVEC_COND and np.all(np.isfinite(modal.Vinv))
    if method == "modal" and not ok:
        raise NumericalError(f"method='modal': the eigenvector matrix of A has condition "
                             f"{modal.condition:.3g} > {_MAX_EIGVEC_COND:g}; use 'auto' or 'expm'")
    return modal if ok else None


def modal_gains(modal: ModalForm, b_modal: np.ndarray, dt: float, hold: str
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-mode ``(a, g₀, g₁)``: ``a = e^{λΔt}`` and the hold gains of (5) for modal input ``b``.

    Parameters
    ----------
    modal
        The modal form.
    b_modal
        ``V⁻¹ B``.
    dt
        Sample period (s).
    hold
        ``"zoh"`` or ``"foh"``.

    Returns
    -------
    tuple of ndarray
        ``(a, g₀, g₁)`` per mode.
    """
    z = modal.eigenvalues * dt
    a = np.exp(z)
    phi1, phi2 = phi_functions(z)
    if hold == "zoh":
        return a, dt * phi1 * b_modal, np.zeros_like(a * b_modal)
    return a, dt * (phi1 - phi2) * b_modal, dt * phi2 * b_modal


def expm_discretization(A: FloatArray, B: FloatArray, dt: float, hold: str
                        ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(Φ, Γ₀, Γ₁)`` of (5) from the single matrix exponential (6).

    Parameters
    ----------
    A, B
        The continuous model.
    dt
        Sample period (s).
    hold
        ``"zoh"`` or ``"foh"``.

    Returns
    -------
    tuple of ndarray
        ``(Φ, Γ₀, Γ₁)``.

    Notes
    -----
    Van Loan (IEEE TAC 23, 1978), eq. (6) of the module docstring.
    """
    n = A.shape[0]
    big = np.zeros((n + 2, n + 2))
    big[:n, :n] = A * dt
    big[:n, n] = B[:, 0] * dt
    big[n, n + 1] = 1.0
    ex = sla.expm(big)
    Phi = ex[:n, :n]
    g1 = ex[:n, n : n + 1]  # Δt φ₁(AΔt) B
    g2 = ex[:n, n + 1 : n + 2]  # Δt φ₂(AΔt) B
    if hold == "zoh":
        return Phi, g1, np.zeros_like(g1)
    return Phi, g1 - g2, g2


def discretize(ss: StateSpace, dt: float, hold: Hold = "foh",
               method: DiscretizationMethod = "auto") -> DiscreteStateSpace:
    """Exact discretisation (5) of ``ss`` at period ``dt`` with zero- or first-order hold.

    Parameters
    ----------
    ss
        The continuous model.
    dt
        Sample period (s).
    hold
        ``"zoh"`` or ``"foh"``.
    method
        ``"modal"`` uses the eigen-decomposition (fails if its eigenvectors are ill-conditioned),
        ``"expm"`` the augmented matrix exponential (6), ``"auto"`` the modal form when its
        eigenvector condition number is at most 1e8, else (6).

    Returns
    -------
    DiscreteStateSpace

    Raises
    ------
    ConfigurationError
        A bad ``dt``, ``hold`` or ``method``.
    NumericalError
        ``method="modal"`` with ill-conditioned eigenvectors.

    Notes
    -----
    Eq. (5) of the module docstring (Franklin, Powell & Workman, *Digital Control of Dynamic
    Systems*, 3rd ed., §4.3.3 and §6.3.2).
    """
    dt = check_dt(dt)
    check_hold(hold)
    modal = select_modal_form(ss, method)
    n = ss.n_states
    if n == 0:
        empty = np.zeros((0, 1))
        return DiscreteStateSpace(np.zeros((0, 0)), empty, empty, ss.C, ss.D, dt, hold, "modal")
    if modal is None:
        Phi, G0, G1 = expm_discretization(ss.A, ss.B, dt, hold)
        return DiscreteStateSpace(Phi, G0, G1, ss.C, ss.D, dt, hold, "expm")
    b = modal.Vinv @ ss.B[:, 0]
    a, g0, g1 = modal_gains(modal, b, dt, hold)
    Phi = np.real((modal.V * a) @ modal.Vinv)
    G0 = np.real(modal.V @ g0)[:, None]
    G1 = np.real(modal.V @ g1)[:, None]
    return DiscreteStateSpace(Phi, G0, G1, ss.C, ss.D, dt, hold, "modal")
