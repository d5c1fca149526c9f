"""Fixed-grid windows over a stream of contiguous sample blocks.

A streaming estimator that measures on windows of ``W`` samples ending on the grid
``origin + k·hop`` (sample indices, so a replay of the same blocks gives the same windows) needs
only the last ``W`` samples.  :class:`SlidingWindows` keeps them and gives, for each block, the
windows that end inside it — ends ``e`` with ``first < e ≤ stop`` (``stop`` one past the block's
last sample), ``e ≡ origin (mod hop)``, ``e − W ≥ origin`` and the whole window buffered.  A
block that does not continue the previous one (a gap or an overlap) restarts the accumulation at
that block, so no window spans a gap (counted in :attr:`SlidingWindows.discontinuities`).
Used by the Welch estimator of unplanned excitation and by the whole-sweep windows of stepped
sines and chirps.
"""

from __future__ import annotations

import numpy as np

from fracmon_ros.core.errors import ConfigurationError, InputDataError

__all__ = ["SlidingWindows"]


class SlidingWindows:
    """The last ``window`` samples of force and displacement, and the windows each block ends.

    See the module docstring for the grid of window ends.

    Parameters
    ----------
    window
        Window length ``W`` (samples), a positive integer.
    hop
        Spacing of the window ends (samples), a positive integer.
    origin
        Sample index of the grid's origin.

    Raises
    ------
    ConfigurationError
        ``window`` or ``hop`` not a positive integer.
    """

    def __init__(self, window: int, hop: int, origin: int = 0) -> None:
        if int(window) != window or int(hop) != hop or window < 1 or hop < 1:
            raise ConfigurationError(f"window and hop must be positive integers (samples), got "
                                     f"{window!r} and {hop!r}")
        self.window, self.hop = int(window), int(hop)
        self.discontinuities = 0
        self.reset(origin)

    def reset(self, origin: int | None = None) -> None:
        """Forget the samples (the next block starts a new stream).

        Parameters
        ----------
        origin
            New origin of the grid; None keeps it.
        """
        if origin is not None:
            self.origin = int(origin)
        self._f = np.zeros(0)
        self._x = np.zeros(0)
        self._next: int | None = None

    @property
    def next_index(self) -> int | None:
        """Index the next block must start at to continue the stream (None before the first)."""
        return self._next

    def push(self, force, displacement, first_index: int
             ) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """Add a block and return the windows it ends.

        Parameters
        ----------
        force, displacement
            The block's samples (1-D, one length).
        first_index
            Sample index of the block's first sample; one that does not continue the previous block
            restarts the accumulation (counted in ``discontinuities``).

        Returns
        -------
        list of tuple
            ``(start index, force, displacement)`` of each window the block ends, oldest first.

        Raises
        ------
        InputDataError
            ``force`` and ``displacement`` not 1-D of one length.
        """
        f = np.asarray(force, dtype=float)
        x = np.asarray(displacement, dtype=float)
        if f.ndim != 1 or f.shape != x.shape:
            raise InputDataError(f"force and displacement must be 1-D of one length, got "
                                 f"shapes {f.shape} and {x.shape}")
        start = int(first_index)
        if self._next is not None and start != self._next:
            self.discontinuities += 1
            self.reset()
        buf_start = start - self._f.size  # sample index of the buffer's first sample
        self._f = np.concatenate((self._f, f))
        self._x = np.concatenate((self._x, x))
        stop = start + f.size
        w, hop, origin = self.window, self.hop, self.origin
        first_end = max(start + 1, buf_start + w, origin + w)
        first_end = origin + -(-(first_end - origin) // hop) * hop
        out = []
        for end in range(first_end, stop + 1, hop):
            a = end - w - buf_start
            out.append((end - w, self._f[a:a + w], self._x[a:a + w]))
        keep = min(self._f.size, w)
        self._f, self._x = self._f[self._f.size - keep:], self._x[self._x.size - keep:]
        self._next = stop
        return out
