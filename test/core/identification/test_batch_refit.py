"""The bootstrap's replicates refitted all at once give the one-at-a-time refits' results."""

import numpy as np
import pytest
from scipy.optimize import minimize

from fracmon_ros.core.identification.batch_refit import grid_cost, slsqp_many, slsqp_one
from fracmon_ros.core.identification.continuous import fit_continuous_orders
from fracmon_ros.core.identification.fit import FitProblem, fit_fractional_model, refine
from fracmon_ros.core.identification.uncertainty import (
    GridRefit,
    add_line_noise,
    continuous_replicates,
    line_noise_std,
    order_confidence,
)
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance

W = 10 ** np.linspace(-0.8, 1.6, 25)
SIGMA = line_noise_std(40.0, W.size, samples_per_period=8942)

# a hard case too: a window half healthy, half damaged (the grid fit's shares then sit on two
# neighbouring orders and the replicates' SLSQP runs are long)
CASES = {"healthy": [()], "damaged": [("spring:1:1=0.1",)],
         "mixed": [(), ("spring:1:1=0.1",)]}


def _response(case: str) -> np.ndarray:
    return np.mean([tree_compliance(TreeSpec(7, damage=d), W) for d in CASES[case]], axis=0)


def _replicates(g: np.ndarray, n: int, seed: int, sigma=SIGMA) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.array([add_line_noise(g, sigma, sigma, rng) for _ in range(n)])


# (J rel., θ abs. / max θ): SLSQP stops on the flat bottom of J where the last bits
# of J and its gradient (here a matrix product instead of matrix-vector products) decide the
# exact stop: healthy replicates end within the replay tests' J tolerance (1e-9) of where
# minimize ends; in the mixed window SLSQP crawls along a flat valley for ~100 iterations and
# the end points spread along it (as they do between CPUs)
STEP_TOL = {"healthy": (1e-9, 1e-5), "mixed": (1e-6, 1e-3)}


@pytest.mark.parametrize("case", sorted(STEP_TOL))
def test_slsqp_many_takes_slsqps_own_steps(case):
    """Each row ends where ``refine`` (one SLSQP run, :func:`slsqp_one`: minimize's own
    iterations, see the next test) ends."""
    tol_j, tol_theta = STEP_TOL[case]
    g = add_line_noise(_response(case), SIGMA, SIGMA, 3)
    refit = GridRefit(W)
    theta0 = refit.theta_from_fit(fit_fractional_model(W, g))
    rows = _replicates(g, 12, 4)
    c = np.exp(np.mean(np.log(np.abs(rows)), axis=1))
    gn = rows / c[:, None]
    stack = refit._problem.den_stack
    x, _ = slsqp_many(lambda sub, t: grid_cost(stack, gn[sub], 1 / np.abs(gn[sub]), t),
                        theta0[None, :] * c[:, None], 500)
    for b in range(rows.shape[0]):
        problem = FitProblem(W / refit.omega0, gn[b], refit.orders, np.array([0.0]))
        ref, _ = refine(problem, theta0 * c[b], 500)
        j_ref, _ = problem(ref)
        j_many, _ = problem(x[b])
        assert j_many == pytest.approx(j_ref, rel=tol_j)
        np.testing.assert_allclose(x[b], ref, rtol=0, atol=tol_theta * ref.max())



@pytest.mark.parametrize("case", ["healthy", "mixed"])
@pytest.mark.parametrize("numerator", [(0.0,), (0.0, 0.5)])
def test_slsqp_one_is_minimize(case, numerator):
    """``slsqp_one`` drives scipy's SLSQP step as ``minimize(method="SLSQP")`` does: from the
    same start on the same function, the same iterations, to the same bits (the half-order start
    and a convex-fit start, with and without a numerator term)."""
    g = add_line_noise(_response(case), SIGMA, SIGMA, 5)
    w_hat = W / np.exp(np.mean(np.log(W)))
    orders = np.arange(14) / 6
    problem = FitProblem(w_hat, g / np.abs(g).mean(), orders, np.array(numerator))
    n = orders.size + len(numerator) - 1
    starts = [np.eye(n)[3], np.full(n, 0.1)]
    for x0 in starts:
        res = minimize(problem, x0, jac=True, method="SLSQP", bounds=[(0.0, None)] * n,
                       options={"maxiter": 500, "ftol": 1e-13})
        x, nit = slsqp_one(problem, x0, 500)
        assert nit == res.nit > 3
        assert np.array_equal(x, np.clip(res.x, 0.0, None))

