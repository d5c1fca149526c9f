"""The committed bag ``test/data/coverage_small/`` replays to the estimates it recorded.

The bag is a real run of the graph recorded by the project's own recorder
(``test/data/make_coverage_small.py``, params ``test/data/coverage_small.yaml``: 7-layer coverage
tree, 13-line multisine of 0.05 s samples, healthy baseline, then ``spring:1:1=0.1``).

"Replays to the same results" means: the same windows, sample times, orders, dominant orders
(and their confidence intervals, which are grid orders too) and the same alerts (level, kind,
orders, suspected components, detection time) exactly, and every floating-point number within
the tolerances of :data:`TOL` — each derived from how the number is computed and checked
against the spread measured across arithmetic variants of one CPU (AMD EPYC, AVX2; the bag
itself was recorded on another machine): plain; ``NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4"``
(numpy's SSE loops instead of AVX2); ``OPENBLAS_CORETYPE=Haswell`` and ``Sandybridge``;
``OPENBLAS_NUM_THREADS=2``.  Bit-identical floats are not promised: numpy's SIMD ufunc loops
differ by an ulp between CPUs, and the fit, an iterative optimisation stopped at a tolerance,
turns such differences into larger ones in the coefficients it determines poorly.

* offline — its ``excitation/plan`` and ``response`` messages go through the identifier's core
  (:class:`~fracmon_ros.core.online.monitor.OrderMonitor`, exactly as the node calls it), in this
  process and in a child process in other arithmetic (no AVX2 loops in numpy, Sandybridge BLAS
  kernels, two BLAS threads): every field of every ``order_estimate`` and ``damage_alert`` the
  identifier published during the recording comes out again;
* ROS — a fresh ``identifier`` process fed the bag's plan and response messages (in lock step
  with its estimates) publishes the same estimates and alerts;
* independent reader — the bag opens with ``mcap`` + ``mcap_ros2`` and every topic has the
  message count ``metadata.yaml`` lists.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import platform
import re
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import PYTHON

pytestmark = pytest.mark.slow  # replays the whole committed recording (~25 s)

DATA = Path(__file__).resolve().parents[1] / "data"
BAG = DATA / "coverage_small"
NS = "/coverage"
IDENTIFIER = Path(sys.executable).with_name("identifier")


def _maker():
    """``test/data/make_coverage_small.py`` as a module (its offline replay is shared)."""
    if "make_coverage_small" in sys.modules:
        return sys.modules["make_coverage_small"]
    spec = importlib.util.spec_from_file_location("make_coverage_small",
                                                  DATA / "make_coverage_small.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


# -- what "the same results" means ------------------------------------------------------------
# Each tolerance with its reason; "measured" is the largest difference between a replay and the
# recording over its 19 estimates and 2 alerts, over the arithmetic variants of the module
# docstring.
TOL = {
    # The FRF and what is computed from it alone: an rfft of 790 samples (rounding ≲ log2(790)
    # ε ≈ 10 ε of the spectrum's norm, ≈ √13 times a line's size) and a few vectorised
    # transcendentals (hypot, arctan2, log, the hold correction's sin; numpy's SIMD and scalar
    # loops each within 4 ulp): ≲ 20 ε·√13 ≈ 1.6e-14, the local slope a difference quotient over
    # 0.2 decade (× 2/0.46): ≈ 7e-14.  Measured: magnitude 5.0e-16 relative, phase 2.2e-16 rad,
    # magnitude_uncertainty 4.0e-16 relative, local_order_phase 2.2e-16, local_order_slope 1.8e-15.
    "frf": 1e-13,
    # J: SLSQP stops when an iteration changes J by less than ftol = 1e-13; the bottom of J is
    # flat, so runs stop at slightly different points of it.  Measured 3.2e-11 relative; 30×.
    "cost_j": 1e-9,
    # Shares (and the coefficients divided by their sum, which are the shares): a term with a
    # small share hardly changes J, so the stop above leaves it loosely fixed.  Measured 2.9e-7
    # absolute; 10×.  The message's coefficients are normalised to the highest order's = 1; when
    # that term's share is small (1.5e-3 in the first estimate) the normalisation multiplies
    # every error by 1/share (measured 1.1e-4 relative), hence the comparison of c/Σc.
    "shares": 3e-6,
    # The numerator over the same Σc (the model's gain, free of that normalisation): measured
    # 4.7e-8 relative; 20×.
    "numerator": 1e-6,
    # mean order Σ s_k α_k: measured 3.1e-8 absolute; 30×.
    "mean_order": 1e-6,
    # Bootstrap quantiles of the mean order: 30 refits on resampled data, some of them poorly
    # conditioned, each stopped as above.  Measured 2.8e-6 absolute; 10×.
    "mean_order_ci": 3e-5,
    # Localisation: the factor is an argmin of χ² found by comparing χ² values (grid, then
    # golden section), which fixes it only to ≈ √ε ≈ 1.5e-8 relative times √(χ²/χ'').
    # Measured 4.9e-8 relative; 20×.
    "factors": 1e-6,
    # Likelihoods exp(−Δχ²/2)/Σ: relative error ≈ |δΔχ²|/2, δχ² of second order in the factor's
    # error at the minimum and ≈ χ²·"frf" from the data.  Measured 6.4e-14 relative.
    "likelihoods": 1e-9,
    # Text (model, alert message): the same words, every number within one unit of its last
    # printed digit plus this relative tolerance (the coefficients in the model text carry the
    # 1.1e-4 above; 9×).
    "text": 1e-3,
}
# magnitude shift: 20/ln 10 × a mean of log-magnitude differences (each ≤ 2 "frf")
TOL["magnitude_shift_db"] = 20 / math.log(10) * 2 * TOL["frf"]
# severity min(1, max(|Δq_dom|, |Δq_mean|)/0.5 + |ΔdB|/12): Δq_dom is exact
TOL["severity"] = 2 * TOL["mean_order"] / 0.5 + TOL["magnitude_shift_db"] / 12

# every field of the messages is compared: exactly, or by the named rule
_EXACT_ESTIMATE = ("stamp", "frame_id", "window_start_index", "window_end_index",
                   "periods_averaged", "orders", "dominant_order", "dominant_orders",
                   "dominant_order_ci_low", "dominant_order_ci_high", "frequencies",
                   "band_low", "band_high",
                   "skipped_windows")  # plan frequencies, grid orders, decisions
_FRF_RELATIVE = ("magnitude", "magnitude_uncertainty")
_FRF_ABSOLUTE = ("phase", "local_order_phase", "local_order_slope")
_EXACT_ALERT = ("stamp", "frame_id", "level", "kind", "kind_name", "baseline_order",
                "current_order", "order_shift", "suspected_components",
                "detection_sample_time", "alert_id", "update_of", "preliminary",
                "localization_window_start", "localization_window_end",
                "classification_source")  # decisions, grid orders and their difference, times
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _fields(msg) -> dict:
    """Every field of a message (header as stamp and frame_id; arrays as numpy arrays)."""
    from fracmon_ros.ros.topics import from_time

    out = {"stamp": from_time(msg.header.stamp), "frame_id": msg.header.frame_id}
    for name in msg.get_fields_and_field_types():
        if name != "header":
            value = getattr(msg, name)
            out[name] = value if isinstance(value, (str, int, float)) else (
                list(value) if name == "suspected_components" else np.asarray(value, float))
    return out


def _last_digit(token: str) -> float:
    """One unit of the last printed digit of a number as written (``"0.3571"`` → 1e-4)."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def _assert_same_text(ours: str, recorded: str, what: str, integer_digits: int) -> None:
    """The same words; numbers within one unit of their last printed digit plus TOL["text"],
    integers of up to ``integer_digits`` digits (counts, order fractions) exactly.  (In the
    model text a coefficient of 100 … 9999 is printed as an integer by ``.4g``; in the alert
    message every integer is a count.)"""
    assert _NUMBER.split(ours) == _NUMBER.split(recorded), (what, ours, recorded)
    for a, b in zip(_NUMBER.findall(ours), _NUMBER.findall(recorded), strict=True):
        digits = a.lstrip("+-")
        if digits.isdigit() and b.lstrip("+-").isdigit() and len(digits) <= integer_digits:
            assert a == b, (what, a, b, recorded)
        else:
            x, y = float(a), float(b)
            assert abs(x - y) <= max(_last_digit(a), _last_digit(b)) + TOL["text"] * abs(y), (
                what, a, b, recorded)


