"""Band-limited random force: the unplanned, broadband excitation of a shaker driven by noise.

For testing the identifier's no-plan mode (:mod:`.broadband`) the force must be random — not a
periodic plan the identifier could use — yet reproducible from a sample index, like the planned
signals of :mod:`.excitation`.  :class:`BandLimitedNoise` is stationary Gaussian noise with a
flat power spectrum on ``[ω_lo, ω_hi]`` built by **weighted overlap-add** of independent
periodic segments: segment ``c`` (``L`` samples, starting at ``c·L/2``) is the inverse DFT of
complex Gaussian coefficients on the bins inside the band (seeded by ``(seed, c)``), scaled to
unit variance, and is multiplied by the sine window ``w_n = sin(π (n + ½)/L)``; two segments
overlap at every sample and ``w_n² + w_{n+L/2}² = 1``, so the sum

    u_n = σ Σ_c w_{n − cL/2} y_c(n − cL/2)                                                   (1)

has variance ``σ²`` at every sample (stationary) and the segments' flat spectrum, smeared by
the window: its sidelobes fall as ``1/Δω²``, about −30 dB ten bins of ``2π/(L Δt)`` outside the
band (L = 2¹⁶ by default: 0.01 rad/s at Δt = 0.01 s).  Any ``(start_index, count)`` is
computed from the segments it touches, so blocks can be published in any order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from fracmon_ros.core.errors import ConfigurationError

__all__ = ["BandLimitedNoise"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BandLimitedNoise:
    """Gaussian noise with a flat spectrum on a band (module docstring, eq. 1).

    Attributes
    ----------
    low, high
        The band (rad/s), ``0 < low < high ≤ π/Δt``.
    rms
        RMS ``σ`` of the force, > 0.
    sample_period
        ``Δt`` (s), > 0.
    seed
        Seed of the segments' coefficients.
    segment
        Segment length ``L`` (samples), even and ≥ 8.

    Raises
    ------
    ConfigurationError
        On construction: a value out of range, or no DFT bin of a segment in the band.
    """

    low: float
    high: float
    rms: float
    sample_period: float
    seed: int = 0
    segment: int = 1 << 16
    _cache: dict[int, FloatArray] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        dt = float(self.sample_period)
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"sample_period must be finite and positive, got "
                                     f"{self.sample_period!r}")
        nyquist = math.pi / dt
        if not (0 < self.low < self.high <= nyquist):
            raise ConfigurationError(f"band must satisfy 0 < low < high ≤ π/Δt = {nyquist:.6g} "
                                     f"rad/s, got {self.low!r} … {self.high!r}")
        if not (math.isfinite(self.rms) and self.rms > 0):
            raise ConfigurationError(f"rms must be finite and positive, got {self.rms!r}")
        if self.segment < 8 or self.segment % 2:
            raise ConfigurationError(f"segment must be an even number ≥ 8, got "
                                     f"{self.segment!r}")
        if self._bins().size == 0:
            raise ConfigurationError(f"no DFT bin of a {self.segment}-sample segment lies in "
                                     f"{self.low:g} … {self.high:g} rad/s: use a longer segment")

    def _bins(self) -> npt.NDArray[np.int64]:
        b = np.arange(1, self.segment // 2)
        w = 2.0 * math.pi * b / (self.segment * self.sample_period)
        return b[(w >= self.low) & (w <= self.high)]

    @property
    def kind(self) -> str:
        """``"random"``."""
        return "random"

    def _segment(self, c: int) -> FloatArray:
        """Segment ``c`` of eq. (1), windowed, at unit variance before the window."""
        cached = self._cache.get(c)
        if cached is not None:
            return cached
        rng = np.random.default_rng([self.seed, c + (1 << 40)])  # c ≥ −1
        bins = self._bins()
        spectrum = np.zeros(self.segment // 2 + 1, dtype=complex)
        spectrum[bins] = rng.standard_normal(bins.size) + 1j * rng.standard_normal(bins.size)
        y = np.fft.irfft(spectrum, n=self.segment)
        y /= math.sqrt(np.mean(y**2)) if np.any(y) else 1.0
        w = np.sin(math.pi * (np.arange(self.segment) + 0.5) / self.segment)
        out = y * w
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[c] = out
        return out

    def samples(self, start_index: int, count: int) -> FloatArray:
        """``u_n`` for ``n = start_index … start_index + count − 1`` (n ≥ 0).

        Parameters
        ----------
        start_index
            First sample index, ≥ 0.
        count
            Number of samples, ≥ 0.

        Returns
        -------
        ndarray
            ``count`` samples of eq. (1).

        Raises
        ------
        ConfigurationError
            ``start_index`` or ``count`` negative.
        """
        start, count = int(start_index), int(count)
        if start < 0 or count < 0:
            raise ConfigurationError(f"start_index and count must be ≥ 0, got {start_index!r}, "
                                     f"{count!r}")
        out = np.zeros(count)
        hop = self.segment // 2
        first = (start - self.segment) // hop + 1  # segment −1 covers the start too
        last = (start + count - 1) // hop if count else first - 1
        for c in range(first, last + 1):
            lo, hi = c * hop, c * hop + self.segment
            a, b = max(lo, start), min(hi, start + count)
            if a < b:
                out[a - start:b - start] += self._segment(c)[a - lo:b - lo]
        return self.rms * out

    def to_dict(self) -> dict[str, Any]:
        """The signal's description (kind, band, rms, sample period, seed, segment).

        Returns
        -------
        dict
        """
        return {"kind": "random", "low": self.low, "high": self.high, "rms": self.rms,
                "sample_period": self.sample_period, "seed": self.seed,
                "segment": self.segment}