def test_grid_cost_is_fitproblems_cost():
    g = _replicates(_response("healthy"), 3, 1)
    refit = GridRefit(W)
    theta = np.abs(np.random.default_rng(2).standard_normal((3, refit.orders.size)))
    j, grad = grid_cost(refit._problem.den_stack, g, 1 / np.abs(g), theta)
    for b in range(3):
        j_b, grad_b = refit._problem.with_data(g[b])(theta[b])
        assert j[b] == pytest.approx(j_b, rel=1e-13)
        np.testing.assert_allclose(grad[b], grad_b, rtol=1e-11, atol=1e-13 * np.abs(grad_b).max())


@pytest.mark.parametrize("case", ["damaged", "healthy",
                                  pytest.param("mixed", marks=pytest.mark.slow)])  # ~3 s
def test_order_confidence_equals_the_replicate_loop(case):
    """order_confidence (all replicates at once) against the loop it replaced: replicate b
    draws the b-th pair of normals, is refitted by GridRefit.refit and by
    fit_continuous_orders from the point estimate; the same dominant orders, the intervals
    within the replay tests' CI tolerance (3e-5; test_replay_bag.py).  A single replicate's
    mean order may move by more (up to 4e-5 in the mixed window: SLSQP's end point in a flat
    valley, see STEP_TOL), its continuous order not (a smooth least-squares minimum)."""
    g = add_line_noise(_response(case), SIGMA, SIGMA, 11)
    fit = fit_fractional_model(W, g)
    conf = order_confidence(W, g, SIGMA, SIGMA, n_boot=40, rng=5, fit=fit)
    refit = GridRefit(W, orders=fit.orders)
    theta0 = refit.theta_from_fit(fit)
    start = fit_continuous_orders(W, g, grid_fit=fit, terms=(1,)).model(1)
    rows = _replicates(g, 40, 5)
    loop = [refit.refit(gb, theta0) for gb in rows]
    cont = [fit_continuous_orders(W, gb, terms=(1,), initial=[start]).single_order
            for gb in rows]
    np.testing.assert_array_equal(conf.samples["dominant"], [e.dominant_order for e in loop])
    mean = np.array([e.mean_order for e in loop])
    np.testing.assert_allclose(conf.samples["mean"], mean, rtol=0, atol=3e-4)
    np.testing.assert_allclose(conf.samples["continuous"], cont, rtol=0, atol=1e-6)
    half = conf.mean_ci[1] - conf.mean_order
    assert half == pytest.approx(1.6448536 * np.std(mean, ddof=1), abs=3e-5)
    assert conf.continuous_std == pytest.approx(np.std(cont, ddof=1), abs=1e-6)


def test_continuous_replicates_fall_back_for_a_row_it_cannot_finish():
    """A replicate that leaves the box (here: a response that wants α beyond max_order 2.5)
    is refitted by fit_continuous_orders, not reported from an unfinished solver."""
    g = _response("healthy")
    start = fit_continuous_orders(W, g, terms=(1,)).model(1)
    steep = (1j * W) ** -3.0
    rows = np.array([g, steep * np.abs(g).mean() / np.abs(steep).mean()])
    out = continuous_replicates(W, rows, (None, None), start)
    ref = [fit_continuous_orders(W, r, terms=(1,), initial=[start]).single_order for r in rows]
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-6)
