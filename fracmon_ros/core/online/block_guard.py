"""Block checks and stream synchronisation of a sampled stream, before any signal processing.

:class:`BlockGuard` decides, block by block, whether a received block is used, kept for later
or skipped, and where the stream it belongs to stands.  Rules (each rejected block is counted
under its reason and skipped; the stream stays in sync, so what is computed from it stays
right):

``non_finite``     NaN or infinite samples (force, or force and displacement);
``length``         channels of different lengths, or empty;
``sample_period``  non-positive or non-finite sample period, or not the stream's (the
                   excitation plan's; a guard that *follows* the period instead restarts the
                   stream at a new one);
``duplicate``      a block starting at a sample index already received;
``backwards``      a block starting before the next expected sample (time going backwards);
``no_plan``        a block before the stream's sample period is known (no excitation plan
                   yet), when more than ``early_blocks`` such blocks are waiting (up to that
                   many are kept and handed back by :meth:`BlockGuard.take_early` once the
                   plan is there: plan and blocks travel on different topics, so the first
                   blocks may overtake the plan);
``too_long``       more than ``max_block_samples`` samples (default 2²⁰ = 1 048 576, 8 MiB
                   per channel): a producer that sends that much at once is broken, and
                   streaming it would be one long uninterruptible computation;
``implausible``    an amplitude no physical sensor of this stream produces: a peak above
                   ``absolute_limit`` (1e100), or — once ``plausibility_blocks`` blocks set the
                   running level — a peak ``plausibility_ratio`` (10⁴, 80 dB) above the median
                   peak of the last accepted blocks (a 1e300 displacement, a 10⁶ spike).  The
                   level adapts: ``plausibility_blocks`` contiguous blocks, all at one new level,
                   are taken as a real change of level (e.g. a new excitation amplitude).

A *gap* (a block starting after the next expected sample: blocks were lost) is not an error of
the block: the stream resumes at the new block and the gap is counted.  A run of
``clock_restart_blocks`` contiguous blocks, all "backwards" or "duplicate", means the
excitation's sample clock restarted (e.g. a restarted sweep_excitation): the stream follows it
from the last block of the run.  A producer restarted when its ``sequence`` starts again from a
lower value *and* either its sample index does not continue the stream or the next block
continues the new sequence; one block whose sequence is off while its samples continue the
stream, followed by a block that continues the old sequence, is a *sequence glitch* (counted,
data kept).  A producer restart, a sample-clock restart and a change of level are *restarts*
(:attr:`Admission.restart`): a restarted producer may have restarted the physical simulation, a
new clock or level is a new excitation, so whatever is computed from the stream starts again
there, transient and all.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Block", "GuardLimits", "BlockVerdict", "Admission", "BlockGuard", "REJECT_REASONS"]

REJECT_REASONS = ("non_finite", "length", "sample_period", "duplicate", "backwards", "no_plan",
                  "too_long", "implausible")


@dataclass
class Block:
    """One received sample block (see ``fracmon_msgs/SampleBlock``).

    Attributes
    ----------
    first_index
        Sample index of the first sample since the start of the run.
    sample_period
        Time between consecutive samples (s).
    force, displacement
        The samples of each channel (N, m); of one length.
    stamp
        Sample time of the first sample (s); NaN when not given.
    sequence
        The producer's block counter (incremented by 1 per block); negative: none.
    source
        Name of the producing node (empty: unknown; sequences are tracked per source).
    """

    first_index: int
    sample_period: float
    force: np.ndarray
    displacement: np.ndarray
    stamp: float = float("nan")
    sequence: int = -1
    source: str = ""

    @property
    def count(self) -> int:
        """Number of samples in the block (the force channel's)."""
        return int(np.size(self.force))


@dataclass
class GuardLimits:
    """The limits of the block checks (the identifier's ROS parameters of the same names).

    Attributes
    ----------
    clock_restart_blocks
        Contiguous "backwards"/"duplicate" blocks taken as a restart of the sample clock.
    early_blocks
        Blocks kept while no plan has arrived yet.
    max_block_samples
        Longest block accepted (samples).
    absolute_limit
        Magnitude beyond which a sample is ``implausible`` in any unit.
    plausibility_ratio
        Factor over the running median peak beyond which a block is ``implausible``.
    plausibility_blocks
        Accepted blocks before the running level is trusted, and the run of contiguous
        blocks at a new level taken as a real change of level.
    """

    clock_restart_blocks: int = 5
    """Contiguous "backwards"/"duplicate" blocks taken as a restart of the sample clock."""
    early_blocks: int = 256
    """Blocks kept while no plan has arrived yet (handed back once it has)."""
    max_block_samples: int = 1 << 20
    """Longest block accepted (samples); longer ones are rejected as ``too_long``."""
    absolute_limit: float = 1e100
    """A force or displacement beyond this magnitude is ``implausible`` in any unit."""
    plausibility_ratio: float = 1e4
    """A block whose peak exceeds the running median peak by this factor is ``implausible``."""
    plausibility_blocks: int = 8
    """Accepted blocks before the running level is trusted; also the run of contiguous blocks
    at a new level that is taken as a real change of level."""


@dataclass
class BlockVerdict:
    """Whether a block was used, and what happened to its stream.

    Attributes
    ----------
    rejected
        The reason (one of :data:`REJECT_REASONS`) the block is skipped, or None.
    message
        One line on why it was rejected or deferred (empty otherwise).
    deferred
        Kept until the sample period is known.
    events
        What happened to the stream at this accepted block, as text.
    """

    rejected: str | None = None
    """The reason (one of :data:`REJECT_REASONS`) the block is skipped, or None."""
    message: str = ""
    deferred: bool = False
    """Kept until the sample period is known: the excitation plan arrives (see
    :meth:`BlockGuard.take_early`)."""
    events: list[str] = field(default_factory=list)
    """What happened to the stream at this accepted block (restarts, glitches, gaps), as text."""


@dataclass
class Admission(BlockVerdict):
    """The guard's verdict on one block.

    Attributes
    ----------
    rejected, message, deferred, events
        As in :class:`BlockVerdict`.
    start
        The stream position was unknown before this block.
    restart
        Producer restart, sample-clock restart or change of level at this block.
    clock_restart
        The sample clock restarted at this block.
    gap
        Samples lost between the previous accepted block and this one.
    period_changed
        A guard that follows the sample period: this block has a new one.
    """

    start: bool = False
    """The stream position was unknown before this block (first block, new plan or clock)."""
    restart: bool = False
    """Producer restart, sample-clock restart or change of level at this block."""
    clock_restart: bool = False
    """The sample clock restarted at this block."""
    gap: int = 0
    """Samples lost between the previous accepted block and this one."""
    period_changed: bool = False
    """A guard that follows the sample period: this block has a new one (the stream starts)."""


def _extend_run(run: list[Block], block: Block, length: int) -> bool:
    """Append ``block`` to a run of contiguous blocks (a block that does not continue it starts
    a new one); True once the run has ``length`` blocks."""
    if run and block.first_index != run[-1].first_index + run[-1].count:
        run.clear()
    run.append(block)
    return len(run) >= length


class BlockGuard:
    """The block checks and the stream position of one sampled stream (module docstring).

    Parameters
    ----------
    limits
        The limits of the checks (default :class:`GuardLimits`).
    counters
        Shared with the caller (e.g. for ``/diagnostics``); counts ``rejected``,
        ``rejected_<reason>``, ``early_blocks``, ``gaps``, ``lost_samples``,
        ``clock_restarts``, ``producer_restarts``, ``sequence_glitches`` and
        ``level_changes`` (default: a new counter).
    channels
        The channels checked, ``("force", "displacement")`` or ``("force",)`` for force-only
        blocks.
    follow_period
        A block with a valid new sample period restarts the stream at it (a simulator driven
        by whatever period it is given) instead of being rejected.
    """

    def __init__(self, limits: GuardLimits | None = None, counters: Counter[str] | None = None,
                 channels: tuple[str, ...] = ("force", "displacement"),
                 follow_period: bool = False) -> None:
        self.limits = limits or GuardLimits()
        self.counters: Counter[str] = Counter() if counters is None else counters
        self.channels = channels
        self.follow_period = follow_period
        self.sample_period: float | None = None
        """The stream's sample period; None until known (no plan yet)."""
        self.expected_index: int | None = None
        """Sample index the next block should start at; None: not known (stream start)."""
        self.recent_starts: deque[int] = deque(maxlen=64)
        self.last_sequence: dict[str, int] = {}
        self.sequence_suspect: dict[str, tuple[int, int]] = {}
        """Per source: (old sequence, odd sequence) of a block whose sequence broke while its
        samples continued the stream; the next block tells a glitch from a restart."""
        self.backwards_run: list[Block] = []
        self.peaks: deque[tuple[float, ...]] = deque(maxlen=32)
        """Peak magnitude of each channel of the last accepted blocks (plausibility level)."""
        self.implausible_run: list[Block] = []
        self.early: list[Block] = []

    # -- set-up --------------------------------------------------------------------------------
    def start(self, sample_period: float) -> None:
        """A new stream at ``sample_period`` (a new plan): position and sequences forgotten.

        Parameters
        ----------
        sample_period
            The stream's sample period (s).
        """
        self.sample_period = float(sample_period)
        self.restart()

    def restart(self) -> None:
        """Forget the stream position and the producers' sequences (a new sample clock)."""
        self.expected_index = None
        self.recent_starts.clear()
        self.backwards_run = []
        self.last_sequence.clear()
        self.sequence_suspect.clear()

    def take_early(self) -> list[Block]:
        """The blocks kept before the sample period was known (emptied).

        Returns
        -------
        list of Block
            In the order received; the guard keeps none after the call.
        """
        early, self.early = self.early, []
        return early

    # -- checks --------------------------------------------------------------------------------
    def _arrays(self, block: Block) -> list[np.ndarray]:
        return [np.asarray(getattr(block, name), float) for name in self.channels]

    def _new_period(self, block: Block) -> bool:
        """A guard that follows the period: ``block``'s (valid) period is a new one."""
        dt = block.sample_period
        return self.follow_period and (self.sample_period is None
                                       or abs(dt - self.sample_period) > 1e-12 * dt)

    def _check_samples(self, block: Block) -> tuple[str | None, str]:
        """The checks of the block alone: lengths, size, finite samples, sample period."""
        arrays = self._arrays(block)
        f = arrays[0]
        if f.ndim != 1 or any(a.shape != f.shape for a in arrays) or f.size == 0:
            return "length", (f"block at index {block.first_index}: " + " and ".join(
                f"{a.size} {name}s" for name, a in zip(self.channels, arrays, strict=True)))
        if f.size > self.limits.max_block_samples:
            return "too_long", (f"block at index {block.first_index}: {f.size} samples, more "
                                f"than the {self.limits.max_block_samples} accepted at once")
        if not all(np.all(np.isfinite(a)) for a in arrays):
            bad = int(sum(np.sum(~np.isfinite(a)) for a in arrays))
            return "non_finite", (f"block at index {block.first_index}: {bad} NaN/inf "
                                  "samples")
        dt = block.sample_period
        if not (math.isfinite(dt) and dt > 0):
            return "sample_period", f"block at index {block.first_index}: sample period {dt}"
        return None, ""

    def _check_position(self, block: Block) -> tuple[str | None, str]:
        """The checks against the stream: its period, position and amplitude level."""
        dt, period = block.sample_period, self.sample_period
        if period is None:
            return "no_plan", "no excitation plan received yet"
        if abs(dt - period) > 1e-9 * period:
            return "sample_period", (f"block at index {block.first_index}: sample period {dt} "
                                     f"s is not the plan's {period} s")
        if block.first_index < 0:
            return "backwards", f"negative sample index {block.first_index}"
        if self.expected_index is not None and block.first_index < self.expected_index:
            if block.first_index in self.recent_starts:
                return "duplicate", f"block at index {block.first_index} received twice"
            return "backwards", (f"block at index {block.first_index} starts before the next "
                                 f"expected index {self.expected_index} (time went backwards)")
        why = self._implausible(self._arrays(block))
        if why:
            return "implausible", f"block at index {block.first_index}: {why}"
        return None, ""

    def _implausible(self, arrays: list[np.ndarray]) -> str:
        """Why the amplitudes of a block cannot be measurements of this stream, or ``""``."""
        c = self.limits
        peaks = [float(np.max(np.abs(a))) for a in arrays]
        for name, peak in zip(self.channels, peaks, strict=True):
            if peak > c.absolute_limit:
                return f"{name} peak {peak:.3g} beyond {c.absolute_limit:.3g}"
        if len(self.peaks) < c.plausibility_blocks:
            return ""
        for k, (name, peak) in enumerate(zip(self.channels, peaks, strict=True)):
            level = float(np.median([p[k] for p in self.peaks]))
            if peak > c.plausibility_ratio * level:
                return (f"{name} peak {peak:.3g} is {peak / level:.3g}× the running level "
                        f"{level:.3g} (limit {c.plausibility_ratio:.3g}×)")
        return ""

    # -- the verdict ---------------------------------------------------------------------------
    def admit(self, block: Block) -> Admission:
        """Check ``block`` and, when it is used, advance the stream to its end.

        Parameters
        ----------
        block
            The received block.

        Returns
        -------
        Admission
            ``rejected`` (counted under its reason) or ``deferred`` (no plan yet), or accepted
            with the stream's events: start, gap, clock or producer restart, change of level.

        Notes
        -----
        The rules of the module docstring, in order: the block's own checks (lengths, size,
        finite samples, sample period), then those against the stream (the plan's period,
        position, amplitude level).  A rejected "backwards"/"duplicate" block that completes
        a run of ``clock_restart_blocks`` contiguous ones is a clock restart, an implausible
        one that completes ``plausibility_blocks`` contiguous blocks at one level a change of
        level; both are accepted.
        """
        out = Admission()
        reason, message = self._check_samples(block)
        if reason is None:
            if self._new_period(block):
                self.start(block.sample_period)
                out.period_changed = True
            reason, message = self._check_position(block)
        if reason == "no_plan" and len(self.early) < self.limits.early_blocks:
            self.early.append(block)
            self.counters["early_blocks"] += 1
            return Admission(deferred=True, message=message)
        if reason in ("backwards", "duplicate") and self._clock_restarted(block):
            reason, message = None, ""
            out.clock_restart = True
            out.events.append(f"sample clock restarted at index {block.first_index}: "
                              "resynchronised, transient discarded")
        if reason == "implausible" and self._level_changed(block):
            out.events.append(f"amplitude level changed at index {block.first_index} "
                              f"({self.limits.plausibility_blocks} contiguous blocks at the new "
                              "level): accepted")
            reason, message = None, ""
        if reason is not None:
            self.counters["rejected"] += 1
            self.counters[f"rejected_{reason}"] += 1
            out.rejected, out.message = reason, message
            return out
        # a clock restart or a new level restarts the stream anyway: sequences are only tracked
        quiet = bool(out.events)
        self.backwards_run = []
        self.implausible_run = []
        expected = self.expected_index
        contiguous = expected is not None and block.first_index == expected
        out.restart = self._producer_restarted(block, contiguous, out, quiet=quiet) or quiet
        out.start = expected is None
        if expected is not None and block.first_index > expected:
            out.gap = block.first_index - expected
            if not out.restart:  # a restart is not a loss
                self.counters["gaps"] += 1
                self.counters["lost_samples"] += out.gap
                out.events.append(f"gap of {out.gap} samples before index {block.first_index}: "
                                  "resynchronised")
        self.expected_index = block.first_index + block.count
        self.recent_starts.append(block.first_index)
        self.peaks.append(tuple(float(np.max(np.abs(a))) for a in self._arrays(block)))
        return out

    def _clock_restarted(self, block: Block) -> bool:
        if not _extend_run(self.backwards_run, block, self.limits.clock_restart_blocks):
            return False
        self.counters["clock_restarts"] += 1
        self.expected_index = None
        self.recent_starts.clear()
        self.backwards_run = []
        # the run's earlier blocks were rejected; the stream restarts at this one
        return True

    def _level_changed(self, block: Block) -> bool:
        """``plausibility_blocks`` contiguous implausible blocks at one level: a new level."""
        run = self.implausible_run
        if not _extend_run(run, block, self.limits.plausibility_blocks):
            return False
        peaks = np.array([[np.max(np.abs(a)) for a in self._arrays(b)] for b in run])
        if np.any(peaks.max(axis=0) > self.limits.plausibility_ratio * peaks.min(axis=0)) or \
                np.any(peaks > self.limits.absolute_limit):
            return False
        self.counters["level_changes"] += 1
        self.peaks.clear()
        self.implausible_run = []
        return True

    def _producer_restarted(self, block: Block, contiguous: bool, out: Admission,
                            quiet: bool = False) -> bool:
        """Did the producer restart at ``block``?  Tracks its sequence (see the module
        docstring: a lower sequence with continuing samples waits for the next block).
        ``quiet``: the stream restarts anyway: only track."""
        if not block.source or block.sequence < 0:
            return False
        src, seq = block.source, block.sequence
        last = self.last_sequence.get(src)
        self.last_sequence[src] = seq
        suspect = self.sequence_suspect.pop(src, None)
        if quiet:
            return False
        if suspect is not None:
            old, odd = suspect
            if seq == old + 2 or (seq > old and seq != odd + 1):
                # the old sequence goes on: the odd block was a glitch
                self.counters["sequence_glitches"] += 1
                out.events.append(f"{src}: sequence glitch ({odd} between {old} and {seq}) "
                                  "in a continuous stream: data kept")
                return False
            if seq == odd + 1 and odd < old:
                return self._restart_event(block, out)
            return False  # a new sequence that goes on: renumbered, data continuous
        if last is None or seq == last + 1:
            return False
        if contiguous:
            self.sequence_suspect[src] = (last, seq)
            return False
        if seq < last:
            return self._restart_event(block, out)
        return False

    def _restart_event(self, block: Block, out: Admission) -> bool:
        self.counters["producer_restarts"] += 1
        out.events.append(f"{block.source} restarted (sequence {block.sequence}): windows "
                          f"restart at index {block.first_index}, transient discarded")
        return True
