"""Tests of the two-link walker core (dissertation ch. 6; docs/science.md#walker)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fracmon_ros.commands.analysis.walker_study import write_walker_study_outputs
from fracmon_ros.core.fractional.pade import pade_fractional_power
from fracmon_ros.core.walker import (
    DISTURBANCE_STATE,
    NOMINAL_STATE,
    FractionalPDController,
    PDController,
    VirtualConstraint,
    WalkerParams,
    feedback_terms,
    find_periodic_gait,
    make_controller,
    simulate_walker,
)
from fracmon_ros.core.walker.control import linearising_torque
from fracmon_ros.core.walker.dynamics import (
    angular_momentum,
    body_kinematics,
    coriolis_matrix,
    gravity_vector,
    impact_map,
    kinetic_energy,
    mass_matrix,
    mass_matrix_derivative,
    open_loop_acceleration,
    potential_energy,
    strike_function,
    swing_foot_height,
    total_energy,
)
from fracmon_ros.core.walker.simulate import make_closed_loop, poincare_map
from fracmon_ros.core.walker.study import format_markdown_table, run_walker_study
from fracmon_ros.figures.walker import write_walker_study_figures

P = WalkerParams()
RNG_SEED = 1234


def _random_states(n: int, seed: int = RNG_SEED) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-0.8, 0.8, 2), rng.uniform(-3.0, 3.0, 2)) for _ in range(n)]


def _strike_states(
    n: int, slope: float = 0.0, seed: int = RNG_SEED
) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        th2 = slope + rng.uniform(0.05, 0.4)
        out.append((np.array([2.0 * (th2 - slope), th2]), rng.uniform(-3.0, 3.0, 2)))
    return out


# --------------------------------------------------------------------------- dynamics


def test_kinetic_energy_matches_point_kinematics() -> None:
    """½ θ̇ᵀ D θ̇ equals Σ ½ m |v_c|² + ½ J ω² from the geometry (checks D independently)."""
    for th, dth in _random_states(20):
        k = body_kinematics(th, dth, P)
        t_geo = sum(
            0.5 * P.m * float(k[f"v_{leg}_com"] @ k[f"v_{leg}_com"])
            + 0.5 * P.J * float(k[f"w_{leg}"]) ** 2  # type: ignore[operator]
            for leg in ("stance", "swing")
        )
        assert kinetic_energy(th, dth, P) == pytest.approx(t_geo, rel=1e-12, abs=1e-14)


def test_gravity_is_gradient_of_potential() -> None:
    eps = 1e-6
    for th, _ in _random_states(10):
        grad = [
            (potential_energy(th + eps * e, P) - potential_energy(th - eps * e, P)) / (2 * eps)
            for e in np.eye(2)
        ]
        np.testing.assert_allclose(gravity_vector(th, P), grad, rtol=0, atol=1e-8)


def test_ddot_minus_2c_is_skew_symmetric() -> None:
    """Ḋ (numerical, along θ̇) − 2C is skew-symmetric; Ḋ also matches its closed form."""
    eps = 1e-6
    largest = 0.0
    for th, dth in _random_states(20):
        d_dot = (mass_matrix(th + eps * dth, P) - mass_matrix(th - eps * dth, P)) / (2 * eps)
        np.testing.assert_allclose(d_dot, mass_matrix_derivative(th, dth, P), rtol=0, atol=1e-8)
        n_mat = d_dot - 2.0 * coriolis_matrix(th, dth, P)
        np.testing.assert_allclose(n_mat + n_mat.T, np.zeros((2, 2)), rtol=0, atol=1e-8)
        largest = max(largest, float(np.max(np.abs(n_mat))))
    assert largest > 1e-2  # the check is not on a zero matrix


def test_energy_conserved_without_torque_or_impact() -> None:
    """u = 0, no impacts: E = T + V constant to 1e-8 relative over 2 s."""
    th0, dth0 = np.array([0.3, 0.1]), np.array([-0.5, 0.8])

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[2:], open_loop_acceleration(y[:2], y[2:], 0.0, P)])

    sol = solve_ivp(
        rhs,
        (0.0, 2.0),
        np.concatenate([th0, dth0]),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        dense_output=True,
    )
    assert sol.success
    e0 = total_energy(th0, dth0, P)
    ts = np.linspace(0.0, 2.0, 201)
    energies = np.array([total_energy(y[:2], y[2:], P) for y in sol.sol(ts).T])
    assert np.max(np.abs(energies - e0)) / abs(e0) < 1e-8
    # The motion is not trivial: potential and kinetic energy trade a lot.
    kin = np.array([kinetic_energy(y[:2], y[2:], P) for y in sol.sol(ts).T])
    assert kin.max() - kin.min() > 0.1 * abs(e0)


@pytest.mark.parametrize("slope", [0.0, 0.03])
def test_impact_map_conserves_its_angular_momenta(slope: float) -> None:
    """Whole walker about the new stance foot, trailing leg about the hip: both conserved."""
    p = WalkerParams(slope=slope)
    for th_m, dth_m in _strike_states(20, slope):
        th_p, dth_p = impact_map(th_m, dth_m, p)
        np.testing.assert_allclose(th_p, [-th_m[0], th_m[1] - th_m[0]], rtol=0, atol=0)
        h_whole_m = angular_momentum(th_m, dth_m, "swing_foot", "both", p)
        h_whole_p = angular_momentum(th_p, dth_p, "stance_foot", "both", p)
        assert h_whole_p == pytest.approx(h_whole_m, rel=1e-12, abs=1e-13)
        h_trail_m = angular_momentum(th_m, dth_m, "hip", "stance", p)
        h_trail_p = angular_momentum(th_p, dth_p, "hip", "swing", p)
        assert h_trail_p == pytest.approx(h_trail_m, rel=1e-12, abs=1e-13)
        # The map really changes the rates (it is not the identity up to relabelling).
        assert not np.allclose(dth_p, dth_m, atol=1e-3)
        # The new stance foot is where the old swing foot was, and it is on the ground.
        assert swing_foot_height(th_m, p) == pytest.approx(0.0, abs=1e-14)


def test_swing_foot_height_matches_kinematics() -> None:
    for slope in (0.0, 0.05):
        p = WalkerParams(slope=slope)
        for th, dth in _random_states(10):
            foot = body_kinematics(th, dth, p)["swing_foot"]
            normal = foot[1] * math.cos(slope) + foot[0] * math.sin(slope)  # type: ignore[index]
            assert swing_foot_height(th, p) == pytest.approx(normal, abs=1e-14)


def test_parameter_validation_names_the_input() -> None:
    with pytest.raises(ValueError, match="lc"):
        WalkerParams(lc=1.5)
    with pytest.raises(ValueError, match="m must"):
        WalkerParams(m=-1.0)
    with pytest.raises(ValueError, match="theta"):
        mass_matrix([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="state0"):
        simulate_walker([0.0, 0.0, 1.0], PDController(), n_steps=1)
    with pytest.raises(ValueError, match="n_steps or t_final"):
        simulate_walker(NOMINAL_STATE, PDController())
    with pytest.raises(ValueError, match="q must lie"):
        FractionalPDController(q=1.2)
    with pytest.raises(ValueError, match="init"):
        FractionalPDController(q=0.9, init="bogus")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="kd"):
        FractionalPDController(q=0.9, kd=0.0)
    with pytest.raises(ValueError, match="kp"):
        PDController(kp=-1.0)


# --------------------------------------------------------------------------- control


def test_constraint_coefficients_are_ascending_and_fit_the_gait() -> None:
    """z(θ2) in ascending powers passes through both ends of a symmetric step; derivatives by FD."""
    vc = VirtualConstraint()
    assert vc.z(0.0) == pytest.approx(0.469)
    assert vc.z(0.2241) == pytest.approx(2 * 0.2241, abs=3e-3)  # pre-impact: θ1 = 2θ2
    assert vc.z(-0.2241) == pytest.approx(-2 * 0.2241, abs=5e-3)  # post-impact: θ1⁺ = −θ1⁻
    for x in (-0.3, 0.0, 0.17):
        assert vc.dz(x) == pytest.approx((vc.z(x + 1e-6) - vc.z(x - 1e-6)) / 2e-6, rel=1e-7)
        assert vc.ddz(x) == pytest.approx((vc.dz(x + 1e-6) - vc.dz(x - 1e-6)) / 2e-6, rel=1e-6)


def test_feedback_linearisation_gives_hddot_equal_v() -> None:
    vc = VirtualConstraint()
    for (th, dth), v in zip(_random_states(10), np.linspace(-50, 50, 10), strict=True):
        _, _, lf2h, lglfh = feedback_terms(th, dth, P, vc)
        u = linearising_torque(float(v), lf2h, lglfh)
        acc = open_loop_acceleration(th, dth, u, P)
        hddot = acc[0] - vc.dz(th[1]) * acc[1] - vc.ddz(th[1]) * dth[1] ** 2
        assert hddot == pytest.approx(v, abs=1e-9 * (1 + abs(v)))


def test_fast_closed_loop_matches_numpy_reference() -> None:
    """The scalar right-hand side equals the numpy model (D, C, G, feedback terms, PD law)."""
    ctrl = PDController(400.0, 60.0)
    loop = make_closed_loop(ctrl, P)
    vc = VirtualConstraint()
    for th, dth in _random_states(10):
        y = list(th) + list(dth) + [0.0, 0.0]
        h, dh, lf2h, lglfh = feedback_terms(th, dth, P, vc)
        u = linearising_torque(ctrl.v(h, dh, np.zeros(0)), lf2h, lglfh)
        out = loop.rhs(0.0, y)
        np.testing.assert_allclose(
            out[2:4], open_loop_acceleration(th, dth, u, P), rtol=1e-10, atol=1e-10
        )
        assert out[4] == pytest.approx(abs(h), abs=1e-14)
        assert out[5] == pytest.approx(abs(u), rel=1e-10)


def test_fractional_controller_realises_the_pade_approximant() -> None:
    """C(sI − A)⁻¹B + D equals (1 + 39 s)/(39 + s) for q = 0.95, order 1 about s0 = 1."""
    c = FractionalPDController(q=0.95)
    num, den = pade_fractional_power(0.95, 1, 1.0)
    np.testing.assert_allclose(num / den[0], [39.0, 1.0], rtol=1e-12)
    for s in (0.1j, 1.0, 3.0 + 2.0j, 40.0j):
        tf = c.C @ np.linalg.solve(s * np.eye(c.n_states) - c.A, c.B) + c.D
        assert tf == pytest.approx((1 + 39 * s) / (39 + s), rel=1e-12)


def test_controller_state_conventions() -> None:
    h0, dh0 = -0.0142, -17.7
    zero_v = FractionalPDController(q=0.95, init="zero_v")
    assert zero_v.v(h0, dh0, zero_v.initial_state(h0, dh0)) == pytest.approx(0.0, abs=1e-10)
    pd_v = FractionalPDController(q=0.95, init="pd_v")
    assert pd_v.v(h0, dh0, pd_v.initial_state(h0, dh0)) == pytest.approx(
        PDController().v(h0, dh0, np.zeros(0))
    )
    # v continuous through a jump of h at an impact.
    x = np.array([0.7])
    x_p = zero_v.impact_reset(x, 0.01, -0.03, 2.0)
    assert zero_v.v(-0.03, 2.0, x_p) == pytest.approx(zero_v.v(0.01, 0.0, x), rel=1e-12)
    kept = FractionalPDController(q=0.95, reset="continuous_state")
    np.testing.assert_array_equal(kept.impact_reset(x, 0.01, -0.03, 2.0), x)


# --------------------------------------------------------------------------- simulation


@pytest.fixture(scope="module")
def gait() -> object:
    return find_periodic_gait(PDController(400.0, 60.0), P)


@pytest.fixture(scope="module")
def pd_disturbance() -> object:
    return simulate_walker(
        DISTURBANCE_STATE, PDController(400.0, 60.0), P, n_steps=10, record_dt=0.001
    )


@pytest.mark.slow
def test_periodic_gait_fixed_point(gait: object) -> None:
    """Poincaré-map root (own Newton/hybr solve) matches docs/science.md#walker."""
    fp = gait
    th2, w1, w2 = fp.section_state  # type: ignore[attr-defined]
    assert fp.residual < 1e-9  # type: ignore[attr-defined]
    assert th2 == pytest.approx(0.2241, abs=2e-4)
    assert w1 == pytest.approx(-0.447, abs=2e-3)
    assert w2 == pytest.approx(0.945, abs=2e-3)
    assert fp.step_length == pytest.approx(0.4445, abs=2e-4)  # type: ignore[attr-defined]
    assert fp.step_time == pytest.approx(1.3, abs=0.03)  # type: ignore[attr-defined]
    assert fp.speed == pytest.approx(0.34, abs=0.01)  # type: ignore[attr-defined]
    assert fp.stable  # type: ignore[attr-defined]


