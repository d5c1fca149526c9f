"""``identify_frf``: the public fit of measured frequency-response arrays."""

from __future__ import annotations

import numpy as np
import pytest

from fracmon_ros.core.errors import InputDataError
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.identification.frf_fit import (
    coefficient_count,
    default_max_order,
    identify_frf,
)
from fracmon_ros.core.networks.model import parse_network


def test_same_fit_as_fit_fractional_model_in_any_point_order():
    w = 10.0 ** np.linspace(-0.8, 1.6, 25)
    g = parse_network("tree", 7, 1000, 2.0, 1.0, 0.0, ["spring:1:1=0.1"]).compliance(w)
    ref = fit_fractional_model(w, g).as_dict()
    assert identify_frf(w, g, numerator_orders=(0.0,)).as_dict() == ref
    shuffled = np.random.default_rng(0).permutation(w.size)
    assert identify_frf(w[shuffled], g[shuffled], numerator_orders=(0,)).as_dict() == ref


def test_exact_half_order_model_is_recovered():
    w = np.logspace(-0.8, 1.6, 25)
    fit = identify_frf(w, 1.0 / ((1j * w) ** 0.5 + 1.0))
    assert fit.J < 1e-6
    assert fit.as_dict()["orders"] == pytest.approx([0.0, 0.5])


def test_defaults_and_counts():
    assert default_max_order("1/6") == "13/6"
    assert default_max_order("0.01") == default_max_order("1/100") == "2.2"
    assert coefficient_count("1/6", "13/6", (0.0,)) == 15
    assert coefficient_count("0.01", "2.2", (0.0, 0.5)) == 42  # working set of 40


@pytest.mark.parametrize("w, g, message", [
    ([1.0, 2.0, np.nan], [1, 1, 1], "point 2: frequency nan must be finite and positive"),
    ([1.0, -2.0, 3.0], [1, 1, 1], "point 1: frequency -2 must be finite and positive"),
    ([1.0, 2.0, 3.0], [1, 0, 1], "point 1: response 0"),
    ([1.0, 2.0, 3.0], [1, np.inf, 1], "point 1: response"),
    ([3.0, 1.0, 2.0, 1.0], [1, 1, 1, 1], "point 3: frequency 1 rad/s already at point 1"),
    ([1.0, 2.0, 3.0], [1, 1, 1], "3 frequencies give 6 real equations for 15 coefficients"),
])
def test_bad_points_are_named(w, g, message):
    with pytest.raises(InputDataError) as info:
        identify_frf(np.array(w), np.array(g, dtype=complex))
    assert message in str(info.value)
