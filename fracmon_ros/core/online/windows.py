"""Where the monitor's windows come from: one source per kind of excitation.

The monitor estimates the frequency response on sliding windows of the block stream and fits each
one.  How a window's response is measured depends on the excitation:

* **multisine plan** (:class:`MultisineWindows`): ``hops`` staggered
  :class:`~fracmon_ros.core.measurement.frf.StreamingMultisineFRF` streams, stream ``j`` on the
  window grid ``base + D + j·N/hops + p·N`` (``N`` samples per period, ``D`` =
  ``discard_periods``·N, ``base`` the sample where the transient began), so a window of
  ``window_periods`` periods ends every ``N/hops`` samples;
* **stepped-sine or log-chirp plan** (:class:`SweepWindows`): the response needs whole sweeps
  (every dwell complete; every chirp period whole), so windows are ``window_periods`` sweeps
  aligned on the sweep grid ``base + D + p·L`` and end once per sweep (``L`` samples per sweep),
  estimated by :func:`~fracmon_ros.core.measurement.frf.estimate_frf_stepped` /
  :func:`~fracmon_ros.core.measurement.frf.estimate_frf_chirp` (``chirp_bands_per_decade``
  bands);
* **no plan** (:class:`BroadbandWindows`): whatever force arrives, H1 by Welch averaging
  (:class:`~fracmon_ros.core.measurement.broadband.StreamingWelchFRF`: windows of
  ``unplanned_segments`` segments of ``unplanned_segment_samples`` samples, 50 % overlapped,
  ending every window/``hops`` samples), fitted on the lines whose coherence and excitation level
  pass (:func:`~fracmon_ros.core.measurement.broadband.select_lines`), after a transient of
  ``discard_periods`` segments.  The lines of the *first*
  window are kept for every later window, so the baseline, the detector and the localisation
  compare like with like; :attr:`BroadbandWindows.band` reports them.

Every source gives :class:`Window` ``(start, end, response)`` with ``end`` one past the last
sample index, and resynchronises the same way: :meth:`restart` after a producer restart
(discard the transient again from ``base``), :meth:`resync` after a gap (drop the partial
window).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from fracmon_ros.core.errors import ConfigurationError, InputDataError
from fracmon_ros.core.measurement.broadband import StreamingWelchFRF
from fracmon_ros.core.measurement.excitation import LogChirp, Multisine, SteppedSine
from fracmon_ros.core.measurement.frf import (
    FrequencyResponse,
    StreamingMultisineFRF,
    chirp_band_centres,
    estimate_frf_chirp,
    estimate_frf_stepped,
)
from fracmon_ros.core.measurement.sliding import SlidingWindows
from fracmon_ros.core.online.config import WindowSettings

__all__ = ["Window", "WindowSource", "WindowSettings", "MultisineWindows", "SweepWindows",
           "BroadbandWindows", "window_source", "plan_lines"]


@dataclass(frozen=True, eq=False)
class Window:
    """A completed window: samples ``[start, end)`` and the response measured on them.

    Attributes
    ----------
    start
        Sample index of its first sample.
    end
        One past the sample index of its last sample.
    response
        The frequency response measured on it.
    """

    start: int
    end: int
    response: FrequencyResponse


class WindowSource(Protocol):
    """What the monitor asks of a window source (module docstring).

    Attributes
    ----------
    sample_period
        The blocks' sample period (s).
    window_samples
        Samples per window.
    """

    sample_period: float
    window_samples: int
    """Samples per window (for lags, pooling and the localisation window)."""

    def restart(self, base: int) -> None:
        """After a producer restart: discard the transient again from ``base``.

        Parameters
        ----------
        base
            Sample index where the new transient begins.
        """

    def resync(self, first_index: int) -> None:
        """After a gap: drop the partial window; the stream goes on at ``first_index``.

        Parameters
        ----------
        first_index
            Sample index of the block after the gap.
        """

    def push(self, force: np.ndarray, displacement: np.ndarray,
             first_index: int) -> list[Window]:
        """Feed one accepted block.

        Parameters
        ----------
        force, displacement
            The block's samples.
        first_index
            Sample index of its first sample.

        Returns
        -------
        list of Window
            The windows it completed, by end.
        """


class MultisineWindows:
    """Sliding multisine windows, ``hops`` per period (module docstring).

    Parameters
    ----------
    plan
        The multisine.
    settings
        ``hops``, ``discard_periods``, ``window_periods`` and ``hold``.
    base
        Sample index where the transient begins.

    Raises
    ------
    ConfigurationError
        ``hops`` below 1.
    """

    def __init__(self, plan: Multisine, settings: WindowSettings, base: int = 0) -> None:
        if settings.hops < 1:
            raise ConfigurationError(f"hops = {settings.hops} must be ≥ 1")
        self.plan = plan
        self.settings = settings
        self.sample_period = plan.sample_period
        self.window_samples = settings.window_periods * plan.samples_per_period
        self.restart(base)

    def restart(self, base: int) -> None:
        """New streams on the window grid ``base + D + j·N/hops`` (the transient discarded).

        Parameters
        ----------
        base
            Sample index where the new transient begins.
        """
        s, n = self.settings, self.plan.samples_per_period
        d = int(round(s.discard_periods * n))
        self.offsets = [base + d + (j * n) // s.hops for j in range(s.hops)]
        self.streams = [StreamingMultisineFRF(self.plan, discard_periods=off / n,
                                              window_periods=s.window_periods, hold=s.hold)
                        for off in self.offsets]

    def resync(self, first_index: int) -> None:
        """Every stream drops its partial window and goes on at ``first_index``.

        Parameters
        ----------
        first_index
            Sample index of the block after the gap.
        """
        for stream in self.streams:
            stream.reset(first_index)

    def push(self, force: np.ndarray, displacement: np.ndarray,
             first_index: int) -> list[Window]:
        """Feed one accepted block to every stream.

        Parameters
        ----------
        force, displacement
            The block's samples.
        first_index
            Sample index of its first sample.

        Returns
        -------
        list of Window
            The windows it completed, by end.
        """
        n = self.plan.samples_per_period
        stop = first_index + force.size
        out = []
        for stream, off in zip(self.streams, self.offsets, strict=True):
            frfs = stream.push(force, displacement, first_index)
            # windows end on the grid off + (p+1)·N; these are the len(frfs) last ends ≤ stop
            last_end = off + ((stop - off) // n) * n
            for k, frf in enumerate(frfs):
                end = last_end - (len(frfs) - 1 - k) * n
                out.append(Window(end - int(frf.periods) * n, end, frf))
        return sorted(out, key=lambda w: w.end)


class SweepWindows:
    """Whole-sweep windows of a stepped sine or a periodic log chirp (module docstring).

    Parameters
    ----------
    plan
        The stepped sine or log chirp.
    settings
        ``discard_periods`` (in sweeps), ``window_periods`` (sweeps per window), ``hold`` and
        ``chirp_bands_per_decade``.
    base
        Sample index where the transient begins.
    """

    def __init__(self, plan: SteppedSine | LogChirp, settings: WindowSettings,
                 base: int = 0) -> None:
        self.plan = plan
        self.settings = settings
        self.sample_period = plan.sample_period
        self.sweep = plan.sweep_samples if isinstance(plan, SteppedSine) \
            else plan.samples_per_period
        self.window_samples = settings.window_periods * self.sweep
        self.restart(base)

    def restart(self, base: int) -> None:
        """Windows on the sweep grid ``base + D + p·L`` (the transient discarded).

        Parameters
        ----------
        base
            Sample index where the new transient begins.
        """
        grid = base + int(round(self.settings.discard_periods * self.sweep))
        self._windows = SlidingWindows(self.window_samples, self.sweep, origin=grid)

    def resync(self, first_index: int) -> None:
        """Drop the partial window (the grid stays).

        Parameters
        ----------
        first_index
            Sample index of the block after the gap.
        """
        self._windows.reset()

    def _response(self, f: np.ndarray, x: np.ndarray, start: int) -> FrequencyResponse:
        hold = self.settings.hold
        if isinstance(self.plan, SteppedSine):
            return estimate_frf_stepped(f, x, self.plan, start_index=start, hold=hold)
        # the window holds whole periods only: nothing to discard inside it
        return estimate_frf_chirp(f, x, self.plan, start_index=start, discard=0.0, hold=hold,
                                  bands=self.settings.chirp_bands_per_decade)

    def push(self, force: np.ndarray, displacement: np.ndarray,
             first_index: int) -> list[Window]:
        """Feed one accepted block; a completed window the plan cannot estimate is dropped.

        Parameters
        ----------
        force, displacement
            The block's samples.
        first_index
            Sample index of its first sample.

        Returns
        -------
        list of Window
            The windows it completed, by end.
        """
        out = []
        for start, f, x in self._windows.push(force, displacement, first_index):
            try:
                frf = self._response(f, x, start)
            except InputDataError:
                continue  # a window the plan cannot estimate (counted by the caller as none)
            out.append(Window(start, start + self.window_samples, frf))
        return out


class BroadbandWindows:
    """H1 windows of an unplanned excitation, on the first window's lines (module docstring).

    Parameters
    ----------
    sample_period
        The blocks' sample period ``Δt`` (s).
    settings
        ``hops``, ``discard_periods`` (in segments), ``hold`` and the ``unplanned_*`` settings.

    Raises
    ------
    ConfigurationError
        ``hops`` below 1, fewer than two segments, a band whose low edge has fewer than two
        Welch lines ``2π/(L·Δt)`` apart below it, or whose high edge is above the Nyquist
        frequency ``π/Δt``.
    """

    def __init__(self, sample_period: float, settings: WindowSettings) -> None:
        if settings.hops < 1:
            raise ConfigurationError(f"hops = {settings.hops} must be ≥ 1")
        seg, count = int(settings.unplanned_segment_samples), int(settings.unplanned_segments)
        if count < 2:
            raise ConfigurationError(f"unplanned_segments = {count} must be ≥ 2 (H1 averages)")
        self.settings = settings
        self.sample_period = float(sample_period)
        self.window_samples = seg * count
        resolution = 2.0 * math.pi / (seg * self.sample_period)
        nyquist = math.pi / self.sample_period
        band = settings.unplanned_band
        if band is not None and 0 < band[0] < 2.0 * resolution:
            need = 2 ** math.ceil(math.log2(4.0 * math.pi / (band[0] * self.sample_period)))
            raise ConfigurationError(
                f"unplanned band from {band[0]:.4g} rad/s: the Welch lines are "
                f"2π/(L·Δt) = {resolution:.4g} rad/s apart, fewer than two lie below it; use "
                f"unplanned_segment_samples ≥ {need}")
        if band is not None and nyquist < band[1] < math.inf:
            raise ConfigurationError(
                f"unplanned band up to {band[1]:.4g} rad/s is above the Nyquist frequency "
                f"π/Δt = {nyquist:.4g} rad/s of blocks sampled every {self.sample_period:g} s")
        self.hop = max(1, self.window_samples // settings.hops)
        self.lines: np.ndarray | None = None
        """Mask (over the Welch bins) of the lines fitted: the first window's selection."""
        self.band: tuple[float, float] | None = None
        self.line_frequencies: np.ndarray | None = None
        """The fitted lines (rad/s), once the first window fixed them."""
        self.stream = StreamingWelchFRF(
            self.sample_period, self.window_samples, seg, self.hop, hold=settings.hold,
            min_coherence=settings.unplanned_min_coherence,
            max_drop_db=settings.unplanned_max_drop_db, band=settings.unplanned_band,
            lines_per_decade=settings.unplanned_lines_per_decade)
        self.restart(0)

    def restart(self, base: int) -> None:
        """Drop the Welch averages; windows beginning before the transient's end are skipped.

        Parameters
        ----------
        base
            Sample index where the new transient begins.
        """
        self.stream.reset()
        self._skip_until = base + int(round(self.settings.discard_periods
                                            * self.settings.unplanned_segment_samples))

    def resync(self, first_index: int) -> None:
        """Drop the Welch averages (the partial window).

        Parameters
        ----------
        first_index
            Sample index of the block after the gap.
        """
        self.stream.reset()

    def push(self, force: np.ndarray, displacement: np.ndarray,
             first_index: int) -> list[Window]:
        """Feed one accepted block; the first window with three lines or more fixes the lines.

        Parameters
        ----------
        force, displacement
            The block's samples.
        first_index
            Sample index of its first sample.

        Returns
        -------
        list of Window
            The windows it completed, by end.
        """
        out = []
        for w in self.stream.push(force, displacement, first_index):
            if w.start_index < self._skip_until:
                continue  # the transient after a (re)start
            if self.lines is None:
                if w.selection.count < 3:
                    continue  # nothing coherent yet: wait for a window with lines to fit
                self.lines = w.selection.mask.copy()
                self.band = (w.selection.low, w.selection.high)
                self.line_frequencies = w.estimate.frf.frequencies[self.lines]
            out.append(Window(w.start_index, w.end_index, w.estimate.frf.at_lines(self.lines)))
        return out


