"""QoS profiles, topic names and message conversions of the monitoring graph.

Topics (relative to the node namespace, so ``-r __ns:=/coverage`` gives ``/coverage/...``):

* ``excitation/plan`` — ExcitationPlan, reliable, transient-local, depth 1;
* ``excitation/force`` — SampleBlock (force only), reliable, volatile, depth 100
  (subscriptions: depth 5000, see :data:`BLOCK_SUB_QOS`);
* ``response`` — SampleBlock (force and displacement), as ``excitation/force``;
* ``order_estimate`` — OrderEstimate, reliable, transient-local, depth 10;
* ``damage_alert`` — DamageAlert, reliable, transient-local, depth 10;
* ``/diagnostics`` — diagnostic_msgs/DiagnosticArray, reliable, volatile, depth 10.

Sample blocks are stamped with SAMPLE time: ``header.stamp`` is the time of the first sample,
``first_sample_index · sample_period`` after the plan's start time.
"""

from __future__ import annotations

import array
import math

import numpy as np
from builtin_interfaces.msg import Time
from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate, SampleBlock
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fracmon_ros.core.diagnosis.alerts import Alert
from fracmon_ros.core.errors import FracmonError, InputDataError
from fracmon_ros.core.identification.order_spectrum import unwrapped_phase
from fracmon_ros.core.online.results import Block, EstimateResult

__all__ = [
    "PLAN_TOPIC", "FORCE_TOPIC", "RESPONSE_TOPIC", "ESTIMATE_TOPIC", "ALERT_TOPIC",
    "DIAGNOSTICS_TOPIC", "PLAN_QOS", "BLOCK_QOS", "BLOCK_SUB_QOS", "RESULT_QOS",
    "DIAGNOSTICS_QOS",
    "to_time", "from_time", "f64", "block_from_msg", "block_msg", "plan_msg", "plan_from_msg",
    "estimate_msg", "alert_msg",
]

PLAN_TOPIC = "excitation/plan"
FORCE_TOPIC = "excitation/force"
RESPONSE_TOPIC = "response"
ESTIMATE_TOPIC = "order_estimate"
ALERT_TOPIC = "damage_alert"
DIAGNOSTICS_TOPIC = "/diagnostics"

PLAN_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST)
BLOCK_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
BLOCK_SUB_QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE,
                           history=HistoryPolicy.KEEP_LAST)
"""Subscriptions to sample blocks: a deep reader history, so a consumer whose Python thread is
busy (a fit holding the GIL) never has DDS drop blocks (reliable delivery acknowledges a sample
once it is in the reader's history; keep-last then discards the oldest unread one)."""
RESULT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        history=HistoryPolicy.KEEP_LAST)
DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE,
                             history=HistoryPolicy.KEEP_LAST)

KIND_CODES = {"multisine": ExcitationPlan.KIND_MULTISINE,
              "stepped_sine": ExcitationPlan.KIND_STEPPED_SINE,
              "chirp": ExcitationPlan.KIND_CHIRP}


