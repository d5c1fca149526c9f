"""Controller probe: the walker's PD^q controller driven by a multisine on ``h``, in blocks.

The pure core of ``walker_sim``'s ``mode: controller_probe`` (docs/science.md#controller-probe:
on the controller's h→v relation the identifier recovers the controller order q).  The walking
gait is a poor excitation (one step frequency), so the probe drives the controller itself — the very
state-space realisation the walker integrates (:class:`.control.FractionalPDController`:
``ẋ = A x + B h``, ``y = C x + D h ≈ D^q h``, ``v = −(K_D y + K_P h)``) — with a periodic
multisine ``h(t)`` about the Padé point ``s0``, and hands out the samples block by block, the
way :class:`.stream.WalkerStream` hands out the walker's.

* Plan: :func:`probe_plan` — :func:`.controller_order.controller_probe_plan` (that is
  :func:`..excitation.design_multisine`) on ``lines`` log-spaced targets over
  ``s0·10^band_low … s0·10^band_high`` (default one decade, ``s0·10^±0.5``), the shortest
  whole-sample period with distinct harmonics (44.82 s for 11 lines about 1 rad/s at 0.01 s).
* Signals: :func:`.controller_order.controller_probe_signals` — one period of ``h`` (the
  multisine samples), ``y`` and ``v``, in periodic steady state (the controller states
  integrated exactly for the multisine, no transient); sample ``k`` of the stream is sample
  ``k mod N`` of that period.
* Force channels (:data:`PROBE_FORCES`), displacement always ``h``:

  ``derivative``  ``y = C x + D h``, the controller's estimate of ``D^q h`` (rad/s^q): the
                  relation ``X/F = 1/R_n(jω) ≈ s^−q`` (``R_n`` the Padé approximant of
                  ``s^q``), whose share-dominant order is the controller order ``q``;
  ``minus_v``     ``−v = K_P h + K_D y`` (rad/s²), the controller's h → v relation:
                  ``X/F = 1/(K_P + K_D R_n(jω))``, share-dominant order 0 whenever ``K_P``
                  dominates (:mod:`.controller_order` explains and fits the derivative order).

A controller change (:meth:`ControllerProbe.set_controller`) takes effect at the next block: the
new controller's periodic steady state from that sample on (no switching transient).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.measurement.excitation import Multisine

from .control import FractionalPDController
from .controller_order import controller_probe_plan, controller_probe_signals

__all__ = [
    "PROBE_FORCES",
    "ControllerProbe",
    "ProbeBlock",
    "force_label",
    "probe_plan",
]

FloatArray = npt.NDArray[np.float64]
PROBE_FORCES: tuple[str, ...] = ("derivative", "minus_v")
"""Force channels of the probe's blocks (module docstring)."""

_FORCE_UNITS = {"derivative": ("D^q h", "rad/s^q"), "minus_v": ("-v", "rad/s^2")}


@dataclass(frozen=True)
class ProbeBlock:
    """Samples ``first_index … first_index + count − 1`` of the probe.

    Attributes
    ----------
    first_index
        Sample index of the first sample.
    sample_period
        ``Δt`` (s).
    h
        The multisine on the constraint error (rad): the displacement.
    y
        The controller's ``D^q h`` estimate ``C x + D h`` (rad/s^q).
    v
        The controller's virtual input ``v = −(K_D y + K_P h)`` (rad/s²).
    """

    first_index: int
    sample_period: float
    h: FloatArray
    """The multisine on the constraint error (rad): the displacement."""
    y: FloatArray
    """The controller's ``D^q h`` estimate ``C x + D h`` (rad/s^q)."""
    v: FloatArray
    """The controller's virtual input ``v = −(K_D y + K_P h)`` (rad/s²)."""

    @property
    def count(self) -> int:
        """Number of samples."""
        return int(self.h.size)

    @property
    def t(self) -> FloatArray:
        """Sample times ``k·Δt`` (s)."""
        return (self.first_index + np.arange(self.count)) * self.sample_period

    def force(self, channel: str = "derivative") -> FloatArray:
        """The force samples of ``channel`` (:data:`PROBE_FORCES`).

        Parameters
        ----------
        channel
            ``"derivative"`` (``y``) or ``"minus_v"`` (``−v``).

        Returns
        -------
        ndarray

        Raises
        ------
        ConfigurationError
            An unknown channel.
        """
        if channel == "derivative":
            return self.y
        if channel == "minus_v":
            return -self.v
        raise ConfigurationError(
            f"probe force channel must be one of {PROBE_FORCES}, got {channel!r}")