def _assert_same_estimate(ours, recorded) -> None:
    a, b = _fields(ours), _fields(recorded)
    assert a.keys() == b.keys()
    rules = (set(_EXACT_ESTIMATE) | set(_FRF_RELATIVE) | set(_FRF_ABSOLUTE)
             | {"cost_j", "coefficients", "shares", "numerator", "mean_order",
                "mean_order_ci_low", "mean_order_ci_high", "model", "latency"})
    assert rules == a.keys(), f"fields without a rule: {a.keys() - rules}"
    # latency is wall time of the run that published it (NaN offline): only its sense is checked
    assert b["latency"] >= 0 and (math.isnan(a["latency"]) or a["latency"] >= 0)
    for key in _EXACT_ESTIMATE:
        assert np.array_equal(a[key], b[key]), (key, a[key], b[key])
    for key in _FRF_RELATIVE:
        np.testing.assert_allclose(a[key], b[key], rtol=TOL["frf"], atol=0, err_msg=key)
    for key in _FRF_ABSOLUTE:
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=TOL["frf"], err_msg=key)
    assert a["cost_j"] == pytest.approx(b["cost_j"], rel=TOL["cost_j"], abs=0)
    np.testing.assert_allclose(a["shares"], b["shares"], rtol=0, atol=TOL["shares"])
    sum_a, sum_b = a["coefficients"].sum(), b["coefficients"].sum()
    np.testing.assert_allclose(a["coefficients"] / sum_a, b["coefficients"] / sum_b, rtol=0,
                               atol=TOL["shares"], err_msg="coefficients / their sum")
    assert a["numerator"] / sum_a == pytest.approx(b["numerator"] / sum_b,
                                                   rel=TOL["numerator"], abs=0)
    assert a["mean_order"] == pytest.approx(b["mean_order"], rel=0, abs=TOL["mean_order"])
    for key in ("mean_order_ci_low", "mean_order_ci_high"):
        assert a[key] == pytest.approx(b[key], rel=0, abs=TOL["mean_order_ci"]), key
    _assert_same_text(a["model"], b["model"], "model", integer_digits=2)