def to_time(seconds: float) -> Time:
    """Sample time (s, ≥ 0) as a ``builtin_interfaces/Time``."""
    if not math.isfinite(seconds) or seconds < 0:
        seconds = 0.0
    sec = int(math.floor(seconds))
    nsec = int(round((seconds - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return Time(sec=sec, nanosec=nsec)


def from_time(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def f64(values) -> array.array:
    """A float64 ``array.array`` (the fast path of the generated message setters)."""
    if isinstance(values, array.array) and values.typecode == "d":
        return values
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def block_from_msg(msg: SampleBlock) -> Block:
    """The core :class:`~fracmon_ros.core.online.monitor.Block` of a message (no copy of the
    data)."""
    return Block(int(msg.first_sample_index), float(msg.sample_period),
                 np.frombuffer(msg.force, dtype=np.float64) if len(msg.force) else np.zeros(0),
                 np.frombuffer(msg.displacement, dtype=np.float64) if len(msg.displacement)
                 else np.zeros(0),
                 from_time(msg.header.stamp), int(msg.sequence), msg.source)


def block_msg(first_index: int, sample_period: float, start_time: float, force,
              displacement=None, sequence: int = 0, network: str = "", source: str = ""
              ) -> SampleBlock:
    """A sample block stamped with the sample time of its first sample."""
    msg = SampleBlock()
    msg.header.stamp = to_time(start_time + first_index * sample_period)
    msg.header.frame_id = network
    msg.sample_period = float(sample_period)
    msg.sequence = int(sequence)
    msg.first_sample_index = int(first_index)
    msg.force = f64(force)
    if displacement is not None:
        msg.displacement = f64(displacement)
    msg.force_name, msg.force_unit = "F_in", "N"
    msg.displacement_name, msg.displacement_unit = "x_in", "m"
    msg.source = source
    return msg


def plan_msg(plan, kind: str = "multisine", plan_id: int = 0, start_time: float = 0.0,
             network: str = "") -> ExcitationPlan:
    """The message of a :class:`~fracmon_ros.core.measurement.excitation.Multisine` (or stepped
    sine/chirp,
    from their ``to_dict``)."""
    msg = ExcitationPlan()
    msg.header.stamp = to_time(start_time)
    msg.header.frame_id = network
    msg.kind = KIND_CODES[kind]
    d = plan.to_dict()
    msg.sample_period = float(d["sample_period"])
    msg.start_time = float(start_time)
    msg.plan_id = int(plan_id) & 0xFFFFFFFF
    if kind == "multisine":
        msg.frequencies = f64(d["frequencies"])
        msg.amplitudes = f64(d["amplitudes"])
        msg.phases = f64(d["phases"])
        msg.period = float(d["period"])
        msg.samples_per_period = int(d["samples_per_period"])
    elif kind == "stepped_sine":
        msg.frequencies = f64(d.get("frequencies", []))
        msg.amplitudes = f64(np.broadcast_to(d.get("amplitudes", 0.0),
                                             (len(msg.frequencies),)))
        msg.phases = f64(np.zeros(len(msg.frequencies)))
        msg.period = float(plan.period)
        # one dwell per line in the plan; the message has one number: the mean (s)
        msg.dwell_time = float(np.mean(plan.dwell_samples) * plan.sample_period)
    else:
        msg.period = float(plan.period)
        msg.chirp_f0 = float(d["f0"])
        msg.chirp_f1 = float(d["f1"])
        msg.amplitudes = f64([float(d["amplitude"])])
        msg.samples_per_period = int(plan.samples_per_period)
    return msg


def plan_from_msg(msg: ExcitationPlan):
    """The core plan of a plan message (Multisine, SteppedSine or LogChirp); InputDataError with
    the reason for an inconsistent one.

    A stepped sine's message carries the mean dwell (``dwell_time``) and the sweep (``period``)
    only, not each line's dwell and settling periods: they are recovered as the same number of
    periods for every line (what ``sweep_excitation`` sends), and refused when that does not
    reproduce both numbers to the sample.
    """
    from fracmon_ros.core.measurement.excitation import LogChirp, Multisine, SteppedSine

    dt = float(msg.sample_period)
    if not (math.isfinite(dt) and dt > 0):
        raise InputDataError(f"plan with sample period {dt} s")
    w = np.frombuffer(msg.frequencies, dtype=np.float64) if len(msg.frequencies) else np.zeros(0)
    if msg.kind == ExcitationPlan.KIND_MULTISINE:
        n = int(msg.samples_per_period)
        if n < 3:
            raise InputDataError(f"plan with {n} samples per period of {dt} s")
        period = n * dt
        h = np.rint(w * period / (2 * math.pi)).astype(np.int64)
        return Multisine(w.copy(), h, np.array(msg.amplitudes, dtype=float),
                         np.array(msg.phases, dtype=float), period, dt, n)
    if msg.kind == ExcitationPlan.KIND_CHIRP:
        amplitude = float(msg.amplitudes[0]) if len(msg.amplitudes) else float("nan")
        plan = LogChirp(float(msg.chirp_f0), float(msg.chirp_f1), float(msg.period), amplitude,
                        dt)
        if plan.samples_per_period != int(msg.samples_per_period):
            raise InputDataError(f"chirp plan: {msg.samples_per_period} samples per period, but "
                                 f"a period of {msg.period} s at {dt} s has "
                                 f"{plan.samples_per_period}")
        return plan
    if msg.kind != ExcitationPlan.KIND_STEPPED_SINE:
        raise InputDataError(f"plan kind {msg.kind} is none of multisine (0), stepped sine (1), "
                             "chirp (2)")
    if w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InputDataError("stepped-sine plan without valid line frequencies")
    periods = 2 * math.pi / w
    amplitudes = np.array(msg.amplitudes, dtype=float)
    dwell0 = float(msg.dwell_time) / float(np.mean(periods))
    for digits in range(7):  # the coarsest numbers of periods that give the message's times
        dwell = round(dwell0, digits)
        dwell_total = float(np.sum(np.round(dwell * periods / dt))) * dt
        settle = round(max(float(msg.period) - dwell_total, 0.0) / float(np.sum(periods)), digits)
        try:
            plan = SteppedSine(w.copy(), amplitudes, np.full(w.size, dwell),
                               np.full(w.size, settle), dt)
        except FracmonError:
            continue
        if abs(plan.period - float(msg.period)) <= dt / 2 and abs(
                float(np.mean(plan.dwell_samples)) * dt - float(msg.dwell_time)) <= 1e-9 * dt:
            return plan
    raise InputDataError("stepped-sine plan: its lines' dwell and settling times differ from "
                         "line to line, which the plan message cannot carry (it holds their "
                         "mean only)")


def estimate_msg(result: EstimateResult, network: str = "",
                 latency: float = float("nan")) -> OrderEstimate:
    """The ``OrderEstimate`` of one identified window (all fields filled; the confidence
    intervals NaN when the identifier ran without bootstrap; ``latency``: wall seconds from the
    block that completed the window to now, NaN offline)."""
    fit, frf = result.fit, result.frf
    msg = OrderEstimate()
    msg.header.stamp = to_time(result.sample_time)
    msg.header.frame_id = network
    w = np.asarray(fit.frequencies, float)
    g = np.asarray(fit.response, complex)
    msg.band_low = float(w.min())
    msg.band_high = float(w.max())
    present = np.asarray(fit.coefficients) > 0
    msg.orders = f64(np.asarray(fit.orders)[present])
    msg.coefficients = f64(np.asarray(fit.coefficients)[present])
    msg.shares = f64(np.asarray(fit.shares)[present])
    msg.numerator = float(fit.numerator)
    msg.cost_j = float(fit.J)
    msg.dominant_order = float(fit.dominant_order)
    msg.dominant_orders = f64([float(q) for q in fit.dominant_orders])
    msg.mean_order = float(fit.mean_order)
    nan = float("nan")
    ci = result.confidence
    msg.dominant_order_ci_low, msg.dominant_order_ci_high = (
        (float(ci.dominant_ci[0]), float(ci.dominant_ci[1])) if ci is not None else (nan, nan))
    msg.mean_order_ci_low, msg.mean_order_ci_high = (
        (float(ci.mean_ci[0]), float(ci.mean_ci[1])) if ci is not None else (nan, nan))
    msg.frequencies = f64(w)
    msg.magnitude = f64(np.abs(g))
    msg.phase = f64(unwrapped_phase(g))
    # FrequencyResponse.magnitude_std is already relative (1-σ of |G| / |G|)
    mag_std = getattr(frf, "magnitude_std", None)
    rel = (np.asarray(mag_std, float) if mag_std is not None and np.size(mag_std) == w.size
           else np.full(w.size, nan))
    msg.magnitude_uncertainty = f64(rel)
    phase_order, slope_order = result.local_orders()
    msg.local_order_phase, msg.local_order_slope = f64(phase_order), f64(slope_order)
    msg.periods_averaged = max(0, int(result.periods_averaged))
    msg.window_start_index = max(0, int(result.window_start_index))
    msg.window_end_index = max(0, int(result.window_end_index))
    msg.model = result.model
    msg.skipped_windows = max(0, int(result.skipped_before))
    msg.latency = float(latency)
    return msg


def alert_msg(alert: Alert, network: str = "") -> DamageAlert:
    """``DamageAlert`` of an :class:`~fracmon_ros.core.diagnosis.alerts.Alert`, provenance
    fields included."""
    msg = DamageAlert()
    msg.header.stamp = to_time(alert.sample_time)
    msg.header.frame_id = network
    msg.level = int(alert.level)
    msg.kind = int(alert.kind)
    msg.kind_name = alert.kind_name
    msg.baseline_order = float(alert.baseline_order)
    msg.current_order = float(alert.current_order)
    msg.order_shift = float(alert.order_shift)
    msg.magnitude_shift_db = float(alert.magnitude_shift_db)
    msg.severity = float(alert.severity)
    msg.suspected_components = list(alert.suspected_components)
    msg.estimated_factors = f64(alert.estimated_factors)
    msg.likelihoods = f64(alert.likelihoods)
    msg.detection_sample_time = float(alert.detection_sample_time)
    msg.alert_id = int(alert.alert_id)
    msg.update_of = int(alert.update_of)
    msg.preliminary = bool(alert.preliminary)
    msg.localization_window_start, msg.localization_window_end = (
        float(t) for t in alert.localization_window)
    msg.classification_source = alert.classification_source
    msg.message = alert.message
    return msg