@pytest.mark.slow
def test_steady_gait_twenty_steps(gait: object) -> None:
    """From the post-impact point of the orbit, PD walks ≥ 20 identical steps."""
    th_m = np.array(gait.state_minus[:2])  # type: ignore[attr-defined]
    dth_m = np.array(gait.state_minus[2:])  # type: ignore[attr-defined]
    th_p, dth_p = impact_map(th_m, dth_m, P)
    run = simulate_walker(np.concatenate([th_p, dth_p]), PDController(400.0, 60.0), P, n_steps=20)
    assert run.status == "ok" and run.n_steps == 20
    for st in run.steps:
        np.testing.assert_allclose(st.theta_minus, th_m, atol=1e-7)
        np.testing.assert_allclose(st.dtheta_minus, dth_m, atol=1e-6)
        assert st.duration == pytest.approx(gait.step_time, abs=1e-7)  # type: ignore[attr-defined]
        assert st.length == pytest.approx(gait.step_length, abs=1e-9)  # type: ignore[attr-defined]
        assert st.speed == pytest.approx(st.length / st.duration, rel=1e-12)
        assert st.int_abs_h > 0.0 and st.int_abs_u > 0.0 and st.peak_abs_u > 0.0


@pytest.mark.slow
def test_disturbance_case_recovers_under_pd(pd_disturbance: object, gait: object) -> None:
    """θ̇2 raised to 4.2 rad/s: PD (400, 60) takes ten steps and converges back to the orbit."""
    run = pd_disturbance
    assert run.status == "ok" and run.n_steps == 10  # type: ignore[attr-defined]
    durations = [s.duration for s in run.steps]  # type: ignore[attr-defined]
    assert all(
        b > a for a, b in zip(durations, durations[1:], strict=False)
    )  # slows down from the push
    longer = simulate_walker(DISTURBANCE_STATE, PDController(400.0, 60.0), P, n_steps=40)
    assert longer.status == "ok" and longer.n_steps == 40
    last = longer.steps[-1]
    np.testing.assert_allclose(
        [last.theta_minus[1], *last.dtheta_minus],
        gait.section_state,
        atol=2e-3,  # type: ignore[attr-defined]
    )


