# Diagnosis of a change in the monitored network relative to its baseline.
#
# header.stamp = SAMPLE time of the estimate that triggered the alert.
# header.frame_id = network name.
std_msgs/Header header

# Severity level (same values as diagnostic_msgs/DiagnosticStatus).
uint8 OK=0
uint8 WARN=1
uint8 ERROR=2
uint8 level

# Kind of change, from the sign of the order shift and the magnitude shift.
uint8 KIND_UNKNOWN=0
uint8 KIND_STIFFNESS_LOSS=1
uint8 KIND_DAMPING_LOSS=2
uint8 KIND_STIFFENING=3
uint8 KIND_DAMPING_INCREASE=4
uint8 kind

# Name of kind, e.g. "stiffness_loss".
string kind_name

# Dominant order of the baseline and the current estimate, and their
# difference current - baseline (dimensionless).
float64 baseline_order
float64 current_order
float64 order_shift

# Mean change of |G| over the band, current vs baseline (dB; > 0 = more compliant).
float64 magnitude_shift_db

# Overall severity (0 = healthy .. 1 = certain, large damage).
float64 severity

# Candidate damaged components, most likely first, in the project's damage
# syntax, e.g. "spring:1:1" (tree spring k_{1,1}) or "damper:3:4".
string[] suspected_components

# Estimated factor (new value / nominal value) of each suspected component,
# same length as suspected_components (dimensionless).
float64[] estimated_factors

# Relative likelihood of each suspected component (0..1, sums to <= 1),
# same length as suspected_components.
float64[] likelihoods

# Sample time at which the change was first detected (s).
float64 detection_sample_time

# Number of this alert, unique per identifier run, counting from 1.
uint32 alert_id

# 0 for a new alert; else the alert_id of the alert this one refines (the same
# detection, same detection_sample_time, localised again from a later window).
uint32 update_of

# The localisation comes from a window that straddles the change (its factors
# lie between the old and the new value): an update follows.
bool preliminary

# Sample time of the first and the last sample of the window the localisation
# was made from (s); NaN when the alert carries no localisation.
float64 localization_window_start
float64 localization_window_end

# Where kind comes from: "order_signature" (the signs of the order and magnitude
# shifts), "localization" (the kind the localisation's candidates name) or
# "none" (a return to the baseline).
string classification_source

# Human-readable summary.
string message
