"""The control law solved for its derivative term (walker_sim's ``derivative`` force channel)."""

import numpy as np
import pytest

from fracmon_ros.core.walker.control import derivative_term, make_controller

KP, KD = 300.0, 30.0


@pytest.mark.parametrize("q, order", [(1.0, 1), (0.93, 1), (0.93, 3)])
def test_derivative_term_inverts_the_control_law(q, order):
    ctrl = make_controller(q, KP, KD, order=order)
    rng = np.random.default_rng(3)
    h, dh = rng.standard_normal(20), rng.standard_normal(20)
    states = [rng.standard_normal(ctrl.n_states) for _ in h]
    v = np.array([ctrl.v(a, b, x) for a, b, x in zip(h, dh, states, strict=True)])
    y = np.array([ctrl.derivative_estimate(a, b, x) for a, b, x in zip(h, dh, states,
                                                                        strict=True)])
    assert np.allclose(derivative_term(v, h, KP, KD), y, rtol=1e-12, atol=1e-12)
    if q == 1.0:
        assert np.allclose(derivative_term(v, h, KP, KD), dh, rtol=1e-12, atol=1e-12)


def test_derivative_term_is_elementwise_on_samples():
    assert derivative_term([-KP], [1.0], KP, KD) == pytest.approx([0.0])
    assert derivative_term(-KD * 2.0, 0.0, KP, KD) == pytest.approx(2.0)