def _assert_same_alert(ours, recorded) -> None:
    a, b = _fields(ours), _fields(recorded)
    assert a.keys() == b.keys()
    rules = set(_EXACT_ALERT) | {"magnitude_shift_db", "severity", "estimated_factors",
                                 "likelihoods", "message"}
    assert rules == a.keys(), f"fields without a rule: {a.keys() - rules}"
    for key in _EXACT_ALERT:
        assert np.array_equal(a[key], b[key]), (key, a[key], b[key])
    for key in ("magnitude_shift_db", "severity"):
        assert a[key] == pytest.approx(b[key], rel=0, abs=TOL[key]), key
    np.testing.assert_allclose(a["estimated_factors"], b["estimated_factors"],
                               rtol=TOL["factors"], atol=0, err_msg="estimated_factors")
    np.testing.assert_allclose(a["likelihoods"], b["likelihoods"], rtol=TOL["likelihoods"],
                               atol=0, err_msg="likelihoods")
    _assert_same_text(a["message"], b["message"], "message", integer_digits=1000)


def _assert_same_replay(estimates, alerts, replay) -> None:
    """``estimates`` and ``alerts`` (messages) are the recording's: the same count, each the
    same (:func:`_assert_same_estimate`, :func:`_assert_same_alert`)."""
    assert len(estimates) == len(replay.recorded_estimates)
    for i, (ours, recorded) in enumerate(zip(estimates, replay.recorded_estimates,
                                             strict=True)):
        try:
            _assert_same_estimate(ours, recorded)
        except AssertionError as exc:
            raise AssertionError(f"estimate {i}: {exc}") from exc
    assert len(alerts) == len(replay.recorded_alerts)
    for i, (ours, recorded) in enumerate(zip(alerts, replay.recorded_alerts, strict=True)):
        try:
            _assert_same_alert(ours, recorded)
        except AssertionError as exc:
            raise AssertionError(f"alert {i}: {exc}") from exc


