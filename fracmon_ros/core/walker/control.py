"""Virtual constraint, feedback linearisation and the PD / PD^q walker controllers.

Leyden, *System Monitoring by Tracking Fractional Order* (dissertation, 2018),
ch. 6; docs/science.md#walker.

Virtual constraint.  The output to be zeroed is

    h(θ) = θ1 − z(θ2),   z(θ2) = Σ_k c_k θ2^k,   c = [0.469, 3.06, −17.9, −21.0, 170],

with the coefficients in **ascending** powers: ``z = 0.469 + 3.06 θ2 − 17.9 θ2²
− 21.0 θ2³ + 170 θ2⁴``.  That is the only reading that gives a gait: it puts the
constraint through both ends of a symmetric step — at the strike ``θ1 = 2θ2``
(``z(0.2241) = 0.449 ≈ 2·0.2241``) and, after the legs swap, at
``θ1⁺ = −θ1⁻`` (``z(−0.2241) = −0.451``).  Read in descending powers
(``polyval`` order), ``z(0) = 170`` rad, which is no gait at all.

Feedback linearisation.  With ``H = [1, −z'(θ2)]`` and
``θ̈ = D⁻¹(B u − C θ̇ − G)``,

    ḣ = θ̇1 − z'(θ2) θ̇2
    ḧ = L_f²h + L_g L_f h · u,
    L_f²h = H D⁻¹(−C θ̇ − G) − z''(θ2) θ̇2²,   L_g L_f h = H D⁻¹ B,

and ``u = (v − L_f²h) / L_g L_f h`` gives ``ḧ = v``.  It fails where
``L_g L_f h`` reaches 0 (the disturbance case's failure mode at low gains).

Controllers on ``ḧ = v``:

* PD:   ``v = −(K_D ḣ + K_P h)``;
* PD^q: ``v = −(K_D D^q h + K_P h)``, with ``s^q`` replaced by the Padé
  approximant of order ``n`` about ``s0`` (:mod:`fracmon_ros.core.fractional.pade`; first
  order about 1 for q = 0.95 is ``(1 + 39 s)/(39 + s)``), realised as
  ``ẋ = A x + B h``, ``y = C x + D h ≈ D^q h``.  Its ``n`` states are integrated
  together with the walker's.  ``q = 1`` needs no approximant (``s¹ = s``,
  ``D¹h = ḣ``), so it *is* PD, with no states.

Conventions for the controller state (the dissertation leaves them open; the
PD^q outcome depends on them, docs/science.md#walker):

* ``init`` — the state at t = 0: ``"zero_v"`` (default) chooses the
  minimum-norm ``x(0)`` with ``v(0) = 0``; ``"pd_v"`` chooses it so that
  ``y(0) = ḣ(0)``, i.e. ``v(0)`` equals the PD value; ``"zero_state"`` sets
  ``x(0) = 0``.
* ``reset`` — at a heel strike ``h`` and ``ḣ`` jump: ``"continuous_v"``
  (default) shifts ``x`` by the minimum-norm amount that keeps ``v`` continuous
  through the impact; ``"continuous_state"`` keeps ``x``; ``"reinit"`` applies
  the ``init`` rule again to the post-impact ``h⁺, ḣ⁺`` (each step restarts the
  controller).  PD has no state: its ``v`` jumps with ``ḣ``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError, NumericalError
from fracmon_ros.core.fractional.pade import pade_state_space

from .dynamics import (
    DEFAULT_PARAMS,
    WalkerParams,
    coriolis_matrix,
    gravity_vector,
    input_matrix,
    mass_matrix,
)

__all__ = [
    "DEFAULT_CONSTRAINT",
    "DEFAULT_KD",
    "DEFAULT_KP",
    "FractionalPDController",
    "InitMode",
    "PDController",
    "ResetMode",
    "VirtualConstraint",
    "WalkerController",
    "Z_COEFFS",
    "feedback_terms",
    "linearising_torque",
    "make_controller",
]

FloatArray = npt.NDArray[np.float64]
InitMode = Literal["zero_v", "pd_v", "zero_state"]
ResetMode = Literal["continuous_v", "continuous_state", "reinit"]
_INIT_MODES: tuple[str, ...] = ("zero_v", "pd_v", "zero_state")
_RESET_MODES: tuple[str, ...] = ("continuous_v", "continuous_state", "reinit")

#: Coefficients of z(θ2) in ascending powers of θ2 (dissertation ch. 6).
Z_COEFFS: tuple[float, ...] = (0.469, 3.06, -17.9, -21.0, 170.0)
#: Default gains: they walk the nominal gait and recover the disturbance case (docs/science.md).
DEFAULT_KP: float = 400.0
DEFAULT_KD: float = 60.0


@dataclass(frozen=True)
class VirtualConstraint:
    """``h = θ1 − z(θ2)`` with ``z(θ2) = Σ_k coeffs[k] θ2^k`` (ascending powers).

    Attributes
    ----------
    coeffs
        Coefficients of ``z`` in ascending powers of ``θ2`` (default :data:`Z_COEFFS`, the
        dissertation's, ch. 6).

    Raises
    ------
    ConfigurationError
        Empty or non-finite coefficients.
    """

    coeffs: tuple[float, ...] = Z_COEFFS

    def __post_init__(self) -> None:
        c = tuple(float(x) for x in self.coeffs)
        if len(c) == 0 or not all(math.isfinite(x) for x in c):
            raise ConfigurationError(
                "VirtualConstraint.coeffs must be a non-empty sequence of finite numbers, "
                f"got {self.coeffs!r}"
            )
        object.__setattr__(self, "coeffs", c)

    def z(self, theta2: float) -> float:
        """``z(θ2)`` (Horner's scheme).

        Parameters
        ----------
        theta2
            Swing-leg angle ``θ2`` (rad).

        Returns
        -------
        float
        """
        acc = 0.0
        for c in reversed(self.coeffs):
            acc = acc * theta2 + c
        return acc

    def dz(self, theta2: float) -> float:
        """``z'(θ2) = Σ_k k c_k θ2^(k−1)``.

        Parameters
        ----------
        theta2
            Swing-leg angle ``θ2`` (rad).

        Returns
        -------
        float
        """
        acc = 0.0
        for k in range(len(self.coeffs) - 1, 0, -1):
            acc = acc * theta2 + k * self.coeffs[k]
        return acc

    def ddz(self, theta2: float) -> float:
        """``z''(θ2) = Σ_k k(k−1) c_k θ2^(k−2)``.

        Parameters
        ----------
        theta2
            Swing-leg angle ``θ2`` (rad).

        Returns
        -------
        float
        """
        acc = 0.0
        for k in range(len(self.coeffs) - 1, 1, -1):
            acc = acc * theta2 + k * (k - 1) * self.coeffs[k]
        return acc

    def h(self, theta: npt.ArrayLike) -> float:
        """``h = θ1 − z(θ2)``.

        Parameters
        ----------
        theta
            Joint angles ``(θ1, θ2)`` (rad).

        Returns
        -------
        float
        """
        th = np.asarray(theta, dtype=float)
        return float(th[0] - self.z(float(th[1])))

    def dh(self, theta: npt.ArrayLike, dtheta: npt.ArrayLike) -> float:
        """``ḣ = θ̇1 − z'(θ2) θ̇2``.

        Parameters
        ----------
        theta, dtheta
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        float
        """
        th = np.asarray(theta, dtype=float)
        dth = np.asarray(dtheta, dtype=float)
        return float(dth[0] - self.dz(float(th[1])) * dth[1])


#: The dissertation's constraint (:data:`Z_COEFFS`).
DEFAULT_CONSTRAINT = VirtualConstraint()


def feedback_terms(
    theta: npt.ArrayLike,
    dtheta: npt.ArrayLike,
    p: WalkerParams = DEFAULT_PARAMS,
    constraint: VirtualConstraint = DEFAULT_CONSTRAINT,
) -> tuple[float, float, float, float]:
    """The terms of the feedback linearisation at a state (numpy reference).

    Parameters
    ----------
    theta, dtheta
        Joint angles (rad) and rates (rad/s).
    p
        Walker parameters.
    constraint
        The virtual constraint.

    Returns
    -------
    tuple of float
        ``(h, ḣ, L_f²h, L_g L_f h)``.

    Notes
    -----
    With ``H = [1, −z'(θ2)]`` and ``θ̈ = D⁻¹(B u − C θ̇ − G)`` (module docstring; Leyden 2018,
    ch. 6): ``L_f²h = H D⁻¹(−C θ̇ − G) − z''(θ2) θ̇2²`` and ``L_g L_f h = H D⁻¹ B``.
    """
    th = np.asarray(theta, dtype=float)
    dth = np.asarray(dtheta, dtype=float)
    D = mass_matrix(th, p)
    drift = np.linalg.solve(D, -coriolis_matrix(th, dth, p) @ dth - gravity_vector(th, p))
    gain = np.linalg.solve(D, input_matrix())
    dz = constraint.dz(float(th[1]))
    H = np.array([1.0, -dz])
    lf2h = float(H @ drift) - constraint.ddz(float(th[1])) * dth[1] ** 2
    return constraint.h(th), constraint.dh(th, dth), lf2h, float(H @ gain)


def linearising_torque(v: float, lf2h: float, lglfh: float) -> float:
    """Hip torque ``u = (v − L_f²h) / L_g L_f h`` that makes ``ḧ = v``.

    Parameters
    ----------
    v
        Outer-loop input (the wanted ``ḧ``).
    lf2h, lglfh
        ``L_f²h`` and ``L_g L_f h`` (:func:`feedback_terms`).

    Returns
    -------
    float
        The torque ``u``.

    Raises
    ------
    NumericalError
        ``L_g L_f h`` zero or not finite (the decoupling is singular).
    """
    if lglfh == 0.0 or not math.isfinite(lglfh):
        raise NumericalError(
            f"lglfh must be finite and non-zero (decoupling singular), got {lglfh!r}")
    return (v - lf2h) / lglfh


def _check_gain(value: float, name: str, positive: bool) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x) or x < 0.0 or (positive and x == 0.0):
        need = "> 0" if positive else ">= 0"
        raise ConfigurationError(f"{name} must be finite and {need}, got {value!r}")
    return x


def derivative_term(v: npt.ArrayLike, h: npt.ArrayLike, kp: float, kd: float) -> FloatArray:
    """The controller's ``D^q h`` estimate recovered from its output ``v``: the control law
    ``v = −(K_D y + K_P h)`` (ch. 6) solved for its derivative term,

        y = (−v − K_P h) / K_D,

    which is ``ḣ`` for PD; element-wise on sample arrays."""
    return (-np.asarray(v, dtype=float) - kp * np.asarray(h, dtype=float)) / kd


@dataclass(frozen=True)
class PDController:
    """PD on the constraint output: ``v = −(K_D ḣ + K_P h)``.  No controller states.

    Attributes
    ----------
    kp, kd
        Gains ``K_P``, ``K_D`` (finite, ≥ 0).

    Raises
    ------
    ConfigurationError
        A gain that is no finite non-negative number.
    """

    kp: float = DEFAULT_KP
    kd: float = DEFAULT_KD

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", _check_gain(self.kp, "kp", positive=False))
        object.__setattr__(self, "kd", _check_gain(self.kd, "kd", positive=False))

    @property
    def n_states(self) -> int:
        """Number of controller states (0)."""
        return 0

    @property
    def label(self) -> str:
        """Short description for tables and plots."""
        return f"PD (K_P={self.kp:g}, K_D={self.kd:g})"

    def derivative_estimate(self, h: float, dh: float, x: FloatArray) -> float:
        """``D¹h = ḣ`` exactly.

        Parameters
        ----------
        h, dh
            Constraint output ``h`` and its rate ``ḣ``.
        x
            Controller state.

        Returns
        -------
        float
        """
        return dh

    def v(self, h: float, dh: float, x: FloatArray) -> float:
        """Outer-loop input ``v = −(K_D ḣ + K_P h)``.

        Parameters
        ----------
        h, dh
            Constraint output ``h`` and its rate ``ḣ``.
        x
            Controller state.

        Returns
        -------
        float
        """
        return -(self.kd * dh + self.kp * h)

    def state_derivative(self, h: float, x: FloatArray) -> FloatArray:
        """``ẋ`` (empty).

        Parameters
        ----------
        h
            Constraint output.
        x
            Controller state (empty).

        Returns
        -------
        ndarray
            Empty.
        """
        return np.zeros(0)

    def initial_state(self, h: float, dh: float) -> FloatArray:
        """Initial controller state (empty).

        Parameters
        ----------
        h, dh
            Constraint output and rate at t = 0.

        Returns
        -------
        ndarray
            Empty.
        """
        return np.zeros(0)

    def impact_reset(
        self, x: FloatArray, h_minus: float, h_plus: float, dh_plus: float
    ) -> FloatArray:
        """Controller state after a heel strike (empty).

        Parameters
        ----------
        x
            Controller state just before the strike.
        h_minus, h_plus
            Constraint output before and after the impact map.
        dh_plus
            ``ḣ`` after the impact map.

        Returns
        -------
        ndarray
            Empty.
        """
        return np.zeros(0)


def _pade_realisation(
    q: float, order: int, s0: float
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """State space ``(A, B, C, D)`` of the Padé approximant of ``s^q`` (:mod:`..pade`)."""
    A, B, C, D = pade_state_space(q, order, s0)
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n)
    C = np.asarray(C, dtype=float).reshape(n)
    Dv = float(np.asarray(D, dtype=float).reshape(-1)[0])
    if A.shape != (n, n):
        raise NumericalError(f"pade_state_space returned A of shape {A.shape}, expected square")
    return A, B, C, Dv


@dataclass(frozen=True)
class FractionalPDController:
    """PD^q on the constraint output: ``v = −(K_D D^q h + K_P h)``, ``s^q`` by Padé.

    Attributes
    ----------
    q
        Derivative order, ``0 < q ≤ 1``; ``q = 1`` is PD (no states).
    kp, kd
        Gains (``kp ≥ 0``, ``kd > 0``).
    order
        Padé order ``n`` (number of controller states).
    s0
        Expansion point of the approximant (rad/s).
    init, reset
        Controller-state conventions (module docstring).
    A, B, C, D
        The realisation ``ẋ = A x + B h``, ``y = C x + D h ≈ D^q h`` (derived; empty for
        ``q = 1``).

    Raises
    ------
    ConfigurationError
        ``q`` outside (0, 1], an order below 1, a non-positive ``s0``, an unknown convention
        or a gain out of range.
    NumericalError
        The Padé realisation is not square.

    Notes
    -----
    ``s^q`` is replaced by its Padé approximant of order ``n`` about ``s0``
    (:mod:`fracmon_ros.core.fractional.pade`); Leyden 2018, ch. 6.
    """

    q: float
    kp: float = DEFAULT_KP
    kd: float = DEFAULT_KD
    order: int = 1
    s0: float = 1.0
    init: InitMode = "zero_v"
    reset: ResetMode = "continuous_v"
    A: FloatArray = field(init=False, repr=False, compare=False)
    B: FloatArray = field(init=False, repr=False, compare=False)
    C: FloatArray = field(init=False, repr=False, compare=False)
    D: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            q = float(self.q)
        except (TypeError, ValueError):
            raise ConfigurationError(f"q must be a real number, got {self.q!r}") from None
        if not (math.isfinite(q) and 0.0 < q <= 1.0):
            raise ConfigurationError(f"q must lie in (0, 1], got {self.q!r}")
        if (
            not isinstance(self.order, (int, np.integer))
            or isinstance(self.order, bool)
            or self.order < 1
        ):
            raise ConfigurationError(f"order must be an integer >= 1, got {self.order!r}")
        if not (math.isfinite(float(self.s0)) and float(self.s0) > 0.0):
            raise ConfigurationError(f"s0 must be a finite positive frequency, got {self.s0!r}")
        if self.init not in _INIT_MODES:
            raise ConfigurationError(f"init must be one of {_INIT_MODES}, got {self.init!r}")
        if self.reset not in _RESET_MODES:
            raise ConfigurationError(f"reset must be one of {_RESET_MODES}, got {self.reset!r}")
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "kp", _check_gain(self.kp, "kp", positive=False))
        object.__setattr__(self, "kd", _check_gain(self.kd, "kd", positive=True))
        object.__setattr__(self, "s0", float(self.s0))
        object.__setattr__(self, "order", int(self.order))
        if q == 1.0:
            A, B, C, D = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0
        else:
            A, B, C, D = _pade_realisation(q, self.order, self.s0)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "D", D)

    @property
    def n_states(self) -> int:
        """Number of controller states (the Padé order; 0 for q = 1)."""
        return int(self.A.shape[0])

    @property
    def label(self) -> str:
        """Short description for tables and plots."""
        return f"PD^{self.q:g} (K_P={self.kp:g}, K_D={self.kd:g})"

    def derivative_estimate(self, h: float, dh: float, x: FloatArray) -> float:
        """``y = C x + D h ≈ D^q h`` (``ḣ`` for q = 1).

        Parameters
        ----------
        h, dh
            Constraint output ``h`` and its rate ``ḣ``.
        x
            Controller state.

        Returns
        -------
        float
        """
        if self.n_states == 0:
            return dh
        return float(self.C @ x) + self.D * h

    def v(self, h: float, dh: float, x: FloatArray) -> float:
        """Outer-loop input ``v = −(K_D y + K_P h)``.

        Parameters
        ----------
        h, dh
            Constraint output ``h`` and its rate ``ḣ``.
        x
            Controller state.

        Returns
        -------
        float
        """
        return -(self.kd * self.derivative_estimate(h, dh, x) + self.kp * h)

    def state_derivative(self, h: float, x: FloatArray) -> FloatArray:
        """``ẋ = A x + B h``.

        Parameters
        ----------
        h
            Constraint output.
        x
            Controller state.

        Returns
        -------
        ndarray
        """
        return self.A @ x + self.B * h

    def _state_with_output(self, target_cx: float) -> FloatArray:
        """Minimum-norm ``x`` with ``C x = target_cx``."""
        return self.C * (target_cx / float(self.C @ self.C))

    def initial_state(self, h: float, dh: float) -> FloatArray:
        """``x(0)`` by the ``init`` convention.

        Parameters
        ----------
        h, dh
            Constraint output and rate at t = 0.

        Returns
        -------
        ndarray

        Notes
        -----
        ``"zero_v"``: the minimum-norm ``x`` with ``C x = −(D + K_P/K_D) h`` (so ``v(0) = 0``);
        ``"pd_v"``: with ``C x = ḣ − D h`` (so ``y(0) = ḣ(0)``); ``"zero_state"``: ``x = 0``.
        """
        if self.n_states == 0:
            return np.zeros(0)
        if self.init == "zero_v":
            return self._state_with_output(-(self.D + self.kp / self.kd) * h)
        if self.init == "pd_v":
            return self._state_with_output(dh - self.D * h)
        return np.zeros(self.n_states)

    def impact_reset(
        self, x: FloatArray, h_minus: float, h_plus: float, dh_plus: float
    ) -> FloatArray:
        """Controller state after a heel strike by the ``reset`` convention.

        Parameters
        ----------
        x
            Controller state just before the strike.
        h_minus, h_plus
            Constraint output before and after the impact map.
        dh_plus
            ``ḣ`` after the impact map.

        Returns
        -------
        ndarray

        Notes
        -----
        ``"continuous_v"``: ``x`` plus the minimum-norm ``Δx`` with
        ``C Δx = (D + K_P/K_D)(h⁻ − h⁺)``, which keeps ``v`` continuous through the jump of
        ``h``; ``"continuous_state"``: ``x`` kept; ``"reinit"``: :meth:`initial_state` of
        ``h⁺, ḣ⁺``.
        """
        if self.n_states == 0:
            return np.zeros(0)
        if self.reset == "continuous_state":
            return np.array(x, dtype=float)
        if self.reset == "reinit":
            return self.initial_state(h_plus, dh_plus)
        shift = (self.D + self.kp / self.kd) * (h_minus - h_plus)
        return np.asarray(x, dtype=float) + self._state_with_output(shift)


WalkerController = PDController | FractionalPDController


def make_controller(
    q: float | None = None,
    kp: float = DEFAULT_KP,
    kd: float = DEFAULT_KD,
    order: int = 1,
    s0: float = 1.0,
    init: InitMode = "zero_v",
    reset: ResetMode = "continuous_v",
) -> WalkerController:
    """PD if ``q`` is None or 1, else PD^q with the given Padé order, point and conventions.

    Parameters
    ----------
    q
        Derivative order (None or 1: PD).
    kp, kd
        Gains.
    order, s0
        Padé order and expansion point (rad/s) of PD^q.
    init, reset
        Controller-state conventions of PD^q (module docstring).

    Returns
    -------
    PDController or FractionalPDController

    Raises
    ------
    ConfigurationError
        A parameter out of range (see the two controllers).
    NumericalError
        The Padé realisation is not square.
    """
    if q is None or float(q) == 1.0:
        return PDController(kp=kp, kd=kd)
    return FractionalPDController(q=q, kp=kp, kd=kd, order=order, s0=s0, init=init, reset=reset)
