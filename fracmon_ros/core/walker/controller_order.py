"""Identify the order of the walker's PD^q controller from sampled h → v data.

Run on the controller's h→v relation, the identifier recovers the controller order q
(docs/science.md#controller-probe).  The walker's gait alone is a poor excitation (one dominant
step frequency), so the check drives the controller itself, the very realisation the walker
integrates (:class:`.control.FractionalPDController`: ``ẋ = A x + B h``, ``y = C x + D h ≈ D^q h``,
``v = −(K_D y + K_P h)``), with a periodic multisine ``h(t)`` around the Padé point ``s0``
and identifies the fractional model of chapter 4 from the samples:

1. plan: :func:`..excitation.design_multisine` on ``lines`` log-spaced targets over
   ``band`` (default ``s0·10^±0.5``), the shortest period with distinct harmonics;
2. signals: ``h`` = the multisine samples; the controller states integrated exactly for the
   multisine interpolated linearly on a grid ten times finer than the samples
   (:func:`controller_probe_signals`), started on the periodic steady state (no transient);
3. FRF: :func:`..frf.estimate_multisine_frf` with *force* ``= −v`` (the virtual input the
   controller applies) and *displacement* ``= h`` — the identifier's compliance convention —
   which is ``X/F = 1/(K_P + K_D R_n(jω))``, ``R_n`` the Padé approximant of ``s^q``;
4. fit: :func:`..identification.fit_fractional_model` (order grid 0, 0.01, …).

Which order is "the controller order".  The fitted model is ``N / (a_0 + Σ_α a_α s^α)``:
``a_0`` is the proportional gain and the ``α > 0`` terms are the derivative part.  The
identifier's *share-dominant* order (largest ``a_k`` over their sum, in rad/s units) is 0
whenever ``K_P > K_D`` (400 against 60 with the default gains): the proportional term then
dominates ``h → v`` in every band, and shares are band-independent.  The controller's
fractional order is the order of the derivative term, reported here as

* ``derivative_order`` — the mean of the ``α > 0`` orders weighted by each term's magnitude
  at the band centre ``ω0`` (``a_α ω0^α``), and
* ``derivative_dominant`` — the ``α > 0`` order with the largest such weight.

``channel="derivative"`` instead identifies ``h → y`` (force ``= y``, the controller's
``D^q h`` estimate): ``X/F = 1/R_n(jω) ≈ s^−q``, whose share-dominant order is the
derivative order itself.

The first-order approximant matches ``s^q`` only near ``s0`` (its phase at ``ω = s0`` is
``2 atan((1+q)/(1−q)) − π/2``, e.g. 87.1° instead of 85.5° for q = 0.95), so the recovered
order there is close to q but not exact; higher Padé orders converge to q (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.linalg import expm
from scipy.signal import lfilter

from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.identification.fit import FitResult, fit_fractional_model
from fracmon_ros.core.measurement.excitation import Multisine, design_multisine
from fracmon_ros.core.measurement.frf import FrequencyResponse, estimate_multisine_frf

from .control import DEFAULT_KD, DEFAULT_KP, FractionalPDController

__all__ = [
    "Channel",
    "ControllerOrderResult",
    "controller_probe_plan",
    "controller_probe_signals",
    "derivative_orders",
    "identify_controller_order",
]

FloatArray = npt.NDArray[np.float64]
Channel = Literal["v", "derivative"]
_CHANNELS: tuple[str, ...] = ("v", "derivative")


@dataclass(frozen=True)
class ControllerOrderResult:
    """Result of :func:`identify_controller_order` (module docstring).

    Attributes
    ----------
    q, kp, kd, pade_order, s0
        The controller probed.
    channel
        ``"v"`` (h → v) or ``"derivative"`` (h → y).
    band
        The excited band (rad/s).
    plan
        The multisine ``h``.
    frf
        The measured response (force ``−v`` or ``y``, displacement ``h``).
    fit
        The fractional model fitted to it.
    derivative_order, derivative_dominant
        The weighted-mean and the largest-weight order of the derivative part
        (:func:`derivative_orders`; for ``channel="derivative"`` the fit's mean and dominant
        orders).
    pade_phase_order
        Local order of the approximant from its phase at ``ω = s0``: ``arg R_n(j s0)/(π/2)``.
    """

    q: float
    kp: float
    kd: float
    pade_order: int
    s0: float
    channel: str
    band: tuple[float, float]
    plan: Multisine
    frf: FrequencyResponse
    fit: FitResult
    derivative_order: float
    derivative_dominant: float
    pade_phase_order: float
    """Local order of the approximant from its phase at ``ω = s0``: ``arg R_n(j s0)/(π/2)``."""

    @property
    def dominant_order(self) -> float:
        """The fit's share-dominant order (what the identifier node reports)."""
        return float(self.fit.dominant_order)

    @property
    def error(self) -> float:
        """``derivative_order − q``."""
        return self.derivative_order - self.q

    def as_dict(self) -> dict[str, object]:
        """Plain JSON-serialisable summary.

        Returns
        -------
        dict
            The controller, channel, band, plan size and periods, the orders, the error and
            the fit's own summary.
        """
        return {
            "q": self.q,
            "kp": self.kp,
            "kd": self.kd,
            "pade_order": self.pade_order,
            "s0": self.s0,
            "channel": self.channel,
            "band": list(self.band),
            "lines": int(self.plan.frequencies.size),
            "period": self.plan.period,
            "sample_period": self.plan.sample_period,
            "derivative_order": self.derivative_order,
            "derivative_dominant": self.derivative_dominant,
            "dominant_order": self.dominant_order,
            "pade_phase_order": self.pade_phase_order,
            "error": self.error,
            "fit": self.fit.as_dict(),
        }


