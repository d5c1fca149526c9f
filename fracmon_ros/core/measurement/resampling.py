"""Two stamped sensor streams → blocks on one uniform sample grid (the core of ``sensor_bridge``).

A real rig publishes force (e.g. a force/torque sensor) and displacement (encoders, a tracker) as
separate messages with their own header stamps, at a nominal rate with jitter, the odd dropped or
duplicated message, messages that arrive out of order, and clock jumps.  The identifier needs
force and displacement **on one uniform grid** ``t_n = n Δt`` (``n`` an absolute sample index, so
the grid does not depend on when the bridge started).  :class:`StreamResampler` builds it:

* **Reordering.**  Samples are kept sorted by stamp; the grid is produced only up to the
  *horizon* ``min(latest force stamp, latest displacement stamp) − reorder_window``, so a message
  that arrives up to ``reorder_window`` seconds late still lands in order.  Later ones are
  counted (``late``) and dropped; equal stamps are counted (``duplicates``) and dropped;
  non-finite values or stamps likewise (``non_finite``).
* **Interpolation.**  Each stream is interpolated **linearly** between the two stamped samples
  around ``t_n`` (a first-order hold: at a stream rate ``f_s`` and frequency ``ω`` the amplitude
  error is at most ``(ωΔ)²/8`` with ``Δ`` the local sample spacing — 0.05 % at ω = 40 rad/s and
  ``Δ`` = 2 ms — and jittered stamps cost nothing as long as they are the true sample times).
* **Gaps.**  Where two consecutive samples of either stream are more than ``max_gap`` apart, the
  grid points between them are not produced: the current block ends, and the next one starts
  after the gap with a start index that jumps — exactly what the simulator publishes on a gap,
  so the identifier restarts its windows there.  Counted (``gaps``, ``gap_seconds``).
* **Clock jumps.**  Stamps more than ``clock_jump`` seconds *before* what has already been
  produced mean the source clock was reset (a restarted driver, a simulator reset) — but only
  when ``restart_after`` such messages arrive in a row (default 5): one stray old message is just
  late.  Then everything buffered is dropped and the grid restarts from the new stamps
  (``restarts``); the next block's start index is lower, which the identifier's block guard
  treats as a producer restart.
* **Blocks.**  Consecutive grid samples are cut into blocks of ``block_samples``; the rest waits
  for more data (:meth:`StreamResampler.flush` emits it).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError

__all__ = ["ResampledBlock", "ResamplerCounters", "StreamResampler", "STREAMS"]

STREAMS = ("force", "displacement")
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ResampledBlock:
    """A block of force and displacement on the uniform grid.

    Attributes
    ----------
    start_index
        Grid index of the first sample.
    sample_period
        ``Δt`` (s).
    force, displacement
        The resampled samples.
    after_gap
        Samples are missing between the previous block and this one.
    after_restart
        The source clock was reset before this block.
    """

    start_index: int
    sample_period: float
    force: FloatArray
    displacement: FloatArray
    after_gap: bool = False
    after_restart: bool = False

    @property
    def start_time(self) -> float:
        """Stamp of the first sample, ``start_index · Δt`` (s)."""
        return self.start_index * self.sample_period


@dataclass
class ResamplerCounters:
    """What happened to the input, for ``/diagnostics`` (nothing is dropped without a count).

    Attributes
    ----------
    received
        Messages received per stream.
    late, duplicates, non_finite
        Samples dropped as too late, as repeated stamps, as non-finite.
    gaps, gap_seconds
        Gaps not interpolated over, and their total length (s).
    restarts
        Source clock resets.
    blocks, samples_out
        Blocks and samples produced.
    """

    received: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STREAMS, 0))
    late: int = 0
    duplicates: int = 0
    non_finite: int = 0
    gaps: int = 0
    gap_seconds: float = 0.0
    restarts: int = 0
    blocks: int = 0
    samples_out: int = 0


class _Stream:
    """Sorted stamps and values of one input."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.v: list[float] = []

    def insert(self, stamp: float, value: float) -> bool:
        """Insert in stamp order; False for a duplicate stamp."""
        i = bisect.bisect_left(self.t, stamp)
        if i < len(self.t) and self.t[i] == stamp:
            return False
        self.t.insert(i, stamp)
        self.v.insert(i, value)
        return True

    @property
    def latest(self) -> float:
        return self.t[-1] if self.t else -math.inf

    def prune_before(self, stamp: float) -> None:
        """Drop samples no longer needed to interpolate at ``stamp`` or later (keep one before)."""
        i = bisect.bisect_right(self.t, stamp) - 1
        if i > 0:
            del self.t[:i]
            del self.v[:i]

    def clear(self) -> None:
        self.t.clear()
        self.v.clear()


