"""IdentifierSession: the plan intake, skip rule, latency accounting and reconfiguration the
node, ``fracmon identify --bag`` and the replay of the committed bag share."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import TREE, blocks_of, tree_plan, tree_response

import fracmon_ros.core.online.session as session_module
from fracmon_ros.core.diagnosis.detection import model_signatures
from fracmon_ros.core.measurement.excitation import LogChirp
from fracmon_ros.core.networks.model import network_model
from fracmon_ros.core.networks.tree import TreeSpec
from fracmon_ros.core.online.monitor import Block, MonitorConfig
from fracmon_ros.core.online.session import IdentifierSession
from fracmon_ros.core.online.windows import plan_lines

DT = 0.05
BLOCK = 250


class Lines:
    """Collects what a session logs."""

    def __init__(self) -> None:
        self.info_lines: list[str] = []
        self.error_lines: list[str] = []

    def info(self, message: str) -> None:
        self.info_lines.append(message)

    def error(self, message: str) -> None:
        self.error_lines.append(message)


def fast(**kw) -> MonitorConfig:
    """No bootstrap, no automatic band: the fit only."""
    return MonitorConfig.of(bootstrap_samples=0, auto_band=False, discard_periods=0.0, **kw)


@pytest.fixture(scope="module")
def plan():
    return tree_plan(10 ** (np.arange(13) / 6 - 0.8), DT)


@pytest.fixture(scope="module")
def blocks(plan):
    """Two periods of the healthy tree's response, in blocks."""
    total = (2 * plan.samples_per_period // BLOCK) * BLOCK
    return blocks_of(*tree_response(plan, total), DT, BLOCK, source="sim")


def test_plan_names_the_network_and_refusals_are_counted(plan):
    log = Lines()
    session = IdentifierSession(fast(network=""), log=log)
    assert session.plan(plan, 7, 0.0, "tree7") == []  # nothing kept from before it
    assert session.network == "tree7"
    assert any(line.startswith("plan 7 (Multisine): 13 lines") for line in log.info_lines)
    assert session.plan(plan, 7, 0.0, "other") == [] and session.network == "tree7"
    # a plan that cannot even be made (f0 = 0) is refused while converting, the node goes on
    assert session.plan(lambda: LogChirp(0.0, 1.0, 10.0, 1.0, DT), 8) == []
    assert session.monitor.counters["rejected_plans"] == 1
    assert session.last_error.startswith("excitation plan refused: ")
    assert log.error_lines == [session.last_error]
    named = IdentifierSession(fast(network="mine"))
    named.plan(plan, 1, 0.0, "tree7")
    assert named.network == "mine"
    unplanned = IdentifierSession(fast(), unplanned=True)
    assert unplanned.plan(plan, 1) == [] and unplanned.monitor.plan is None
    assert unplanned.monitor.counters["ignored_plans"] == 1


def test_chirp_signatures_are_on_the_measured_bands():
    """The signatures are predicted on the lines the windows report (a chirp's band centres),
    not on the plan's frequency range: the copy in the bag replay used the plan's list."""
    chirp = LogChirp(0.2, 3.0, 200.0, 1.0, DT)
    model = network_model(TREE)
    session = IdentifierSession(fast(), model=model)
    session.plan(chirp, 1)
    bands = plan_lines(chirp, session.monitor.config.windows)
    assert bands.size > 2
    expected = model_signatures(model.compliance, bands, model.input_address,
                                resolution="1/6", max_order="13/6", tie_ratio=0.8)
    assert session.monitor.signatures == expected


def test_identical_formations_share_one_signature_computation(plan, monkeypatch):
    """Sessions of equal models on equal lines (a formation host's identifiers) compute the
    signatures once: the same values as alone, each its own list; another model computes its
    own."""
    calls = []
    real = session_module.model_signatures

    def counting(*args, **kw):
        calls.append(args[1].size)
        return real(*args, **kw)
    monkeypatch.setattr(session_module, "model_signatures", counting)
    monkeypatch.setattr(session_module, "_signatures", type(session_module._signatures)())
    model = network_model(TREE)
    first, second = (IdentifierSession(fast(), model=network_model(TREE)) for _ in range(2))
    first.plan(plan, 1)
    second.plan(plan, 2)
    assert len(calls) == 1
    expected = real(model.compliance, first.monitor.lines, model.input_address,
                    resolution="1/6", max_order="13/6", tie_ratio=0.8)
    assert first.monitor.signatures == second.monitor.signatures == expected
    assert first.monitor.signatures is not second.monitor.signatures
    other = IdentifierSession(fast(), model=network_model(TreeSpec(7, 3.0, 1.0)))
    other.plan(plan, 3)
    assert len(calls) == 2 and other.monitor.signatures != expected


def test_skip_rule_and_latency(plan, blocks):
    """Windows completed more than max_lag before the batch ends are skipped when newer ones
    are ready; at most one period (hops windows) of current ones is fitted; each estimate's
    latency is measured from the arrival of the block that completed its window."""
    session = IdentifierSession(fast(hops=4))
    session.plan(plan, 1)
    for i, block in enumerate(blocks):
        out = session.ingest(block, arrival=100.0 + i)  # one block a second
        assert out is not None and out.rejected is None
    queued = session.monitor.queued_windows
    assert queued >= 4
    ends = [w.end for w in session.monitor.windows]
    arrivals = [session.arrivals[e] for e in ends]
    now = arrivals[-1] + 0.5
    # max_lag 1.6 s: the two newest windows are current (0.5 s, and 1.5 s or more if the two
    # completed on different blocks) -> at least the newest, at most two fitted
    current = sum(1 for t in arrivals if now - t <= 1.6)
    out = session.estimate(now, max_lag=1.6)
    assert len(out.estimates) == max(1, min(current, 4))
    assert out.skipped == queued - len(out.estimates)
    assert out.estimates[0].skipped_before == out.skipped
    assert session.monitor.queued_windows == 0
    # latency at publication: from the arrival of the block that completed the window
    published = now + 2.0
    for e in out.estimates:
        expected = published - arrivals[ends.index(e.window_end_index + 1)]
        assert session.latency(e, published) == pytest.approx(expected, abs=1e-12)
    assert session.max_latency == pytest.approx(published - arrivals[-len(out.estimates)],
                                                abs=1e-12)
    assert len(session.latencies) == len(out.estimates)
    assert session.arrivals == {}  # the skipped windows' arrivals are gone too
    assert math.isnan(session.latency(out.estimates[-1], published))  # counted once
    assert session.estimate(now, 1.6) is None
    assert session.fit_seconds > 0.0
    # the CPU of that work: this thread's, never more than its wall time (1 ms of clock slack)
    assert 0.0 < session.fit_cpu_seconds <= session.fit_seconds + 1e-3


def test_offline_push_estimates_every_window(plan, blocks):
    session = IdentifierSession(fast(hops=4))
    session.plan(plan, 1)
    estimates = [e for b in blocks for e in session.push(b).estimates]
    assert len(estimates) >= 4
    assert all(e.skipped_before == 0 for e in estimates)
    assert session.newest_sample_time == pytest.approx(blocks[-1].first_index * DT
                                                       + (BLOCK - 1) * DT, abs=1e-9)


def test_early_blocks_are_replayed_after_the_plan(plan, blocks):
    session = IdentifierSession(fast(hops=4))
    for block in blocks:
        out = session.ingest(block, arrival=1.0)
        assert out.deferred
    replayed = session.plan(plan, 1)
    assert len(replayed) == len(blocks)
    assert sum(len(r.estimates) for r in replayed) >= 4
    measure_only = IdentifierSession(fast(hops=4), windows_only=True)
    for block in blocks:
        measure_only.ingest(block)
    assert all(not r.estimates for r in measure_only.plan(plan, 1))
    windows = measure_only.take_windows()
    assert len(windows) == sum(len(r.estimates) for r in replayed)
    assert measure_only.window_sample_time(windows[-1]) == pytest.approx(
        (windows[-1].end - 1) * DT, abs=1e-9)


def test_unplanned_refusal_is_reported_once():
    log = Lines()
    # a band above the Nyquist frequency of 0.05 s samples (62.8 rad/s) cannot be measured
    session = IdentifierSession(fast(unplanned_band=(100.0, 200.0)), unplanned=True, log=log)
    block = Block(0, DT, np.ones(BLOCK), np.ones(BLOCK), 0.0, 0, "sim")
    assert session.ingest(block) is None
    assert session.ingest(block) is None
    assert session.last_error.startswith("unplanned mode refused: ")
    assert log.error_lines == [session.last_error]


def test_reconfigure_tunes_the_detector_and_keeps_its_state(plan, blocks):
    session = IdentifierSession(fast(hops=4, baseline_estimates=2, network="n"))
    session.plan(plan, 1)
    for block in blocks:
        session.push(block)
    detector = session.monitor.detector
    assert detector is not None
    streak, last = list(detector.streak), detector.last
    session.reconfigure(fast(hops=4, baseline_estimates=2, network="", dominant_threshold=0.3,
                             mean_threshold=0.2, n_sigma=1.0, debounce=5, clear_ratio=0.25,
                             magnitude_deadband_db=2.0))
    assert session.monitor.detector is detector and session.network == "n"
    assert (detector.dominant_threshold, detector.mean_threshold_floor, detector.n_sigma,
            detector.debounce, detector.clear_ratio, detector.magnitude_deadband_db) == (
        0.3, 0.2, 1.0, 5, 0.25, 2.0)
    assert detector.streak == streak and detector.last is last
