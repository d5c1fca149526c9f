"""One formation's part of ``fracmon demo``: what it has seen, where it is in its schedule, its
outcome and its summary.

A :class:`FormationRun` subscribes (through a node in the formation's namespace) to the
excitation plan, the order estimates and the damage alerts; the demo feeds it the formation's
``/diagnostics`` statuses and calls :meth:`FormationRun.step` from its spin loop, which moves it
through its schedule without blocking, so that one loop serves one formation or many:

baseline   until ``baseline_estimates`` estimates have arrived;
hold       until the stream is ``inject_after_periods`` periods past the baseline;
catch_up   until the identifier lags less than one period behind the stream (at most
           ``catch_up`` s: a busy machine delays the injection, not the verdict);
injecting  the ``damage`` parameter set through ``network_sim``'s parameter service;
alert      until the first alert, missed after :data:`MISS_ESTIMATES` estimates of windows
           entirely after the injection without one; then, after a preliminary alert, up to
           two periods for its update;
silence    (``expect: none``) ``watch_periods`` periods of estimates after the baseline or the
           injection without an alert.

An alert before the injection, or any alert of a formation expected silent (even after its
watch, while the run goes on), is a false alarm.  Detection delay: sample
time of the alert (the end of the window that confirmed it) minus the sample time at which
``network_sim`` applied the damage (its ``/diagnostics`` key ``damage_applied_at``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from fracmon_ros.core.identification.formatting import format_order

from .formations import FormationPlan

__all__ = ["MISS_ESTIMATES", "SILENT_WARNING", "FormationRun", "suspects"]

MISS_ESTIMATES = 8
"""Estimates of windows entirely after the injection without an alert: the damage is missed
(a detection takes two; counted in estimates, not sample time, because an identifier that
falls behind skips windows)."""

SILENT_WARNING = 30.0
"""Wall seconds without an estimate after which the demo says what the formation lacks."""

_PERIOD_FALLBACK = 100.0
"""Sample seconds taken as the period while no excitation plan has arrived."""


def suspects(msg) -> str:
    """``spring:1:1 x0.1 (1.00), …`` of a DamageAlert."""
    return ", ".join(f"{c} x{f:.3g} ({p:.2f})" for c, f, p in zip(
        msg.suspected_components, msg.estimated_factors, msg.likelihoods, strict=False))


def number(text) -> float | None:
    """A ``/diagnostics`` value as a finite number, or None."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def draw_order_spectrum(estimates: list, n_baseline: int, path: Path) -> Path | None:
    """PNG of the local order across the band (phase and slope) of the last baseline estimate
    and of the last estimate, from the OrderEstimate fields: which band moved."""
    if len(estimates) <= n_baseline:
        return None
    import numpy as np

    from fracmon_ros.core.identification.order_spectrum import OrderSpectrum
    from fracmon_ros.figures.spectrum import plot_order_spectrum

    def spectrum(msg) -> OrderSpectrum:
        nan = np.full(len(msg.frequencies), np.nan)
        return OrderSpectrum(np.asarray(msg.frequencies), np.asarray(msg.local_order_phase),
                             np.asarray(msg.local_order_slope), nan, nan)

    def seconds(msg) -> float:
        return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec

    base, last = estimates[n_baseline - 1], estimates[-1]
    return plot_order_spectrum(
        [(f"baseline (t = {seconds(base):.0f} s)", spectrum(base)),
         (f"last estimate (t = {seconds(last):.0f} s)", spectrum(last))],
        path, title="local order across the band")


@dataclass
class _Seen:
    """What the demo has received from the formation."""

    plan_period: float = float("nan")
    estimates: list = field(default_factory=list)
    alerts: list = field(default_factory=list)
    applied_at: float | None = None
    applied_damage: str = ""
    alert_wall: float | None = None
    identifier: dict = field(default_factory=dict)
    """Key-values of the identifier's last ``/diagnostics`` status."""