def test_disturbance_case_fails_with_low_gains() -> None:
    """The push needs high gains; at (200, 30) the decoupling term vanishes."""
    run = simulate_walker(DISTURBANCE_STATE, PDController(200.0, 30.0), P, n_steps=10)
    assert run.status == "singular" and run.n_steps < 10


def test_strike_times_accurate_to_1e9(pd_disturbance: object) -> None:
    ref = simulate_walker(
        DISTURBANCE_STATE, PDController(400.0, 60.0), P, n_steps=10, rtol=1e-13, atol=1e-13
    )
    t_ref = np.array([s.t_end for s in ref.steps])
    t_run = np.array([s.t_end for s in pd_disturbance.steps])  # type: ignore[attr-defined]
    assert np.max(np.abs(t_run - t_ref)) < 1e-9
    for s in pd_disturbance.steps:  # type: ignore[attr-defined]
        assert abs(strike_function(s.theta_minus)) < 1e-10
        assert s.theta_minus[1] > 0.0


def test_step_records_are_consistent(pd_disturbance: object) -> None:
    run = pd_disturbance
    steps = run.steps  # type: ignore[attr-defined]
    assert sum(s.int_abs_h for s in steps) == pytest.approx(run.int_abs_h, rel=1e-12)  # type: ignore[attr-defined]
    assert sum(s.int_abs_u for s in steps) == pytest.approx(run.int_abs_u, rel=1e-12)  # type: ignore[attr-defined]
    assert max(s.peak_abs_u for s in steps) == pytest.approx(run.peak_abs_u, rel=1e-12)  # type: ignore[attr-defined]
    for a, b in zip(steps, steps[1:], strict=False):
        assert b.t_start == a.t_end
    smp = run.samples  # type: ignore[attr-defined]
    # Quadrature ∫|h| vs trapezoid on the 1 ms samples (the strike instants are in the samples).
    trap_h = float(np.sum(0.5 * (np.abs(smp["h"][1:]) + np.abs(smp["h"][:-1])) * np.diff(smp["t"])))
    assert trap_h == pytest.approx(run.int_abs_h, rel=2e-3)  # type: ignore[attr-defined]
    trap_u = float(np.sum(0.5 * (np.abs(smp["u"][1:]) + np.abs(smp["u"][:-1])) * np.diff(smp["t"])))
    assert trap_u == pytest.approx(run.int_abs_u, rel=2e-3)  # type: ignore[attr-defined]
    assert run.peak_abs_u >= np.max(np.abs(smp["u"])) - 1e-9  # type: ignore[attr-defined]
    assert run.peak_abs_u == pytest.approx(np.max(np.abs(smp["u"])), rel=1e-2)  # type: ignore[attr-defined]


