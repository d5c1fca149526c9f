"""One formation's schedule in ``fracmon demo`` (fracmon_ros.commands.demos.demo_formation), driven
with messages by hand: the verdicts ok, missed, false alarm, wrong kind and failed, and the
detection delay, without starting anything."""

from __future__ import annotations

import pytest
from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters

from fracmon_ros.commands.demos.demo_formation import MISS_ESTIMATES, SILENT_WARNING, FormationRun
from fracmon_ros.commands.demos.formations import plan_formation

PERIOD = 100.0
NETWORK = {"/**": {"ros__parameters": {"network": "tree", "layers": 7}}}


class FakeNode:
    """Takes the subscriptions' callbacks, so the test can call them."""

    def __init__(self) -> None:
        self.callbacks: dict = {}

    def create_subscription(self, _type, topic, callback, _qos):
        self.callbacks[topic] = callback


class FakeFuture:
    def __init__(self, result) -> None:
        self._result = result

    def done(self) -> bool:
        return True

    def result(self):
        return self._result


class FakeClient:
    """``network_sim``'s parameter service: accepts (or refuses with ``reason``)."""

    def __init__(self, reason: str | None = None) -> None:
        self.reason = reason
        self.requests: list = []

    def services_are_ready(self) -> bool:
        return True

    def set_parameters(self, parameters):
        self.requests.append(parameters)
        ok = self.reason is None
        return FakeFuture(SetParameters.Response(results=[SetParametersResult(
            successful=ok, reason=self.reason or "")]))


def _stamped(msg, t: float):
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
    return msg


def estimate(t: float, order: float = 0.5) -> OrderEstimate:
    return _stamped(OrderEstimate(dominant_order=order), t)


def alert(t: float, kind: str = "stiffness_loss", preliminary: bool = False, alert_id: int = 1,
          update_of: int = 0) -> DamageAlert:
    return _stamped(DamageAlert(level=2, kind_name=kind, current_order=2 / 3,
                                preliminary=preliminary, alert_id=alert_id,
                                update_of=update_of), t)


class Formation:
    """A FormationRun on a fake node, fed and stepped by the test."""

    def __init__(self, damage=("spring:1:1=0.1",), expect="stiffness_loss", reason=None,
                 identifier=None, **schedule) -> None:
        data = {**NETWORK, "/f1/fracmon_demo": {"ros__parameters": schedule},
                "/f1/identifier": {"ros__parameters": identifier or {}}}
        plan = plan_formation(data, "/f1", damage=damage, expect=expect if damage else "none")
        self.node, self.client, self.lines = FakeNode(), FakeClient(reason), []
        self.run = FormationRun(self.node, plan, self.lines.append, verbose=False,
                                catch_up=20.0, client=self.client)
        self.now = 0.0
        self.node.callbacks["excitation/plan"](ExcitationPlan(period=PERIOD))

    def feed(self, msg, dt: float = 0.1) -> None:
        topic = "order_estimate" if isinstance(msg, OrderEstimate) else "damage_alert"
        self.node.callbacks[topic](msg)
        self.step(dt)

    def step(self, dt: float = 0.1) -> None:
        self.now += dt
        self.run.step(self.now)

    def status(self, name: str, **values) -> None:
        self.run.on_status(name, {k: str(v) for k, v in values.items()})

    def baseline(self) -> None:
        for t in (150.0, 175.0, 200.0):
            self.feed(estimate(t))

    def inject(self, applied_at: float = 205.0) -> None:
        self.baseline()
        self.status("identifier: fractional order", lag_sample_s=10.0)
        self.step()
        assert self.run.phase == "alert", self.run.phase
        self.status("network_sim: simulation", damage="spring:1:1=0.1",
                    damage_applied_at=applied_at)


def test_detection_with_its_update_is_ok_and_timed():
    f = Formation()
    f.baseline()
    assert f.run.phase == "catch_up" and not f.client.requests  # lag not known yet
    f.inject()
    (request,) = f.client.requests
    assert request[0].name == "damage" and request[0].value == ["spring:1:1=0.1"]
    f.feed(estimate(225.0))
    f.feed(alert(260.0, preliminary=True, alert_id=7))
    assert f.run.phase == "update"  # waits for the localisation update
    f.feed(alert(300.0, update_of=7))
    assert f.run.outcome == "ok"
    s = f.run.summary()
    assert s["detection_delay_s"] == pytest.approx(55.0)
    assert s["detection_delay_periods"] == pytest.approx(0.55)
    assert s["injected_at"] == 205.0 and s["baseline_order"] == pytest.approx(0.5)
    assert [a["update"] for a in s["alerts"]] == [False, True]
    assert s["identifier_lag_at_injection_s"] == 10.0