def controller_probe_plan(
    s0: float = 1.0,
    band: tuple[float, float] | None = None,
    lines: int = 11,
    sample_period: float = 0.01,
    rms: float = 0.01,
) -> Multisine:
    """Multisine for ``h`` on ``lines`` log-spaced targets over ``band`` (rad/s).

    Parameters
    ----------
    s0
        Padé point (rad/s): the default band is ``(s0/√10, s0·√10)``.
    band
        The excited band ``(low, high)`` (rad/s); None: the default.
    lines
        Number of targets (≥ 2).
    sample_period
        Sample period (s).
    rms
        RMS of ``h`` (rad); the controller is linear: it only scales the data.

    Returns
    -------
    Multisine
        On the shortest whole-sample period whose nearest harmonics are distinct (44.8 s for
        11 lines over one decade about 1 rad/s).

    Raises
    ------
    ConfigurationError
        A non-positive ``s0``, a band that is not ``0 < low < high``, fewer than two lines,
        or a plan :func:`~fracmon_ros.core.measurement.excitation.design_multisine` refuses.
    """
    lo, hi = _band(s0, band)
    if not isinstance(lines, (int, np.integer)) or isinstance(lines, bool) or lines < 2:
        raise ConfigurationError(f"lines must be an integer >= 2, got {lines!r}")
    targets = np.logspace(math.log10(lo), math.log10(hi), int(lines))
    return design_multisine(targets, sample_period, rms=rms)


