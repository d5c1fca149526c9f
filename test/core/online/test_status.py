"""The identifier's /diagnostics rules (core/online/status.py), one test per rule."""

from collections import Counter
from types import SimpleNamespace

import numpy as np

from fracmon_ros.core.diagnosis.alerts import KIND_NAMES, KIND_STIFFNESS_LOSS, LEVEL_ERROR
from fracmon_ros.core.online.status import (
    LEVEL_STALE,
    MonitorSnapshot,
    NodeState,
    identifier_status,
)

NOW = 100.0
PLAN = SimpleNamespace(frequencies=np.array([0.1, 1.0, 10.0]))
BASELINE = SimpleNamespace(dominant_order=0.5, mean_order=0.52)
LAST = SimpleNamespace(
    fit=SimpleNamespace(dominant_order=0.5, mean_order=0.51, J=0.01,
                        frequencies=PLAN.frequencies, dominant_orders=[0.5]),
    sample_time=12.0, confidence=None, shift=None, band=None)


def _node(arrival=NOW - 0.1, valid=NOW - 0.1, queued=0, **kw) -> NodeState:
    base = dict(last_arrival=arrival, last_valid=valid, queued=queued, stale_after=5.0,
                dropped=0, fit_seconds=0.0, other_publishers=0,
                estimate_topic="/f/order_estimate")
    return NodeState(**(base | kw))


def _snap(**kw) -> MonitorSnapshot:
    base = dict(counters=Counter(), lines=PLAN.frequencies, learned=1, to_learn=3)
    return MonitorSnapshot(**(base | kw))


def test_stale_before_the_plan():
    report = identifier_status(_snap(lines=None), _node(arrival=None, valid=None), NOW)
    assert (report.level, report.message) == (LEVEL_STALE, "no excitation plan yet")


def test_stale_without_a_plan_waits_for_blocks_not_for_a_plan():
    report = identifier_status(_snap(lines=None, unplanned=True),
                               _node(arrival=None, valid=None), NOW)
    assert (report.level, report.message) == (LEVEL_STALE, "no response blocks yet")


def test_stale_before_the_first_block():
    report = identifier_status(_snap(), _node(arrival=None, valid=None), NOW)
    assert (report.level, report.message) == (LEVEL_STALE, "no response blocks yet")


def test_stale_when_blocks_stop_arriving_even_with_a_backlog():
    report = identifier_status(_snap(), _node(arrival=NOW - 7.0, queued=3), NOW)
    assert report.level == LEVEL_STALE
    assert report.message == "no response block received for 7.0 s (3 still queued)"


def test_stale_when_only_invalid_blocks_arrive_and_the_queue_is_empty():
    report = identifier_status(_snap(), _node(valid=None), NOW)
    assert (report.level, report.message) == (LEVEL_STALE, "no valid response block yet")
    report = identifier_status(_snap(), _node(valid=NOW - 6.0), NOW)
    assert report.message == "no valid response block for 6.0 s"


def test_a_backlog_that_keeps_arriving_is_live():
    report = identifier_status(_snap(), _node(valid=None, queued=10), NOW)
    assert report.level == 0 and report.message == "learning baseline (1/3 estimates)"


def test_an_active_alert_is_the_status():
    alert = SimpleNamespace(level=LEVEL_ERROR, kind=KIND_STIFFNESS_LOSS, message="damage")
    report = identifier_status(_snap(alert=alert, active=True, baseline=BASELINE, last=LAST),
                               _node(), NOW)
    assert (report.level, report.message) == (LEVEL_ERROR, "damage")
    assert report.values["kind"] == KIND_NAMES[KIND_STIFFNESS_LOSS]
    cleared = identifier_status(_snap(alert=alert, active=False, baseline=BASELINE, last=LAST),
                                _node(), NOW)
    assert cleared.level == 0


def test_ok_texts_learning_monitoring_and_the_order():
    assert identifier_status(_snap(), _node(), NOW).message == \
        "learning baseline (1/3 estimates)"
    assert identifier_status(_snap(baseline=BASELINE), _node(), NOW).message == "monitoring"
    report = identifier_status(_snap(baseline=BASELINE, last=LAST), _node(), NOW)
    assert (report.level, report.message) == (0, "dominant order 0.5 (baseline 0.5)")
    assert report.values["order"] == 0.5 and report.values["baseline_order"] == 0.5


def test_new_problems_since_the_previous_report_warn_once():
    counters = Counter(rejected=2, rejected_non_finite=2, internal_errors=1)
    report = identifier_status(_snap(counters=counters), _node(dropped=4), NOW)
    assert report.level == 1
    assert report.message == ("learning baseline (1/3 estimates); 2 bad blocks skipped; "
                              "1 internal errors; 4 blocks dropped (overloaded)")
    again = identifier_status(_snap(counters=counters), _node(dropped=4,
                                                               reported=report.reported), NOW)
    assert again.level == 0
    assert again.values["rejected_non_finite"] == 2 and again.values["dropped_blocks"] == 4


def test_another_estimate_publisher_warns():
    report = identifier_status(_snap(), _node(other_publishers=1), NOW)
    assert report.level == 1 and report.values["other_estimate_publishers"] == 1
    assert report.message.endswith("1 other publisher(s) on /f/order_estimate (two identifiers "
                                   "in one namespace?)")


def test_fit_time_reported_as_wall_and_cpu_seconds():
    values = identifier_status(_snap(), _node(fit_seconds=3.0, fit_cpu_seconds=0.25),
                               NOW).values
    assert (values["fit_wall_s"], values["fit_cpu_s"]) == (3.0, 0.25)
