"""The identifier online on the other kinds of excitation (real processes).

sweep_excitation with ``kind: stepped_sine`` (whole-sweep windows of a published plan) or
``kind: random`` (no plan published, identifier in ``excitation: unplanned``) drives
network_sim; the identifier measures on the kind's windows and gives the healthy order 1/2.  A
chirp plan takes the stepped sine's path online (the same sweep windows; its message round trip
is test/ros/test_plan_from_msg.py); every kind's alert and delay are checked offline on the
node's code path in test/core/online/test_windows.py and benchmarked in bench_excitation.
"""

from __future__ import annotations

from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from test_graph_integration import node_cmd, observer  # noqa: E402, F401

from fracmon_ros.commands.demos.processes import write_overrides  # noqa: E402

KINDS = {
    # 7 lines 0.4 decade apart, 2 measured + 1 settling periods each: a 198 s sweep
    "stepped_sine": ({"kind": "stepped_sine", "n_lines": 7, "dwell_periods": 2.0,
                      "settle_periods": 1.0, "amplitudes": "flat"},
                     {"discard_periods": 0.0}),
    "random": ({"kind": "random", "seed": 3},
               {"excitation": "unplanned", "unplanned_band_low": 0.158,
                "unplanned_band_high": 39.9}),
}


@pytest.mark.parametrize("kind", list(KINDS))
def test_identifier_measures_each_kind(spawn, observer, tmp_path, kind):  # noqa: F811
    sweep, ident = KINDS[kind]
    overrides = write_overrides(tmp_path / "kind.yaml", {
        "sweep_excitation": {**sweep, "real_time_factor": 100.0, "min_response_subscribers": 1},
        "identifier": {**ident, "auto_band": False, "bootstrap_samples": 0,
                       "stale_timeout": 5.0}})
    ns = f"/kind_{kind}"
    obs = observer(ns)
    procs = [spawn(node_cmd(name, ns, Path(overrides)), name=name)
             for name in ("identifier", "network_sim", "sweep_excitation")]
    obs.spin_until(lambda: len(obs.estimates) >= 3, 90, f"three {kind} estimates", procs)
    assert [e.dominant_order for e in obs.estimates[:3]] == pytest.approx([0.5] * 3)
    values = obs.values("identifier: fractional order")
    assert int(values.get("rejected_plans", 0)) == 0
    est = obs.estimates[0]
    if kind == "random":
        assert 20 <= len(est.frequencies) <= 26  # 10 per decade, coherent, inside the band
        assert 0.158 <= min(est.frequencies) and max(est.frequencies) <= 39.9
    assert all(p.popen.poll() is None for p in procs)
