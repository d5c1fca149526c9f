"""``sweep_excitation``: publishes the excitation plan and the force blocks, in sample time.

The plan (``excitation/plan``, transient-local, so late joiners and restarted identifiers get it)
describes the signal; the force blocks (``excitation/force``, SampleBlock with force only) carry
``block_size`` samples each, stamped with the sample time of their first sample.  Sample time
runs ``real_time_factor`` times faster than wall time (default 100); ``real_time_factor: 0`` runs
as fast as the simulator answers.  Flow control (any speed, once a simulator has answered): at
most ``max_lead_blocks`` blocks ahead of the last ``response`` block seen; after a second without
an answer one block is sent anyway (a restarted simulator then picks up the stream).

Start: once ``min_subscribers`` listen to the force (and ``min_response_subscribers`` to the
response), and ``start_delay`` wall seconds plus ``start_phase`` of a period after that: a fleet
staggers its sweeps so that the formations of one host do not publish their blocks, and complete
their windows, all at once (a formation host gives its sweeps their ``start_phase``: its
``spread_starts``, :mod:`fracmon_ros.core.fleet.stagger`). Sample time is unaffected: the first
block is sample 0 whenever it comes. With ``start_delay_from: process`` the delay counts from the
process's start instead (:func:`~fracmon_ros.ros.lifetime.process_started`), a clock every sweep of
a formation host shares: a host creating 150 nodes takes ~20 s, and the delays counted from each
sweep's subscribers came on top of it, whereas from the common clock they run while the later nodes
are created. A sweep whose subscribers come after its due time starts then with sample time from
the due time: the blocks owed since (at most :data:`BURST`) go out at once, so its windows end when
they would have.

Kinds: ``multisine`` (lines on the harmonics nearest ``n_lines`` log-spaced targets between
``10^band_low`` and ``10^band_high`` rad/s, or every ``step`` decades; ``period: 0`` picks the
shortest period whose nearest harmonics are distinct; Schroeder phases; amplitudes ``flat`` or
``inverse_gain`` = ∝ 1/|G| of the healthy network model), ``stepped_sine``, ``chirp``, and
``random``: band-limited Gaussian noise on the same band
(:class:`~fracmon_ros.core.measurement.random_excitation.BandLimitedNoise`, ``seed``), for which
**no plan is published** — it stands for excitation nobody planned (a shaker driven by noise,
operational forces), which the identifier's no-plan mode estimates by H1.
"""

from __future__ import annotations

import math
import os
import time
from types import SimpleNamespace
from typing import Any

import numpy as np
from fracmon_msgs.msg import SampleBlock

from fracmon_ros.core.measurement.excitation import LogChirp, SteppedSine, design_multisine
from fracmon_ros.core.measurement.random_excitation import BandLimitedNoise

from ..core.errors import ConfigurationError
from ..ros.diagnostics import OK, STALE, WARN, DiagnosticsReporter, Status
from ..ros.lifetime import process_started
from ..ros.node import FracmonNode
from ..ros.params import Param, declare
from ..ros.topics import (
    BLOCK_QOS,
    FORCE_TOPIC,
    PLAN_QOS,
    PLAN_TOPIC,
    RESPONSE_TOPIC,
    block_msg,
    plan_msg,
)
from ._common import NETWORK_PARAMS, network_model, run_node

__all__ = ["SweepExcitationNode", "main", "PARAMS", "design_plan", "wall_period"]

BURST = 20
"""Blocks one tick publishes at most: no burst can overrun a subscriber's queue (the blocks' QoS
keeps 100), and the most a sweep owes when it starts after its due time."""