def test_strike_on_a_slope() -> None:
    p = WalkerParams(slope=0.02)
    run = simulate_walker(NOMINAL_STATE, PDController(400.0, 60.0), p, n_steps=3)
    assert run.status == "ok" and run.n_steps == 3
    for s in run.steps:
        assert abs(strike_function(s.theta_minus, p.slope)) < 1e-10
        assert abs(swing_foot_height(s.theta_minus, p)) < 1e-10
        assert abs(strike_function(s.theta_minus, 0.0)) > 0.03  # not the flat-ground condition


def test_poincare_map_rejects_stateful_controller() -> None:
    with pytest.raises(ValueError, match="stateless"):
        poincare_map([0.22, -0.45, 0.95], FractionalPDController(q=0.95))


@pytest.mark.slow
def test_fractional_pd_tends_to_pd_as_q_tends_to_1(pd_disturbance: object) -> None:
    """q = 1 is PD exactly; as q → 1 PD^q converges to PD (error ∝ 1 − q)."""
    pd = pd_disturbance
    assert make_controller(1.0) == PDController()
    c1 = FractionalPDController(q=1.0)
    assert c1.n_states == 0
    same = simulate_walker(DISTURBANCE_STATE, c1, P, n_steps=10)
    assert same.int_abs_h == pytest.approx(pd.int_abs_h, rel=1e-12)  # type: ignore[attr-defined]
    errs = []
    for q in (0.999, 0.9999):
        run = simulate_walker(
            DISTURBANCE_STATE, FractionalPDController(q=q), P, n_steps=10, method="LSODA"
        )
        assert run.status == "ok" and run.n_steps == 10
        errs.append(abs(run.int_abs_h / pd.int_abs_h - 1.0))  # type: ignore[attr-defined]
        t_err = max(abs(a.t_end - b.t_end) for a, b in zip(run.steps, pd.steps, strict=True))  # type: ignore[attr-defined]
        if q == 0.9999:
            assert errs[-1] < 5e-3 and t_err < 5e-3
    assert errs[1] < errs[0] / 5.0