def window_source(plan: Multisine | SteppedSine | LogChirp | None, settings: WindowSettings,
                  sample_period: float | None = None, base: int = 0) -> WindowSource:
    """The window source for a plan.

    Parameters
    ----------
    plan
        The excitation plan; None: no plan, H1 of whatever arrives.
    settings
        How the windows are measured.
    sample_period
        The blocks' sample period (s); needed without a plan.
    base
        Sample index where the transient begins.

    Returns
    -------
    WindowSource
        :class:`MultisineWindows`, :class:`SweepWindows` or :class:`BroadbandWindows`.

    Raises
    ------
    ConfigurationError
        No plan and no valid sample period, a plan of no known kind, or settings the source
        refuses.
    """
    if plan is None:
        if sample_period is None or not (math.isfinite(sample_period) and sample_period > 0):
            raise ConfigurationError("no-plan mode needs the sample period of the blocks")
        return BroadbandWindows(sample_period, settings)
    if isinstance(plan, Multisine):
        return MultisineWindows(plan, settings, base)
    if isinstance(plan, (SteppedSine, LogChirp)):
        return SweepWindows(plan, settings, base)
    raise ConfigurationError(f"no window source for a {type(plan).__name__} plan")


def plan_lines(plan: Multisine | SteppedSine | LogChirp, settings: WindowSettings) -> np.ndarray:
    """The lines every window of a plan reports.

    Parameters
    ----------
    plan
        The excitation plan.
    settings
        The window settings (a chirp's bands per decade).

    Returns
    -------
    numpy.ndarray
        The lines (rad/s): a multisine's or stepped sine's own, a chirp's band centres
        (:func:`~fracmon_ros.core.measurement.frf.chirp_band_centres`).
    """
    if isinstance(plan, LogChirp):
        return chirp_band_centres(plan, settings.chirp_bands_per_decade)
    return np.asarray(plan.frequencies, dtype=float)
