"""The identifier node stays live and honest under attack: real processes.

A huge valid block, absurd amplitudes, sequence glitches, a second identifier in the namespace,
SIGINT while it works. Each test feeds one identifier from ``helpers/garbage_source.py
--attack …`` (healthy 7-layer tree responses with one attack) and watches its topics and
``/diagnostics`` from an in-test node.
"""

from __future__ import annotations

import re
import signal
import sys
import time

import pytest
import test_graph_integration as graph
from test_graph_integration import HELPERS, node_cmd

pytestmark = pytest.mark.graph
observer = graph.observer
quick_overrides = graph.quick_overrides
NAME = "identifier: fractional order"


def _source(spawn, ns: str, attack: str, *extra: str):
    src = spawn([sys.executable, str(HELPERS / "garbage_source.py"), "--namespace", ns,
                 "--attack", attack, *extra], name="garbage_source")
    src.wait_for(r'"ready"', 60)
    return src


def test_huge_block_keeps_services_and_shutdown_live(spawn, observer, quick_overrides):
    """One valid block of 10⁶ samples (≈ 447 windows): the identifier keeps publishing
    /diagnostics and answering its parameter service while it takes the block in, estimates
    only the newest window of it (the others counted as skipped), goes on with the stream, and
    exits 0 on SIGINT without errors."""
    ns = "/lv_huge"
    obs = observer(ns)
    ident = spawn(node_cmd("identifier", ns, quick_overrides), name="identifier")
    src = _source(spawn, ns, "huge", "--rtf", "200", "--periods", "4")
    obs.spin_until(lambda: int(obs.values(NAME).get("skipped_windows", 0)) > 400, 120,
                   "the huge block's windows skipped", [ident, src])
    # the services answer at once (the worker holds nothing they need)
    t0 = time.monotonic()
    ok = obs.set_params("identifier", debounce=3)
    assert ok[0].successful and time.monotonic() - t0 < 5.0
    src.wait_for(r'"done"', 120)
    huge_end = 10 * 500 + 1_000_000  # ten ordinary blocks, then the huge one
    obs.spin_until(lambda: any(e.window_start_index >= huge_end for e in obs.estimates), 60,
                   "an estimate of a window after the huge block", [ident, src])
    assert all(e.dominant_order == pytest.approx(0.5) for e in obs.estimates)
    # /diagnostics is published once a second from a snapshot: wait for the one that follows
    # the last estimate (a window may be skipped after the huge block too)
    # the sum over every estimate the identifier published, from its log (one line each): the
    # observer, which spins only inside spin_until, may miss some of a burst (the identifier's
    # writer keeps the last 10) on a loaded machine
    def logged() -> list[int]:
        return [int(n) for n in re.findall(r"\((\d+) stale windows skipped\)",
                                           ident.stdout + "\n" + ident.stderr)]

    obs.spin_until(lambda: sum(logged()) == int(obs.values(NAME)["skipped_windows"]), 20,
                   "/diagnostics to count the skipped windows the estimates report",
                   [ident, src])
    assert max(logged()) > 400  # the huge block's windows, reported by the estimate after it
    assert not obs.alerts
    # /diagnostics kept coming while it worked: STALE only once the data stopped
    ident.send(signal.SIGINT)
    assert ident.wait(15.0) == 0
    assert "processing failed" not in ident.stderr and "RCLError" not in ident.stderr
    assert "Traceback" not in ident.stderr


def test_absurd_amplitudes_rejected_without_alert(spawn, observer, quick_overrides):
    """A 1e300 displacement and a 10⁶ spike are rejected as implausible (counted, WARN), and
    raise no estimate or alert; the order stays 1/2."""
    ns = "/lv_absurd"
    obs = observer(ns)
    ident = spawn(node_cmd("identifier", ns, quick_overrides), name="identifier")
    src = _source(spawn, ns, "absurd", "--rtf", "100", "--periods", "6")
    src.wait_for(r'"done"', 120)
    obs.spin_until(lambda: int(obs.values(NAME).get("rejected_implausible", 0)) == 2
                   and int(obs.values(NAME).get("estimates", 0)) >= 8, 60,
                   "both absurd blocks counted", [ident, src])
    v = obs.values(NAME)
    assert int(v["rejected_blocks"]) == 2 and int(v["gaps"]) == 2
    assert obs.estimates and all(e.dominant_order == pytest.approx(0.5) for e in obs.estimates)
    assert all(e.cost_j < 0.5 for e in obs.estimates)
    assert not obs.alerts
    assert "implausible" in ident.stderr