class StreamResampler:
    """Align and resample the force and displacement streams onto ``t_n = n Δt`` (module doc).

    Parameters
    ----------
    sample_period
        ``Δt`` of the output grid (s), > 0.
    block_samples
        Samples per output block, a positive integer.
    reorder_window
        How late (s) a message may arrive and still be used, ≥ 0.
    max_gap
        The longest spacing of input samples (s) that is interpolated over, ≥ Δt (default 5 Δt).
    clock_jump
        How far back (s) a stamp must go to count as a clock reset, > ``reorder_window``
        (default ``max(1 s, 4·reorder_window)``).
    restart_after
        How many such messages in a row confirm a reset.

    Raises
    ------
    ConfigurationError
        A setting out of range.
    """

    def __init__(self, sample_period: float, block_samples: int, reorder_window: float = 0.05,
                 max_gap: float | None = None, clock_jump: float | None = None,
                 restart_after: int = 5) -> None:
        dt = float(sample_period)
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"sample_period must be finite and positive, got "
                                     f"{sample_period!r}")
        if int(block_samples) != block_samples or block_samples < 1:
            raise ConfigurationError(f"block_samples must be a positive integer, got "
                                     f"{block_samples!r}")
        if not (math.isfinite(reorder_window) and reorder_window >= 0):
            raise ConfigurationError(f"reorder_window must be ≥ 0 s, got {reorder_window!r}")
        max_gap = 5.0 * dt if max_gap is None else float(max_gap)
        if not (math.isfinite(max_gap) and max_gap >= dt):
            raise ConfigurationError(f"max_gap must be at least the sample period {dt} s, got "
                                     f"{max_gap!r}")
        clock_jump = max(1.0, 4.0 * reorder_window) if clock_jump is None else float(clock_jump)
        if not (math.isfinite(clock_jump) and clock_jump > reorder_window):
            raise ConfigurationError(f"clock_jump must exceed reorder_window ({reorder_window} s), "
                                     f"got {clock_jump!r}")
        if int(restart_after) != restart_after or restart_after < 1:
            raise ConfigurationError(f"restart_after must be a positive integer, got "
                                     f"{restart_after!r}")
        self.restart_after = int(restart_after)
        self.sample_period = dt
        self.block_samples = int(block_samples)
        self.reorder_window = float(reorder_window)
        self.max_gap = max_gap
        self.clock_jump = clock_jump
        self.counters = ResamplerCounters()
        self._streams = {name: _Stream() for name in STREAMS}
        self._next: int | None = None  # next grid index to produce
        self._pending_f: list[float] = []
        self._pending_x: list[float] = []
        self._pending_start: int | None = None
        self._gap_before = False
        self._in_gap = False
        self._restart_before = False
        self._backward: list[tuple[str, float, float]] = []  # candidates of a clock reset

    # ----------------------------------------------------------------------- input
    def push(self, stream: str, stamp: float, value: float) -> None:
        """One stamped sample of ``stream``.

        Parameters
        ----------
        stream
            ``"force"`` or ``"displacement"``.
        stamp
            Header stamp (s).
        value
            The sample.

        Raises
        ------
        ConfigurationError
            An unknown ``stream``.
        """
        if stream not in self._streams:
            raise ConfigurationError(f"stream must be one of {STREAMS}, got {stream!r}")
        self.counters.received[stream] += 1
        stamp, value = float(stamp), float(value)
        if not (math.isfinite(stamp) and math.isfinite(value)):
            self.counters.non_finite += 1
            return
        produced = self._produced_until()
        if stamp < produced - self.clock_jump:
            self._backward.append((stream, stamp, value))
            if len(self._backward) < self.restart_after:
                return
            candidates, self._backward = self._backward, []
            self._restart()
            for name, t, v in candidates:
                self._insert(name, t, v)
            return
        if self._backward:  # not a reset after all: those were stray late messages
            self.counters.late += len(self._backward)
            self._backward.clear()
        if stamp < produced:
            self.counters.late += 1
            return
        self._insert(stream, stamp, value)

    def _insert(self, stream: str, stamp: float, value: float) -> None:
        if not self._streams[stream].insert(stamp, value):
            self.counters.duplicates += 1

    def _produced_until(self) -> float:
        return -math.inf if self._next is None else (self._next - 1) * self.sample_period

    def _restart(self) -> None:
        for s in self._streams.values():
            s.clear()
        self._next = None
        self._pending_f.clear()
        self._pending_x.clear()
        self._pending_start = None
        self._gap_before = self._in_gap = False
        self._restart_before = True
        self.counters.restarts += 1

    # ----------------------------------------------------------------------- output
    def pull(self) -> list[ResampledBlock]:
        """The complete blocks the data received so far allow (module docstring: horizon).

        Returns
        -------
        list of ResampledBlock
        """
        f, x = self._streams["force"], self._streams["displacement"]
        if not f.t or not x.t:
            return []
        horizon = min(f.latest, x.latest) - self.reorder_window
        dt = self.sample_period
        if self._next is None:
            self._next = math.ceil(max(f.t[0], x.t[0]) / dt - 1e-9)
        last = math.floor(horizon / dt + 1e-9)
        if last < self._next:
            return []
        n = np.arange(self._next, last + 1)
        tn = n * dt
        vf, ok_f = _interpolate(f, tn, self.max_gap)
        vx, ok_x = _interpolate(x, tn, self.max_gap)
        ok = ok_f & ok_x
        out: list[ResampledBlock] = []
        for lo, hi, valid in _runs(ok):
            if valid:
                self._append(int(n[lo]), vf[lo:hi], vx[lo:hi], out)
                self._in_gap = False
            else:
                self._close_partial(out)
                self.counters.gaps += not self._in_gap  # a gap may span several pulls
                self.counters.gap_seconds += (hi - lo) * dt
                self._gap_before = self._in_gap = True
        self._next = last + 1
        for s in (f, x):
            s.prune_before(last * dt)
        return out

    def flush(self) -> list[ResampledBlock]:
        """Emit the partial block (at shutdown).

        Returns
        -------
        list of ResampledBlock
            The partial block, or nothing.
        """
        out: list[ResampledBlock] = []
        self._close_partial(out)
        return out

    def _append(self, start: int, vf: FloatArray, vx: FloatArray,
                out: list[ResampledBlock]) -> None:
        if self._pending_start is None:
            self._pending_start = start
        self._pending_f.extend(vf.tolist())
        self._pending_x.extend(vx.tolist())
        while len(self._pending_f) >= self.block_samples:
            k = self.block_samples
            self._emit(self._pending_f[:k], self._pending_x[:k], out)
            del self._pending_f[:k]
            del self._pending_x[:k]
            self._pending_start += k

    def _close_partial(self, out: list[ResampledBlock]) -> None:
        if self._pending_f:
            self._emit(self._pending_f, self._pending_x, out)
        self._pending_f, self._pending_x = [], []
        self._pending_start = None

    def _emit(self, vf: list[float], vx: list[float], out: list[ResampledBlock]) -> None:
        assert self._pending_start is not None
        out.append(ResampledBlock(self._pending_start, self.sample_period, np.array(vf),
                                  np.array(vx), self._gap_before, self._restart_before))
        self._gap_before = self._restart_before = False
        self.counters.blocks += 1
        self.counters.samples_out += len(vf)


def _interpolate(stream: _Stream, tn: FloatArray, max_gap: float
                 ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Linear interpolation of ``stream`` at ``tn``, and where it is valid (bracketed by two
    samples at most ``max_gap`` apart, or on a sample)."""
    t = np.asarray(stream.t)
    v = np.asarray(stream.v)
    right = np.searchsorted(t, tn, side="left")
    on_sample = (right < t.size) & (t[np.minimum(right, t.size - 1)] == tn)
    inside = (right > 0) & (right < t.size)
    r = np.clip(right, 1, t.size - 1) if t.size > 1 else np.zeros_like(right)
    spacing = t[r] - t[r - 1] if t.size > 1 else np.full(tn.shape, np.inf)
    ok = on_sample | (inside & (spacing <= max_gap))
    return np.interp(tn, t, v), ok


def _runs(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int, bool]]:
    """Maximal runs ``[lo, hi)`` of equal values of ``mask``."""
    if mask.size == 0:
        return []
    edges = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1
    bounds = np.concatenate(([0], edges, [mask.size]))
    return [(int(a), int(b), bool(mask[a])) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
