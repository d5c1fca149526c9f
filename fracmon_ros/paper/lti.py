"""Exact time-domain responses of spring/damper/mass networks, including prescribed base motion.

The report's chapter-3 experiment moves the tree's input node with a prescribed acceleration
(the root-acceleration test input) and watches a mass at the far end; chapter 5 drives ladders and
trees with a force.  Both are linear time-invariant systems built here from the network matrices
(:meth:`~fracmon_ros.core.networks.network.Network.mass_matrix`, ``damping_matrix``,
``stiffness_matrix``):

    M ẍ + C ẋ + K x = f.                                                                      (1)

*Prescribed motion.*  Nodes ``P`` with prescribed displacement ``u(t)`` are removed from the
unknowns; their motion enters the free nodes ``F`` as the force ``−C_FP u̇ − K_FP u``.  ``u`` and
``u̇`` are two extra states driven by the input ``ü`` (the prescribed acceleration), so a piecewise
constant acceleration is reproduced exactly by a zero-order hold whose steps fall on samples.

*Massless nodes.*  Free nodes without mass (``L``) carry no velocity state: their rows of (1) are
``C_LL ẋ_L = f_L − C_LM v_M − C_LP u̇ − K_L· x``, solved for ``ẋ_L`` (``C_LL`` must be
non-singular — every massless node needs a damper path to a massive, prescribed or ground node).
The state is ``z = [x_L, x_M, v_M, u, u̇]`` and

    ż = A z + B w,   y = c z,                                                                  (2)

with ``w`` the force (force-driven) or the prescribed acceleration (base-driven).

*Exact discretisation.*  In modal coordinates (``A = V Λ V⁻¹``) each mode obeys
``η̇ = λ η + β w`` and, over one step ``h`` with ``w`` held (ZOH) or linear (FOH) between samples,

    η[n+1] = e^{λh} η[n] + h φ₁(λh) β w[n]                                  (ZOH)
    η[n+1] = e^{λh} η[n] + h (φ₁ − φ₂)(λh) β w[n] + h φ₂(λh) β w[n+1]       (FOH)          (3)

with ``φ₁(z) = (e^z − 1)/z`` and ``φ₂(z) = (e^z − 1 − z)/z²`` (series for small ``|z|``) —
Hochbruck & Ostermann, "Exponential integrators", Acta Numerica 19 (2010), §2.  When the modal
basis is ill-conditioned the same holds are applied with ``expm`` of the augmented matrix
(Van Loan, IEEE TAC 23, 1978).  Both are exact for inputs of the assumed shape.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, expm
from scipy.signal import fftconvolve

from fracmon_ros.core.networks.network import GROUND, Branch, Network

__all__ = ["StateSpace", "mechanical_state_space", "simulate", "phi_functions",
           "rewire_ground"]

_MODAL_CONDITION_LIMIT = 1e8
_DENSE_ORDER_LIMIT = 400


@dataclass(frozen=True)
class StateSpace:
    """``ż = A z + B w``, ``y = c z`` (single input, single output), eq. (2)."""

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    labels: tuple[str, ...] = ()

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])


def rewire_ground(network: Network, node_mass: float, name: str = "") -> Network:
    """The network with every branch to :data:`GROUND` ending on one new node of ``node_mass``.

    For the tree this turns the last layer's ground into a single rigid end mass: the tree is
    then the two-terminal element between its input node and that mass.
    """
    if not np.isfinite(node_mass) or node_mass < 0:
        raise ValueError(f"node_mass = {node_mass} must be finite and non-negative")
    new = network.n_nodes
    branches = [Branch(br.a if br.a != GROUND else new, br.b if br.b != GROUND else new,
                       br.kind, br.k, br.c, br.admittance, br.name) for br in network.branches]
    return Network(masses=np.append(network.masses, node_mass), branches=branches,
                   input_node=network.input_node, name=name or f"{network.name}+end")


def mechanical_state_space(network: Network, output_node: int, force_node: int | None = None,
                           prescribed_node: int | None = None) -> StateSpace:
    """Eq. (2) for ``network``: input = force at ``force_node`` or acceleration of
    ``prescribed_node`` (exactly one of the two), output = displacement of ``output_node``."""
    if (force_node is None) == (prescribed_node is None):
        raise ValueError("give exactly one of force_node (force input) or prescribed_node "
                         "(prescribed acceleration input)")
    n = network.n_nodes
    for label, node in (("output_node", output_node), ("force_node", force_node),
                        ("prescribed_node", prescribed_node)):
        if node is not None and not 0 <= node < n:
            raise ValueError(f"{label} = {node} is not a node of the network (0…{n - 1})")
    if prescribed_node is not None and output_node == prescribed_node:
        raise ValueError("output_node is the prescribed node: its motion is the input itself")
    m_all = np.asarray(network.masses, dtype=float)
    c_all = network.damping_matrix().toarray()
    k_all = network.stiffness_matrix().toarray()
    free = np.array([i for i in range(n) if i != prescribed_node], dtype=int)
    massive = free[m_all[free] > 0]
    massless = free[m_all[free] == 0]
    p = [] if prescribed_node is None else [prescribed_node]
    n_l, n_m, n_p = massless.size, massive.size, len(p)
    size = n_l + 2 * n_m + 2 * n_p
    # state layout
    i_l = np.arange(n_l)
    i_xm = n_l + np.arange(n_m)
    i_vm = n_l + n_m + np.arange(n_m)
    i_u = n_l + 2 * n_m + np.arange(n_p)
    i_ud = i_u + n_p

    def select(idx: np.ndarray) -> np.ndarray:
        out = np.zeros((idx.size, size))
        out[np.arange(idx.size), idx] = 1.0
        return out

    s_l, s_xm, s_vm, s_u, s_ud = (select(i) for i in (i_l, i_xm, i_vm, i_u, i_ud))
    force = np.zeros(n)
    if force_node is not None:
        force[force_node] = 1.0
    pp = np.array(p, dtype=int)

    def blk(mat: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return mat[np.ix_(rows, cols)]

    a = np.zeros((size, size))
    b = np.zeros(size)
    e_l = np.zeros((n_l, size))
    e_f = np.zeros(n_l)
    if n_l:
        c_ll = blk(c_all, massless, massless)
        try:
            factor = cho_factor(c_ll)
        except np.linalg.LinAlgError:
            factor = None
        pivots = np.abs(np.diag(factor[0])) if factor is not None else np.zeros(1)
        if factor is None or pivots.min() ** 2 < 1e-13 * pivots.max() ** 2:
            raise ValueError("massless nodes without a damper path to a massive, prescribed or "
                             "ground node: C restricted to the massless nodes is singular")
        rhs = (-blk(k_all, massless, massless) @ s_l - blk(k_all, massless, massive) @ s_xm
               - blk(c_all, massless, massive) @ s_vm)
        if n_p:
            rhs = rhs - blk(k_all, massless, pp) @ s_u - blk(c_all, massless, pp) @ s_ud
        e_l = cho_solve(factor, rhs)
        e_f = cho_solve(factor, force[massless])
        a[i_l] = e_l
        b[i_l] = e_f
    if n_m:
        m_inv = 1.0 / m_all[massive]
        acc = (-blk(c_all, massive, massless) @ e_l - blk(c_all, massive, massive) @ s_vm
               - blk(k_all, massive, massless) @ s_l - blk(k_all, massive, massive) @ s_xm)
        acc_f = force[massive] - blk(c_all, massive, massless) @ e_f
        if n_p:
            acc = acc - blk(c_all, massive, pp) @ s_ud - blk(k_all, massive, pp) @ s_u
        a[i_xm] = s_vm
        a[i_vm] = m_inv[:, None] * acc
        b[i_vm] = m_inv * acc_f
    if n_p:
        a[i_u] = s_ud
        b[i_ud] = 1.0
    c_out = np.zeros(size)
    where_l = np.flatnonzero(massless == output_node)
    where_m = np.flatnonzero(massive == output_node)
    if where_l.size:
        c_out[i_l[where_l[0]]] = 1.0
    else:
        c_out[i_xm[where_m[0]]] = 1.0
    labels = tuple([f"x{i}" for i in massless] + [f"x{i}" for i in massive]
                   + [f"v{i}" for i in massive] + [f"u{i}" for i in p] + [f"du{i}" for i in p])
    return StateSpace(A=a, B=b, c=c_out, labels=labels)


def phi_functions(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``φ₁(z) = (e^z − 1)/z`` and ``φ₂(z) = (e^z − 1 − z)/z²``, by series where ``|z| < 1e-2``."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1e-2
    zs = np.where(small, 1.0, z)
    with np.errstate(invalid="ignore", divide="ignore"):
        phi1 = np.where(small, 0, np.expm1(zs) / zs)
        phi2 = np.where(small, 0, (np.expm1(zs) - zs) / zs**2)
    zz = z[small]
    phi1[small] = 1 + zz / 2 + zz**2 / 6 + zz**3 / 24 + zz**4 / 120 + zz**5 / 720
    phi2[small] = 0.5 + zz / 6 + zz**2 / 24 + zz**3 / 120 + zz**4 / 720 + zz**5 / 5040
    return phi1, phi2


def simulate(ss: StateSpace, w: Sequence[float] | np.ndarray, dt: float,
             hold: str = "foh", method: str = "auto") -> np.ndarray:
    """Output samples ``y[n] = c z(n dt)`` from rest for input samples ``w[n] = w(n dt)``, eq. (3).

    ``hold`` is ``"zoh"`` (input constant on ``[t_n, t_{n+1})``) or ``"foh"`` (linear between
    samples).  ``method`` is ``"modal"``, ``"expm"`` or ``"auto"``: modal for symmetric ``A``
    (``eigh``), dense ``expm`` for other systems of up to 400 states (the prescribed-motion states
    form a Jordan block, which has no modal basis), else modal unless the eigenvector basis is
    ill-conditioned.
    """
    if hold not in ("zoh", "foh"):
        raise ValueError(f"hold {hold!r} is not 'zoh' or 'foh'")
    if method not in ("auto", "modal", "expm"):
        raise ValueError(f"method {method!r} is not 'auto', 'modal' or 'expm'")
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt = {dt} must be finite and positive")
    u = np.asarray(w, dtype=float)
    if u.ndim != 1 or not np.all(np.isfinite(u)):
        raise ValueError("input samples must be a finite 1-D array")
    symmetric = np.allclose(ss.A, ss.A.T, rtol=0, atol=1e-12 * max(1.0, np.abs(ss.A).max()))
    if method == "auto" and not symmetric and ss.order <= _DENSE_ORDER_LIMIT:
        method = "expm"   # small non-normal systems (e.g. the Jordan block of base motion)
    use_modal = method == "modal"
    if method == "auto" or use_modal:
        if symmetric:
            lam, vec = np.linalg.eigh(ss.A)
            vec_inv = vec.T
            cond = 1.0
        else:
            lam, vec = np.linalg.eig(ss.A)
            cond = np.linalg.cond(vec)
            vec_inv = np.linalg.inv(vec) if np.isfinite(cond) else None
        if method == "auto":
            use_modal = cond < _MODAL_CONDITION_LIMIT
        elif cond >= _MODAL_CONDITION_LIMIT:
            raise ValueError(f"modal basis is ill-conditioned (cond {cond:.3g}); use method='expm'")
    if use_modal:
        return _simulate_modal(lam, vec, vec_inv, ss, u, dt, hold)
    return _simulate_expm(ss, u, dt, hold)


def _simulate_modal(lam: np.ndarray, vec: np.ndarray, vec_inv: np.ndarray, ss: StateSpace,
                    u: np.ndarray, dt: float, hold: str, chunk: int = 2048) -> np.ndarray:
    """Eq. (3) summed as convolutions: ``y[n] = Σ_k h₀[n−1−k] w[k] + h₁[n−1−k] w[k+1]`` with
    ``h_i[j] = Re Σ_modes c_m e^{λ_m j h} g_{i,m}`` (powers built chunk by chunk)."""
    beta = vec_inv @ ss.B
    out_w = ss.c @ vec
    z = lam * dt
    phi1, phi2 = phi_functions(z)
    if hold == "zoh":
        g0, g1 = dt * phi1 * beta, np.zeros_like(beta)
    else:
        g0, g1 = dt * (phi1 - phi2) * beta, dt * phi2 * beta
    y = np.zeros(u.size)
    if u.size < 2:
        return y
    n = u.size - 1
    h0 = np.empty(n)
    h1 = np.empty(n)
    w0, w1 = out_w * g0, out_w * g1
    for start in range(0, n, chunk):
        j = np.arange(start, min(n, start + chunk))
        powers = np.exp(np.outer(j, z))
        h0[j] = (powers @ w0).real
        h1[j] = (powers @ w1).real
    y[1:] = fftconvolve(h0, u[:-1])[:n] + fftconvolve(h1, u[1:])[:n]
    return y


def _simulate_expm(ss: StateSpace, u: np.ndarray, dt: float, hold: str) -> np.ndarray:
    """Van Loan discretisation, then ``y[n] = Σ_k c Φ^{n−1−k} (Γ₀ w[k] + Γ₁ w[k+1])``: the rows
    ``c Φ^j`` are built by doubling (``[R; R Φ^L]``, BLAS-3) and the sums are FFT convolutions."""
    n = ss.order
    big = np.zeros((n + 2, n + 2))
    big[:n, :n] = ss.A * dt
    big[:n, n] = ss.B * dt
    big[n, n + 1] = 1.0
    e = expm(big)
    phi = e[:n, :n]
    gam = e[:n, n]               # h φ₁(Ah) B
    gam2 = e[:n, n + 1]          # h φ₂(Ah) B
    if hold == "zoh":
        g0, g1 = gam, np.zeros(n)
    else:
        g0, g1 = gam - gam2, gam2
    y = np.zeros(u.size)
    if u.size < 2:
        return y
    rows = ss.c[None, :]
    power = phi
    while rows.shape[0] < u.size - 1:
        rows = np.vstack([rows, rows @ power])
        power = power @ power
    rows = rows[: u.size - 1]
    h0, h1 = rows @ g0, rows @ g1
    u_next = u[1:]
    y[1:] = fftconvolve(h0, u[:-1])[: u.size - 1] + fftconvolve(h1, u_next)[: u.size - 1]
    return y
