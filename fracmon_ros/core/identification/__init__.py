"""Fractional-order identification from frequency-response data: grid fit, continuous orders,
uncertainty, order spectrum, automatic band."""
