"""Replay timing: when each recorded message is due, at a rate that may change or pause."""

from __future__ import annotations

import math

from fracmon_ros.core.errors import ConfigurationError

__all__ = ["PlaybackClock"]


class PlaybackClock:
    """Maps bag log time (ns) to wall time (ns) for replay at ``rate`` (1 = recorded speed).

    ``rate`` 0 means as fast as possible (every message is due at once, order kept). The mapping
    is anchored at one (bag time, wall time) pair; changing the rate or pausing re-anchors at the
    current position so playback continues from where it is::

        due(t) = wall_anchor + (t - bag_anchor) / rate
    """

    def __init__(self, rate: float, bag_start_ns: int, wall_now_ns: int,
                 paused: bool = False) -> None:
        self._check(rate)
        self.rate = float(rate)
        self._bag_anchor = float(bag_start_ns)
        self._wall_anchor = float(wall_now_ns)
        self.paused = paused

    @staticmethod
    def _check(rate: float) -> None:
        if not (rate >= 0 and math.isfinite(rate)):
            raise ConfigurationError(f"playback rate must be finite and >= 0, got {rate}")

    def position(self, wall_now_ns: int) -> float:
        """Bag time (ns) reached at wall time ``wall_now_ns``."""
        if self.paused or self.rate == 0:
            return self._bag_anchor
        return self._bag_anchor + (wall_now_ns - self._wall_anchor) * self.rate

    def due(self, log_ns: int) -> float:
        """Wall time (ns) at which the message logged at ``log_ns`` is due; ``-inf`` at rate 0,
        ``+inf`` while paused."""
        if self.paused:
            return math.inf
        if self.rate == 0:
            return -math.inf
        return self._wall_anchor + (log_ns - self._bag_anchor) / self.rate

    def advance_to(self, log_ns: int) -> None:
        """Note that the message at ``log_ns`` was just sent (keeps rate-0 and pause anchored
        at the last message sent)."""
        if self.rate == 0 or self.paused:
            self._bag_anchor = float(log_ns)

    def set_rate(self, rate: float, wall_now_ns: int) -> None:
        """Continue from the current position at ``rate``."""
        self._check(rate)
        self._bag_anchor = self.position(wall_now_ns)
        self._wall_anchor = float(wall_now_ns)
        self.rate = float(rate)

    def pause(self, wall_now_ns: int) -> None:
        """Hold the current position."""
        if not self.paused:
            self._bag_anchor = self.position(wall_now_ns)
            self.paused = True

    def resume(self, wall_now_ns: int) -> None:
        """Continue from the held position."""
        if self.paused:
            self._wall_anchor = float(wall_now_ns)
            self.paused = False
