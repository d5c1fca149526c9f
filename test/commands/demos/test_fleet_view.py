"""The fleet view at 100 formations, from generated data (offline, a few seconds): the grid of
formations × time (worst first, order shift from baseline), its heat-map PNG, and
``fracmon fleet --bag … --out`` on a generated bag of 100 formations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fracmon_ros.core.fleet.summary import FormationTimeline, TimelineAlert, fleet_grid

PERIOD = 22.4  # a quarter of the demo's excitation period: one estimate each
TIMES = np.arange(180.0, 1800.0, PERIOD)


def fleet(n: int = 100) -> dict[str, FormationTimeline]:
    """n formations at order 1/2; every 9th switches to 2/3 at 600 + 10 k s (ERROR), every
    23rd to 1/3 at 900 s (WARN); formations 9·23 = 207 > 100, so no overlap."""
    out = {}
    for k in range(1, n + 1):
        tl = FormationTimeline()
        orders = np.full(TIMES.size, 0.5)
        if k % 9 == 0:
            orders[TIMES > 600 + 10 * k] = 2 / 3
            tl.add_alert(TimelineAlert(630.0 + 10 * k, 2, "stiffness_loss", False, 0), 0.5)
        if k % 23 == 0:
            orders[TIMES > 900] = 1 / 3
            tl.add_alert(TimelineAlert(925.0, 1, "damping_loss", False, 0), 0.5)
        for t, o in zip(TIMES, orders, strict=True):
            tl.add_estimate(float(t), float(o), o - 0.02, o + 0.02)
        out[f"f{k}"] = tl
    return out


def test_grid_worst_first_with_shifts_from_the_baseline():
    tls = fleet()
    grid = fleet_grid(tls, bins=100)
    errors = [f"f{k}" for k in range(9, 101, 9)]        # earliest detection first
    warns = [f"f{k}" for k in range(23, 101, 23)]
    assert list(grid.names[:11]) == errors and list(grid.names[11:15]) == warns
    healthy = [n for n in grid.names[15:]]
    assert healthy == sorted(healthy, key=lambda s: int(s[1:]))  # f2 before f10
    assert grid.shift.shape == (100, 100) and grid.edges[0] == 0.0
    assert grid.edges[-1] == pytest.approx(TIMES[-1])
    np.testing.assert_allclose(grid.baselines, 0.5)
    first_bin = np.searchsorted(grid.edges, TIMES[0], side="right") - 1
    assert np.all(np.isnan(grid.shift[:, :first_bin]))      # nothing before the first estimate
    # carried forward: no gap after the first estimate although bins (18 s) < estimates (22 s)
    assert np.all(np.isfinite(grid.shift[:, first_bin:]))
    np.testing.assert_allclose(grid.shift[15:, first_bin:], 0.0, atol=1e-12)
    f9 = grid.names.index("f9")
    assert grid.shift[f9, -1] == pytest.approx(1 / 6)
    assert grid.shift[grid.names.index("f23"), -1] == pytest.approx(-1 / 6)
    assert grid.alerts[f9] == ((720.0, 2, "stiffness_loss"),)
    assert grid.alerts[-1] == ()


def test_grid_takes_the_last_estimate_of_a_bin_and_baseline_from_first_estimates():
    tl = FormationTimeline()
    for t, o in ((0.0, 0.5), (1.0, 0.5), (2.0, 0.5), (5.0, 0.6), (5.5, 0.7), (9.9, 0.7)):
        tl.add_estimate(t, o, math.nan, math.nan)
    grid = fleet_grid({"a": tl, "b": FormationTimeline()}, bins=2)
    assert grid.names == ("a", "b")
    np.testing.assert_allclose(grid.shift[0], [0.0, 0.2])   # bin [4.95, 9.9]: last is 0.7
    assert np.all(np.isnan(grid.shift[1])) and math.isnan(grid.baselines[1])


def test_heatmap_png_for_100_formations(tmp_path):
    from matplotlib.image import imread

    from fracmon_ros.figures.fleet import plot_fleet

    out = plot_fleet(fleet(), tmp_path / "fleet.png")
    image = imread(out)
    # one figure of bounded size, not a 100-panel stack (that was 1.2 + 2 × 100 in high)
    assert image.shape[0] <= 14 * 120 + 1 and image.shape[1] == 11 * 120
    two = plot_fleet(dict(list(fleet().items())[:2]), tmp_path / "two.png")
    assert imread(two).shape[0] == int((1.2 + 2.0 * 2) * 120)   # few: the panel stack


@pytest.mark.slow  # a CLI process that imports matplotlib and rclpy (~5 s idle)
def test_fleet_bag_with_100_formations(run, tmp_path):
    """``fracmon fleet --bag --out`` on a generated bag: 100 formations' estimates and
    alerts (real CDR messages in an MCAP bag, written by the project's BagWriter)."""
    from fracmon_msgs.msg import DamageAlert, OrderEstimate
    from rclpy.serialization import serialize_message

    from fracmon_ros.bagio import BagWriter, TypeDefinitions

    types = TypeDefinitions()
    bag = BagWriter(tmp_path / "fleet")
    bag.open()
    for name, tl in fleet().items():
        est = bag.add_topic(f"/{name}/order_estimate", types.definition(
            "fracmon_msgs/msg/OrderEstimate"), typename="fracmon_msgs/msg/OrderEstimate")
        for i, (t, o) in enumerate(zip(tl.times, tl.orders, strict=True)):
            m = OrderEstimate()
            m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round(t % 1 * 1e9))
            m.dominant_order = o
            m.dominant_order_ci_low, m.dominant_order_ci_high = o - 0.02, o + 0.02
            bag.write(est, i, serialize_message(m))
        if tl.alerts:
            alerts = bag.add_topic(f"/{name}/damage_alert", types.definition(
                "fracmon_msgs/msg/DamageAlert"), typename="fracmon_msgs/msg/DamageAlert")
            for a in tl.alerts:
                m = DamageAlert()
                m.level, m.kind_name, m.detection_sample_time = a.level, a.kind, a.time
                m.baseline_order = 0.5
                bag.write(alerts, 10**6, serialize_message(m))
    bag.close()
    import sys

    out = tmp_path / "fleet.png"
    done = run([sys.executable, "-m", "fracmon_ros.cli", "fleet", "--bag",
                str(tmp_path / "fleet"), "--out", str(out)])
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 101 and lines[-1] == f"wrote {out}"
    assert "f9: 73 estimates (last order 0.6667), 1 alert(s), 1 alert message(s)" in lines
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_live_table_fits_a_terminal():
    from fracmon_ros.commands.demos.fleet import format_table

    rows = [{"formation": f"f{k}", "level": "ERROR" if k < 3 else "OK", "message": "m"}
            for k in range(1, 101)]
    text = format_table({"level": "ERROR", "message": "100 formations"}, rows, max_rows=10)
    lines = text.splitlines()
    assert len(lines) == 1 + 1 + 10  # fleet line, header, 9 formations + the rest in one
    assert lines[2].startswith("f1 ") and lines[10].startswith("f9 ")
    assert lines[-1] == ("… 91 more (91 OK): f10, f11, f12, f13, f14, f15, f16, f17, f18, "
                         "f19, f20, f21, … f100")
    assert len(format_table({}, rows).splitlines()) == 102   # piped / --once: every line