def test_sequence_glitches_are_not_restarts(spawn, observer, quick_overrides):
    """A sequence reset and a jump by 1000 in a continuous stream: two glitches, no restart,
    no estimate discarded (one every quarter period from the second period on)."""
    ns = "/lv_glitch"
    obs = observer(ns)
    ident = spawn(node_cmd("identifier", ns, quick_overrides), name="identifier")
    src = _source(spawn, ns, "glitch", "--rtf", "100", "--periods", "5")
    src.wait_for(r'"done"', 120)
    # every window of the stream is completed: estimated or (if the machine is slow) skipped
    n, block = 8942, 500
    total = int(5 * n) // block * block
    offsets = [n + j * n // 4 for j in range(4)]  # one period discarded, four hops
    windows = sum((total - off) // n for off in offsets)

    def counted() -> bool:
        v = obs.values(NAME)
        return int(v.get("sequence_glitches", 0)) == 2 and (
            int(v.get("estimates", 0)) + int(v.get("skipped_windows", 0)) == windows)
    obs.spin_until(counted, 60, "both glitches counted, every window", [ident, src])
    v = obs.values(NAME)
    assert int(v["producer_restarts"]) == 0 and int(v["gaps"]) == 0
    assert all(e.dominant_order == pytest.approx(0.5) for e in obs.estimates)


def test_second_identifier_in_namespace_is_warned(spawn, observer, quick_overrides):
    """Two identifiers on one namespace publish every estimate twice: each says so (WARN),
    within the 10 s an identifier may take to ask the graph again (``sources.REFRESH_SECONDS``:
    the one that started first answered its first reports before the other existed)."""
    ns = "/lv_twice"
    obs = observer(ns)
    a = spawn(node_cmd("identifier", ns, quick_overrides), name="identifier_a")
    b = spawn(node_cmd("identifier", ns, quick_overrides, "-r", "__node:=identifier_b"),
              name="identifier_b")
    # data for ~18 s of wall time, past a graph refresh: not STALE (which outranks the WARN)
    _source(spawn, ns, "glitch", "--rtf", "100", "--periods", "20")

    def warned() -> bool:
        st = obs.status.get(f"{ns}/{NAME}")
        return st is not None and st.level[0] == 1 and "other publisher" in st.message
    obs.spin_until(lambda: warned() and obs.status.get(f"{ns}/identifier_b: fractional order")
                   is not None, 30, "the duplicate warning", [a, b])
    assert obs.values(NAME)["other_estimate_publishers"] == "1"


def test_refused_plan_is_counted_on_diagnostics(spawn, observer, quick_overrides):
    """An excitation plan the identifier cannot use (a chirp without its band) is refused:
    counted as ``rejected_plans`` with the reason in ``last_error`` on /diagnostics, and the node
    goes on."""
    from fracmon_msgs.msg import ExcitationPlan

    from fracmon_ros.ros.topics import PLAN_QOS, PLAN_TOPIC

    ns = "/lv_plan"
    obs = observer(ns)
    ident = spawn(node_cmd("identifier", ns, quick_overrides), name="identifier")
    pub = obs.node.create_publisher(ExcitationPlan, PLAN_TOPIC, PLAN_QOS)
    pub.publish(ExcitationPlan(kind=ExcitationPlan.KIND_CHIRP, sample_period=0.01,
                               samples_per_period=1000, period=10.0))
    obs.spin_until(lambda: int(obs.values(NAME).get("rejected_plans", 0)) == 1, 30,
                   "the refused plan on /diagnostics", [ident])
    v = obs.values(NAME)
    assert "plan refused" in v["last_error"] and "f0 must be finite and positive" in v[
        "last_error"]
    assert int(v["internal_errors"]) == 0
    assert ident.popen.poll() is None
