"""The identifier recovers the walker controller's order q from sampled h → v data."""

import math

import numpy as np
import pytest

from fracmon_ros.core.fractional.pade import pade_frequency_response
from fracmon_ros.core.walker import FractionalPDController
from fracmon_ros.core.walker.controller_order import (
    controller_probe_plan,
    controller_probe_signals,
    identify_controller_order,
)


@pytest.mark.parametrize("q", [0.93, 0.96])
def test_first_order_pade_order_within_0_05(q):
    res = identify_controller_order(q, 400.0, 60.0, pade_order=1, s0=1.0)
    assert abs(res.derivative_order - q) <= 0.05, res.as_dict()
    # the first-order approximant is q-like only near s0: the fit follows its phase there,
    # arg R_1(j s0) = 2 atan((1 + q)/(1 - q)) - pi/2
    phase_order = (2 * math.atan((1 + q) / (1 - q)) - math.pi / 2) / (math.pi / 2)
    assert res.pade_phase_order == pytest.approx(phase_order, rel=1e-12)
    assert res.derivative_order == pytest.approx(phase_order, abs=0.01)
    # K_P = 400 > K_D = 60: the proportional term carries the largest share of h -> v
    assert res.dominant_order == 0.0
    assert res.fit.J < 0.2


@pytest.mark.parametrize("q", [0.93, 0.96])
def test_higher_pade_order_converges_to_q(q):
    res = identify_controller_order(q, 400.0, 60.0, pade_order=3, s0=1.0)
    assert abs(res.derivative_order - q) <= 0.01, res.as_dict()
    assert res.fit.J < 0.02


def test_pd_is_order_one():
    res = identify_controller_order(1.0, 400.0, 60.0)
    assert res.derivative_order == pytest.approx(1.0, abs=1e-6)
    assert res.fit.J < 1e-6


def test_derivative_channel_share_dominant_is_q():
    res = identify_controller_order(0.93, pade_order=3, channel="derivative")
    assert res.dominant_order == pytest.approx(0.93, abs=0.01)


def test_sampled_frf_matches_the_realisation():
    ctrl = FractionalPDController(q=0.95, kp=400.0, kd=60.0, order=2, s0=1.0)
    plan = controller_probe_plan(1.0, lines=7)
    h, y, v = controller_probe_signals(ctrl, plan, periods=2)
    n = plan.samples_per_period
    assert np.allclose(h[:n], h[n:]) and np.allclose(v[:n], v[n:])  # periodic steady state
    assert np.allclose(v, -(60.0 * y + 400.0 * h))
    spec = lambda x: np.fft.rfft(x[:n])[plan.harmonics]  # noqa: E731
    measured = spec(y) / spec(h)
    exact = pade_frequency_response(0.95, 2, 1.0, plan.frequencies)
    # interpolation on a grid 10x finer than the samples: (w dt/10)^2/12 |R(inf)/R - 1|
    assert np.max(np.abs(measured / exact - 1)) < 1e-4


@pytest.mark.parametrize("kwargs, match", [
    ({"channel": "torque"}, "channel"),
    ({"band": (2.0, 1.0)}, "band"),
    ({"lines": 1}, "lines"),
    ({"s0": -1.0}, "s0"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        identify_controller_order(0.95, **kwargs)
