"""Staggered starts: the formations of one host excite, and so estimate, at different moments.

An identifier's estimate comes when the block holding its window's end arrives, and the fit
takes the host's CPU for a while (~0.1–0.2 s, :mod:`~fracmon_ros.core.online.monitor`).  Sweeps
started together publish their blocks together, so every identifier of a host has its window
ready in the same block arrival and the estimates queue behind each other: the last one waits
for all the others.  Delaying formation ``j`` (from 0) of a host's ``n`` by

    φ_j = j · min(1/hops, most) / n   excitation periods

spreads the window ends evenly over one hop (the time between two estimates of one formation,
``1/hops`` of a period), or over ``most`` periods if that is shorter; the sample time of each
formation is unchanged (its first block is sample 0 whenever it is sent).  The last
formation's first estimate comes up to ``most`` periods later.
"""

from __future__ import annotations

__all__ = ["MAX_SPREAD", "start_phase"]

MAX_SPREAD = 1.0
"""The most periods a host's starts are spread over: one whole hop at one estimate per period,
so that a host's estimates come evenly over the time between two of one formation's (N = 50 on
2 hosts at 1×, BENCHMARKS.md "Fleet capacity": latency p99 1.4 s, against 4.5–7.5 s spread over
half a period, whose estimates came twice as fast as the hosts fitted them)."""


def start_phase(j: int, n: int, hops: int, most: float = MAX_SPREAD) -> float:
    """φ_j of the module docstring: the fraction of an excitation period by which formation
    ``j`` (from 0) of a host's ``n`` starts later, for ``hops`` estimates per period.

    Parameters
    ----------
    j
        The formation's place among its host's (0 … n − 1).
    n
        Formations on the host.
    hops
        Estimates per excitation period of the formation's identifier (≥ 1).
    most
        The most periods the host's starts spread over (default :data:`MAX_SPREAD`).

    Returns
    -------
    float
        φ_j, in periods (0 for the first formation).

    >>> start_phase(1, 4, hops=4)
    0.0625
    """
    if not 0 <= j < n:
        raise ValueError(f"formation {j} of {n}: expected 0 … {n - 1}")
    if hops < 1 or most < 0:
        raise ValueError(f"hops = {hops}, most = {most}: expected hops ≥ 1 and most ≥ 0")
    return j * min(1.0 / hops, most) / n
