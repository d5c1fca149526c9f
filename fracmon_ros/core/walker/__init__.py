"""Two-link walker with PD and PD^q virtual-constraint control (dissertation ch. 6).

Modules: :mod:`.dynamics` (model, energy, momenta, heel strike), :mod:`.control`
(virtual constraint, feedback linearisation, controllers), :mod:`.simulate`
(event-accurate hybrid integration, periodic gait), :mod:`.study` (the q sweep
and reduced-gain search); its figures are in :mod:`fracmon_ros.figures.walker`.
"""

from .control import (
    DEFAULT_KD,
    DEFAULT_KP,
    Z_COEFFS,
    FractionalPDController,
    PDController,
    VirtualConstraint,
    feedback_terms,
    make_controller,
)
from .dynamics import WalkerParams, impact_map, total_energy
from .simulate import (
    DISTURBANCE_STATE,
    NOMINAL_STATE,
    GaitFixedPoint,
    StepRecord,
    WalkerRun,
    find_periodic_gait,
    poincare_map,
    simulate_walker,
)
from .study import DEFAULT_Q_VALUES, run_walker_study

__all__ = [
    "DEFAULT_KD",
    "DEFAULT_KP",
    "DEFAULT_Q_VALUES",
    "DISTURBANCE_STATE",
    "NOMINAL_STATE",
    "Z_COEFFS",
    "FractionalPDController",
    "GaitFixedPoint",
    "PDController",
    "StepRecord",
    "VirtualConstraint",
    "WalkerParams",
    "WalkerRun",
    "feedback_terms",
    "find_periodic_gait",
    "impact_map",
    "make_controller",
    "poincare_map",
    "run_walker_study",
    "simulate_walker",
    "total_energy",
]
