"""The kinds of damage an alert can name, and the alert levels (plain constants, no imports).

The codes are the constants of ``fracmon_msgs/DamageAlert``; the levels are the values of
``diagnostic_msgs/DiagnosticStatus``.  Detection (:mod:`.detection`), the alert
(:mod:`.alerts`) and the alert pipeline (:mod:`.pipeline`) all read them from here, so none of
them needs another for its vocabulary.
"""

from __future__ import annotations

__all__ = [
    "KIND_UNKNOWN", "KIND_STIFFNESS_LOSS", "KIND_DAMPING_LOSS", "KIND_STIFFENING",
    "KIND_DAMPING_INCREASE", "KIND_NAMES", "LEVEL_OK", "LEVEL_WARN", "LEVEL_ERROR",
]

KIND_UNKNOWN = 0
KIND_STIFFNESS_LOSS = 1
KIND_DAMPING_LOSS = 2
KIND_STIFFENING = 3
KIND_DAMPING_INCREASE = 4
KIND_NAMES = {
    KIND_UNKNOWN: "unknown",
    KIND_STIFFNESS_LOSS: "stiffness_loss",
    KIND_DAMPING_LOSS: "damping_loss",
    KIND_STIFFENING: "stiffening",
    KIND_DAMPING_INCREASE: "damping_increase",
}
"""Kind codes (the constants of ``fracmon_msgs/DamageAlert``) and their names."""

LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = 0, 1, 2
"""Alert levels, the values of ``diagnostic_msgs/DiagnosticStatus``."""
