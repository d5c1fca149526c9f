"""One identifier run on a stream: what the node, ``fracmon identify --bag`` and the replay of a
recorded bag all do around :class:`~fracmon_ros.core.online.monitor.OrderMonitor`.

:class:`IdentifierSession` owns

* **plan intake**: a plan is converted and checked (a refused one is counted as
  ``rejected_plans`` and named in :attr:`~IdentifierSession.last_error`; with no plan expected it
  is counted as ``ignored_plans``), the network's name taken from the plan's ``frame_id`` when no
  name is configured, the damage signatures of the network model computed on the plan's lines
  (:attr:`OrderMonitor.lines <fracmon_ros.core.online.monitor.OrderMonitor.lines>`, the lines the
  windows are measured on: for a chirp these are its bands, not the plan's frequency list), and
  the blocks that arrived before the plan replayed;
* the **unplanned start**: with no plan expected, the first block's sample period starts H1 by
  Welch averaging; settings that cannot measure it are refused once (logged, ``last_error``);
  the signatures follow once the first window has fixed the lines;
* **arrival and latency accounting**: the wall time at which the block that completed each
  window arrived, and for each estimate the latency from that arrival to its publication;
* the **skip rule** of a consumer that falls behind: after a batch of blocks only the windows
  completed within ``max_lag`` wall seconds are current (at least the newest, at most ``hops`` —
  one period — of them), the older queued ones are skipped (counted, and reported with the next
  estimate);
* :meth:`~IdentifierSession.reconfigure` with a new configuration (the detector's thresholds
  change in place, its state is kept).

It holds no ROS types: callers convert messages to :class:`~.block_guard.Block` and plans
(``fracmon_ros.ros.topics``) and turn the results back into messages.  Wall times are whatever
monotonic clock the caller passes (``time.monotonic()`` in the node); offline, without arrival
times, every completed window is estimated.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict, deque
from collections.abc import Callable
from typing import Protocol

import numpy as np

from fracmon_ros.core.diagnosis.baseline import Baseline
from fracmon_ros.core.diagnosis.detection import Signature, model_signatures
from fracmon_ros.core.diagnosis.kinds import KIND_NAMES
from fracmon_ros.core.errors import FracmonError
from fracmon_ros.core.measurement.excitation import Multisine
from fracmon_ros.core.networks.model import NetworkModel
from fracmon_ros.core.online.block_guard import Block
from fracmon_ros.core.online.config import MonitorConfig
from fracmon_ros.core.online.monitor import OrderMonitor, Plan
from fracmon_ros.core.online.results import EstimateResult, PushResult
from fracmon_ros.core.online.status import MonitorSnapshot
from fracmon_ros.core.online.windows import Window

__all__ = ["IdentifierSession", "SessionLog", "shared_signatures"]

LATENCY_HISTORY = 256
"""Latencies kept for the ``/diagnostics`` percentiles."""


SIGNATURE_CACHE = 16
"""Damage signatures kept per process (:func:`shared_signatures`)."""

_signatures: OrderedDict[tuple, tuple[Signature, ...]] = OrderedDict()
_signatures_lock = threading.Lock()


def shared_signatures(model: NetworkModel, lines: np.ndarray,
                      options: dict) -> list[Signature]:
    """:func:`~fracmon_ros.core.diagnosis.detection.model_signatures` of ``model`` on
    ``lines`` with fit ``options``, computed once per process for equal arguments.

    A formation host runs many identifiers of identical formations, whose plans (delivered to
    all at once, at start-up) have the same lines: five fits each, 0.1–0.5 s of CPU, were
    repeated by every one of them, one GIL, while their sweeps were starting.  The result
    depends on nothing else (the fits are deterministic), so equal arguments share it; one
    computation at a time (the others wait for it instead of repeating it concurrently), at
    most :data:`SIGNATURE_CACHE` kept.

    Parameters
    ----------
    model
        The network model (its spec, healthy or not, is part of the key).
    lines
        The lines the monitor measures on (rad/s).
    options
        The fit's options (:meth:`~fracmon_ros.core.online.config.FitSettings.options`).

    Returns
    -------
    list of Signature
        A new list (the signatures themselves are frozen).
    """
    w = np.asarray(lines, float)
    try:
        key = (model, w.tobytes(), tuple(sorted(options.items())))
        hash(key)
    except TypeError:  # e.g. masses given as a list: not hashable, computed every time
        return model_signatures(model.compliance, w, model.input_address, **options)
    with _signatures_lock:
        found = _signatures.get(key)
        if found is None:
            found = tuple(model_signatures(model.compliance, w, model.input_address,
                                           **options))
            _signatures[key] = found
            while len(_signatures) > SIGNATURE_CACHE:
                _signatures.popitem(last=False)
        else:
            _signatures.move_to_end(key)
    return list(found)


class SessionLog(Protocol):
    """Where a session reports what an operator should read (an rclpy logger fits)."""

    def info(self, message: str) -> object:
        """Report a line of information.

        Parameters
        ----------
        message
            The line.

        Returns
        -------
        object
            Ignored.
        """

    def error(self, message: str) -> object:
        """Report a refusal or a failure.

        Parameters
        ----------
        message
            The line.

        Returns
        -------
        object
            Ignored.
        """


class _Silent:
    def info(self, message: str) -> None:
        pass

    def error(self, message: str) -> None:
        pass


class IdentifierSession:
    """An :class:`~.monitor.OrderMonitor` with its plan intake, unplanned start, signatures,
    arrival accounting and skip rule (module docstring).

    Parameters
    ----------
    config
        The monitor's configuration; ``config.network`` empty: named by the first plan's
        ``frame_id``.
    baseline
        A loaded baseline (kept for every plan with the same lines), or None to learn one.
    unplanned
        No plan is expected: plans are ignored, the first block starts Welch H1.
    model
        The network model whose damage signatures classify alerts (``classification: model``);
        None classifies by the coverage tree's sign table.
    log
        Receives the info and error lines (default: none).
    windows_only
        Measure only (the windows are taken with :meth:`take_windows`): the blocks kept from
        before a plan are replayed without fitting their windows.
    """

    def __init__(self, config: MonitorConfig, baseline: Baseline | None = None, *,
                 unplanned: bool = False, model: NetworkModel | None = None,
                 log: SessionLog | None = None, windows_only: bool = False) -> None:
        self.monitor = OrderMonitor(config, baseline)
        self.windows_only = windows_only
        self.unplanned = self.monitor.unplanned = bool(unplanned)
        self.model = model
        self.log: SessionLog = log or _Silent()
        self.signatures_pending = self.unplanned
        self.unplanned_refused = False
        self.last_error = ""
        """The last refusal or failure, for ``/diagnostics`` (empty: none)."""
        self.arrivals: dict[int, float] = {}
        """Window end index → wall time of the block that completed it (for the latency)."""
        self.latencies: deque[float] = deque(maxlen=LATENCY_HISTORY)
        self.max_latency = 0.0
        self.fit_seconds = 0.0
        """Wall seconds of every estimate's work so far."""
        self.fit_cpu_seconds = 0.0
        """CPU seconds of the same work."""
        self.newest_sample_time = float("nan")

    @property
    def network(self) -> str:
        """The network's name in messages and on ``/diagnostics`` (empty: not known yet)."""
        return self.monitor.config.network

    # -- plans ----------------------------------------------------------------------------------
    def plan(self, plan: Plan | Callable[[], Plan], plan_id: int | None = None,
             start_time: float = 0.0, frame_id: str = "") -> list[PushResult]:
        """Take an excitation plan (or the conversion that makes it: a plan that cannot be
        converted is refused like an inconsistent one).

        Parameters
        ----------
        plan
            The plan, or a callable that converts and checks it.
        plan_id
            Its identity (the same id and plan again: no change).
        start_time
            Sample time of its sample 0 (s).
        frame_id
            The plan's ``frame_id``: the network's name when none is configured.

        Returns
        -------
        list of PushResult
            What the blocks kept from before the plan produced when they were replayed
            (ingested only when ``windows_only``); empty for a known, refused or (no plan
            expected) ignored plan.

        Notes
        -----
        A plan whose conversion or :meth:`~.monitor.OrderMonitor.set_plan` raises a
        :class:`~fracmon_ros.core.errors.FracmonError` is refused: counted as
        ``rejected_plans``, logged and kept in :attr:`last_error`; nothing is raised.
        """
        if self.unplanned:
            self.monitor.counters["ignored_plans"] += 1
            return []
        try:
            if callable(plan):
                plan = plan()
            if not self.network and frame_id:
                self.monitor.config.network = frame_id
            new = self.monitor.set_plan(plan, plan_id, float(start_time))
        except FracmonError as exc:
            self.monitor.counters["rejected_plans"] += 1
            self.last_error = f"excitation plan refused: {exc}"
            self.log.error(self.last_error)
            return []
        if not new:
            return []
        if self.model is not None:
            self._signatures(self.monitor.lines)
        replay = self.monitor.ingest if self.windows_only else self.monitor.push
        replayed = [replay(block) for block in self.monitor.guard.take_early()]
        lines = self.monitor.lines
        every = self.monitor.source.window_samples * plan.sample_period
        if isinstance(plan, Multisine):
            every /= self.monitor.config.windows.hops * self.monitor.config.windows.window_periods
        self.log.info(
            f"plan {plan_id} ({type(plan).__name__}): {lines.size} lines "
            f"{lines[0]:.4g}…{lines[-1]:.4g} rad/s, period {plan.period:.6g} s; "
            f"estimates every {every:.4g} s of sample time")
        return replayed

    def _signatures(self, lines: np.ndarray) -> None:
        model, cfg = self.model, self.monitor.config
        sigs = shared_signatures(model, lines, cfg.fit.options())
        self.monitor.set_signatures(sigs)
        self.log.info(
            f"damage signatures of {model.name} on these lines: " + "; ".join(
                f"{KIND_NAMES[s.kind]} ({s.component}): order {s.order_shift:+.3f}, "
                f"|G| {s.magnitude_shift_db:+.2f} dB" for s in sigs))

    # -- blocks ---------------------------------------------------------------------------------
    def _start_unplanned(self, sample_period: float) -> bool:
        try:
            self.monitor.set_unplanned(sample_period)
        except FracmonError as exc:
            self.unplanned_refused = True
            self.last_error = f"unplanned mode refused: {exc}"
            self.log.error(self.last_error)
            return False
        src = self.monitor.source
        self.log.info(
            f"unplanned excitation: H1 on windows of {src.window_samples} samples "
            f"({src.window_samples * sample_period:.4g} s), an estimate every "
            f"{src.hop * sample_period:.4g} s; lines fixed by the first window's coherence")
        return True

    def ingest(self, block: Block, arrival: float | None = None) -> PushResult | None:
        """Check one block and feed it to the windows (no fit: :meth:`estimate`).

        Parameters
        ----------
        block
            The received block.
        arrival
            Its wall time, recorded for the windows it completes (None: not known).

        Returns
        -------
        PushResult or None
            The monitor's :meth:`~.monitor.OrderMonitor.ingest`; None when no plan is expected
            and the settings cannot measure blocks of its sample period (refused once, logged).
        """
        monitor = self.monitor
        if self.unplanned and monitor.source is None:
            if self.unplanned_refused or not self._start_unplanned(block.sample_period):
                return None
        out = monitor.ingest(block)
        if self.unplanned and self.signatures_pending and monitor.source.lines is not None:
            self.signatures_pending = False  # the first window fixed the lines
            if self.model is not None:
                self._signatures(monitor.source.line_frequencies)
        if arrival is not None:
            for end in out.completed:
                self.arrivals[end] = arrival
        if out.rejected is None and not out.deferred:
            self.newest_sample_time = monitor.plan_start_time + (
                monitor.expected_index - 1) * monitor.source.sample_period
        return out

    def push(self, block: Block) -> PushResult | None:
        """Offline: :meth:`ingest` one block, then estimate every window it completed.

        Parameters
        ----------
        block
            The received block.

        Returns
        -------
        PushResult or None
            As :meth:`ingest`, with the estimates merged in.
        """
        out = self.ingest(block)
        if out is not None and out.rejected is None and not out.deferred:
            out.merge(self.monitor.estimate())
        return out

    def take_windows(self) -> list[Window]:
        """The completed windows, unestimated, removed from the queue (``identify --bag``).

        Returns
        -------
        list of Window
            Oldest first.
        """
        windows = list(self.monitor.windows)
        self.monitor.windows.clear()
        return windows

    def window_sample_time(self, window: Window) -> float:
        """Sample time of the last sample of ``window``, the stamp of its estimate.

        Parameters
        ----------
        window
            A window of the current plan.

        Returns
        -------
        float
            ``plan_start_time + (end − 1)·Δt`` (s).
        """
        return self.monitor.plan_start_time + (window.end - 1) * self.monitor.source.sample_period

    # -- estimates ------------------------------------------------------------------------------
    def estimate(self, now: float, max_lag: float) -> PushResult | None:
        """After a batch of blocks: fit the current windows (the skip rule of the module
        docstring).

        Parameters
        ----------
        now
            Wall time now (the caller's monotonic clock, s).
        max_lag
            Windows whose completing block arrived at most this long ago are current (s).

        Returns
        -------
        PushResult or None
            The estimates of the newest ``max(1, min(current, hops))`` windows, the older ones
            skipped; None when none is queued.

        Notes
        -----
        The arrival times of the estimated windows are kept for :meth:`latency`, those of the
        skipped ones dropped.
        """
        monitor = self.monitor
        if not monitor.queued_windows:
            return None
        self._forget_unqueued()  # skipped while ingesting (more than max_queued_windows)
        # windows completed within max_lag s are current, the newest always; at most one
        # period of them (a huge block completes hundreds at once)
        current = sum(1 for t in self.arrivals.values() if now - t <= max_lag)
        keep = max(1, min(current, monitor.config.windows.hops))
        out = monitor.estimate(keep=keep)
        self._forget_unqueued({e.window_end_index + 1 for e in out.estimates})
        return out

    def _forget_unqueued(self, keep: set[int] = frozenset()) -> None:
        """Drop the arrival times of windows no longer queued (estimated or skipped), but those
        of the window ends in ``keep``."""
        queued = {w.end for w in self.monitor.windows} | keep
        self.arrivals = {e: t for e, t in self.arrivals.items() if e in queued}

    def latency(self, result: EstimateResult, now: float) -> float:
        """Account for one estimate about to be published: its fit time and its latency.

        Parameters
        ----------
        result
            The estimate.
        now
            Wall time now (s, the clock of the arrivals).

        Returns
        -------
        float
            Wall time from the arrival of the block that completed its window to ``now`` (s);
            NaN when that arrival is not known.
        """
        self.fit_seconds += result.fit_seconds
        self.fit_cpu_seconds += result.fit_cpu_seconds
        arrival = self.arrivals.pop(result.window_end_index + 1, None)
        if arrival is None:
            return math.nan
        latency = now - arrival
        self.latencies.append(latency)
        self.max_latency = max(self.max_latency, latency)
        return latency

    # -- configuration and state ------------------------------------------------------------------
    def reconfigure(self, config: MonitorConfig) -> None:
        """Use ``config`` from now on, keeping the network's name; the detector's thresholds,
        debounce and hysteresis change in place (its streak and state are kept).

        Parameters
        ----------
        config
            The new configuration (its ``network`` is overwritten with the session's).
        """
        config.network = self.network
        self.monitor.reconfigure(config)

    def internal_error(self, exc: BaseException) -> str:
        """Count a failure outside the data checks (a bug).

        Parameters
        ----------
        exc
            The exception.

        Returns
        -------
        str
            The line to log (kept in :attr:`last_error`).
        """
        self.last_error = f"{type(exc).__name__}: {exc}"
        self.monitor.counters["internal_errors"] += 1
        return self.last_error

    def snapshot(self) -> MonitorSnapshot:
        """What ``/diagnostics`` reports of the session, frozen now.

        Returns
        -------
        MonitorSnapshot
        """
        return MonitorSnapshot.of(self.monitor, self.latencies, self.max_latency,
                                  self.newest_sample_time)