@pytest.fixture(scope="module")
def replay():
    """The in-process offline replay (this process's arithmetic) and the recorded messages."""
    return _maker().replay_offline(BAG)


def test_committed_bag_is_small_and_complete(replay):
    files = sorted(p.name for p in BAG.iterdir())
    assert files == ["coverage_small.mcap", "metadata.yaml"]
    assert sum(p.stat().st_size for p in BAG.iterdir()) < 1_000_000
    assert replay.blocks >= 10 and replay.rejected == 0
    recorded = replay.recorded_estimates
    assert len(recorded) >= 6
    assert [e.dominant_order for e in recorded[:3]] == pytest.approx([0.5] * 3)
    assert recorded[-1].dominant_order == pytest.approx(2 / 3)
    kinds = [a.kind_name for a in replay.recorded_alerts if a.level > 0]
    assert kinds and kinds[0] == "stiffness_loss"


def test_offline_replay_matches_recorded(replay):
    """In this process's arithmetic: every estimate and alert the same as recorded."""
    from fracmon_ros.ros.topics import alert_msg, estimate_msg

    _assert_same_replay([estimate_msg(e, replay.network) for e in replay.estimates],
                        [alert_msg(a, replay.network) for a in replay.alerts], replay)


def _replay_to_json(bag: Path, out: Path) -> None:
    """Child process of the other-arithmetic test: the offline replay's messages as CDR hex."""
    from rclpy.serialization import serialize_message

    from fracmon_ros.ros.topics import alert_msg, estimate_msg

    result = _maker().replay_offline(bag)
    out.write_text(json.dumps({
        "estimates": [serialize_message(estimate_msg(e, result.network)).hex()
                      for e in result.estimates],
        "alerts": [serialize_message(alert_msg(a, result.network)).hex()
                   for a in result.alerts]}), encoding="utf-8")