def force_label(channel: str) -> tuple[str, str]:
    """``(name, unit)`` of a probe force channel, for the message's ``force_name/unit``.

    Parameters
    ----------
    channel
        One of :data:`PROBE_FORCES`.

    Returns
    -------
    tuple of str
        ``("D^q h", "rad/s^q")`` or ``("-v", "rad/s^2")``.

    Raises
    ------
    ConfigurationError
        An unknown channel.
    """
    try:
        return _FORCE_UNITS[channel]
    except KeyError:
        raise ConfigurationError(f"probe force channel must be one of {PROBE_FORCES}, "
                                 f"got {channel!r}") from None


def probe_plan(
    s0: float = 1.0,
    band_low: float = -0.5,
    band_high: float = 0.5,
    lines: int = 11,
    sample_period: float = 0.01,
    rms: float = 0.01,
) -> Multisine:
    """The probe's multisine on ``h``: ``lines`` targets over ``s0·10^band_low … s0·10^band_high``.

    Parameters
    ----------
    s0
        Padé point (rad/s).
    band_low, band_high
        Band edges in decades relative to ``s0``.
    lines
        Number of log-spaced targets.
    sample_period
        ``Δt`` (s).
    rms
        RMS of ``h`` (rad).

    Returns
    -------
    Multisine
        :func:`.controller_order.controller_probe_plan` on that band.

    Raises
    ------
    ConfigurationError
        With the reason, for an empty band, a non-positive ``s0``, too few lines, or lines
        above the Nyquist frequency of ``sample_period``.
    """
    lo, hi = float(band_low), float(band_high)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ConfigurationError(
            f"probe band must satisfy band_low < band_high (decades about s0), "
            f"got {lo} and {hi}")
    s0 = float(s0)
    if not (math.isfinite(s0) and s0 > 0.0):
        raise ConfigurationError(f"s0 must be a finite positive frequency, got {s0!r}")
    return controller_probe_plan(s0, (s0 * 10.0**lo, s0 * 10.0**hi), int(lines),
                                 float(sample_period), float(rms))


class ControllerProbe:
    """Block-by-block samples of ``controller`` driven by ``plan`` (module docstring).

    Parameters
    ----------
    controller
        The PD^q controller (``q = 1``: PD, ``y = ḣ`` exactly).
    plan
        The multisine on ``h`` (:func:`probe_plan`).
    substeps
        Fine-grid factor of the exact integration
        (:func:`.controller_order.controller_probe_signals`).

    Raises
    ------
    ConfigurationError
        ``substeps`` not a positive integer.
    """

    def __init__(self, controller: FractionalPDController, plan: Multisine,
                 substeps: int = 10) -> None:
        self.plan = plan
        self.substeps = int(substeps)
        self.next_index = 0
        self.controller = controller
        self._h, self._y, self._v = controller_probe_signals(controller, plan, 1, self.substeps)

    @property
    def sample_period(self) -> float:
        """``Δt`` (s), the plan's."""
        return float(self.plan.sample_period)

    @property
    def sample_time(self) -> float:
        """Sample time of the next sample (s)."""
        return self.next_index * self.sample_period

    def set_controller(self, controller: FractionalPDController) -> None:
        """Probe ``controller`` from the next block on (its periodic steady state).

        Parameters
        ----------
        controller
            The new controller.
        """
        h, y, v = controller_probe_signals(controller, self.plan, 1, self.substeps)
        self.controller, self._h, self._y, self._v = controller, h, y, v

    def block(self, first_index: int, count: int) -> ProbeBlock:
        """Samples ``first_index … first_index + count − 1`` (any index; no state change).

        Parameters
        ----------
        first_index
            Sample index of the first sample (≥ 0).
        count
            Number of samples (≥ 0).

        Returns
        -------
        ProbeBlock
            Sample ``k`` is sample ``k mod N`` of the steady-state period.

        Raises
        ------
        InputDataError
            A negative index or count.
        """
        if first_index < 0 or count < 0:
            raise InputDataError(f"block from index {first_index} of {count} samples")
        idx = (int(first_index) + np.arange(int(count))) % self.plan.samples_per_period
        return ProbeBlock(int(first_index), self.sample_period, self._h[idx], self._y[idx],
                          self._v[idx])

    def advance(self, count: int) -> ProbeBlock:
        """The next ``count`` samples.

        Parameters
        ----------
        count
            Number of samples (≥ 0).

        Returns
        -------
        ProbeBlock

        Raises
        ------
        InputDataError
            A negative count.
        """
        out = self.block(self.next_index, count)
        self.next_index += int(count)
        return out
