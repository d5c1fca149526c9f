"""The monitoring graph as separate processes on this test run's ROS domain.

* tree, first spring at 10 % injected through network_sim's parameter service: healthy baseline
  1/2, alert "stiffness_loss" with orders near 2/3; invalid parameter values are refused with a
  reason; STALE on /diagnostics once the excitation stops;
* the same with the first damper: "damping_loss", order 1/3;
* bad input: a publisher mixing NaN/inf, mismatched lengths, dt ≤ 0, duplicates, time going
  backwards and a gap into healthy blocks: counted on /diagnostics, the identifier keeps running
  and its estimates stay 1/2; a restarted identifier gets the (transient-local) plan and resumes.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from fracmon_msgs.msg import DamageAlert, OrderEstimate  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from fracmon_ros.commands.demos.processes import write_overrides  # noqa: E402
from fracmon_ros.ros.topics import DIAGNOSTICS_QOS, RESULT_QOS, from_time  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "demo.yaml"
HELPERS = Path(__file__).resolve().parents[1] / "helpers"
BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def overrides(tmp_path_factory) -> Path:
    """Test settings on top of config/demo.yaml (a later params file beats it; ``-p`` would not,
    being a wildcard override)."""
    return write_overrides(tmp_path_factory.mktemp("params") / "overrides.yaml", {
        # the whole band search at the first estimate (the node spreads it over ~40 estimates)
        "identifier": {"stale_timeout": 1.5, "band_fits_per_estimate": 0},
        "sweep_excitation": {"min_response_subscribers": 1}})


@pytest.fixture(scope="module")
def no_band_overrides(tmp_path_factory) -> Path:
    """As :func:`overrides`, without the automatic band (its 4 s search at the first estimate is
    checked once, in the spring test)."""
    return write_overrides(tmp_path_factory.mktemp("params") / "no_band.yaml", {
        "identifier": {"stale_timeout": 1.5, "auto_band": False},
        "sweep_excitation": {"min_response_subscribers": 1}})


@pytest.fixture(scope="module")
def quick_overrides(tmp_path_factory) -> Path:
    """As :func:`overrides`, without the automatic band and the bootstrap (a 4 s search at the
    first estimate and 0.35 s per estimate: at 60× real time the identifier would fall behind
    the bad-input source's short stream, which a restarted identifier has to join)."""
    return write_overrides(tmp_path_factory.mktemp("params") / "quick.yaml", {
        "identifier": {"stale_timeout": 1.5, "auto_band": False, "bootstrap_samples": 0},
        "sweep_excitation": {"min_response_subscribers": 1}})


def node_cmd(name: str, ns: str, overrides: Path, *extra: str) -> list[str]:
    script = BIN / name
    exe = [str(script)] if script.exists() else [sys.executable, "-m",
                                                  f"fracmon_ros.nodes.{name}"]
    return [*exe, "--ros-args", "--params-file", str(CONFIG), "--params-file", str(overrides),
            "-r", f"__ns:={ns}", *extra]


class Observer:
    """An in-test node collecting estimates, alerts and /diagnostics of one namespace."""

    def __init__(self, ns: str) -> None:
        self.ns = ns
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("observer", namespace=ns, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.estimates: list[OrderEstimate] = []
        self.alerts: list[DamageAlert] = []
        self.status: dict[str, object] = {}
        # RESULT_QOS with a deep reader history: the observer spins only inside spin_until, and
        # a test that waits on something else meanwhile must not lose all but the last 10
        results = QoSProfile(depth=10000, reliability=RESULT_QOS.reliability,
                             durability=RESULT_QOS.durability, history=RESULT_QOS.history)
        self.node.create_subscription(OrderEstimate, "order_estimate", self.estimates.append,
                                      results)
        self.node.create_subscription(DamageAlert, "damage_alert", self.alerts.append, results)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._diag,
                                      DIAGNOSTICS_QOS)

    def _diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.startswith(self.ns + "/"):
                self.status[st.name] = st

    def values(self, name: str) -> dict[str, str]:
        st = self.status.get(f"{self.ns}/{name}")
        return {kv.key: kv.value for kv in st.values} if st is not None else {}

    def level(self, name: str) -> int | None:
        st = self.status.get(f"{self.ns}/{name}")
        return st.level[0] if st is not None else None

    def spin_until(self, predicate, timeout: float, what: str, procs=()) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            for p in procs:
                if p.popen.poll() is not None:
                    raise AssertionError(f"{p.name} died while waiting for {what}:\n"
                                         + p.describe())
            if time.monotonic() > deadline:
                details = "\n".join(p.describe()[-3000:] for p in procs)
                raise AssertionError(f"timeout ({timeout} s) waiting for {what}; estimates "
                                     f"{[e.dominant_order for e in self.estimates]}\n{details}")
            self.executor.spin_once(timeout_sec=0.05)

    def set_params(self, node: str, **values) -> list:
        client = AsyncParameterClient(self.node, f"{self.ns}/{node}")
        assert client.wait_for_services(10.0), f"no parameter service on {node}"
        params = []
        for name, value in values.items():
            kind = (Parameter.Type.STRING_ARRAY if isinstance(value, list)
                    else Parameter.Type.from_parameter_value(value))
            params.append(Parameter(name, kind, value))
        future = client.set_parameters(params)
        self.executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done(), "set_parameters timed out"
        return list(future.result().results)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def observer(ros_env, monkeypatch):
    created = []

    def make(ns: str) -> Observer:
        for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
            monkeypatch.setenv(key, ros_env[key])
        obs = Observer(ns)
        created.append(obs)
        return obs

    yield make
    for obs in created:
        obs.close()


def _graph(spawn, ns: str, overrides: Path):
    return [spawn(node_cmd(name, ns, overrides), name=name)
            for name in ("identifier", "network_sim", "sweep_excitation")]


@pytest.mark.parametrize("damage, kind, order", [
    ("spring:1:1=0.1", "stiffness_loss", 2 / 3),
    ("damper:1:1=0.1", "damping_loss", 1 / 3),
])
def test_damage_alert(spawn, observer, overrides, no_band_overrides, damage, kind, order):
    ns = f"/it_{damage.split(':')[0]}"
    obs = observer(ns)
    band = kind == "stiffness_loss"
    procs = _graph(spawn, ns, overrides if band else no_band_overrides)
    # the excitation waits for the identifier (estimates are transient-local: none missed)
    obs.spin_until(lambda: len(obs.estimates) >= 3, 60, "the baseline", procs)
    assert [e.dominant_order for e in obs.estimates[:3]] == pytest.approx([0.5] * 3)
    assert all(e.cost_j == pytest.approx(0.395, abs=0.03) for e in obs.estimates[:3])
    est = obs.estimates[0]
    assert len(est.frequencies) == len(est.magnitude) == len(est.phase) == 25
    assert len(est.orders) == len(est.coefficients) == len(est.shares) > 0
    assert est.periods_averaged == 1 and est.window_end_index > est.window_start_index
    assert "s^(1/2)" in est.model and ("auto band" in est.model) == band
    # bootstrap intervals, the relative per-line uncertainty (40 dB) and the order spectrum
    assert est.dominant_order_ci_low <= 0.5 <= est.dominant_order_ci_high
    assert est.mean_order_ci_low < est.mean_order < est.mean_order_ci_high
    assert est.mean_order_ci_high - est.mean_order_ci_low < 0.01
    assert 0 < max(est.magnitude_uncertainty) < 0.01
    assert len(est.local_order_phase) == len(est.local_order_slope) == 25
    assert abs(est.local_order_phase[12] - 0.5) < 0.1

    if kind == "stiffness_loss":
        # invalid values are refused with the reason, through the parameter service
        bad = obs.set_params("network_sim", damage=["spring:9:1=0.1"])
        assert not bad[0].successful and "outside" in bad[0].reason
        bad = obs.set_params("network_sim", k=3.0)
        assert not bad[0].successful and "start-up" in bad[0].reason
        bad = obs.set_params("network_sim", noise_snr_db=-5.0)
        assert not bad[0].successful
        bad = obs.set_params("identifier", debounce=0)
        assert not bad[0].successful

    ok = obs.set_params("network_sim", damage=[damage])
    assert ok[0].successful, ok[0].reason
    obs.spin_until(lambda: obs.alerts, 60, "the alert", procs)
    alert = obs.alerts[0]
    component = damage.split("=")[0]
    assert alert.kind_name == kind
    # the uncertainty test may fire before the dominant order has moved
    assert min(abs(alert.current_order - q) for q in (0.5, order)) < 1e-9
    assert alert.baseline_order == pytest.approx(0.5)
    assert alert.magnitude_shift_db > 0.5 and alert.level >= 1
    assert component in alert.suspected_components[:3]
    assert len(alert.estimated_factors) == len(alert.likelihoods) == 3
    # a preliminary localisation (the window straddles the change) is re-published with that
    # of the first window after the change; an identifier that skipped stale windows may have
    # confirmed the detection on such a window already
    if alert.preliminary:
        obs.spin_until(lambda: len(obs.alerts) >= 2, 60, "the localisation update", procs)
        update = obs.alerts[1]
        assert update.update_of == alert.alert_id and not update.preliminary
    else:
        update = alert
    assert update.detection_sample_time == alert.detection_sample_time
    assert update.kind_name == kind and update.current_order == pytest.approx(order)
    assert update.suspected_components[0] == component
    assert update.estimated_factors[0] == pytest.approx(0.1, rel=0.1)
    obs.spin_until(lambda: obs.values("network_sim: simulation").get("damage") == damage,
                   10, "network_sim diagnostics")
    applied = float(obs.values("network_sim: simulation")["damage_applied_at"])
    period = 89.42
    assert 0 < from_time(alert.header.stamp) - applied <= 2 * period
    n = len(obs.estimates)
    obs.spin_until(lambda: len(obs.estimates) >= n + 2, 30, "estimates after the alert", procs)
    assert obs.estimates[-1].dominant_order == pytest.approx(order)
    obs.spin_until(lambda: obs.level("identifier: fractional order") == 2, 10,
                   "ERROR on /diagnostics")
    assert obs.values("identifier: fractional order")["kind"] == kind

    if kind == "stiffness_loss":
        procs[2].stop()  # the excitation stops: STALE within stale_timeout (1.5 s)
        obs.spin_until(lambda: obs.level("identifier: fractional order") == 3, 10, "STALE")
        assert procs[0].popen.poll() is None and procs[1].popen.poll() is None
    else:
        # repaired: the alert clears (an OK alert logged as a warning after the ERROR ones —
        # rclpy refused a second severity from one call site, so this used to fail)
        ok = obs.set_params("network_sim", damage="")
        assert ok[0].successful, ok[0].reason
        obs.spin_until(lambda: any(a.level == 0 for a in obs.alerts), 60, "the alert cleared",
                       procs)
        obs.spin_until(lambda: obs.level("identifier: fractional order") == 0, 10,
                       "OK on /diagnostics")
        assert "processing failed" not in procs[0].stderr


def test_bad_input_counted_and_restart(spawn, observer, quick_overrides):
    overrides = quick_overrides
    ns = "/it_bad"
    obs = observer(ns)
    ident = spawn(node_cmd("identifier", ns, overrides), name="identifier")
    source = spawn([sys.executable, str(HELPERS / "garbage_source.py"), "--namespace", ns,
                    "--rtf", "60", "--periods", "8"], name="garbage_source")
    source.wait_for(r'"ready"', 30)
    name = "identifier: fractional order"

    def counted() -> bool:
        v = obs.values(name)
        return bool(v) and int(v.get("gaps", 0)) >= 1 and int(v.get("estimates", 0)) >= 3
    obs.spin_until(counted, 60, "the bad blocks on /diagnostics", [ident, source])
    v = obs.values(name)
    for reason, count in (("non_finite", 2), ("length", 1), ("sample_period", 3),
                          ("duplicate", 1), ("backwards", 1)):
        assert int(v[f"rejected_{reason}"]) == count, (reason, v)
    assert int(v["rejected_blocks"]) == 8 and int(v["gaps"]) == 1
    assert ident.popen.poll() is None
    assert obs.estimates and all(e.dominant_order == pytest.approx(0.5) for e in obs.estimates)
    assert all(e.cost_j < 0.5 for e in obs.estimates)
    assert not obs.alerts

    # restart: the new identifier gets the plan (transient local) and resumes mid-stream
    ident.stop()
    assert ident.popen.returncode == 0
    before = len(obs.estimates)
    ident2 = spawn(node_cmd("identifier", ns, overrides), name="identifier2")
    obs.spin_until(lambda: len(obs.estimates) > before, 60, "estimates after the restart",
                   [ident2, source])
    assert all(e.dominant_order == pytest.approx(0.5) for e in obs.estimates[before:])
    source.wait_for(r'"done"', 60)
    obs.spin_until(lambda: obs.level(name) == 3, 10, "STALE after the data stopped")
    assert ident2.popen.poll() is None
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"


def test_simulator_restart_rejoins(spawn, observer, no_band_overrides):
    """network_sim killed and restarted: it rejoins the running excitation; the identifier sees
    the restart (sequence from 0), discards the new transient and raises no false alarm."""
    overrides = no_band_overrides
    ns = "/it_restart"
    obs = observer(ns)
    procs = _graph(spawn, ns, overrides)
    obs.spin_until(lambda: len(obs.estimates) >= 3, 60, "the baseline", procs)
    procs[1].stop()
    assert procs[1].popen.returncode == 0
    sim2 = spawn(node_cmd("network_sim", ns, overrides), name="network_sim2")
    name = "identifier: fractional order"
    obs.spin_until(lambda: int(obs.values(name).get("producer_restarts", 0)) == 1, 60,
                   "the restart on /diagnostics", [procs[0], procs[2], sim2])
    n = len(obs.estimates)
    obs.spin_until(lambda: len(obs.estimates) >= n + 3, 60, "estimates after the restart",
                   [procs[0], procs[2], sim2])
    assert all(e.dominant_order == pytest.approx(0.5) for e in obs.estimates)
    assert not obs.alerts