def _other_arithmetic() -> dict[str, str]:
    """Environment of a child process whose arithmetic differs from the default's: numpy's
    SSE loops instead of AVX2/AVX-512, OpenBLAS's Sandybridge (AVX) kernels instead of the
    Haswell ones Zen and Intel AVX2 CPUs get, and two BLAS threads (another reduction order).
    Off x86-64 only the threading changes."""
    env = {"OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"}
    if platform.machine().lower() in ("x86_64", "amd64"):
        env |= {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4", "OPENBLAS_CORETYPE": "Sandybridge"}
    return env


def test_offline_replay_matches_recorded_in_other_arithmetic(replay, tmp_path):
    """In a child process with other SIMD loops, BLAS kernels and threading: every estimate
    and alert the same as recorded (the tolerances hold beyond this process's arithmetic)."""
    from fracmon_msgs.msg import DamageAlert, OrderEstimate
    from rclpy.serialization import deserialize_message

    out = tmp_path / "replay.json"
    proc = subprocess.run([PYTHON, __file__, str(BAG), str(out)],
                          env={**os.environ, **_other_arithmetic(),
                               "PYTHONPATH": str(Path(__file__).resolve().parents[1])},
                          capture_output=True,
                          text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = json.loads(out.read_text(encoding="utf-8"))
    _assert_same_replay(
        [deserialize_message(bytes.fromhex(h), OrderEstimate) for h in data["estimates"]],
        [deserialize_message(bytes.fromhex(h), DamageAlert) for h in data["alerts"]], replay)


def test_fresh_identifier_replays_the_bag(replay, spawn, ros_env, monkeypatch):
    """The bag's plan and response messages into a new identifier process: every estimate and
    alert the same as recorded.

    Fed in lock step — each response block once the estimates of the windows completed before
    it (known from the recording) are out — because the identifier fits only the newest window
    and skips the ones that went stale while it fitted (``skipped_windows``): a replay faster
    than its fits tests that liveness rule (``test_identifier_liveness.py``), not the results.
    """
    import rclpy
    from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate, SampleBlock
    from rclpy.serialization import deserialize_message

    from fracmon_ros.bagio import BagReader
    from fracmon_ros.ros.topics import BLOCK_QOS, PLAN_QOS, RESULT_QOS

    maker = _maker()
    plans, blocks = [], []
    with BagReader(BAG) as reader:
        for topic, _log_ns, data in reader.messages({maker.PLAN_TOPIC, maker.RESPONSE_TOPIC}):
            if topic.name == maker.PLAN_TOPIC:
                plans.append(deserialize_message(data, ExcitationPlan))
            else:
                blocks.append(deserialize_message(data, SampleBlock))
    ends = [e.window_end_index for e in replay.recorded_estimates]
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(key, ros_env[key])
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("replay_feeder", namespace=NS, context=ctx)
        estimates: list = []
        alerts: list = []
        node.create_subscription(OrderEstimate, "order_estimate", estimates.append, RESULT_QOS)
        node.create_subscription(DamageAlert, "damage_alert", alerts.append, RESULT_QOS)
        plan_pub = node.create_publisher(ExcitationPlan, "excitation/plan", PLAN_QOS)
        block_pub = node.create_publisher(SampleBlock, "response", BLOCK_QOS)
        executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        identifier = spawn([IDENTIFIER, "--ros-args", "--params-file",
                            DATA / "coverage_small.yaml", "-r", f"__ns:={NS}"],
                           env={"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
                           name="identifier")

        def spin_until(predicate, what: str, limit: float = 60.0) -> None:
            deadline = time.monotonic() + limit
            while not predicate():
                assert identifier.popen.poll() is None, identifier.describe()
                assert time.monotonic() < deadline, f"no {what}:\n{identifier.describe()}"
                executor.spin_once(timeout_sec=0.02)

        spin_until(lambda: block_pub.get_subscription_count() > 0
                   and plan_pub.get_subscription_count() > 0
                   and node.count_publishers(f"{NS}/order_estimate") > 0
                   and node.count_publishers(f"{NS}/damage_alert") > 0, "identifier matched")
        for plan in plans:
            plan_pub.publish(plan)
        for block in blocks:
            first = block.first_sample_index
            due = sum(1 for end in ends if end < first)
            spin_until(lambda due=due: len(estimates) >= due, f"{due} estimates")
            block_pub.publish(block)
        spin_until(lambda: len(estimates) >= len(ends)
                   and len(alerts) >= len(replay.recorded_alerts), "every estimate and alert")
        settle = time.monotonic() + 1.0  # nothing more comes
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    _assert_same_replay(estimates, alerts, replay)
    assert alerts[0].kind_name == "stiffness_loss"


def test_independent_mcap_reader_counts():
    """``mcap`` + ``mcap_ros2`` decode every message; counts per topic are metadata.yaml's."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    info = yaml.safe_load((BAG / "metadata.yaml").read_text(encoding="utf-8"))[
        "rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert info["storage_identifier"] == "mcap"
    files = [BAG / Path(name).name for name in info["relative_file_paths"]]
    assert files == [BAG / "coverage_small.mcap"]
    counts: Counter = Counter()
    types: dict[str, str] = {}
    with open(files[0], "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            types[channel.topic] = schema.name
            if channel.topic == f"{NS}/order_estimate":
                assert math.isfinite(decoded.cost_j) and len(decoded.orders) > 0
    assert dict(counts) == listed
    assert sum(counts.values()) == info["message_count"]
    for topic in (f"{NS}/excitation/plan", f"{NS}/excitation/force", f"{NS}/response",
                  f"{NS}/order_estimate", f"{NS}/damage_alert", "/diagnostics"):
        assert counts[topic] > 0, topic
    assert types[f"{NS}/response"] == "fracmon_msgs/msg/SampleBlock"
    assert types[f"{NS}/order_estimate"] == "fracmon_msgs/msg/OrderEstimate"


if __name__ == "__main__":  # child process of test_..._in_other_arithmetic
    _replay_to_json(Path(sys.argv[1]), Path(sys.argv[2]))
