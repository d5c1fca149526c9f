# Fractional-order model identified from one window of samples.
#
# Model:  F(s) = numerator / (sum_k coefficients[k] * s^orders[k])
# scaled so that the coefficient of the highest retained order is 1.
#
# header.stamp = SAMPLE time of the last sample in the analysis window.
# header.frame_id = network name.
std_msgs/Header header

# Frequency band of the fit (rad/s).
float64 band_low
float64 band_high

# Orders alpha_k of the denominator terms (dimensionless), ascending.
float64[] orders

# Denominator coefficient of each order, same length as orders; scaled so the
# coefficient of the highest order with a non-zero coefficient is 1.
float64[] coefficients

# Share of each coefficient in the sum of the denominator coefficients
# (0..1, dimensionless), same length as orders.
float64[] shares

# Numerator gain, in the same scaling as coefficients.
float64 numerator

# Fit cost J = sum_i |F(j w_i) - G(j w_i)| / |G(j w_i)| (dimensionless).
float64 cost_j

# Order of the largest share (dimensionless).
float64 dominant_order

# All orders whose share nearly ties with the largest (includes dominant_order).
float64[] dominant_orders

# Share-weighted mean order, sum(shares * orders) (dimensionless).
float64 mean_order

# Confidence intervals (same units as the orders); NaN if unknown.
float64 dominant_order_ci_low
float64 dominant_order_ci_high
float64 mean_order_ci_low
float64 mean_order_ci_high

# Measured frequency response used in the fit:
# angular frequencies (rad/s),
float64[] frequencies
# compliance magnitude |G(j w)| (m/N),
float64[] magnitude
# compliance phase arg G(j w) (rad, NOT degrees; unwrapped, typically in [-pi, 0]),
float64[] phase
# relative 1-sigma uncertainty of magnitude (dimensionless, e.g. 0.01 = 1 %),
float64[] magnitude_uncertainty
# local order from phase: -phase / (pi/2) (dimensionless),
float64[] local_order_phase
# local order from magnitude slope: -d ln|G| / d ln w (dimensionless).
float64[] local_order_slope

# Number of excitation periods averaged in this window.
uint32 periods_averaged

# Global sample indices of the first and last sample of the window.
uint64 window_start_index
uint64 window_end_index

# Human-readable transfer function, e.g. "562 / (s^(11/6) + 11 s^(2/3) + 776 s^(1/2) + 10)".
string model

# Completed windows NOT estimated just before this one: the identifier estimates the newest
# window and skips those that went stale while it was fitting (0 when it keeps up).
uint32 skipped_windows

# Wall seconds from the arrival of the block that completed this window to this estimate's
# publication (NaN when unknown, e.g. computed offline).
float64 latency