PARAMS = (
    *NETWORK_PARAMS,
    Param("kind", "multisine", "Excitation signal.",
          choices=("multisine", "stepped_sine", "chirp", "random")),
    Param("seed", 0, "Random: seed of the noise.", low=0, high=2**31 - 1),
    Param("band_low", -0.8, "Lowest target frequency, log10(rad/s).", low=-8.0, high=8.0),
    Param("band_high", 1.6, "Highest target frequency, log10(rad/s).", low=-8.0, high=8.0),
    Param("n_lines", 25, "Number of log-spaced lines (used when step is 0).", low=2,
          high=2000),
    Param("step", 0.0, "Line spacing in decades; 0 = use n_lines.", low=0.0, high=4.0),
    Param("sample_period", 0.01, "Sample period of the force (s).", low=1e-6, high=1e4),
    Param("period", 0.0, "Multisine period (s); 0 = shortest with distinct lines.",
          low=0.0, high=1e9),
    Param("amplitudes", "flat", "Line amplitudes: flat, or inverse_gain (flat response, "
          "from the healthy network model).", choices=("flat", "inverse_gain")),
    Param("rms", 1.0, "RMS of the force (N).", low=1e-12, high=1e12),
    Param("dwell_periods", 4.0, "Stepped sine: measured periods per line.", low=0.1, high=1e6),
    Param("settle_periods", 2.0, "Stepped sine: settling periods per line.", low=0.0,
          high=1e6),
    Param("chirp_duration", 0.0, "Chirp: sweep duration (s); 0 = 10 periods of the lowest "
          "frequency.", low=0.0, high=1e9),
    Param("block_size", 500, "Samples per force block.", low=1, high=10_000_000),
    Param("real_time_factor", 100.0, "Sample seconds per wall second; 0 = as fast as the "
          "simulator answers (flow control).", low=0.0, high=1e9, dynamic=True),
    Param("max_lead_blocks", 20, "Flow control: blocks published ahead of the last response "
          "seen.", low=1, high=100000, dynamic=True),
    Param("duration", 0.0, "Stop after this much sample time (s); 0 = run until stopped.",
          low=0.0, high=1e12, dynamic=True),
    Param("wait_for_subscribers", True, "Start only once min_subscribers subscribe to the "
          "force topic (so no block is lost at start-up)."),
    Param("min_subscribers", 1, "Subscribers to the force topic to wait for (e.g. 2: the "
          "simulator and a recorder).", low=1, high=1000),
    Param("min_response_subscribers", 0, "Also wait for this many other subscribers to the "
          "response topic (e.g. the identifier and a recorder).", low=0, high=1000),
    Param("start_delay", 0.0, "Wall seconds between the subscribers being there (or the "
          "process's start: start_delay_from) and the first block (a fleet staggers its sweeps "
          "so that their blocks, and so the windows of its identifiers, do not all arrive at "
          "once).", low=0.0, high=86400.0),
    Param("start_delay_from", "subscribers", "What start_delay counts from: subscribers (their "
          "being there), or process (the process's start: the sweeps of one formation host keep "
          "their spacing however long their nodes take to be created; a sweep whose subscribers "
          f"come later starts then, with the blocks it owes since, at most {BURST}, at once).",
          choices=("subscribers", "process")),
    Param("start_phase", 0.0, "Fraction of the excitation period (in wall time) added to "
          "start_delay: a formation host staggers its sweeps with it (its spread_starts).",
          low=0.0, high=1.0),
)


def design_plan(p, model=None):
    """The excitation object (Multisine, SteppedSine or LogChirp) from the parameters."""
    lo, hi = float(p.band_low), float(p.band_high)
    if hi <= lo:
        raise ConfigurationError(f"band_high = {hi} must be above band_low = {lo}")
    step = float(p.step)
    if step > 0:
        count = int(math.floor((hi - lo) / step + 1e-9)) + 1
        logs = lo + step * np.arange(count)
    else:
        logs = np.linspace(lo, hi, int(p.n_lines))
    targets = 10.0 ** logs
    dt = float(p.sample_period)
    kind = p.kind
    if kind == "multisine":
        gain = None
        if p.amplitudes == "inverse_gain":
            model = model or network_model(p)
            gain = model.compliance
        return design_multisine(targets, dt, period=float(p.period) or None,
                                amplitudes=p.amplitudes, gain=gain, rms=float(p.rms))
    if kind == "stepped_sine":
        amp = float(p.rms) * math.sqrt(2.0)
        return SteppedSine(targets, np.full(targets.size, amp),
                           np.full(targets.size, float(p.dwell_periods)),
                           np.full(targets.size, float(p.settle_periods)), dt)
    if kind == "random":
        return BandLimitedNoise(float(targets[0]), float(targets[-1]), float(p.rms), dt,
                                int(p.seed))
    duration = float(p.chirp_duration) or 10 * 2 * math.pi / targets[0]
    return LogChirp(targets[0], targets[-1], duration, float(p.rms) * math.sqrt(2.0), dt)


def wall_period(params: dict[str, Any]) -> float:
    """Wall seconds of one excitation period of a sweep given ``params`` (the others at their
    defaults): the multisine's period over ``real_time_factor``; NaN for kinds without a period
    or for ``real_time_factor`` 0 (as fast as the simulator answers)."""
    values = {spec.name: params.get(spec.name, spec.default) for spec in PARAMS}
    rtf = float(values["real_time_factor"])
    if values["kind"] != "multisine" or rtf <= 0:
        return math.nan  # no plan to design
    return _wall_period(values["kind"], design_plan(SimpleNamespace(**values)), rtf)