def _band(s0: float, band: tuple[float, float] | None) -> tuple[float, float]:
    if not (math.isfinite(float(s0)) and float(s0) > 0.0):
        raise ConfigurationError(f"s0 must be a finite positive frequency, got {s0!r}")
    if band is None:
        return float(s0) / math.sqrt(10.0), float(s0) * math.sqrt(10.0)
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise ConfigurationError(f"band must be two frequencies (low, high) in rad/s, got {band!r}"
                                 ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise ConfigurationError(f"band must satisfy 0 < low < high (rad/s), got {band!r}")
    return lo, hi


def controller_probe_signals(
    controller: FractionalPDController, plan: Multisine, periods: int = 1, substeps: int = 10
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(h, y, v)`` samples over ``periods`` periods of ``plan``, in periodic steady state.

    Parameters
    ----------
    controller
        The PD^q controller (its realisation ``A, B, C, D`` and gains).
    plan
        The multisine ``h``.
    periods
        Periods of samples (≥ 1).
    substeps
        Fine-grid points per sample for the integration (≥ 1).

    Returns
    -------
    tuple of ndarray
        ``h = plan.samples(0, periods·N)``; ``y ≈ D^q h`` from the controller's Padé states;
        ``v = −(K_D y + K_P h)``.

    Raises
    ------
    ConfigurationError
        ``periods`` or ``substeps`` not a positive integer.

    Notes
    -----
    The states are integrated exactly for ``h`` linear between the points of a grid
    ``substeps`` times finer than the samples, on which ``h`` is the exact multisine (the
    step ``x⁺ = Φ x + Γ0 u_k + Γ1 (u_{k+1} − u_k)/Δt`` of one block matrix exponential, per
    eigenmode of ``A``, started on the periodic steady state ``z0 = w_end/(1 − p^m)``: no
    transient).  The sampled ``y`` then matches the continuous-time controller to a relative
    ``(ω Δt/substeps)²/12 · |R_n(∞)/R_n(jω) − 1|`` (the biproper approximant's direct term
    sees the interpolation error; 3e-5 at 3 rad/s, Δt = 0.01 s, 10 substeps, Padé order 2).
    For ``q = 1`` (no states) ``y`` is the exact derivative of the multisine.
    """
    if not isinstance(periods, (int, np.integer)) or periods < 1:
        raise ConfigurationError(f"periods must be a positive integer, got {periods!r}")
    if not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise ConfigurationError(f"substeps must be a positive integer, got {substeps!r}")
    n = plan.samples_per_period
    dt = plan.sample_period
    h = plan.samples(0, int(periods) * n)
    spec = plan.line_spectrum  # h(t) = Σ Re(U_k e^{jω_k t})
    if controller.n_states == 0:
        t = np.arange(n) * dt
        y_one = np.real(np.exp(1j * np.outer(t, plan.frequencies))
                        @ (1j * plan.frequencies * spec))
    else:
        m = n * int(substeps)
        dtf = dt / int(substeps)
        tf = np.arange(m) * dtf
        u = np.real(np.exp(1j * np.outer(tf, plan.frequencies)) @ spec)
        du = (np.roll(u, -1) - u) / dtf  # periodic: fine sample m is sample 0
        lam, vec = np.linalg.eig(controller.A)
        vinv = np.linalg.inv(vec)
        _, g0, g1 = _foh_matrices(controller.A, controller.B, dtf)
        b0, b1 = vinv @ g0, vinv @ g1
        cz = controller.C @ vec
        y_f = controller.D * u.astype(complex)
        k = np.arange(m)
        for i, li in enumerate(lam):
            p = np.exp(li * dtf)
            # z[j+1] = p z[j] + in[j]; w[j] = z[j+1] from z[0] = 0
            w = lfilter([1.0], [1.0, -p], b0[i] * u + b1[i] * du)
            z0 = w[-1] / (1.0 - p**m)  # periodic steady state
            z = p**k * z0
            z[1:] += w[:-1]
            y_f += cz[i] * z
        y_one = np.real(y_f[:: int(substeps)])
    y = np.tile(y_one, int(periods))
    v = -(controller.kd * y + controller.kp * h)
    return h, y, v


def _foh_matrices(a: FloatArray, b: FloatArray, dt: float
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact step of ``ẋ = A x + B u`` over ``Δt`` with ``u`` linear in between:
    ``x⁺ = Φ x + Γ0 u_k + Γ1 (u_{k+1} − u_k)/Δt`` (one block matrix exponential)."""
    n = a.shape[0]
    big = np.zeros((n + 2, n + 2))
    big[:n, :n] = a
    big[:n, n] = b.reshape(-1)
    big[n, n + 1] = 1.0
    e = expm(big * dt)
    return e[:n, :n], e[:n, n].copy(), e[:n, n + 1].copy()


def derivative_orders(fit: FitResult, omega0: float | None = None) -> tuple[float, float]:
    """``(derivative_order, derivative_dominant)`` of a fit (module docstring).

    Parameters
    ----------
    fit
        The fit of ``N / (a_0 + Σ_α a_α s^α)``.
    omega0
        Frequency of the weights (rad/s); None: the fit's band centre.

    Returns
    -------
    tuple of float
        The weighted mean of the ``α > 0`` orders and the one of largest weight; NaN, NaN if
        the fit has no ``α > 0`` term with a positive coefficient.

    Notes
    -----
    Weights ``a_α ω0^α`` (each term's magnitude at ``ω0``): ``derivative_order =
    Σ a_α ω0^α α / Σ a_α ω0^α``.
    """
    w0 = float(fit.omega0 if omega0 is None else omega0)
    orders = np.asarray(fit.orders, dtype=float)
    coef = np.asarray(fit.coefficients, dtype=float)
    mask = (orders > 0.0) & (coef > 0.0)
    if not np.any(mask):
        return math.nan, math.nan
    weight = coef[mask] * w0 ** orders[mask]
    mean = float(weight @ orders[mask] / weight.sum())
    return mean, float(orders[mask][int(np.argmax(weight))])


def identify_controller_order(
    q: float,
    kp: float = DEFAULT_KP,
    kd: float = DEFAULT_KD,
    pade_order: int = 1,
    s0: float = 1.0,
    *,
    band: tuple[float, float] | None = None,
    lines: int = 11,
    sample_period: float = 0.01,
    periods: int = 2,
    channel: Channel = "v",
    resolution: str = "0.01",
    max_order: str = "1.5",
) -> ControllerOrderResult:
    """Drive the PD^q controller with a multisine ``h`` and identify its order (module docstring).

    Parameters
    ----------
    q, kp, kd, pade_order, s0
        The controller (:class:`.control.FractionalPDController`).
    band
        Excited band (rad/s); default ``s0·10^±0.5``.
    lines
        Number of multisine lines.
    sample_period
        Sample period (s) (the walker_sim default, 0.01 s).
    periods
        Periods of data averaged by the FRF estimate.
    channel
        ``"v"`` (force ``= −v``, the h → v relation) or ``"derivative"`` (force ``= y``, the
        h → D^q h estimate).
    resolution, max_order
        The identification's order grid.

    Returns
    -------
    ControllerOrderResult

    Raises
    ------
    ConfigurationError
        An unknown channel, a controller, plan or order-grid setting out of range.
    InputDataError
        From the FRF estimate or the fit (unusable samples or response).
    """
    if channel not in _CHANNELS:
        raise ConfigurationError(f"channel must be one of {_CHANNELS}, got {channel!r}")
    controller = FractionalPDController(q=q, kp=kp, kd=kd, order=pade_order, s0=s0)
    plan = controller_probe_plan(s0, band, lines, sample_period)
    h, y, v = controller_probe_signals(controller, plan, periods)
    force = -v if channel == "v" else y
    frf = estimate_multisine_frf(force, h, plan, discard=0.0, hold=None)
    fit = fit_fractional_model(frf.frequencies, frf.response, resolution=resolution,
                               max_order=max_order)
    if channel == "v":
        d_mean, d_dom = derivative_orders(fit)
    else:
        d_mean, d_dom = float(fit.mean_order), float(fit.dominant_order)
    if controller.n_states:
        from fracmon_ros.core.fractional.pade import pade_frequency_response

        r = complex(pade_frequency_response(controller.q, controller.order, controller.s0,
                                            np.array([controller.s0]))[0])
        phase_order = math.atan2(r.imag, r.real) / (math.pi / 2)
    else:
        phase_order = 1.0
    lo, hi = _band(s0, band)
    return ControllerOrderResult(
        q=controller.q, kp=controller.kp, kd=controller.kd, pade_order=controller.order,
        s0=controller.s0, channel=channel, band=(lo, hi), plan=plan, frf=frf, fit=fit,
        derivative_order=d_mean, derivative_dominant=d_dom, pade_phase_order=phase_order,
    )