def test_with_baseline_settle_the_baseline_is_the_one_its_status_reports():
    """An identifier that may drop its first estimates (``baseline_settle``) has its baseline
    when its status gives ``baseline_order``, not after ``baseline_estimates`` estimates."""
    f = Formation(inject_after_periods=1.0, identifier={"baseline_settle": 3})
    f.baseline()
    assert f.run.phase == "baseline" and f.run.baseline_order is None
    f.feed(estimate(225.0, order=2 / 3))
    f.status("identifier: fractional order", baseline_order=0.5)
    f.step()
    assert f.run.phase == "hold" and f.run.baseline_order == pytest.approx(0.5)
    assert f.run.baseline_time == pytest.approx(225.0)


def test_alert_before_the_injection_is_a_false_alarm():
    f = Formation(inject_after_periods=1.0)
    f.baseline()
    assert f.run.phase == "hold"
    f.feed(estimate(250.0))
    f.feed(alert(250.0))
    assert f.run.outcome == "false alarm" and not f.client.requests


def test_no_alert_after_enough_estimates_wholly_after_the_injection_is_missed():
    f = Formation()
    f.inject(applied_at=205.0)
    # windows ending before 205 + one period straddle the change: they do not count
    for t in (225.0, 250.0, 275.0, 300.0):
        f.feed(estimate(t))
    for k in range(MISS_ESTIMATES):
        assert not f.run.done, k
        f.feed(estimate(305.0 + 25.0 * k))
    assert f.run.outcome == "missed"


def test_alert_of_another_kind_is_wrong():
    f = Formation()
    f.inject()
    f.feed(alert(260.0, kind="damping_loss"))
    assert f.run.outcome == "wrong kind: damping_loss, expected stiffness_loss"
    g = Formation(expect="alert")
    g.inject()
    g.feed(alert(260.0, kind="damping_loss"))
    assert g.run.outcome == "ok"


def test_healthy_formation_watched_in_silence():
    f = Formation(damage=(), watch_periods=2.0)
    f.baseline()
    assert f.run.phase == "silence"
    f.feed(estimate(399.0))
    assert not f.run.done
    f.feed(estimate(400.0))
    assert f.run.outcome == "ok" and not f.client.requests
    g = Formation(damage=())
    g.baseline()
    g.feed(alert(230.0))
    assert g.run.outcome == "false alarm"
    # an alert after the watch, while other formations still run, is one too
    f.feed(alert(450.0))
    assert f.run.outcome == "false alarm"


def test_refused_damage_and_time_out_fail_with_the_reason():
    f = Formation(reason="damage spring:1:1: the simulator cannot apply it")
    f.baseline()
    f.status("identifier: fractional order", lag_sample_s=10.0)
    f.step()
    assert f.run.outcome == ("failed: network_sim refused damage spring:1:1=0.1: damage "
                             "spring:1:1: the simulator cannot apply it")
    g = Formation()
    g.feed(estimate(150.0))
    g.run.timed_out(60.0)
    assert g.run.outcome.startswith("failed: no baseline within 60 s (1 of 3 estimates")
    h = Formation()
    h.inject()
    h.feed(estimate(310.0))
    h.run.timed_out(60.0)
    assert h.run.outcome == (f"failed: out of time after 60 s with 1 of {MISS_ESTIMATES} "
                             "estimates after the injection and no alert yet (the identifier "
                             "is behind)")


def test_formation_without_estimates_is_pointed_out_once():
    f = Formation()
    f.node.callbacks["excitation/plan"](ExcitationPlan(period=float("nan")))
    f.step(0.0)
    f.step(SILENT_WARNING - 1.0)
    assert not f.lines
    f.step(2.0)
    f.step(10.0)
    assert f.lines == [f"no estimate after {SILENT_WARNING:.0f} s: no excitation plan yet: is "
                       "its sweep_excitation still waiting for subscribers?"]


def test_identifier_behind_delays_the_injection_at_most_catch_up():
    f = Formation()
    f.baseline()
    f.status("identifier: fractional order", lag_sample_s=5 * PERIOD)
    f.step(5.0)
    assert not f.client.requests
    f.step(20.0)
    assert len(f.client.requests) == 1
    assert any("injecting anyway" in line for line in f.lines)