class FormationRun:
    """One formation of a demo run (module docstring).

    ``say`` prints a progress line (already prefixed for this formation), ``verbose`` also
    every estimate; ``catch_up`` is the wall time to wait for the identifier before injecting;
    ``client`` sets ``network_sim``'s parameters (default: an ``AsyncParameterClient`` of
    ``<namespace>/network_sim`` on ``node``).
    """

    def __init__(self, node, plan: FormationPlan, say: Callable[[str], None],
                 verbose: bool = True, catch_up: float = 20.0, client=None) -> None:
        from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate

        from ...ros.topics import PLAN_QOS, RESULT_QOS

        self.node = node
        self.plan = plan
        self.say = say
        self.verbose = verbose
        self.catch_up = catch_up
        self.seen = _Seen()
        self.phase = "baseline"
        self.outcome: str | None = None
        self.details = ""
        self.baseline_time: float | None = None
        self.injected_wall: float | None = None
        self.injected_sample: float | None = None
        self.lag_at_injection: float | None = None
        self._deadline = math.inf
        self._until = math.inf
        self._future = None
        self._started: float | None = None
        self._warned = False
        if client is None:
            from rclpy.parameter_client import AsyncParameterClient

            client = AsyncParameterClient(node, f"{plan.namespace}/network_sim")
        self._client = client
        node.create_subscription(ExcitationPlan, "excitation/plan", self._on_plan, PLAN_QOS)
        node.create_subscription(OrderEstimate, "order_estimate", self._on_estimate, RESULT_QOS)
        node.create_subscription(DamageAlert, "damage_alert", self._on_alert, RESULT_QOS)

    # -- what arrives ----------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.outcome is not None

    @property
    def period(self) -> float:
        p = self.seen.plan_period
        return p if math.isfinite(p) and p > 0 else _PERIOD_FALLBACK

    def sample_now(self) -> float:
        """Sample time of the newest estimate (what the identifier has judged so far)."""
        from ...ros.topics import from_time

        return from_time(self.seen.estimates[-1].header.stamp) if self.seen.estimates else 0.0

    def _on_plan(self, msg) -> None:
        self.seen.plan_period = float(msg.period)

    def _on_estimate(self, msg) -> None:
        from ...ros.topics import from_time

        self.seen.estimates.append(msg)
        if self.verbose:
            n, total = len(self.seen.estimates), self.plan.baseline_estimates
            tag = f"  [baseline {n}/{total}]" if n <= total else ""
            self.say(f"t = {from_time(msg.header.stamp):9.1f} s  order "
                     f"{format_order(msg.dominant_order, digits=3):>5}  mean "
                     f"{msg.mean_order:.3f}  J {msg.cost_j:6.3f}  {msg.model}{tag}")

    def _on_alert(self, msg) -> None:
        from ...ros.topics import from_time

        self.seen.alerts.append(msg)
        label = (f"{'UPDATE' if msg.update_of else 'ALERT'} "
                 f"[{('OK', 'WARN', 'ERROR')[min(msg.level, 2)]}] {msg.kind_name}")
        if self.verbose:
            self.say(f"{label}: {msg.message}")
            if msg.suspected_components:
                self.say(f"      suspected: {suspects(msg)}")
        else:  # one line per alert when several formations share the terminal
            top = f", suspected {suspects(msg).split(', ')[0]}" if msg.suspected_components \
                else ""
            self.say(f"{label} at t = {from_time(msg.header.stamp):.1f} s: order "
                     f"{format_order(msg.current_order, digits=3)}{top}")
        if msg.level <= 0:
            return
        if self.seen.alert_wall is None:
            self.seen.alert_wall = time.monotonic()
        if not self.done and self.phase in ("baseline", "hold", "catch_up", "silence"):
            self.finish("false alarm")
        elif self.outcome == "ok" and self.plan.expect == "none":
            # its watch is over but the run goes on (other formations): still a false alarm
            self.outcome = "false alarm"

    def on_status(self, name: str, values: dict[str, str]) -> None:
        """One of the formation's ``/diagnostics`` statuses (``name`` without the namespace)."""
        if name == "identifier: fractional order":
            self.seen.identifier = values
        elif name == "network_sim: simulation":
            applied = values.get("damage_applied_at", "nan")
            if (values.get("damage", "none") != "none" and applied not in ("nan", "")
                    and self.seen.applied_at is None and self.injected_wall is not None):
                self.seen.applied_at = float(applied)
                self.seen.applied_damage = values["damage"]
                self.say(f"network_sim applied {values['damage']} at sample time "
                         f"{self.seen.applied_at:.1f} s")

    # -- the schedule ----------------------------------------------------------------------
    def finish(self, outcome: str) -> None:
        if not self.done:
            self.outcome = outcome
            self.phase = "done"

    def fail(self, reason: str, details: str = "") -> None:
        """The formation could not be run to its verdict (``reason`` one line, ``details``
        e.g. the end of a node's log)."""
        if not self.done:
            self.details = details
        self.finish(f"failed: {reason}")

    def timed_out(self, seconds: float) -> None:
        """The demo's time is up: the verdict from where the formation is."""
        if self.phase == "baseline":
            self.fail(f"no baseline within {seconds:.0f} s ({len(self.seen.estimates)} of "
                      f"{self.plan.baseline_estimates} estimates: see its node logs)")
        elif self.phase == "alert":
            # not missed: too few estimates after the injection to say so
            self.fail(f"out of time after {seconds:.0f} s with {self._estimates_after()} of "
                      f"{MISS_ESTIMATES} estimates after the injection and no alert yet (the "
                      "identifier is behind)")
        else:
            self.fail(f"out of time after {seconds:.0f} s while in phase {self.phase}")

    def _estimates_after(self) -> int:
        """Estimates of windows wholly after the injection (sample time)."""
        from ...ros.topics import from_time

        if self.injected_sample is None:
            return 0
        start = self.seen.applied_at if self.seen.applied_at is not None \
            else self.injected_sample
        window = float(self.plan.params["identifier"].get("window_periods", 1)) * self.period
        return sum(from_time(e.header.stamp) >= start + window for e in self.seen.estimates)

    def _first_alert(self):
        return next((a for a in self.seen.alerts if a.level > 0), None)

    def step(self, now: float) -> None:
        """Move on in the schedule as far as what has arrived allows (``now``: monotonic s)."""
        from ...ros.topics import from_time

        if self.done:
            return
        plan, seen = self.plan, self.seen
        if self._started is None:
            self._started = now
        if self.phase == "baseline":
            if not seen.estimates and not self._warned and now - self._started >= SILENT_WARNING:
                self._warned = True
                lacks = ("no excitation plan yet: is its sweep_excitation still waiting for "
                         "subscribers?" if not math.isfinite(seen.plan_period) else
                         "the excitation runs; its identifier has not estimated yet")
                self.say(f"no estimate after {SILENT_WARNING:.0f} s: {lacks}")
            if len(seen.estimates) < plan.baseline_estimates:
                return
            settling = self._settling()
            if settling > 0 and number(seen.identifier.get("baseline_order")) is None:
                return  # first estimates may be dropped: complete when its status says so
            self.baseline_time = from_time(seen.estimates[-1 if settling > 0 else
                                                          plan.baseline_estimates - 1]
                                           .header.stamp)
            self.say(f"baseline: dominant order {format_order(self.baseline_order, digits=3)} "
                     f"at t = {self.baseline_time:.1f} s (excitation period "
                     f"{seen.plan_period:.6g} s)")
            if plan.damage:
                self.phase = "hold"
                self._until = self.baseline_time + plan.inject_after_periods * self.period
            else:
                self.phase = "silence"
                self._until = self.baseline_time + plan.watch_periods * self.period
        if self.phase == "hold" and self.sample_now() >= self._until:
            self.phase, self._deadline = "catch_up", now + self.catch_up
        if self.phase == "catch_up":
            lag = number(seen.identifier.get("lag_sample_s"))
            if not (lag is not None and lag <= self.period) and now < self._deadline:
                return
            if now >= self._deadline and not self._client.services_are_ready():
                if now >= self._deadline + 10.0:
                    self.fail(f"parameter service of {plan.namespace}/network_sim not "
                              "available")
                return
            if not (lag is not None and lag <= self.period):
                self.say(f"the identifier is still more than one period behind after "
                         f"{self.catch_up:.0f} s (lag {seen.identifier.get('lag_sample_s')} "
                         "s); injecting anyway")
            self._inject(now, lag)
        if self.phase == "injecting" and self._future.done():
            result = self._future.result()
            if result is None or not result.results[0].successful:
                reason = result.results[0].reason if result is not None else "no answer"
                self.fail(f"network_sim refused damage {', '.join(plan.damage)}: {reason}")
                return
            if plan.expect == "none":
                self.phase = "silence"
                self._until = self.injected_sample + plan.watch_periods * self.period
            else:
                self.phase = "alert"
        if self.phase == "alert":
            first = self._first_alert()
            if first is None:
                if self._estimates_after() >= MISS_ESTIMATES:
                    self.finish("missed")
                return
            self.phase, self._deadline = "update", now + 30.0
            # the identifier localises again on the first window after the change and
            # publishes an update of the alert: wait up to two periods for it
            self._until = (from_time(first.header.stamp) + 2 * self.period
                           if first.preliminary else -math.inf)
        if self.phase == "update":
            first = self._first_alert()
            if not (self.sample_now() >= self._until or now >= self._deadline or any(
                    a.update_of == first.alert_id for a in seen.alerts)):
                return
            self.phase, self._deadline = "applied", now + 3.0
        if self.phase == "applied":
            if seen.applied_at is None and now < self._deadline:
                return
            kind = self._first_alert().kind_name
            ok = plan.expect in ("alert", kind)
            self.finish("ok" if ok else f"wrong kind: {kind}, expected {plan.expect}")
        if self.phase == "silence" and self.sample_now() >= self._until:
            self.say(f"no alert up to t = {self.sample_now():.1f} s "
                     f"({plan.watch_periods:g} periods watched)")
            self.finish("ok")

    def _inject(self, now: float, lag: float | None) -> None:
        from rclpy.parameter import Parameter

        self.lag_at_injection = lag
        self.say(f"injecting {', '.join(self.plan.damage)} through {self.plan.namespace}/"
                 "network_sim's parameter service")
        self.injected_wall = now
        self.injected_sample = self.sample_now()
        self._future = self._client.set_parameters([Parameter(
            "damage", Parameter.Type.STRING_ARRAY, list(self.plan.damage))])
        self.phase = "injecting"

    def _settling(self) -> float:
        """The identifier's ``baseline_settle`` (estimates it may drop from its baseline)."""
        return number(self.plan.params.get("identifier", {}).get("baseline_settle")) or 0.0

    # -- the result ------------------------------------------------------------------------
    @property
    def baseline_order(self) -> float | None:
        if self._settling() > 0:  # its first estimates may have been dropped: the status's
            return number(self.seen.identifier.get("baseline_order"))
        n = self.plan.baseline_estimates
        if len(self.seen.estimates) < n:
            return None
        return sum(e.dominant_order for e in self.seen.estimates[:n]) / n

    def alerts(self) -> list:
        """The alert messages above OK, in arrival order."""
        return [a for a in self.seen.alerts if a.level > 0]

    def summary(self, spectrum_png: Path | None = None) -> dict:
        """The formation's summary (the fields of ``fracmon demo --json``)."""
        from ...ros.topics import from_time

        plan, seen = self.plan, self.seen
        alerts = self.alerts()
        first = alerts[0] if alerts else None
        delay = (from_time(first.header.stamp) - seen.applied_at
                 if first is not None and seen.applied_at is not None else None)
        period = seen.plan_period if math.isfinite(seen.plan_period) else None
        return {
            "namespace": plan.namespace,
            "settings_of": plan.source,
            "network": plan.network,
            "expect": plan.expect,
            "outcome": self.outcome or "interrupted",
            "failure_details": self.details or None,
            "baseline_order": self.baseline_order,
            "damage": list(plan.damage),
            "inject_after_periods": plan.inject_after_periods if plan.damage else None,
            "injected_at": seen.applied_at,
            "alerts": [{"kind": a.kind_name, "order": a.current_order,
                        "sample_time": from_time(a.header.stamp), "level": int(a.level),
                        "order_shift": a.order_shift,
                        "magnitude_shift_db": a.magnitude_shift_db,
                        "severity": a.severity, "message": a.message,
                        "suspected_components": list(a.suspected_components),
                        "estimated_factors": list(a.estimated_factors),
                        "likelihoods": list(a.likelihoods),
                        "update": a.update_of > 0} for a in alerts],
            "detection_delay_s": delay,
            "detection_delay_periods": (delay / period if delay is not None and period
                                        else None),
            "detection_wall_delay_s": (seen.alert_wall - self.injected_wall
                                       if seen.alert_wall is not None and self.injected_wall
                                       else None),
            "period_s": period,
            "identifier_lag_at_injection_s": self.lag_at_injection if plan.damage else None,
            "identifier_max_latency_s": number(seen.identifier.get("latency_max_s")),
            "identifier_skipped_windows": number(seen.identifier.get("skipped_windows")),
            "identifier_dropped_blocks": number(seen.identifier.get("dropped_blocks")),
            "baseline_time": self.baseline_time,
            "last_estimate_time": self.sample_now() if seen.estimates else None,
            "estimates": len(seen.estimates),
            "final_order": seen.estimates[-1].dominant_order if seen.estimates else None,
            "order_spectrum_png": None if spectrum_png is None else str(spectrum_png),
        }
