"""Two-link planar walker: equations of motion, energy, angular momenta, heel strike.

Model of Leyden, *System Monitoring by Tracking Fractional Order* (dissertation,
Notre Dame 2018), ch. 6, with the matrices and the impact map as checked in
docs/science.md#walker.

Coordinates: ``θ2`` is the stance leg's angle from the vertical (hip at
``l·(sin θ2, cos θ2)`` with the stance foot at the origin, ``x`` forward, ``y`` up),
``θ1`` is the swing leg's angle *relative to* the stance leg, and
``φ = θ2 − θ1`` is the swing leg's angle from the vertical.  Each leg has length
``l``, mass ``m``, centre of mass ``l_c`` from its foot and inertia ``J`` about
its centre of mass; the hip torque acts on ``θ1`` only (``B = [1, 0]ᵀ``).  With
``a = l − l_c``:

    D(θ) θ̈ + C(θ, θ̇) θ̇ + G(θ) = B u

    D11 = J + m a²
    D12 = D21 = −J − m a (a − l cos θ1)
    D22 = 2J + m l_c² + m (l² + a² − 2 l a cos θ1)
    C   = [[0,                          −m l a sin θ1 θ̇2],
           [−m l a sin θ1 (θ̇1 − θ̇2),    m l a sin θ1 θ̇1]]
    G   = [m g a sin(θ1 − θ2),  −m g ((l + l_c) sin θ2 + a sin(θ1 − θ2))]

(``Ḋ − 2C`` is skew-symmetric.)  Energy is ``E = ½ θ̇ᵀ D θ̇ + V`` with
``V = m g (l_c cos θ2 + l cos θ2 − a cos φ)``.

Ground and heel strike.  The ground is a line through the stance foot sloping
*down* in the walking direction by ``slope = γ`` (default 0, flat).  The swing
foot's height normal to the ground is

    y_f = l (cos(θ2 − γ) − cos(φ − γ)) = 2 l sin(θ1/2 − θ2 + γ) sin(θ1/2),

and the strike is the zero of the first factor, ``θ1 − 2(θ2 − γ)`` crossing from
+ to − with ``θ2 > γ`` (the zero at ``θ1 = 0`` is mid-swing scuffing, which a
two-link walker cannot avoid and which is ignored).  At the strike the legs swap
roles, ``θ1⁺ = −θ1⁻``, ``θ2⁺ = θ2⁻ − θ1⁻``, and the rates follow from
``A·θ̇⁺ = B·θ̇⁻`` (``c = cos θ1⁻``): conservation of the whole walker's angular
momentum about the new stance foot (row 1) and of the trailing leg's angular
momentum about the hip (row 2),

    A11 = J + m a (a − l c)          A12 = −2J − 2m (l_c² + l a (1 − c))
    B11 = J − m l_c a                B12 = −2J − 2m l_c (l c − a)
    A21 = J + m a²                   A22 = −J + m a (l c − a)
    B21 = 0                          B22 = −J + m l_c a.

The map does not depend on gravity, so it holds on a slope too.  The momenta
are also computed independently from the point kinematics
(:func:`angular_momentum`) so that tests can check the map against them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError, InputDataError

__all__ = [
    "DEFAULT_PARAMS",
    "WalkerParams",
    "angular_momentum",
    "body_kinematics",
    "coriolis_matrix",
    "gravity_vector",
    "impact_map",
    "impact_matrices",
    "input_matrix",
    "kinetic_energy",
    "mass_matrix",
    "mass_matrix_derivative",
    "open_loop_acceleration",
    "potential_energy",
    "step_length",
    "strike_function",
    "swing_foot_height",
    "total_energy",
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class WalkerParams:
    """Physical parameters of the two-link walker (dissertation ch. 6).

    Attributes
    ----------
    l
        Leg length (m) (1 m).
    lc
        Distance of each leg's centre of mass from its foot (m) (0.8 m), in (0, l).
    m
        Mass of each leg (kg) (0.3 kg).
    J
        Inertia of each leg about its centre of mass (kg·m²) (0.03 kg·m²).
    g
        Gravitational acceleration (m/s²).
    slope
        Ground slope γ (rad), positive downhill in the walking direction (0 = flat);
        ``|γ| < 0.5``.

    Raises
    ------
    ConfigurationError
        A parameter that is not finite and positive, ``lc`` outside (0, l), or the slope out
        of range.
    """

    l: float = 1.0  # noqa: E741 (the dissertation's symbol)
    lc: float = 0.8
    m: float = 0.3
    J: float = 0.03
    g: float = 9.81
    slope: float = 0.0

    def __post_init__(self) -> None:
        for name in ("l", "m", "J", "g"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigurationError(
                    f"WalkerParams.{name} must be a finite positive number, got {value!r}"
                )
        if not (math.isfinite(self.lc) and 0.0 < self.lc < self.l):
            raise ConfigurationError(
                f"WalkerParams.lc must lie in (0, l) = (0, {self.l}), got {self.lc!r}")
        if not (math.isfinite(self.slope) and abs(self.slope) < 0.5):
            raise ConfigurationError(
                "WalkerParams.slope must be a finite angle with |slope| < 0.5 rad, "
                f"got {self.slope!r}"
            )


#: The dissertation's walker on flat ground.
DEFAULT_PARAMS = WalkerParams()


def _pair(x: npt.ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (2,):
        raise InputDataError(f"{name} must have shape (2,), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputDataError(f"{name} must be finite, got {arr!r}")
    return arr


def mass_matrix(theta: npt.ArrayLike, p: WalkerParams = DEFAULT_PARAMS) -> FloatArray:
    """Inertia matrix ``D(θ)`` (see the module docstring).

    Parameters
    ----------
    theta
        Joint angles ``(θ1, θ2)`` (rad).
    p
        Walker parameters.

    Returns
    -------
    ndarray
        2 × 2, symmetric.

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.
    """
    th1, _ = _pair(theta, "theta")
    a = p.l - p.lc
    c1 = math.cos(th1)
    d11 = p.J + p.m * a * a
    d12 = -p.J - p.m * a * (a - p.l * c1)
    d22 = 2.0 * p.J + p.m * p.lc**2 + p.m * (p.l**2 + a * a - 2.0 * p.l * a * c1)
    return np.array([[d11, d12], [d12, d22]])


def mass_matrix_derivative(
    theta: npt.ArrayLike, dtheta: npt.ArrayLike, p: WalkerParams = WalkerParams()
) -> FloatArray:
    """Time derivative ``Ḋ = (∂D/∂θ1) θ̇1`` of the inertia matrix, in closed form.

    Parameters
    ----------
    theta, dtheta
        Joint angles ``(θ1, θ2)`` (rad) and rates (rad/s).
    p
        Walker parameters.

    Returns
    -------
    ndarray
        ``k [[0, −1], [−1, 2]]`` with ``k = m l (l − l_c) sin θ1 θ̇1``.

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.
    """
    th1, _ = _pair(theta, "theta")
    dth1, _ = _pair(dtheta, "dtheta")
    k = p.m * p.l * (p.l - p.lc) * math.sin(th1) * dth1
    return np.array([[0.0, -k], [-k, 2.0 * k]])


def coriolis_matrix(
    theta: npt.ArrayLike, dtheta: npt.ArrayLike, p: WalkerParams = WalkerParams()
) -> FloatArray:
    """Coriolis/centrifugal matrix ``C(θ, θ̇)`` (see the module docstring).

    Parameters
    ----------
    theta, dtheta
        Joint angles ``(θ1, θ2)`` (rad) and rates (rad/s).
    p
        Walker parameters.

    Returns
    -------
    ndarray
        2 × 2 (``Ḋ − 2C`` is skew-symmetric).

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.
    """
    th1, _ = _pair(theta, "theta")
    dth1, dth2 = _pair(dtheta, "dtheta")
    k = p.m * p.l * (p.l - p.lc) * math.sin(th1)
    return np.array([[0.0, -k * dth2], [-k * (dth1 - dth2), k * dth1]])


def gravity_vector(theta: npt.ArrayLike, p: WalkerParams = DEFAULT_PARAMS) -> FloatArray:
    """Gravity vector ``G(θ) = ∂V/∂θ`` (see the module docstring).

    Parameters
    ----------
    theta
        Joint angles ``(θ1, θ2)`` (rad).
    p
        Walker parameters.

    Returns
    -------
    ndarray
        Shape (2,).

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.
    """
    th1, th2 = _pair(theta, "theta")
    a = p.l - p.lc
    s12 = math.sin(th1 - th2)
    return np.array([p.m * p.g * a * s12, -p.m * p.g * ((p.l + p.lc) * math.sin(th2) + a * s12)])


def input_matrix() -> FloatArray:
    """Torque input matrix ``B = [1, 0]ᵀ``: the hip torque acts on ``θ1`` only.

    Returns
    -------
    ndarray
        ``[1, 0]``.
    """
    return np.array([1.0, 0.0])


def open_loop_acceleration(
    theta: npt.ArrayLike, dtheta: npt.ArrayLike, u: float = 0.0, p: WalkerParams = WalkerParams()
) -> FloatArray:
    """Joint accelerations ``θ̈ = D⁻¹(B u − C θ̇ − G)`` for a hip torque ``u`` (numpy).

    Parameters
    ----------
    theta, dtheta
        Joint angles ``(θ1, θ2)`` (rad) and rates (rad/s).
    u
        Hip torque (N·m).
    p
        Walker parameters.

    Returns
    -------
    ndarray
        ``θ̈`` (rad/s²).

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers, or a non-finite ``u``.
    """
    dq = _pair(dtheta, "dtheta")
    if not math.isfinite(u):
        raise InputDataError(f"u must be finite, got {u!r}")
    rhs = input_matrix() * u - coriolis_matrix(theta, dq, p) @ dq - gravity_vector(theta, p)
    return np.linalg.solve(mass_matrix(theta, p), rhs)


def kinetic_energy(
    theta: npt.ArrayLike, dtheta: npt.ArrayLike, p: WalkerParams = WalkerParams()
) -> float:
    """Kinetic energy ``T = ½ θ̇ᵀ D(θ) θ̇``.

    Parameters
    ----------
    theta, dtheta
        Joint angles ``(θ1, θ2)`` (rad) and rates (rad/s).
    p
        Walker parameters.

    Returns
    -------
    float
        ``T`` (J).

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.
    """
    dq = _pair(dtheta, "dtheta")
    return float(0.5 * dq @ mass_matrix(theta, p) @ dq)


def potential_energy(theta: npt.ArrayLike, p: WalkerParams = DEFAULT_PARAMS) -> float:
    """Potential energy ``V = m g (l_c cos θ2 + l cos θ2 − (l − l_c) cos(θ2 − θ1))``.

    Parameters
    ----------
    theta
        Joint angles ``(θ1, θ2)`` (rad).
    p
        Walker parameters.

    Returns
    -------
    float
        ``V`` (J), zero at the stance foot's height.

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.
    """
    th1, th2 = _pair(theta, "theta")
    phi = th2 - th1
    return p.m * p.g * (p.lc * math.cos(th2) + p.l * math.cos(th2) - (p.l - p.lc) * math.cos(phi))


def total_energy(
    theta: npt.ArrayLike, dtheta: npt.ArrayLike, p: WalkerParams = WalkerParams()
) -> float:
    """Total mechanical energy ``E = T + V``.

    Parameters
    ----------
    theta, dtheta
        Joint angles ``(θ1, θ2)`` (rad) and rates (rad/s).
    p
        Walker parameters.

    Returns
    -------
    float
        ``E`` (J).

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.
    """
    return kinetic_energy(theta, dtheta, p) + potential_energy(theta, p)


def body_kinematics(
    theta: npt.ArrayLike, dtheta: npt.ArrayLike, p: WalkerParams = WalkerParams()
) -> dict[str, FloatArray | float]:
    """Positions, velocities and angular rates of the walker's points and legs.

    Parameters
    ----------
    theta, dtheta
        Joint angles ``(θ1, θ2)`` (rad) and rates (rad/s).
    p
        Walker parameters.

    Returns
    -------
    dict
        ``stance_foot``, ``hip``, ``swing_foot``, ``stance_com``, ``swing_com`` (positions,
        m), the same with a ``v_`` prefix (velocities, m/s), and ``w_stance``, ``w_swing`` —
        the legs' angular velocities about the out-of-plane axis, counter-clockwise positive
        (``−θ̇2`` and ``−φ̇``, rad/s).

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.

    Notes
    -----
    Stance foot at the origin, ``x`` forward, ``y`` up (vertical, independent of the slope);
    hip at ``l·(sin θ2, cos θ2)``, swing foot at ``hip − l·(sin φ, cos φ)``, ``φ = θ2 − θ1``.
    Computed from the geometry directly, not from ``D``, so it can check ``D`` and the
    impact map.
    """
    th1, th2 = _pair(theta, "theta")
    dth1, dth2 = _pair(dtheta, "dtheta")
    a = p.l - p.lc
    phi, dphi = th2 - th1, dth2 - dth1
    e2 = np.array([math.sin(th2), math.cos(th2)])
    de2 = np.array([math.cos(th2), -math.sin(th2)]) * dth2
    ep = np.array([math.sin(phi), math.cos(phi)])
    dep = np.array([math.cos(phi), -math.sin(phi)]) * dphi
    hip, v_hip = p.l * e2, p.l * de2
    return {
        "stance_foot": np.zeros(2),
        "hip": hip,
        "swing_foot": hip - p.l * ep,
        "stance_com": p.lc * e2,
        "swing_com": hip - a * ep,
        "v_stance_foot": np.zeros(2),
        "v_hip": v_hip,
        "v_swing_foot": v_hip - p.l * dep,
        "v_stance_com": p.lc * de2,
        "v_swing_com": v_hip - a * dep,
        "w_stance": -dth2,
        "w_swing": -dphi,
    }


def _cross(r: FloatArray, v: FloatArray) -> float:
    return float(r[0] * v[1] - r[1] * v[0])


def angular_momentum(
    theta: npt.ArrayLike,
    dtheta: npt.ArrayLike,
    about: str,
    legs: str = "both",
    p: WalkerParams = DEFAULT_PARAMS,
) -> float:
    """Angular momentum ``Σ m (r − r_P) × v + J ω`` about a point of the walker.

    Parameters
    ----------
    theta, dtheta
        Configuration (rad) and rates (rad/s).
    about
        Reference point ``"stance_foot"``, ``"swing_foot"`` or ``"hip"`` (its instantaneous
        position; velocities are absolute).
    legs
        ``"both"``, ``"stance"`` or ``"swing"`` — which legs to include.
    p
        Walker parameters.

    Returns
    -------
    float
        Counter-clockwise positive (kg·m²/s).

    Raises
    ------
    ConfigurationError
        An unknown ``about`` or ``legs``.
    InputDataError
        An angle or rate pair that is not two finite numbers.

    Notes
    -----
    Used to verify the impact map: the whole walker about the swing foot before the strike
    equals the whole walker about the stance foot after it, and the old stance leg about the
    hip before equals the new swing leg about the hip after.
    """
    if about not in ("stance_foot", "swing_foot", "hip"):
        raise ConfigurationError(
            f"about must be 'stance_foot', 'swing_foot' or 'hip', got {about!r}")
    if legs not in ("both", "stance", "swing"):
        raise ConfigurationError(f"legs must be 'both', 'stance' or 'swing', got {legs!r}")
    k = body_kinematics(theta, dtheta, p)
    origin = k[about]
    assert isinstance(origin, np.ndarray)
    total = 0.0
    for leg in ("stance", "swing"):
        if legs in ("both", leg):
            r = k[f"{leg}_com"]
            v = k[f"v_{leg}_com"]
            w = k[f"w_{leg}"]
            assert isinstance(r, np.ndarray) and isinstance(v, np.ndarray) and isinstance(w, float)
            total += p.m * _cross(r - origin, v) + p.J * w
    return total


def impact_matrices(
    theta1_minus: float, p: WalkerParams = WalkerParams()
) -> tuple[FloatArray, FloatArray]:
    """Matrices ``(A, B)`` of the heel-strike velocity map ``A θ̇⁺ = B θ̇⁻`` (module docstring).

    Parameters
    ----------
    theta1_minus
        ``θ1⁻``, the inter-leg angle just before the strike (rad).
    p
        Walker parameters.

    Returns
    -------
    tuple of ndarray
        ``A`` and ``B``, 2 × 2.

    Raises
    ------
    InputDataError
        A non-finite ``theta1_minus``.

    Notes
    -----
    Row 1: the whole walker's angular momentum about the new stance foot is conserved; row 2:
    the trailing leg's about the hip (module docstring; Leyden 2018, ch. 6).
    """
    if not math.isfinite(theta1_minus):
        raise InputDataError(f"theta1_minus must be finite, got {theta1_minus!r}")
    a = p.l - p.lc
    c = math.cos(theta1_minus)
    J, m, l, lc = p.J, p.m, p.l, p.lc  # noqa: E741
    A = np.array(
        [
            [J + m * a * (a - l * c), -2.0 * J - 2.0 * m * (lc**2 + l * a * (1.0 - c))],
            [J + m * a * a, -J + m * a * (l * c - a)],
        ]
    )
    B = np.array(
        [
            [J - m * lc * a, -2.0 * J - 2.0 * m * lc * (l * c - a)],
            [0.0, -J + m * lc * a],
        ]
    )
    return A, B


def impact_map(
    theta: npt.ArrayLike, dtheta: npt.ArrayLike, p: WalkerParams = WalkerParams()
) -> tuple[FloatArray, FloatArray]:
    """Heel strike: relabel the legs and map the rates, ``(θ⁻, θ̇⁻) → (θ⁺, θ̇⁺)``.

    Parameters
    ----------
    theta, dtheta
        ``θ⁻`` (rad) and ``θ̇⁻`` (rad/s) just before the strike.
    p
        Walker parameters.

    Returns
    -------
    tuple of ndarray
        ``(θ⁺, θ̇⁺)``.

    Raises
    ------
    InputDataError
        An angle or rate pair that is not two finite numbers.

    Notes
    -----
    ``θ1⁺ = −θ1⁻``, ``θ2⁺ = θ2⁻ − θ1⁻``, ``θ̇⁺ = A⁻¹ B θ̇⁻`` (:func:`impact_matrices`).
    """
    th = _pair(theta, "theta")
    dth = _pair(dtheta, "dtheta")
    A, B = impact_matrices(float(th[0]), p)
    return np.array([-th[0], th[1] - th[0]]), np.linalg.solve(A, B @ dth)


def strike_function(theta: npt.ArrayLike, slope: float = 0.0) -> float:
    """Heel-strike switching function ``θ1 − 2(θ2 − γ)``: strike at its + → − crossing, θ2 > γ.

    Parameters
    ----------
    theta
        Joint angles ``(θ1, θ2)`` (rad).
    slope
        Ground slope ``γ`` (rad).

    Returns
    -------
    float
        The first factor of the swing foot's height (module docstring).

    Raises
    ------
    InputDataError
        An angle pair that is not two finite numbers.
    """
    th1, th2 = _pair(theta, "theta")
    return float(th1 - 2.0 * (th2 - slope))


def swing_foot_height(theta: npt.ArrayLike, p: WalkerParams = DEFAULT_PARAMS) -> float:
    """Swing-foot height normal to the ground, ``2 l sin(θ1/2 − θ2 + γ) sin(θ1/2)``.

    Parameters
    ----------
    theta
        Joint angles ``(θ1, θ2)`` (rad).
    p
        Walker parameters (``l`` and the slope ``γ``).

    Returns
    -------
    float
        Height (m), ``l (cos(θ2 − γ) − cos(φ − γ))`` (module docstring).

    Raises
    ------
    InputDataError
        An angle pair that is not two finite numbers.
    """
    th1, th2 = _pair(theta, "theta")
    return 2.0 * p.l * math.sin(0.5 * th1 - th2 + p.slope) * math.sin(0.5 * th1)


def step_length(theta_minus: npt.ArrayLike, p: WalkerParams = DEFAULT_PARAMS) -> float:
    """Distance between the feet at the strike, ``2 l |sin(θ1⁻/2)|`` (flat: ``2 l sin θ2⁻``).

    Parameters
    ----------
    theta_minus
        Joint angles ``θ⁻`` at the strike (rad).
    p
        Walker parameters.

    Returns
    -------
    float
        Step length (m).

    Raises
    ------
    InputDataError
        An angle pair that is not two finite numbers.
    """
    th1, _ = _pair(theta_minus, "theta_minus")
    return 2.0 * p.l * abs(math.sin(0.5 * th1))