def _wall_period(kind: str, signal: Any, rtf: float) -> float:
    """``signal``'s period over ``rtf``; NaN unless a multisine at ``rtf`` > 0."""
    if kind != "multisine" or rtf <= 0:
        return math.nan
    return float(signal.period) / rtf


class SweepExcitationNode(FracmonNode):
    def __init__(self, **options: Any) -> None:
        """``options``: rclpy ``Node`` keyword arguments (``namespace``, ``context``,
        ``cli_args``, …), e.g. from a formation host."""
        super().__init__("sweep_excitation", **options)
        self.p = declare(self, PARAMS)
        self.model = network_model(self.p)
        self.signal = design_plan(self.p, self.model)
        self.kind = self.p.kind
        self.dt = float(self.p.sample_period)
        self.block = int(self.p.block_size)
        self.plan_id = int.from_bytes(os.urandom(4), "little")
        self.plan_pub = None if self.kind == "random" else self.create_publisher(
            type(plan_msg(self.signal, self.kind)), PLAN_TOPIC, PLAN_QOS)
        self.force_pub = self.create_publisher(SampleBlock, FORCE_TOPIC, BLOCK_QOS)
        sub = self.create_subscription(SampleBlock, RESPONSE_TOPIC, self._on_response,
                                       BLOCK_QOS)
        self.response_topic = sub.topic_name
        if self.plan_pub is not None:
            self.plan_pub.publish(plan_msg(self.signal, self.kind, self.plan_id, 0.0,
                                           self.model.name))
        self.next_index = 0
        self.seq = 0
        self.acked = -1  # highest first index of a response block seen
        self.started = False
        self.ready_wall: float | None = None  # when the subscribers were first all there
        self.finished = False
        self.lagged = 0
        self.probes = 0
        self.last_ack_wall = 0.0
        self.last_probe_wall = 0.0
        self.wall0 = 0.0
        self.sample0 = 0
        self.process_start = process_started()
        self._rtf = float(self.p.real_time_factor)
        self.p.on_change(self._on_params)
        self.diag = DiagnosticsReporter(self, hardware_id=self.model.name)
        self.diag.add("excitation", self._status)
        self.timer = self.create_timer(self._timer_period(), self._tick)
        period = getattr(self.signal, "period", float("nan"))
        lines = np.size(getattr(self.signal, "frequencies", []))
        if self.kind == "random":
            self.get_logger().info(
                f"random: band-limited noise {self.signal.low:.4g} … {self.signal.high:.4g} "
                f"rad/s, RMS {self.signal.rms:g} N, seed {self.signal.seed}; no plan is "
                f"published; blocks of {self.block}, real-time factor {self._rtf:g}")
        else:
            self.get_logger().info(
                f"{self.kind}: {lines} lines, period {period:.6g} s "
                f"({getattr(self.signal, 'samples_per_period', 0)} samples of {self.dt} s), "
                f"blocks of {self.block}, real-time factor {self._rtf:g}, plan id "
                f"{self.plan_id}")

    def start_delay(self) -> float:
        """Wall seconds from the origin to the first block: ``start_delay`` plus
        ``start_phase`` of a wall period (none for an excitation without a period, or at
        ``real_time_factor`` 0)."""
        period = _wall_period(self.kind, self.signal, self._rtf)
        phase = float(self.p.start_phase) * period if math.isfinite(period) else 0.0
        return float(self.p.start_delay) + phase

    def _due(self) -> float:
        """The monotonic time of the first block: :meth:`start_delay` after the subscribers
        came (``ready_wall``) or after the process started."""
        origin = self.process_start if self.p.start_delay_from == "process" else self.ready_wall
        return origin + self.start_delay()

    def _timer_period(self) -> float:
        """Seconds between ticks: 1 ms as fast as possible; 0.05 s while waiting to start;
        then half a block's wall time (a block is never more than that late), at least the
        0.05 s (or a whole block, if shorter) of the start phase and at most 1 s (the flow
        control's probe interval) — at 1× real time a tick a second instead of twenty, each
        one an executor wake-up for nothing to do."""
        if self._rtf <= 0:
            return 0.001
        block = self.block * self.dt / self._rtf
        start = min(0.05, max(0.001, block))
        return start if not self.started else min(1.0, max(start, block / 2))

    def _retime(self) -> None:
        self.timer.cancel()
        self.timer = self.create_timer(self._timer_period(), self._tick)

    def _on_params(self, changed: dict) -> None:
        if "real_time_factor" in changed:
            # keep sample time continuous: re-anchor the wall clock at the current position
            self._rtf = float(changed["real_time_factor"])
            self.wall0, self.sample0 = time.monotonic(), self.next_index
            self._retime()
        if "duration" in changed:
            self.finished = False

    def _on_response(self, msg: SampleBlock) -> None:
        first = int(msg.first_sample_index)
        if first <= self.next_index:  # a response to this run's blocks
            self.acked = max(self.acked, first)
            self.last_ack_wall = time.monotonic()

    def _tick(self) -> None:
        if self.finished:
            return
        if not self.started:
            if self.p.wait_for_subscribers and (
                    self.force_pub.get_subscription_count() < int(self.p.min_subscribers)
                    or self.count_subscribers(self.response_topic) - 1
                    < int(self.p.min_response_subscribers)):
                return
            now = time.monotonic()
            if self.ready_wall is None:
                self.ready_wall = now
            due = self._due()
            if now < due:
                return
            self.started = True
            # started late (start_delay_from process): sample time from the due time, so the
            # blocks owed since go out now, at most a burst of them
            owed = 0.0 if self._rtf <= 0 else BURST * self.block * self.dt / self._rtf
            self.wall0, self.sample0 = max(due, now - owed), self.next_index
            self._retime()
            self.get_logger().info("excitation started")
        duration = float(self.p.duration)
        end = math.inf if duration <= 0 else int(round(duration / self.dt))
        lead = int(self.p.max_lead_blocks)
        burst = BURST
        if self._rtf > 0:
            allowed = self.sample0 + (time.monotonic() - self.wall0) * self._rtf / self.dt
            if allowed - self.next_index > burst * self.block:
                # behind schedule (a slow tick): let sample time slip instead of bursting
                self.lagged += 1
                self.wall0 = time.monotonic()
                self.sample0 = self.next_index
                allowed = self.next_index + burst * self.block
        else:
            allowed = math.inf
        while burst > 0 and self.next_index + min(self.block, 1) <= allowed:
            # flow control: never more than `lead` blocks ahead of the simulator's answers
            # (always for real_time_factor 0; otherwise once a simulator has answered)
            if (self._rtf <= 0 or self.acked >= 0) and \
                    self.next_index - max(self.acked, 0) > lead * self.block:
                # no answer for a second (the simulator died or restarted): probe with one
                # block, so a (new) simulator gets data and the loop resumes
                now = time.monotonic()
                if now - max(self.last_ack_wall, self.last_probe_wall) < 1.0:
                    break
                self.last_probe_wall = now
                self.probes += 1
                if self._rtf > 0:
                    self.wall0, self.sample0 = now, self.next_index
                if not self._publish(end):
                    return
                break
            if self._rtf > 0 and self.next_index + self.block > allowed:
                break
            if not self._publish(end):
                return
            burst -= 1

    def _publish(self, end: float) -> bool:
        if self.next_index >= end:
            self.finished = True
            self.get_logger().info(f"excitation finished at sample time "
                                   f"{self.next_index * self.dt:.3f} s")
            return False
        count = int(min(self.block, end - self.next_index))
        force = self.signal.samples(self.next_index, count)
        self.force_pub.publish(block_msg(self.next_index, self.dt, 0.0, force, None, self.seq,
                                         self.model.name, "sweep_excitation"))
        self.seq += 1
        self.next_index += count
        return True

    def _status(self) -> Status:
        values = {"kind": self.kind, "plan_id": self.plan_id,
                  "sample_time": self.next_index * self.dt, "blocks": self.seq,
                  "real_time_factor": self._rtf, "schedule_slips": self.lagged,
                  "flow_control_probes": self.probes,
                  "period": float(getattr(self.signal, "period", float("nan"))),
                  "subscribers": self.force_pub.get_subscription_count()}
        if not self.started:
            if self.ready_wall is not None:
                origin = " from the process's start" * (self.p.start_delay_from == "process")
                return Status(OK, f"starting after a delay of {self.start_delay():.6g} s"
                              f"{origin}", values)
            return Status(WARN, "waiting for a subscriber to the force topic", values)
        if self.finished:
            return Status(STALE, "excitation finished", values)
        return Status(OK, "exciting", values)


def main(args=None) -> int:
    return run_node(SweepExcitationNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
