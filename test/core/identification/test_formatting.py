"""Orders and models as text (fracmon_ros.core.identification.formatting)."""

from types import SimpleNamespace

import numpy as np

from fracmon_ros.core.identification.formatting import (
    MODEL_DENOMINATOR,
    format_order,
    format_polynomial,
    format_transfer_function,
)


def test_orders_as_fractions_or_decimals():
    assert format_order(2 / 3) == "2/3" and format_order(0.22) == "0.22"
    assert format_order(1.0) == "1" and format_order(0.0) == "0" and format_order(13 / 6) == "13/6"
    assert format_order(0.45678) == "0.4568" and format_order(0.45678, digits=3) == "0.457"
    # the model text writes every order of the 0.01 grid exactly
    assert format_order(0.22, MODEL_DENOMINATOR, 6) == "11/50"
    assert format_order(0.123456789, MODEL_DENOMINATOR, 6) == "0.123457"


def test_models_highest_order_first_with_signs():
    model = SimpleNamespace(orders=np.array([0, 0.5, 1.5]),
                            coefficients=np.array([2.0, -6.0, 1.0]),
                            numerator_orders=np.array([0.0]),
                            numerator_coefficients=np.array([4.0]))
    assert format_transfer_function(model) == "4 / (s^(3/2) - 6 s^(1/2) + 2)"
    two = SimpleNamespace(orders=np.array([0.0, 1.0]), coefficients=np.array([0.0, 1.0]),
                          numerator_orders=np.array([0.0, 0.5]),
                          numerator_coefficients=np.array([1.5, 2.0]))
    assert format_transfer_function(two) == "(2 s^(1/2) + 1.5) / (s)"
    assert format_polynomial(np.array([1.0]), np.array([0.0])) == ("0", 0)