def test_continuous_v_through_impacts() -> None:
    """Default PD^q conventions: v(0) = 0 and v equal just before and after every strike."""
    run = simulate_walker(
        DISTURBANCE_STATE, FractionalPDController(q=0.96), P, n_steps=4, record_dt=0.01
    )
    assert run.status == "ok"
    smp = run.samples
    assert smp is not None
    assert smp["v"][0] == pytest.approx(0.0, abs=1e-9)
    for st in run.steps[:-1]:
        idx = np.flatnonzero(smp["t"] == st.t_end)
        assert idx.size == 2  # pre- and post-impact samples
        assert smp["v"][idx[1]] == pytest.approx(smp["v"][idx[0]], rel=1e-9, abs=1e-9)
        assert smp["h"][idx[1]] != smp["h"][idx[0]]  # h does jump


# --------------------------------------------------------------------------- study


@pytest.mark.slow
def test_walker_study_small_sweep(tmp_path: object) -> None:
    """Sweep q ∈ {0.94, 0.96, 0.97, 1} at (400, 60); expected 26–37 % less ∫|h| for 0.94…0.97."""
    res = run_walker_study(
        q_values=(0.94, 0.96, 0.97, 1.0), kd_step=0.04, rp_tol=0.02, max_reduction=0.4
    )
    json.dumps(res)
    assert {"rows", "best_q", "improvement", "reduced_gain", "pd", "conventions"} <= set(res)
    rows = {r["q"]: r for r in res["rows"]}  # type: ignore[index,attr-defined]
    pd = res["pd"]
    assert rows[1.0]["int_abs_h"] == pd["int_abs_h"] and rows[1.0]["steps"] == 10  # type: ignore[index]
    for q in (0.94, 0.96, 0.97):
        assert rows[q]["status"] == "ok"
        assert 0.60 <= rows[q]["h_ratio"] <= 0.76
        assert rows[q]["own_status"] == "ok" and rows[q]["own_steps"] == 10
    best = min((r for r in rows.values() if r["status"] == "ok"), key=lambda r: r["int_abs_h"])
    assert res["best_q"] == best["q"]
    assert res["improvement"] == pytest.approx(1.0 - best["int_abs_h"] / pd["int_abs_h"], rel=1e-12)  # type: ignore[index]
    rg = res["reduced_gain"]
    assert rg["found"]  # type: ignore[index]
    assert abs(rg["int_abs_h"] / pd["int_abs_h"] - 1.0) <= 0.05  # type: ignore[index]
    assert rg["int_abs_u"] < pd["int_abs_u"]  # type: ignore[index]
    assert (
        rg["kp"] <= 400.0
        and rg["kd"] <= 60.0
        and (rg["kp_reduction"] > 0 or rg["kd_reduction"] > 0)
    )  # type: ignore[index]
    md = format_markdown_table(res)
    assert "| 0.96 |" in md and "best q" in md
    paths = write_walker_study_outputs(res, tmp_path)  # type: ignore[arg-type]
    assert set(paths) == {"csv", "md", "json"}
    paths.update(write_walker_study_figures(res, tmp_path))  # type: ignore[arg-type]
    for key in ("csv", "md", "json", "h_traces", "int_abs_h_vs_q", "torque"):
        assert paths[key].exists() and paths[key].stat().st_size > 100
    assert paths["h_traces"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads(paths["json"].read_text())["best_q"] == res["best_q"]
