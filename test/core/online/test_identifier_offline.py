"""The identifier's logic on arrays: OrderMonitor, exactly what the node calls per block."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TREE, blocks_of, tree_plan, tree_response

from fracmon_ros.core.diagnosis.baseline import Baseline
from fracmon_ros.core.diagnosis.detection import model_signatures
from fracmon_ros.core.measurement.excitation import design_multisine
from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance
from fracmon_ros.core.networks.tree import tree_network
from fracmon_ros.core.online.monitor import Block, MonitorConfig, OrderMonitor
from fracmon_ros.core.simulation.simulator import NetworkSimulator

TARGETS = 10 ** (np.arange(25) / 10 - 0.8)
DT = 0.01
BLOCK = 500
INJECT_PERIODS = 3.0
"""Damage injected after the baseline (windows ending at 2, 2.25 and 2.5 periods) and one
more healthy estimate."""


def fast(**kw) -> MonitorConfig:
    """No bootstrap, no automatic band (the block-handling tests need only the fit)."""
    return MonitorConfig.of(bootstrap_samples=0, auto_band=False, **kw)


@pytest.fixture(scope="module")
def plan():
    return tree_plan(TARGETS, DT)


@pytest.fixture(scope="module")
def healthy_run(plan):
    """Force and displacement of the healthy tree over 5.5 periods, and a damaged continuation
    (spring:1:1 = 0.1 from sample 3 periods on, on a block boundary)."""
    n = plan.samples_per_period
    total = (int(5.5 * n) // BLOCK) * BLOCK
    inject = (int(INJECT_PERIODS * n) // BLOCK) * BLOCK
    force, healthy = tree_response(plan, total)
    _, damaged = tree_response(plan, total, ["spring:1:1=0.1"], inject)
    return force, healthy, damaged, inject


def _blocks(force, disp, start=0, stop=None, source="network_sim"):
    return iter(blocks_of(force, disp, DT, BLOCK, start, stop, source))


def _run(monitor, blocks):
    estimates, alerts, rejected = [], [], []
    for block in blocks:
        out = monitor.push(block)
        estimates += out.estimates
        alerts += out.alerts
        if out.rejected:
            rejected.append(out.rejected)
    return estimates, alerts, rejected


@pytest.mark.slow
def test_healthy_baseline_and_spring_alert(plan, healthy_run):
    force, _, damaged, inject = healthy_run
    # 20 replicates keep the test fast (the node's default is 100)
    monitor = OrderMonitor(MonitorConfig.of(network="tree7", network_spec=TREE,
                                         bootstrap_samples=20))
    assert monitor.set_plan(plan, plan_id=1)
    assert not monitor.set_plan(plan, plan_id=1)  # same plan again: no restart
    estimates, alerts, rejected = _run(monitor, _blocks(force, damaged))
    assert not rejected
    n = plan.samples_per_period
    # first window after one period of transient, then every quarter period
    assert estimates[0].window_start_index == n
    assert estimates[0].window_end_index == 2 * n - 1
    assert np.diff([e.window_end_index for e in estimates]).max() <= n // 4 + 1
    healthy = [e for e in estimates if e.window_end_index < inject]
    assert len(healthy) >= 4
    for e in healthy:
        assert e.fit.dominant_order == pytest.approx(0.5)
        assert e.fit.J == pytest.approx(0.3951, abs=0.01)
        # bootstrap intervals (noise-free data: the noise floor sets their width)
        ci = e.confidence
        assert ci.dominant_ci == (0.5, 0.5)
        assert ci.mean_ci[0] < e.fit.mean_order < ci.mean_ci[1] < ci.mean_ci[0] + 0.005
        assert ci.continuous_ci[0] < ci.continuous_order < ci.continuous_ci[1]
        assert ci.continuous_order == pytest.approx(0.52, abs=0.01)
        # the order spectrum: about 1/2 inside the band, by phase and by slope
        mid = slice(5, 20)
        assert np.all(np.abs(e.spectrum.phase_order[mid] - 0.5) < 0.1)
        assert np.all(np.abs(e.spectrum.slope_order[mid] - 0.5) < 0.1)
    assert all(not e.shift.shifted for e in healthy if e.shift is not None)
    assert monitor.baseline.dominant_order == pytest.approx(0.5)
    assert monitor.baseline.confidence["mean_order"] == pytest.approx(0.498, abs=0.005)
    # the automatic band: chosen once, inside the excited lines, reported with every estimate
    band = monitor.band
    assert band is not None and all(e.band is band for e in estimates)
    assert plan.frequencies.min() <= band.low < band.high <= plan.frequencies.max()
    assert band.fit.dominant_order == pytest.approx(0.5)
    assert "auto band" in estimates[0].model and "s^(1/2)" in estimates[0].model
    # the detection, then its update from the first window after the change
    assert [a.kind_name for a in alerts] == ["stiffness_loss", "stiffness_loss"]
    alert, update = alerts
    delay = alert.sample_time - inject * DT
    assert 0 < delay <= 2 * plan.period
    assert alert.current_order == pytest.approx(2 / 3)
    assert "spring:1:1" in alert.suspected_components[:3]
    assert len(alert.estimated_factors) == len(alert.likelihoods) == 3
    assert 0.1 <= dict(zip(alert.suspected_components, alert.estimated_factors,
                           strict=True))["spring:1:1"] < 0.5  # preliminary: a mixed window
    assert alert.preliminary and "uncertainty test" in alert.message
    assert (alert.alert_id, alert.update_of) == (1, 0)
    assert (update.alert_id, update.update_of) == (2, alert.alert_id) and not update.preliminary
    assert update.detection_sample_time == alert.detection_sample_time
    assert update.sample_time > alert.sample_time
    # each localised from its own window: the first straddles the change, the second is after it
    assert alert.localization_window[0] <= alert.detection_sample_time
    assert alert.localization_window[1] == alert.sample_time
    assert update.localization_window[0] > alert.detection_sample_time
    assert update.localization_window[1] == update.sample_time
    assert update.suspected_components[0] == "spring:1:1"
    assert update.estimated_factors[0] == pytest.approx(0.1, rel=0.05)
    assert update.likelihoods[0] > 0.9
    late = [e for e in estimates if e.window_start_index >= inject + n // 4]
    assert late and all(e.fit.dominant_order == pytest.approx(2 / 3) for e in late)
    assert all(e.shift.shifted for e in late)
    assert late[-1].fit.J == pytest.approx(1.3219, abs=0.02)


@pytest.mark.slow
def test_damper_alert_localised(plan, healthy_run):
    """The first damper at 10 %: a damping loss, localised to damper:1:1 (without bootstrap
    the threshold detector alone detects it; the localisation needs no intervals)."""
    force, _, _, inject = healthy_run
    _, damaged = tree_response(plan, force.size, ["damper:1:1=0.1"], inject)
    monitor = OrderMonitor(fast(network="tree7", network_spec=TREE))
    monitor.set_plan(plan, 1)
    estimates, alerts, _ = _run(monitor, _blocks(force, damaged))
    assert all(e.confidence is None for e in estimates)
    assert [a.kind_name for a in alerts] == ["damping_loss", "damping_loss"]
    alert, update = alerts
    assert 0 < alert.sample_time - inject * DT <= 2 * plan.period
    assert "damper:1:1" in alert.suspected_components[:3]
    assert update.suspected_components[0] == "damper:1:1"
    assert update.estimated_factors[0] == pytest.approx(0.1, rel=0.05)


@pytest.mark.slow
def test_bad_blocks_are_counted_and_skipped(plan, healthy_run):
    """NaN, inf, mismatched lengths, dt ≤ 0, backwards time, duplicates and a gap: the
    estimates stay those of the clean stream."""
    force, healthy, _, _ = healthy_run
    stop = 3 * plan.samples_per_period
    clean = OrderMonitor(fast())
    clean.set_plan(plan, 1)
    ref, _, _ = _run(clean, _blocks(force, healthy, stop=stop))

    def garbage():
        good = list(_blocks(force, healthy, stop=stop))
        gap_at = len(good) // 2
        for k, b in enumerate(good):
            if k == gap_at:
                continue  # lost block: gap
            yield b
            if k == 3:
                bad = b.displacement.copy()
                bad[7] = np.nan
                yield Block(b.first_index + BLOCK, DT, b.force, bad, 0, -1, "")
            if k == 4:
                bad = b.force.copy()
                bad[0] = np.inf
                yield Block(b.first_index + BLOCK, DT, bad, b.displacement, 0, -1, "")
            if k == 5:
                yield Block(b.first_index + BLOCK, DT, b.force, b.displacement[:-1], 0, -1, "")
            if k == 6:
                yield Block(b.first_index + BLOCK, 0.0, b.force, b.displacement, 0, -1, "")
                yield Block(b.first_index + BLOCK, -DT, b.force, b.displacement, 0, -1, "")
                yield Block(b.first_index + BLOCK, 2 * DT, b.force, b.displacement, 0, -1, "")
            if k == 7:
                yield b  # duplicate
            if k == 8:
                yield Block(b.first_index - 3 * BLOCK + 17, DT, b.force, b.displacement, 0, -1,
                            "")  # time going backwards

    monitor = OrderMonitor(fast())
    monitor.set_plan(plan, 1)
    estimates, _, rejected = _run(monitor, garbage())
    c = monitor.counters
    assert c["rejected_non_finite"] == 2
    assert c["rejected_length"] == 1
    assert c["rejected_sample_period"] == 3
    assert c["rejected_duplicate"] == 1
    assert c["rejected_backwards"] == 1
    assert c["gaps"] == 1 and c["lost_samples"] == BLOCK
    assert c["rejected"] == len(rejected) == 8
    # every estimate is one the clean stream also made (windows across the gap are dropped)
    ref_by_end = {e.window_end_index: e for e in ref}
    assert estimates and len(estimates) < len(ref)
    for e in estimates:
        r = ref_by_end[e.window_end_index]
        assert e.fit.dominant_order == r.fit.dominant_order
        assert e.fit.J == pytest.approx(r.fit.J, rel=1e-9)


def test_no_plan_and_late_join(plan, healthy_run):
    force, healthy, _, _ = healthy_run
    monitor = OrderMonitor(fast(early_blocks=2))
    blocks = _blocks(force, healthy)
    assert monitor.push(next(blocks)).deferred  # kept until the plan arrives
    assert monitor.push(next(blocks)).deferred
    assert monitor.push(next(blocks)).rejected == "no_plan"  # beyond early_blocks
    monitor.set_plan(plan, 7)
    assert [r.rejected for r in monitor.replay_early()] == [None, None]
    assert monitor.expected_index == 2 * BLOCK
    monitor = OrderMonitor(fast())
    monitor.set_plan(plan, 7)
    # joining mid-stream (a restarted identifier): windows stay on the plan's grid
    n = plan.samples_per_period
    start = (int(1.3 * n) // BLOCK) * BLOCK
    estimates, _, rejected = _run(monitor, _blocks(force, healthy, start=start,
                                                   stop=start + 2 * n))
    assert not rejected and estimates
    offsets = monitor.source.offsets
    assert all((e.window_start_index - off) % n == 0 and e.window_start_index >= start
               for e, off in ((e, min(offsets, key=lambda o: (e.window_start_index - o) % n))
                              for e in estimates))
    assert all(e.fit.dominant_order == pytest.approx(0.5) for e in estimates)


def test_producer_restart_discards_transient(plan, healthy_run):
    force, healthy, _, _ = healthy_run
    n = plan.samples_per_period
    monitor = OrderMonitor(fast())
    monitor.set_plan(plan, 1)
    _run(monitor, _blocks(force, healthy, stop=2 * n))
    restart = (2 * n // BLOCK + 1) * BLOCK
    # the simulator restarts at rest at `restart` (sequence from 0): a new transient
    sim = NetworkSimulator(tree_network(TREE), DT)
    disp = np.zeros_like(force)
    disp[restart:] = sim.step_block(force[restart:])
    # its samples continue the stream, so one lower sequence number alone could be a glitch;
    # the next block continuing the new sequence confirms the restart
    out = monitor.push(Block(restart, DT, force[restart:restart + BLOCK],
                             disp[restart:restart + BLOCK], 0, 0, "network_sim"))
    assert not out.events and monitor.counters["producer_restarts"] == 0
    blocks = (Block(b.first_index, DT, b.force, b.displacement, 0, b.sequence + 1,
                    "network_sim") for b in _blocks(force, disp, start=restart + BLOCK))
    out = monitor.push(next(blocks))
    assert out.events and "restarted" in out.events[0]
    assert monitor.counters["producer_restarts"] == 1
    estimates, _, _ = _run(monitor, blocks)
    assert estimates
    assert min(e.window_start_index for e in estimates) >= restart + BLOCK + n // 2
    assert all(e.fit.dominant_order == pytest.approx(0.5) for e in estimates)


def test_sample_clock_restart_resyncs(plan, healthy_run):
    force, healthy, _, _ = healthy_run
    monitor = OrderMonitor(fast(clock_restart_blocks=3))
    monitor.set_plan(plan, 1)
    _run(monitor, _blocks(force, healthy, stop=20 * BLOCK))
    # a restarted excitation with the same plan: indices from 0 again
    _, _, rejected = _run(monitor, _blocks(force, healthy, stop=3 * BLOCK, source=""))
    assert rejected == ["duplicate", "duplicate"]
    assert monitor.counters["clock_restarts"] == 1
    assert monitor.expected_index == 3 * BLOCK


def test_plan_change_keeps_matching_baseline(plan, tmp_path):
    from fracmon_ros.core.identification.uncertainty import OrderConfidence

    conf = OrderConfidence(0.9, "pooled", 60, 0.5, (0.5, 0.5), {0.5: 1.0}, 0.498,
                           (0.4978, 0.4982), 1e-4, 0.521, (0.5208, 0.5212), 1e-4)
    base = Baseline(0.5, 0.0, 0.5, 0.0, 0.4, np.sort(plan.frequencies),
                    np.zeros(plan.frequencies.size), np.zeros(plan.frequencies.size), 3,
                    confidence=conf.as_dict())
    path = tmp_path / "b.json"
    base.save(path)
    monitor = OrderMonitor(baseline=Baseline.load(path))
    monitor.set_plan(plan, 1)
    assert monitor.detector is not None
    # the pooled confidence travels with the file: the shift test works from a loaded baseline
    assert monitor.baseline_confidence.as_dict() == conf.as_dict()
    assert monitor.set_plan(plan, 2)  # restarted excitation: same lines, baseline kept
    assert monitor.baseline.count == 3
    other = design_multisine(TARGETS[:20], DT)
    with pytest.raises(ValueError, match="loaded baseline"):
        monitor.set_plan(other, 3)


@pytest.mark.slow
def test_ladder_signatures_name_spring_loss():
    """On the ladder a weaker first spring lowers the order: the sign table would call it a
    damping loss; the model signatures call it what it is."""
    spec = LadderSpec(1000, 100.0, 1.0)
    w = design_multisine(10 ** np.linspace(-2.4, 0.6, 16), 0.1).frequencies
    sigs = model_signatures(lambda x, d: ladder_compliance(spec.with_damage(d), x), w, "1")
    by_kind = {s.kind: s for s in sigs}
    assert by_kind[1].order_shift < 0 < by_kind[1].magnitude_shift_db  # stiffness loss
    from fracmon_ros.core.diagnosis.baseline import Estimate
    from fracmon_ros.core.diagnosis.detection import DamageDetector
    from fracmon_ros.core.identification.fit import fit_fractional_model

    est = [Estimate.from_fit(fit_fractional_model(w, ladder_compliance(
        spec.with_damage(d), w)), 0.0) for d in ([], ["spring:1=0.1"])]
    base = Baseline.from_estimates([est[0]])
    assert DamageDetector(base).assess(est[1]).kind_name == "damping_loss"
    assert DamageDetector(base, signatures=sigs).assess(est[1]).kind_name == "stiffness_loss"


# -- bounded lag, absurd data, sequence glitches ----------------------------------------------
@pytest.mark.slow
def test_skipping_stale_windows_keeps_the_detection(plan, healthy_run):
    """A consumer that falls behind ingests every block but estimates only the newest window:
    the skips are counted, each estimate says how many it follows, and the spring damage is
    still detected within two periods of its onset."""
    force, _, damaged, inject = healthy_run
    n = plan.samples_per_period
    monitor = OrderMonitor(fast(network="tree7"))
    monitor.set_plan(plan, 1)
    estimates, alerts = [], []
    blocks = list(_blocks(force, damaged))
    # the consumer is busy for ~0.4 period per estimate: it takes 7 blocks in at a time
    for k in range(0, len(blocks), 7):
        for block in blocks[k:k + 7]:
            assert monitor.ingest(block).rejected is None
        out = monitor.estimate(keep=1)
        estimates += out.estimates
        alerts += out.alerts
    skipped = monitor.counters["skipped_windows"]
    assert skipped > 0 and skipped == sum(e.skipped_before for e in estimates)
    assert monitor.queued_windows == 0
    # each estimate is of the newest window completed when it was made
    assert np.diff([e.window_end_index for e in estimates]).min() > 0
    first = next(a for a in alerts if a.level > 0)
    assert first.kind_name == "stiffness_loss"
    assert 0 < first.sample_time - inject * DT <= 2 * plan.period
    assert estimates[-1].fit.dominant_order == pytest.approx(2 / 3)
    assert estimates[0].window_end_index == 2 * n - 1 + (estimates[0].skipped_before * n) // 4


@pytest.mark.slow
def test_replay_of_a_run_that_skipped_gives_its_estimates(plan, healthy_run):
    """``estimate(ends=...)`` makes exactly the windows a live run made, with its results."""
    force, _, damaged, _ = healthy_run
    live = OrderMonitor(fast(network="tree7"))
    live.set_plan(plan, 1)
    recorded = []
    for k, block in enumerate(_blocks(force, damaged)):
        live.ingest(block)
        if k % 5 == 4:
            recorded += live.estimate(keep=1).estimates
    ends = {e.window_end_index for e in recorded}
    replay = OrderMonitor(fast(network="tree7"))
    replay.set_plan(plan, 1)
    again = []
    for block in _blocks(force, damaged):
        replay.ingest(block)
        again += replay.estimate(ends=ends).estimates
    assert [e.window_end_index for e in again] == [e.window_end_index for e in recorded]
    assert [e.fit.dominant_order for e in again] == [e.fit.dominant_order for e in recorded]
    assert [e.skipped_before for e in again] == [e.skipped_before for e in recorded]
    for a, b in zip(again, recorded, strict=True):
        # same computation on the same samples in one process: only the BLAS path may differ
        assert a.fit.J == pytest.approx(b.fit.J, rel=1e-9)


def test_absurd_blocks_are_rejected_not_estimated(plan, healthy_run):
    """One 1e300 displacement, one 10⁶ spike, one 10⁷-sample block: rejected and counted, no
    estimate or alert from them; the stream goes on (a gap) and stays healthy."""
    force, healthy, _, _ = healthy_run
    monitor = OrderMonitor(fast(network="tree7", max_block_samples=100_000))
    monitor.set_plan(plan, 1)
    blocks = list(_blocks(force, healthy))
    bad = {20: 1e300, 40: 1e6}
    estimates, alerts, rejected = [], [], []
    for k, b in enumerate(blocks):
        if k in bad:
            x = b.displacement.copy()
            x[7] = bad[k]
            b = Block(b.first_index, DT, b.force, x, b.stamp, b.sequence, b.source)
        out = monitor.push(b)
        estimates += out.estimates
        alerts += out.alerts
        if out.rejected:
            rejected.append((k, out.rejected, out.message))
        if k == 30:
            huge = monitor.push(Block(b.first_index + b.count, DT, np.zeros(200_000),
                                      np.zeros(200_000), 0, -1, ""))
            assert huge.rejected == "too_long" and "200000 samples" in huge.message
    assert [(k, r) for k, r, _ in rejected] == [(20, "implausible"), (40, "implausible")]
    assert "1e+300 beyond" in rejected[0][2] and "running level" in rejected[1][2]
    assert monitor.counters["rejected_implausible"] == 2
    assert monitor.counters["rejected_too_long"] == 1
    assert estimates and all(e.fit.dominant_order == pytest.approx(0.5) for e in estimates)
    assert all(e.fit.J == pytest.approx(0.3951, abs=0.01) for e in estimates)
    assert not alerts


def test_a_new_amplitude_level_is_accepted(plan, healthy_run):
    """Ten times the force and displacement from one block on (a new excitation amplitude, 80
    dB would be implausible, 20 dB is not) passes; 10⁶ times passes after a run of blocks."""
    force, healthy, _, _ = healthy_run
    monitor = OrderMonitor(fast())
    monitor.set_plan(plan, 1)
    blocks = list(_blocks(force, healthy))
    _, _, rejected = _run(monitor, (Block(b.first_index, DT, 10 * b.force, 10 * b.displacement,
                                          b.stamp, b.sequence, b.source) if k > 15 else b
                                    for k, b in enumerate(blocks[:40])))
    assert not rejected
    scale = 1e6
    _, _, rejected = _run(monitor, (Block(b.first_index, DT, scale * b.force,
                                          scale * b.displacement, b.stamp, b.sequence,
                                          b.source) for b in blocks[40:60]))
    runs = monitor.config.guard.plausibility_blocks
    assert rejected == ["implausible"] * (runs - 1)
    assert monitor.counters["level_changes"] == 1


@pytest.mark.slow
@pytest.mark.parametrize("odd", [0, 1000], ids=["reset", "jump"])
def test_one_sequence_glitch_is_not_a_restart(plan, healthy_run, odd):
    """A single block whose sequence resets (or jumps by 1000) while its samples continue the
    stream, followed by the old sequence: counted as a glitch, no window discarded."""
    force, healthy, _, _ = healthy_run
    clean = OrderMonitor(fast())
    clean.set_plan(plan, 1)
    expected, _, _ = _run(clean, _blocks(force, healthy))
    monitor = OrderMonitor(fast())
    monitor.set_plan(plan, 1)
    blocks = list(_blocks(force, healthy))
    k = 30
    g = blocks[k]
    blocks[k] = Block(g.first_index, DT, g.force, g.displacement, g.stamp,
                      odd if odd == 0 else g.sequence + odd, g.source)
    estimates, _, rejected = _run(monitor, blocks)
    assert not rejected
    assert monitor.counters["sequence_glitches"] == 1
    assert monitor.counters["producer_restarts"] == 0
    assert [e.window_end_index for e in estimates] == [e.window_end_index for e in expected]


@pytest.mark.slow
def test_band_search_spread_over_estimates_finds_the_same_band(plan, healthy_run):
    """The identifier node spreads the automatic-band search (a few window fits per estimate):
    the band is reported later, and it is the band the whole search at once finds."""
    force, healthy, _, _ = healthy_run
    whole = OrderMonitor(MonitorConfig.of(bootstrap_samples=0))
    whole.set_plan(plan, 1)
    estimates, _, _ = _run(whole, _blocks(force, healthy))
    spread = OrderMonitor(MonitorConfig.of(bootstrap_samples=0, band_fits_per_estimate=4))
    spread.set_plan(plan, 1)
    later, _, _ = _run(spread, _blocks(force, healthy))
    assert estimates[0].band is whole.band is not None
    assert later[0].band is None and later[-1].band is spread.band is not None
    assert (spread.band.low, spread.band.high) == (whole.band.low, whole.band.high)
    assert [e.fit.dominant_order for e in later] == [e.fit.dominant_order for e in estimates]
