"""Fleet health from /diagnostics statuses (core/fleet/summary.py): merge and per-formation
rules."""

import math
import random

from fracmon_ros.core.fleet.summary import (
    SEVERITY,
    StatusRecord,
    fleet_summary,
    merge,
    parse_name,
)

OK, WARN, ERROR, STALE = 0, 1, 2, 3
NOW = 100.0
AFTER = 5.0
NODES = ("identifier", "network_sim", "sweep_excitation")


def rec(formation: str, node: str, level: int = OK, message: str = "fine", stamp: float = 99.0,
        received: float = 99.0, **values: str) -> StatusRecord:
    what = "fractional order" if node == "identifier" else node
    return StatusRecord(f"/{formation}/{node}: {what}", level, message, stamp, received,
                        values, hardware_id=f"{formation}-net")


def healthy(formation: str, **kw) -> list[StatusRecord]:
    return [rec(formation, "identifier", order="0.5", baseline_order="0.5", **kw),
            *(rec(formation, n, **kw) for n in NODES[1:])]


def summary(records, alerts=None):
    latest, ignored = merge({}, records, AFTER)
    return fleet_summary(latest, NOW, AFTER, alerts), ignored


def test_parse_name():
    assert parse_name("/coverage/identifier: fractional order") == (
        "coverage", "identifier", "fractional order")
    assert parse_name("/site/a/identifier: fractional order")[0] == "site/a"
    assert parse_name("/recorder: bag") == ("", "recorder", "bag")
    assert parse_name("talker: Frequency") == ("", "talker", "Frequency")
    for bad in ("/f1/identifier", "", "/f1/identifier:x", "/f1//x: y", "/f-1/x: y", None, 3):
        assert parse_name(bad) is None


def test_one_healthy_formation():
    s, ignored = summary(healthy("f1"), {"f1": 0})
    assert ignored == 0 and s.level == OK and s.message == "1 formation: 1 OK"
    (f1,) = s.formations
    assert (f1.formation, f1.level_name, f1.order, f1.baseline, f1.alerts, f1.nodes) == (
        "f1", "OK", 0.5, 0.5, 0, 3)
    assert f1.hardware_id == "f1-net" and math.isclose(f1.age, 1.0)
    assert f1.message == "identifier: fine" and f1.worst_node == "identifier"


def test_many_formations_worst_first_then_natural_name_order():
    records = [r for i in range(1, 13) for r in healthy(f"f{i}")]
    records += [rec("f10", "identifier", ERROR, "damage detected", order="0.667",
                    baseline_order="0.5"),
                rec("f3", "network_sim", WARN, "slow"),
                rec("f7", "sweep_excitation", STALE, "excitation finished")]
    s, _ = summary(records, {"f10": 2})
    order = [f.formation for f in s.formations]
    assert order[:3] == ["f10", "f7", "f3"]
    assert order[3:] == ["f1", "f2", "f4", "f5", "f6", "f8", "f9", "f11", "f12"]
    assert s.level == ERROR and s.message == "12 formations: 1 ERROR, 1 STALE, 1 WARN, 9 OK"
    f10 = s.formations[0]
    assert f10.message == "identifier: damage detected" and f10.worst_node == "identifier"
    assert (f10.order, f10.baseline, f10.alerts) == (0.667, 0.5, 2)
    assert s.formations[1].message == "sweep_excitation: excitation finished"


def test_reordered_and_duplicated_statuses_change_nothing():
    base = [r for f in ("a", "b", "c") for r in healthy(f)]
    newer = rec("b", "identifier", ERROR, "damage", stamp=99.5, received=99.6, order="0.6")
    older = rec("b", "identifier", OK, "old", stamp=98.0, received=99.8, order="0.5")
    reference, _ = summary(base + [newer])
    for seed in range(5):
        shuffled = base + [newer, older, newer] + base
        random.Random(seed).shuffle(shuffled)
        s, ignored = summary(shuffled)
        assert ignored == 0
        b = s.formations[0]
        assert (b.formation, b.level, b.message, b.order) == ("b", ERROR, "identifier: damage",
                                                              0.6)
        assert [f.formation for f in s.formations] == [f.formation for f in
                                                       reference.formations]


def test_a_restarted_clock_is_still_heard():
    """An earlier stamp replaces a record that is no longer fresh (the node restarted)."""
    latest, _ = merge({}, [rec("f1", "identifier", OK, "old", stamp=1000.0, received=80.0)],
                      AFTER)
    latest, _ = merge(latest, [rec("f1", "identifier", WARN, "new", stamp=3.0, received=99.0)],
                      AFTER)
    assert fleet_summary(latest, NOW, AFTER).formations[0].message == "identifier: new"


def test_garbage_is_ignored_and_counted():
    garbage = [StatusRecord("no namespace or colon", OK, "", 99.0, 99.0),
               StatusRecord("/f1/identifier: x", 7, "bad level", 99.0, 99.0),
               StatusRecord("/f1/identifier: x", OK, "", math.nan, 99.0),
               "not a record", None]
    s, ignored = summary(healthy("f1") + garbage)
    assert ignored == 5 and s.level == OK and s.formations[0].nodes == 3


def test_unparsable_order_is_nan():
    s, _ = summary([rec("f1", "identifier", order="garbage")])
    assert math.isnan(s.formations[0].order) and math.isnan(s.formations[0].baseline)


def test_global_nodes_belong_to_no_formation():
    s, _ = summary([StatusRecord("/recorder: bag", WARN, "lost", 99.0, 99.0)])
    assert s.formations == () and s.level == STALE and s.message == "no formation reports"


def test_a_formation_that_stops_reporting_goes_stale():
    records = healthy("f1") + healthy("f2", stamp=90.0, received=90.0)
    s, _ = summary(records)
    f2 = s.formations[0]
    assert (f2.formation, f2.level_name) == ("f2", "STALE")
    assert f2.message == "no status from any node for 10.0 s" and f2.worst_node == ""
    assert math.isclose(f2.age, 10.0)
    assert f2.order == 0.5  # the last known order is kept
    assert s.formations[1].level == OK and s.level == STALE


def test_one_silent_node_is_stale_within_a_live_formation():
    records = healthy("f1")[:2] + [rec("f1", "sweep_excitation", stamp=80.0, received=80.0)]
    (f1,) = summary(records)[0].formations
    assert f1.level == STALE and f1.message == "sweep_excitation: no status for 20.0 s"


def test_error_outranks_stale_and_several_at_the_worst_level_are_counted():
    records = [rec("f1", "identifier", ERROR, "damage"), rec("f1", "network_sim", ERROR, "x"),
               rec("f1", "sweep_excitation", STALE, "finished")]
    (f1,) = summary(records)[0].formations
    assert f1.level == ERROR and f1.message == "identifier: damage (+1 more ERROR)"
    assert sorted(SEVERITY, key=SEVERITY.get) == [OK, WARN, STALE, ERROR]
