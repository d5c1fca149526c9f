"""Tests for fracmon_ros.core.simulation.state_space and fracmon_ros.core.simulation.simulator.

References are independent of the code under test: the exact frequency responses of tree.py and
ladder.py (or a dense nodal solve), and ``scipy.integrate.solve_ivp`` on ODEs written directly
from the network matrices (``C ẋ = e f − K x`` for massless networks, ``M ẍ + C ẋ + K x = e f``
when every node has mass), integrated piecewise between the breakpoints of the force.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
import scipy.linalg
from conftest import TREE
from scipy.integrate import solve_ivp

from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance, ladder_network
from fracmon_ros.core.networks.network import GROUND, Branch, Network, rewire_ground
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance, tree_network
from fracmon_ros.core.simulation.simulator import NetworkSimulator, simulate
from fracmon_ros.core.simulation.state_space import (
    discretize,
    modal_form,
    network_state_space,
    phi_functions,
)

TREE7 = TreeSpec(7, k=2.0, b=1.0)
TREE4_MASS = TreeSpec(4, k=2.0, b=1.0, masses=0.1)
LADDER20_MASS = LadderSpec(20, k=100.0, b=1.0, masses=0.01)


def _mixed_network(masses: list[float]) -> Network:
    """Spring-only massless node 5, a floating damper group {1, 2, 3}, a spring‖damper branch."""
    branches = [
        Branch(0, 1, "spring", k=2.0), Branch(1, GROUND, "spring", k=1.0),
        Branch(1, 2, "damper", c=1.0), Branch(2, 3, "damper", c=0.5),
        Branch(3, GROUND, "spring", k=3.0), Branch(2, GROUND, "spring", k=0.7),
        Branch(0, 4, "spring_damper", k=1.0, c=0.3), Branch(4, GROUND, "damper", c=2.0),
        Branch(4, 5, "spring", k=1.5), Branch(5, GROUND, "spring", k=0.2),
    ]
    return Network(masses=np.asarray(masses, dtype=float), branches=branches, name="mixed")


def _dense_compliance(net: Network, w: np.ndarray) -> np.ndarray:
    """All node displacements per unit input force by a dense nodal solve, shape (nw, n)."""
    rhs = np.zeros(net.n_nodes)
    rhs[net.input_node] = 1.0
    return np.array([np.linalg.solve(net.admittance_matrix(1j * wi).toarray(), rhs) for wi in w])


# --------------------------------------------------------------------------- reference ODEs


def _direct_ode(net: Network) -> tuple[np.ndarray, np.ndarray, int]:
    """``(A, B, n)`` of an ODE written straight from M, C, K; displacement of node i is state i."""
    n = net.n_nodes
    K = net.stiffness_matrix().toarray()
    C = net.damping_matrix().toarray()
    e = np.zeros(n)
    e[net.input_node] = 1.0
    if np.all(net.masses == 0):
        return -np.linalg.solve(C, K), np.linalg.solve(C, e), n
    assert np.all(net.masses > 0)
    minv = 1.0 / net.masses
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-minv[:, None] * K, -minv[:, None] * C]])
    return A, np.concatenate([np.zeros(n), minv * e]), n


def _ivp_reference(net: Network, t: np.ndarray, force: Callable[[float], float],
                   breaks: list[float], outputs: list[int] | None = None) -> np.ndarray:
    """DOP853 (rtol 1e-10, atol 1e-16) between breakpoints; node displacements at ``t``."""
    A, B, n = _direct_ode(net)
    z = np.zeros(A.shape[0])
    nodes = [net.input_node] if outputs is None else outputs
    y = np.empty((t.size, len(nodes)))
    edges = [0.0, *breaks, np.inf]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (t >= lo - 1e-12) & (t < hi - 1e-12)
        end = min(hi, t[-1])
        if lo >= end and not sel.any():
            break
        sol = solve_ivp(lambda tq, zq: A @ zq + B * force(tq), (lo, max(end, lo)), z,
                        method="DOP853", rtol=1e-10, atol=1e-16, dense_output=True)
        assert sol.success, sol.message
        y[sel] = sol.sol(t[sel])[nodes].T
        z = sol.sol(end)
    return y


def _step(t: float) -> float:
    return 1.0 if t < 1.0 else (-1.0 if t < 2.0 else 0.0)


def _trapezoid(t: float) -> float:
    """Piecewise linear with breakpoints at 0, 1, 2, 3, 4 s: exact under a triangle hold.

    It jumps from 0 to 0.5 at t = 0: the state at the first sample is the initial state (rest)
    and the force is interpolated from the first sample on, as in ``scipy.signal.lsim``.
    """
    return float(np.interp(t, [0.0, 1.0, 2.0, 3.0, 4.0], [0.5, 1.0, 1.0, -1.0, 0.0]))


# ------------------------------------------------------------------------- the state space


@pytest.mark.parametrize(
    ("net", "exact"),
    [
        (tree_network(TREE7), lambda w: tree_compliance(TREE7, w)),
        (tree_network(TREE4_MASS), lambda w: tree_compliance(TREE4_MASS, w)),
        (tree_network(TreeSpec(5, masses=[0.0, 0.1, 0.0, 0.2, 0.0])),
         lambda w: tree_compliance(TreeSpec(5, masses=[0.0, 0.1, 0.0, 0.2, 0.0]), w)),
        (ladder_network(LADDER20_MASS), lambda w: ladder_compliance(LADDER20_MASS, w)),
        (ladder_network(LadderSpec(200)), lambda w: ladder_compliance(LadderSpec(200), w)),
    ],
    ids=["tree7", "tree4-mass", "tree5-some-mass", "ladder20-mass", "ladder200"],
)
def test_transfer_function_matches_exact_compliance(net: Network, exact: Callable) -> None:
    w = np.logspace(-2, 2.5, 10)
    ss = network_state_space(net)
    np.testing.assert_allclose(ss.transfer(w)[:, 0], exact(w), rtol=1e-9)


@pytest.mark.parametrize("masses", [[0.0] * 6, [0, 0, 0, 0, 0.3, 0], [0.1, 0, 0, 0, 0, 0]])
def test_general_network_with_condensed_nodes_matches_nodal_solve(masses: list[float]) -> None:
    net = _mixed_network(masses)
    ss = network_state_space(net, outputs="all")
    w = np.logspace(-2, 2, 9)
    np.testing.assert_allclose(ss.transfer(w), _dense_compliance(net, w), rtol=1e-9, atol=1e-14)
    # Node 5 is held by springs only: condensed, not a state.  {1, 2, 3} is a floating damper
    # group: two zero-mean coordinates.
    assert "x[5]" not in ss.state_names and "v[5]" not in ss.state_names
    assert sum(name.startswith("p[1,2,3]") for name in ss.state_names) == 2


def test_state_counts_and_names() -> None:
    ss = network_state_space(tree_network(TREE7))
    assert ss.n_states == 127
    assert ss.state_names == tuple(f"x[{i}]" for i in range(127))
    assert ss.symmetric_pencil is not None
    modal = modal_form(ss)
    assert np.isrealobj(modal.eigenvalues) and modal.eigenvalues.max() < 0
    ss_l = network_state_space(ladder_network(LadderSpec(50)))
    assert ss_l.n_states == 50
    ss_m = network_state_space(tree_network(TREE4_MASS))
    assert ss_m.n_states == 30 and ss_m.symmetric_pencil is None
    assert ss_m.state_names[:2] == ("x[0]", "x[1]") and ss_m.state_names[15] == "v[0]"


def test_spring_only_input_node_gives_feedthrough() -> None:
    # Input node 0 massless with springs only: x_0 = (f + k₁ x_1) / (k₁ + k₀) at every instant.
    branches = [Branch(0, 1, "spring", k=3.0), Branch(0, GROUND, "spring", k=1.0),
                Branch(1, GROUND, "damper", c=2.0)]
    net = Network(masses=np.zeros(2), branches=branches)
    ss = network_state_space(net)
    assert ss.n_states == 1 and ss.state_names == ("x[1]",)
    assert ss.D[0, 0] == pytest.approx(1.0 / 4.0, rel=1e-14)
    w = np.logspace(-2, 2, 7)
    np.testing.assert_allclose(ss.transfer(w)[:, 0], _dense_compliance(net, w)[:, 0], rtol=1e-12)


def test_static_network_without_states() -> None:
    net = Network(masses=np.zeros(2), branches=[Branch(0, 1, "spring", k=1.0),
                                                Branch(1, GROUND, "spring", k=1.0)])
    ss = network_state_space(net)
    assert ss.n_states == 0
    u = np.array([0.0, 1.0, -2.0, 0.5])
    for hold in ("zoh", "foh"):
        np.testing.assert_allclose(simulate(net, u, 0.1, hold=hold), 2.0 * u, rtol=1e-14)


@pytest.mark.parametrize(
    "branches",
    [
        [Branch(0, GROUND, "damper", c=1.0), Branch(1, 2, "spring", k=1.0)],
        [Branch(0, GROUND, "damper", c=1.0), Branch(1, 2, "damper", c=1.0)],
        [Branch(0, GROUND, "spring_damper", k=1.0, c=1.0)],
    ],
    ids=["springs-only-floating", "dampers-only-floating", "isolated-node"],
)
def test_undetermined_massless_nodes_are_rejected(branches: list[Branch]) -> None:
    net = Network(masses=np.zeros(3), branches=branches, name="bad")
    with pytest.raises(ValueError, match=r"bad: massless node\(s\) \[1, 2\]"):
        network_state_space(net)


def test_general_admittance_branch_is_rejected() -> None:
    net = Network(masses=np.zeros(1), branches=[
        Branch(0, GROUND, "admittance", admittance=lambda s: s**0.5, name="fractional")])
    with pytest.raises(ValueError, match="fractional"):
        network_state_space(net)


def test_bad_outputs_are_rejected() -> None:
    net = tree_network(TreeSpec(2))
    with pytest.raises(ValueError, match=r"outputs \[7\]"):
        network_state_space(net, outputs=[0, 7])
    with pytest.raises(ValueError, match="outputs"):
        network_state_space(net, outputs="every")


def test_node_maps_round_trip() -> None:
    rng = np.random.default_rng(3)
    for net in (_mixed_network([0, 0, 0, 0, 0.3, 0]), tree_network(TREE4_MASS)):
        ss = network_state_space(net)
        z = rng.normal(size=ss.n_states)
        x = ss.node_displacements(z, 0.7)
        v = ss.node_velocities(z, 0.7)
        np.testing.assert_allclose(ss.state_from_nodes(x, v), z, rtol=0, atol=1e-13)
        # Condensed node displacements satisfy their (massless, spring-only) force balance.
        K = net.stiffness_matrix().toarray()
        if net.name == "mixed":
            assert abs(K[5] @ x) < 1e-13


# --------------------------------------------------------------------------- discretisation


def test_phi_functions_against_closed_forms() -> None:
    z = np.array([1e-12, -3e-6, 0.3, -0.49, 0.51, -2.0, 5.0, -700.0, 0.2 + 0.4j, -1.0 + 30j])
    phi1, phi2 = phi_functions(z)
    with np.errstate(all="ignore"):
        mp_phi1 = np.expm1(z) / z
    big = np.abs(z) > 1e-3
    np.testing.assert_allclose(phi1[big], mp_phi1[big], rtol=1e-13)
    np.testing.assert_allclose(phi1[0], 1.0 + 0.5e-12, rtol=1e-15)
    # φ₂ from its integral definition ∫₀¹ e^{z(1−s)} s ds (Gauss–Legendre, exact to rounding).
    nodes, weights = np.polynomial.legendre.leggauss(60)
    s = 0.5 * (nodes + 1.0)
    quad = np.array([np.sum(0.5 * weights * np.exp(zi * (1 - s)) * s) for zi in z[:7]])
    np.testing.assert_allclose(phi2[:7], quad, rtol=1e-12)
    np.testing.assert_allclose(phi2[7], (np.expm1(-700.0) + 700.0) / 700.0**2, rtol=1e-14)


@pytest.mark.parametrize("hold", ["zoh", "foh"])
@pytest.mark.parametrize("spec", [TREE4_MASS, LADDER20_MASS, TreeSpec(5)], ids=str)
def test_modal_and_matrix_exponential_discretisations_agree(spec, hold: str) -> None:
    net = tree_network(spec) if isinstance(spec, TreeSpec) else ladder_network(spec)
    ss = network_state_space(net)
    dm = discretize(ss, 0.01, hold, method="modal")
    de = discretize(ss, 0.01, hold, method="expm")
    assert (dm.method, de.method) == ("modal", "expm")
    for a, b in ((dm.Phi, de.Phi), (dm.Gamma0, de.Gamma0), (dm.Gamma1, de.Gamma1)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * max(1.0, np.abs(b).max()))
    if hold == "zoh":
        assert not dm.Gamma1.any()


def test_discretize_rejects_bad_arguments() -> None:
    ss = network_state_space(tree_network(TreeSpec(2)))
    for dt in (0.0, -0.1, np.nan, np.inf):
        with pytest.raises(ValueError, match="dt"):
            discretize(ss, dt)
    with pytest.raises(ValueError, match="hold"):
        discretize(ss, 0.1, hold="cubic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="method"):
        discretize(ss, 0.1, method="tustin")  # type: ignore[arg-type]


# ------------------------------------------------------------------- time domain vs solve_ivp


def test_step_force_on_seven_layer_tree_matches_solve_ivp() -> None:
    net = tree_network(TREE7)
    dt = 0.01
    t = np.arange(1500) * dt
    force = np.array([_step(ti) for ti in t])
    y = simulate(net, force, dt, hold="zoh")
    ref = _ivp_reference(net, t, _step, [1.0, 2.0])[:, 0]
    peak = np.abs(ref).max()
    assert np.abs(y - ref).max() < 1e-6 * peak


@pytest.mark.parametrize(
    "net",
    [tree_network(TREE7), tree_network(TREE4_MASS), ladder_network(LADDER20_MASS)],
    ids=["tree7", "tree4-mass", "ladder20-mass"],
)
@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_piecewise_forces_match_solve_ivp_at_every_node(net: Network, hold: str) -> None:
    # ZOH is exact for the step force, FOH for the trapezoid (breakpoints on samples).
    dt = 0.005
    t = np.arange(1200) * dt
    fn, breaks = (_step, [1.0, 2.0]) if hold == "zoh" else (_trapezoid, [1.0, 2.0, 3.0, 4.0])
    force = np.array([fn(ti) for ti in t])
    nodes = [0, 1, net.n_nodes // 2, net.n_nodes - 1]
    y = simulate(net, force, dt, hold=hold, outputs=nodes)  # type: ignore[arg-type]
    ref = _ivp_reference(net, t, fn, breaks, outputs=nodes)
    assert y.shape == (t.size, len(nodes))
    assert np.abs(y - ref).max() < 1e-6 * np.abs(ref).max()


# ----------------------------------------------------------------- steady state vs G(jω)


def _steady_state_response(net: Network, w: float, dt: float, hold: str, settle: float,
                           periods: int = 2) -> complex:
    """Complex amplitude of the displacement under f = sin(ωt), by least squares on
    sin, cos and a constant over whole periods after ``settle`` seconds."""
    period = 2 * np.pi / w
    n_win = int(round(periods * period / dt))
    n_settle = int(np.ceil(settle / dt))
    t = np.arange(n_settle + n_win) * dt
    y = simulate(net, np.sin(w * t), dt, hold=hold)  # type: ignore[arg-type]
    tw, yw = t[n_settle:], y[n_settle:]
    basis = np.column_stack([np.sin(w * tw), np.cos(w * tw), np.ones_like(tw)])
    (a_sin, a_cos, _), *_ = np.linalg.lstsq(basis, yw, rcond=None)
    return complex(a_sin, a_cos)  # y ≈ Im((a_sin + j a_cos) e^{jωt})


@pytest.mark.parametrize("w", [0.1, 1.0, 10.0])
def test_seven_layer_tree_steady_state_sinusoid_matches_compliance(w: float) -> None:
    net = tree_network(TREE7)
    dt = 0.002
    g = complex(tree_compliance(TREE7, [w])[0])
    # Slowest mode: time constant 1/0.0621 = 16 s; 300 s leaves e^−18.6 of the transient.
    foh = _steady_state_response(net, w, dt, "foh", settle=300.0)
    assert abs(abs(foh) / abs(g) - 1) < 1e-4
    assert abs(np.angle(foh / g)) < 1e-4
    # Zero-order hold: a half-sample delay, phase −ω·dt/2 (to 2 %), larger than the FOH error.
    zoh = _steady_state_response(net, w, dt, "zoh", settle=300.0)
    lag = np.angle(zoh / g)
    assert lag == pytest.approx(-w * dt / 2, rel=0.02)
    assert abs(np.angle(foh / g)) < 0.01 * abs(lag)


@pytest.mark.parametrize(
    ("net", "exact", "settle"),
    [
        (tree_network(TREE4_MASS), lambda w: tree_compliance(TREE4_MASS, w), 120.0),
        (ladder_network(LADDER20_MASS), lambda w: ladder_compliance(LADDER20_MASS, w), 60.0),
    ],
    ids=["tree4-mass", "ladder20-mass"],
)
@pytest.mark.parametrize("w", [0.3, 3.0, 15.0])
def test_networks_with_mass_steady_state_matches_compliance(
    net: Network, exact: Callable, settle: float, w: float
) -> None:
    g = complex(exact([w])[0])
    resp = _steady_state_response(net, w, 0.001, "foh", settle=settle, periods=3)
    assert abs(abs(resp) / abs(g) - 1) < 1e-4
    assert abs(np.angle(resp / g)) < 1e-4


# ----------------------------------------------------------------------------- streaming


@pytest.mark.parametrize("hold", ["zoh", "foh"])
@pytest.mark.parametrize(
    ("net", "outputs", "method"),
    [
        (tree_network(TREE7), None, "auto"),
        (tree_network(TREE4_MASS), "all", "auto"),
        (tree_network(TREE4_MASS), None, "expm"),
        (_mixed_network([0, 0, 0, 0, 0.3, 0]), "all", "auto"),
    ],
    ids=["tree7", "tree4-mass-all", "tree4-mass-expm", "mixed-all"],
)
def test_block_splitting_is_invisible(net: Network, outputs, method: str, hold: str) -> None:
    rng = np.random.default_rng(11)
    force = rng.normal(size=9000)
    one = NetworkSimulator(net, 0.01, hold=hold, outputs=outputs, method=method, chunk=512)
    y_one = one.step_block(force)
    many = NetworkSimulator(net, 0.01, hold=hold, outputs=outputs, method=method, chunk=512)
    cuts = np.sort(rng.choice(np.arange(1, force.size), size=25, replace=False))
    cuts = np.concatenate([[0], [0], [1], cuts, [cuts[-1]], [force.size]])
    parts = [many.step_block(force[a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    y_many = np.concatenate(parts)
    assert y_many.shape == y_one.shape
    np.testing.assert_allclose(y_many, y_one, rtol=0, atol=1e-12 * np.abs(y_one).max())
    assert many.sample_index == force.size and many.time == pytest.approx(force.size * 0.01)
    np.testing.assert_allclose(many.state, one.state, rtol=0, atol=1e-12 * np.abs(one.state).max())


def test_block_solver_matches_plain_recursion() -> None:
    # y[n] = C z[n] + D f[n],  z[n+1] = Φ z[n] + Γ₀ f[n] + Γ₁ f[n+1],  z[0] = 0 (rest).
    net = ladder_network(LADDER20_MASS)
    rng = np.random.default_rng(5)
    force = rng.normal(size=1500)
    for hold in ("zoh", "foh"):
        sim = NetworkSimulator(net, 0.004, hold=hold, chunk=64)
        y = sim.step_block(force)
        d = sim.discrete
        z = np.zeros(d.Phi.shape[0])
        ref = np.empty(force.size)
        for i in range(force.size):
            ref[i] = d.C[0] @ z + d.D[0, 0] * force[i]
            if i + 1 < force.size:
                z = d.Phi @ z + d.Gamma0[:, 0] * force[i] + d.Gamma1[:, 0] * force[i + 1]
        np.testing.assert_allclose(y, ref, rtol=0, atol=1e-11 * np.abs(ref).max())


def test_modal_and_expm_simulations_agree() -> None:
    net = tree_network(TREE4_MASS)
    force = np.random.default_rng(2).normal(size=4000)
    y_modal = simulate(net, force, 0.01, method="modal")
    y_expm = simulate(net, force, 0.01, method="expm")
    np.testing.assert_allclose(y_modal, y_expm, rtol=0, atol=1e-10 * np.abs(y_expm).max())


def test_state_get_set_and_reset() -> None:
    net = tree_network(TREE4_MASS)
    force = np.random.default_rng(4).normal(size=3000)
    ref = simulate(net, force, 0.01)
    first = NetworkSimulator(net, 0.01)
    first.step_block(force[:1234])
    second = NetworkSimulator(net, 0.01)
    assert second.last_force is None
    second.state = first.state
    second.last_force = first.last_force
    assert first.last_force == force[1233]
    np.testing.assert_allclose(second.step_block(force[1234:]), ref[1234:], rtol=0,
                               atol=1e-12 * np.abs(ref).max())
    first.reset()
    assert first.sample_index == 0 and first.time == 0.0 and not first.state.any()
    assert first.last_force is None
    np.testing.assert_allclose(first.step_block(force), ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    # A non-zero initial state decays as the free response: check against solve_ivp.
    z0 = np.zeros(30)
    z0[0] = 1.0
    first.reset(initial_state=z0)
    t = np.arange(800) * 0.01
    free = first.step_block(np.zeros(t.size))
    A, _, _ = _direct_ode(net)
    sol = solve_ivp(lambda tq, zq: A @ zq, (0, t[-1]), z0, method="DOP853", rtol=1e-10,
                    atol=1e-16, t_eval=t)
    np.testing.assert_allclose(free, sol.y[0], rtol=0, atol=1e-7)
    with pytest.raises(ValueError, match=r"state must have shape \(30,\)"):
        first.state = np.zeros(29)


@pytest.mark.parametrize(
    ("healthy", "damaged"),
    [
        (tree_network(TREE7), tree_network(TREE7.with_damage(["spring:1:1=0.1"]))),
        (tree_network(TREE7), tree_network(TREE7.with_damage(["damper:1:1=0.1"]))),
        (tree_network(TREE4_MASS), tree_network(TREE4_MASS.with_damage(["spring:2:1=0.3"]))),
    ],
    ids=["tree7-spring", "tree7-damper", "tree4-mass-spring"],
)
def test_damage_injection_keeps_state_and_matches_switched_ode(healthy: Network,
                                                               damaged: Network) -> None:
    dt = 0.01
    n_switch, n_total = 250, 700
    t = np.arange(n_total) * dt
    force = np.array([_step(ti) for ti in t])
    sim = NetworkSimulator(healthy, dt, hold="zoh", outputs="all")
    names = sim.state_space.state_names
    before = sim.step_block(force[:n_switch])
    state_at_switch = sim.state  # the state at the last processed sample, t = 2.49 s
    sim.set_network(damaged)
    assert sim.network is damaged
    after = sim.step_block(force[n_switch:])
    assert sim.state_space.state_names == names  # same reduction: the state maps one to one

    # Reference: the healthy ODE up to the switch, the damaged ODE from its end state.
    A_h, B_h, n = _direct_ode(healthy)
    A_d, B_d, _ = _direct_ode(damaged)
    z = np.zeros(A_h.shape[0])
    ref = np.empty((n_total, n))
    pieces = [(A_h, B_h, 0.0, 1.0, 0, 100, 1.0), (A_h, B_h, 1.0, 2.0, 100, 200, -1.0),
              (A_h, B_h, 2.0, 2.5, 200, 250, 0.0), (A_d, B_d, 2.5, t[-1], 250, n_total, 0.0)]
    for A, B, lo, hi, i0, i1, f in pieces:
        sol = solve_ivp(lambda tq, zq, A=A, B=B, f=f: A @ zq + B * f, (lo, hi), z,
                        method="DOP853", rtol=1e-10, atol=1e-16, dense_output=True)
        ref[i0:i1] = sol.sol(t[i0:i1])[:n].T
        z = sol.sol(hi)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(state_at_switch[:n], ref[n_switch - 1], rtol=0, atol=1e-7 * scale)
    assert sim.last_force == force[-1]
    np.testing.assert_allclose(np.vstack([before, after]), ref, rtol=0, atol=1e-7 * scale)


def test_set_network_changing_the_reduction_keeps_node_displacements() -> None:
    # Removing damper 3:1 (factor 0) leaves node 3 of a 3-layer tree held by springs only, so
    # it is condensed in the damaged model: the state shrinks, the other nodes carry over.
    spec = TreeSpec(3)
    healthy = tree_network(spec)
    damaged = tree_network(spec.with_damage(["damper:3:1=0"]))
    force = np.sin(np.arange(600) * 0.05)
    sim = NetworkSimulator(healthy, 0.01, outputs="all")
    sim.step_block(force[:300])
    # The state at `time` (sample 300) from the last sample's state and force, eq. (1).
    d = sim.discrete
    z_old = d.Phi @ sim.state + d.Gamma0[:, 0] * sim.last_force + d.Gamma1[:, 0] * force[300]
    x_old = sim.state_space.node_displacements(z_old, force[300])
    sim.set_network(damaged)
    y = sim.step_block(force[300:])
    ss_new = sim.state_space
    assert ss_new.n_states == healthy.n_nodes - 1 and "x[3]" not in ss_new.state_names
    z_new = ss_new.state_from_nodes(x_old)
    kept = [i for i in range(healthy.n_nodes) if i != 3]
    np.testing.assert_allclose(ss_new.node_displacements(z_new, force[300])[kept], x_old[kept],
                               rtol=0, atol=1e-15)
    # The same as restarting the damaged network from that state by hand.
    manual = NetworkSimulator(damaged, 0.01, outputs="all", initial_state=z_new)
    np.testing.assert_allclose(y, manual.step_block(force[300:]), rtol=0, atol=1e-14)


def test_set_network_rejects_other_node_sets() -> None:
    sim = NetworkSimulator(tree_network(TreeSpec(3)), 0.01)
    with pytest.raises(ValueError, match="15 nodes"):
        sim.set_network(tree_network(TreeSpec(4)))


# ---------------------------------------------------------------------------- bad inputs


def test_simulator_rejects_bad_inputs() -> None:
    net = tree_network(TreeSpec(3))
    for dt in (0.0, -1e-3, np.nan):
        with pytest.raises(ValueError, match="dt"):
            NetworkSimulator(net, dt)
    with pytest.raises(ValueError, match="hold"):
        NetworkSimulator(net, 0.01, hold="linear")  # type: ignore[arg-type]
    sim = NetworkSimulator(net, 0.01)
    with pytest.raises(ValueError, match=r"force\[2\] = nan"):
        sim.step_block([0.0, 1.0, np.nan, 2.0])
    with pytest.raises(ValueError, match=r"force\[0\] = inf"):
        sim.step_block([np.inf])
    with pytest.raises(ValueError, match="force must be a 1-D"):
        sim.step_block(np.zeros((3, 2)))
    assert sim.sample_index == 0
    with pytest.raises(ValueError, match="last_force"):
        sim.last_force = np.nan
    with pytest.raises(ValueError, match="initial_state must have shape|state must have shape"):
        NetworkSimulator(net, 0.01, initial_state=np.zeros(3))
    with pytest.raises(ValueError, match="force"):
        simulate(net, [1.0, np.nan], 0.01)
    with pytest.raises(ValueError, match="dt"):
        simulate(net, [1.0], -0.01)
    assert simulate(net, [], 0.01).shape == (0,)


# ------------------------------------------------------------ prescribed input-node motion


def test_base_motion_of_a_one_layer_tree_matches_its_ode() -> None:
    # root driven by x11 = sin t: m ẍ + b ẋ + k x = b u̇ + k u has the steady state H(jω) u
    k, b, m = 2.0, 1.0, 1.0
    net = rewire_ground(tree_network(TreeSpec(1, k, b)), m)
    ss = network_state_space(net, outputs=[1], drive="acceleration")
    for w in (0.3, 1.0, 4.0):
        s = 1j * w
        h = ss.transfer(w)[0, 0] * s**2
        assert h == pytest.approx((b * s + k) / (m * s**2 + b * s + k), rel=1e-12)


def test_base_motion_frequency_response_of_a_massless_tree() -> None:
    spec = TREE
    net = rewire_ground(tree_network(spec), 1.0)
    ss = network_state_space(net, outputs=[net.n_nodes - 1], drive="acceleration")
    w = 0.7
    y = 1 / tree_compliance(spec, w)
    h = ss.transfer(w)[0, 0] * (1j * w) ** 2
    assert h == pytest.approx(y / (-(w**2) + y), rel=1e-10)


@pytest.mark.parametrize("masses", [[0.0] * 6, [0, 0, 0, 0, 0.3, 0], [0.1, 0, 0, 0, 0, 0.2]])
def test_base_motion_of_condensed_nodes_matches_nodal_solve(masses: list[float]) -> None:
    # prescribed x_0 = u: the free nodes solve 𝒴_FF x_F = −𝒴_F0 u, and x_0 = u = ü / s²
    net = _mixed_network(masses)
    ss = network_state_space(net, outputs="all", drive="acceleration")
    w = np.logspace(-2, 2, 9)
    expected = np.empty((w.size, net.n_nodes), dtype=complex)
    for i, wi in enumerate(w):
        y = net.admittance_matrix(1j * wi).toarray()
        expected[i, 0] = 1.0
        expected[i, 1:] = -np.linalg.solve(y[1:, 1:], y[1:, 0])
    expected /= (1j * w[:, None]) ** 2
    np.testing.assert_allclose(ss.transfer(w), expected, rtol=1e-9, atol=1e-14)
    assert "x[0]" in ss.state_names and "v[0]" in ss.state_names


def test_base_motion_simulation_matches_solve_ivp() -> None:
    # ZOH on a piecewise constant acceleration is exact; both discretisations agree
    net = rewire_ground(tree_network(TreeSpec(3, 2.0, 1.0)), 0.5)
    out = net.n_nodes - 1
    dt = 0.01
    acc = np.where(np.arange(600) < 100, 1.0, np.where(np.arange(600) < 200, -1.0, 0.0))
    ss = network_state_space(net, outputs=[out], drive="acceleration")
    ref = np.empty(acc.size)
    z = np.zeros(ss.n_states)
    for i in range(acc.size):
        ref[i] = ss.C[0] @ z
        sol = solve_ivp(lambda _t, x, a=acc[i]: ss.A @ x + ss.B[:, 0] * a, (0, dt), z,
                        method="DOP853", rtol=1e-12, atol=1e-14)
        z = sol.y[:, -1]
    for method in ("auto", "expm"):
        y = simulate(net, acc, dt, hold="zoh", outputs=[out], drive="acceleration",
                     method=method)[:, 0]  # type: ignore[arg-type]
        np.testing.assert_allclose(y, ref, atol=1e-9 * np.abs(ref).max())


def test_force_driven_tree_modal_and_expm_agree() -> None:
    spec = TreeSpec(4, 1.0, 1.0)
    ss = network_state_space(tree_network(spec))
    assert ss.transfer(2.0)[0, 0] == pytest.approx(tree_compliance(spec, 2.0), rel=1e-10)
    dt = 0.01
    f = np.sin(1.3 * np.arange(2000) * dt)
    for hold in ("zoh", "foh"):
        a = simulate(tree_network(spec), f, dt, hold, method="modal")  # type: ignore[arg-type]
        e = simulate(tree_network(spec), f, dt, hold, method="expm")  # type: ignore[arg-type]
        np.testing.assert_allclose(a, e, atol=1e-10 * np.abs(e).max())


def test_ladder_modal_simulation_matches_the_frequency_response() -> None:
    spec = LadderSpec(50, 20.0, 1.0)
    omega, dt = 2.0, 0.002
    t = np.arange(40000) * dt
    x = simulate(ladder_network(spec), np.sin(omega * t), dt, "foh")
    g = ladder_compliance(spec, omega)
    tail = t > 60
    # past the transient, x ≈ |G| sin(ωt + ∠G) plus the slow drift of the free uniform mode
    fit = np.linalg.lstsq(np.column_stack([np.sin(omega * t[tail]), np.cos(omega * t[tail]),
                                           np.ones(tail.sum())]), x[tail], rcond=None)[0]
    assert complex(fit[0], fit[1]) == pytest.approx(g, rel=2e-3)


def test_bad_drive_is_rejected() -> None:
    net = tree_network(TreeSpec(2))
    with pytest.raises(ValueError, match="drive"):
        network_state_space(net, drive="velocity")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="drive"):
        simulate(net, [0.0, 1.0], 0.1, drive="velocity")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="node_mass"):
        rewire_ground(net, -1.0)


def test_chain_pencil_by_the_tridiagonal_solver_matches_the_dense_one() -> None:
    # a massless ladder: every damper to the ground (diagonal Cq), springs in a chain
    # (tridiagonal Kq), so modal_form takes LAPACK's tridiagonal solver
    ss = network_state_space(ladder_network(LadderSpec(300, k=100.0, b=1.0)))
    Kq, Cq = ss.symmetric_pencil
    assert not np.any(Cq - np.diag(np.diag(Cq))) and not np.any(np.triu(Kq, 2))
    modal = modal_form(ss)
    w_ref = scipy.linalg.eigh(Kq, Cq, eigvals_only=True)
    np.testing.assert_allclose(np.sort(-modal.eigenvalues), w_ref, rtol=1e-9,
                               atol=1e-12 * w_ref.max())
    V, Vinv = modal.V, modal.Vinv
    np.testing.assert_allclose(Vinv @ V, np.eye(V.shape[0]), atol=1e-9)
    np.testing.assert_allclose(ss.A @ V, V * modal.eigenvalues, atol=1e-9 * np.abs(ss.A).max())


def test_set_network_takes_a_prepared_simulator_and_gives_the_same_motion() -> None:
    spec = LadderSpec(200, k=100.0, b=1.0)
    healthy, damaged = ladder_network(spec), ladder_network(spec.with_damage(["spring:1=0.1"]))
    rng = np.random.default_rng(4)
    force = rng.standard_normal(3000)
    dt = 0.1
    outputs = []
    for given in (damaged, NetworkSimulator(damaged, dt),   # the same settings: its model
                  NetworkSimulator(damaged, 2 * dt)):       # other settings: built anew
        sim = NetworkSimulator(healthy, dt)
        before = sim.step_block(force[:1000])
        sim.set_network(given)
        assert sim.network is damaged
        outputs.append(np.concatenate([before, sim.step_block(force[1000:])]))
    scale = np.abs(outputs[0]).max()
    for other in outputs[1:]:
        np.testing.assert_allclose(other, outputs[0], rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("method", ["modal", "expm"])
@pytest.mark.parametrize("factor", [0.1, 1e16])
def test_spectral_radius_is_that_of_the_discrete_model(method: str, factor: float) -> None:
    net = tree_network(TreeSpec(5, k=2.0, b=1.0, damage=(f"spring:1:1={factor}",)))
    sim = NetworkSimulator(net, 0.01, method=method)  # type: ignore[arg-type]
    phi = sim.discrete.Phi
    assert sim.spectral_radius == pytest.approx(np.max(np.abs(np.linalg.eigvals(phi))),
                                                rel=1e-9)
    assert (sim.spectral_radius <= 1.0) == (factor < 1e6)
