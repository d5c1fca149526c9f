"""Regenerate ``test/data/coverage_small/``: a small bag of a real run of the monitoring graph.

    .venv/bin/python test/data/make_coverage_small.py [--out DIR] [--domain ID] [--force]

Starts ``recorder``, ``identifier``, ``network_sim`` and ``sweep_excitation`` as separate
processes (as ``fracmon demo`` does) with ``test/data/coverage_small.yaml`` under the namespace
``/coverage`` — the demo's 7-layer coverage tree under a reduced excitation (13 lines, sample
period 0.05 s, 250-sample blocks), so an excitation period is 790 samples — then:

1. waits for the identifier's healthy baseline (``baseline_estimates`` order estimates,
   dominant order 1/2, once its ``/diagnostics`` gives ``baseline_order``);
2. sets ``network_sim``'s ``damage`` to ``spring:1:1=0.1`` through the parameter service;
3. waits for the damage alert (stiffness loss) and ``--after`` (3) more estimates;
4. stops ``sweep_excitation`` and ``network_sim`` (SIGINT), waits until the identifier has
   processed every response block (its ``/diagnostics`` ``blocks`` equals the blocks seen on
   ``response``, nothing queued), so the bag holds the estimate of every complete window of
   the recorded blocks; then stops the identifier and, last, the recorder.

The recorder (the project's own, ``-p exclude:=^/rosout$``: the log topic only adds wall-clock
noise) writes the bag; it is then moved to ``--out`` (default ``test/data/coverage_small``,
replaced with ``--force``).  Finally the bag is checked: it opens, every topic has messages, it
is under 1 MB, and the recorded estimates and alerts are exactly what
:class:`~fracmon_ros.core.online.session.IdentifierSession` computes from its plan and response
blocks (:func:`replay_offline`, shared with ``test/nodes/test_replay_bag.py``).

ROS environment: the caller's ``ROS_DOMAIN_ID`` (``--domain``, default 187 when unset;
Fast DDS accepts at most 232) and localhost-only discovery.  Takes about 20 s of wall time.

Arithmetic: the nodes and the check run with single-threaded BLAS (``OPENBLAS_NUM_THREADS=1``,
as ``make test`` runs everything).  The FRF does not depend on it, but the fit is an iterative
optimisation stopped at a tolerance: the reduction order of multi-threaded BLAS changes its
coefficients by up to ~1e-5 relative (J by ~1e-12), so a replay is bit-identical only in the
same arithmetic configuration; ``test/nodes/test_replay_bag.py`` replays under the same setting.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

from fracmon_ros.commands.demos.processes import NodeProcess, node_command

HERE = Path(__file__).resolve().parent
PARAMS_FILE = HERE / "coverage_small.yaml"
DEFAULT_OUT = HERE / "coverage_small"
NAMESPACE = "/coverage"
DAMAGE = ("spring:1:1=0.1",)
PLAN_TOPIC = f"{NAMESPACE}/excitation/plan"
RESPONSE_TOPIC = f"{NAMESPACE}/response"
ESTIMATE_TOPIC = f"{NAMESPACE}/order_estimate"
ALERT_TOPIC = f"{NAMESPACE}/damage_alert"
MAX_BYTES = 1_000_000


# -- the identifier's configuration and the offline replay (also used by the tests) -----------
def identifier_params(path: Path = PARAMS_FILE) -> SimpleNamespace:
    """The identifier's parameter values for ``path``: its declared defaults, overridden by the
    ``/**`` and ``/**/identifier`` sections (as ``--params-file`` gives them to the node)."""
    import yaml

    from fracmon_ros.nodes.identifier import PARAMS

    values = {p.name: p.default for p in PARAMS}
    data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    for key in ("/**", "/**/identifier"):
        values.update((data.get(key) or {}).get("ros__parameters", {}) or {})
    return SimpleNamespace(**values)


@dataclass
class Replay:
    """What :func:`replay_offline` computed and what the bag recorded."""

    estimates: list = field(default_factory=list)
    """:class:`~fracmon_ros.core.online.monitor.EstimateResult` of the offline monitor, in order."""
    alerts: list = field(default_factory=list)
    """:class:`~fracmon_ros.core.diagnosis.alerts.Alert` of the offline monitor, in order."""
    network: str = ""
    recorded_estimates: list = field(default_factory=list)
    """``OrderEstimate`` messages of the bag (log-time order)."""
    recorded_alerts: list = field(default_factory=list)
    rejected: int = 0
    blocks: int = 0


def replay_offline(bag: Path, params_file: Path = PARAMS_FILE) -> Replay:
    """Feed the bag's plan and response blocks through the identifier's session, as the node
    does.

    The identifier node converts each message with :func:`~fracmon_ros.ros.topics.plan_from_msg`
    / :func:`~fracmon_ros.ros.topics.block_from_msg` and hands it to its
    :class:`~fracmon_ros.core.online.session.IdentifierSession` (plan intake with the damage
    signatures of its network model when ``classification: model``, the blocks kept from before
    the plan replayed), in arrival order; this does the same in the bag's log-time order and
    estimates every window (the recorded run skipped none).
    """
    from fracmon_msgs.msg import DamageAlert, ExcitationPlan, OrderEstimate, SampleBlock
    from rclpy.serialization import deserialize_message

    from fracmon_ros.bagio import BagReader
    from fracmon_ros.core.online.session import IdentifierSession
    from fracmon_ros.nodes._common import network_model
    from fracmon_ros.nodes.identifier import monitor_config
    from fracmon_ros.ros.topics import block_from_msg, plan_from_msg

    p = identifier_params(params_file)
    out = Replay()
    session = IdentifierSession(monitor_config(p), model=network_model(p)
                                if p.classification == "model" else None)

    def take(result) -> None:
        if result.rejected is not None:
            out.rejected += 1
        out.estimates += result.estimates
        out.alerts += result.alerts

    types = {PLAN_TOPIC: ExcitationPlan, RESPONSE_TOPIC: SampleBlock,
             ESTIMATE_TOPIC: OrderEstimate, ALERT_TOPIC: DamageAlert}
    with BagReader(bag) as reader:
        for topic, _log_ns, data in reader.messages(set(types)):
            msg = deserialize_message(data, types[topic.name])
            if topic.name == ESTIMATE_TOPIC:
                out.recorded_estimates.append(msg)
            elif topic.name == ALERT_TOPIC:
                out.recorded_alerts.append(msg)
            elif topic.name == PLAN_TOPIC:
                for result in session.plan(plan_from_msg(msg), int(msg.plan_id),
                                           float(msg.start_time), msg.header.frame_id):
                    take(result)
            else:
                out.blocks += 1
                take(session.push(block_from_msg(msg)))
    out.network = session.network
    return out


# -- the run --------------------------------------------------------------------------------
def record(work: Path, bag: Path, after: int, timeout: float) -> dict:
    """Run the graph and record ``bag``; returns what the script saw."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from fracmon_msgs.msg import DamageAlert, OrderEstimate, SampleBlock
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rclpy.signals import SignalHandlerOptions

    from fracmon_ros.commands.demos.processes import write_overrides
    from fracmon_ros.ros.topics import BLOCK_SUB_QOS, DIAGNOSTICS_QOS, RESULT_QOS

    n_baseline = int(identifier_params().baseline_estimates)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    logs = work / "logs"
    logs.mkdir()
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("make_coverage_small", namespace=NAMESPACE)
    seen = {"estimates": 0, "alerts": [], "responses": 0, "ident_blocks": -1,
            "ident_queued": -1, "baseline": False}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == f"{NAMESPACE}/identifier: fractional order":
                values = {kv.key: kv.value for kv in st.values}
                seen["ident_blocks"] = int(values.get("blocks", -1))
                seen["ident_queued"] = int(values.get("queued_blocks", -1))
                seen["baseline"] = "baseline_order" in values

    node.create_subscription(OrderEstimate, "order_estimate",
                             lambda m: seen.__setitem__("estimates", seen["estimates"] + 1),
                             RESULT_QOS)
    node.create_subscription(DamageAlert, "damage_alert",
                             lambda m: seen["alerts"].append(m), RESULT_QOS)
    node.create_subscription(SampleBlock, "response",
                             lambda m: seen.__setitem__("responses", seen["responses"] + 1),
                             BLOCK_SUB_QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, DIAGNOSTICS_QOS)

    children: dict[str, NodeProcess] = {}
    codes: dict[str, int] = {}
    deadline = time.monotonic() + timeout

    def spin_until(predicate, what: str) -> None:
        while not predicate():
            for child in children.values():
                if not child.alive():
                    raise RuntimeError(f"{child.name} exited while waiting for {what}:\n"
                                       + child.tail(20))
            if time.monotonic() > deadline:
                raise RuntimeError(f"timed out waiting for {what}")
            rclpy.spin_once(node, timeout_sec=0.05)

    try:
        children["recorder"] = NodeProcess("recorder", node_command("recorder") + [
            "--ros-args", "-p", f"output:={bag}", "-p", "exclude:=^/rosout$",
            "-r", f"__ns:={NAMESPACE}"], env, logs / "recorder.log")
        # start once the simulator and the recorder take the force blocks and the identifier,
        # the recorder and this script the response blocks: no block is lost
        overrides = write_overrides(work / "overrides.yaml", {
            "sweep_excitation": {"min_subscribers": 2, "min_response_subscribers": 3}})
        for name in ("identifier", "network_sim", "sweep_excitation"):
            children[name] = NodeProcess(name, node_command(name) + [
                "--ros-args", "--params-file", str(PARAMS_FILE), "--params-file",
                str(overrides), "-r", f"__ns:={NAMESPACE}"], env, logs / f"{name}.log")
        # the baseline is complete once its status says so: at least n_baseline estimates,
        # more when its first ones were dropped while the response settled (baseline_settle)
        spin_until(lambda: seen["estimates"] >= n_baseline and seen["baseline"], "the baseline")
        print(f"baseline learned ({seen['estimates']} estimates); injecting {', '.join(DAMAGE)}",
              flush=True)
        client = AsyncParameterClient(node, f"{NAMESPACE}/network_sim")
        if not client.wait_for_services(10.0):
            raise RuntimeError("network_sim's parameter service is not available")
        future = client.set_parameters([Parameter("damage", Parameter.Type.STRING_ARRAY,
                                                  list(DAMAGE))])
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        result = future.result()
        if result is None or not result.results[0].successful:
            raise RuntimeError(f"network_sim refused the damage: {result}")
        spin_until(lambda: any(a.level > 0 for a in seen["alerts"]), "the alert")
        at_alert = seen["estimates"]
        print(f"alert: {seen['alerts'][0].kind_name}; {after} more estimates", flush=True)
        spin_until(lambda: seen["estimates"] >= at_alert + after, "the estimates after it")
        for name in ("sweep_excitation", "network_sim"):
            codes[name] = children.pop(name).stop()
        time.sleep(0.5)
        rclpy.spin_once(node, timeout_sec=0.1)
        total = seen["responses"]
        spin_until(lambda: seen["ident_blocks"] == seen["responses"]
                   and seen["ident_queued"] == 0, "the identifier to process every block")
        settle = time.monotonic() + 1.0
        while time.monotonic() < settle:
            rclpy.spin_once(node, timeout_sec=0.05)
        if seen["responses"] != total:
            raise RuntimeError("response blocks arrived after the simulator stopped")
    finally:
        for name in ("sweep_excitation", "network_sim", "identifier"):
            if name in children:
                codes[name] = children.pop(name).stop()
        if "recorder" in children:
            codes["recorder"] = children.pop("recorder").stop()
        node.destroy_node()
        rclpy.try_shutdown()
    return {"estimates": seen["estimates"], "alerts": len(seen["alerts"]),
            "responses": seen["responses"], "exit_codes": codes}


def check(bag: Path) -> None:
    """The checks of the module docstring; raises RuntimeError on a failure."""
    from fracmon_ros.bagio import inspect_bag

    summary = inspect_bag(bag)
    size = sum(s for _, s in summary.files) + (bag / "metadata.yaml").stat().st_size
    counts = {t.name: t.count for t in summary.topics}
    print(f"{bag}: {size} bytes, {summary.message_count} messages: {counts}")
    if summary.problems:
        raise RuntimeError(f"bag problems: {summary.problems}")
    if size >= MAX_BYTES:
        raise RuntimeError(f"bag is {size} bytes, not under {MAX_BYTES}")
    for topic in (PLAN_TOPIC, RESPONSE_TOPIC, ESTIMATE_TOPIC, ALERT_TOPIC, "/diagnostics"):
        if not counts.get(topic):
            raise RuntimeError(f"no messages on {topic}")
    replay = replay_offline(bag)
    from fracmon_ros.ros.topics import estimate_msg

    skipped = sum(int(e.skipped_windows) for e in replay.recorded_estimates)
    if skipped:
        raise RuntimeError(f"the identifier skipped {skipped} stale windows while recording "
                           "(the machine was too busy): the bag must hold the estimate of every "
                           "window; run again")

    if len(replay.estimates) != len(replay.recorded_estimates):
        raise RuntimeError(f"offline replay: {len(replay.estimates)} estimates, the bag "
                           f"{len(replay.recorded_estimates)}")
    for ours, theirs in zip(replay.estimates, replay.recorded_estimates, strict=True):
        mine = estimate_msg(ours, replay.network)
        if not (mine.dominant_order == theirs.dominant_order
                and math.isclose(mine.cost_j, theirs.cost_j, rel_tol=1e-9)):
            raise RuntimeError(f"offline replay differs: {mine} vs {theirs}")
    kinds = [a.kind_name for a in replay.alerts]
    if kinds != [a.kind_name for a in replay.recorded_alerts] or "stiffness_loss" not in kinds:
        raise RuntimeError(f"alerts: offline {kinds}, recorded "
                           f"{[a.kind_name for a in replay.recorded_alerts]}")
    print(f"offline replay: {len(replay.estimates)} estimates and alerts {kinds}, as recorded")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="bag directory to write")
    parser.add_argument("--force", action="store_true", help="replace an existing --out")
    parser.add_argument("--domain", type=int, default=None,
                        help="ROS_DOMAIN_ID (default: the environment's, else 187)")
    parser.add_argument("--after", type=int, default=3,
                        help="estimates to record after the alert (default 3)")
    parser.add_argument("--timeout", type=float, default=120.0, help="wall seconds")
    parser.add_argument("--keep", action="store_true", help="keep the work directory (logs)")
    args = parser.parse_args(argv)
    if args.out.exists() and not args.force:
        parser.error(f"{args.out} exists (--force replaces it)")
    if args.domain is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    os.environ.setdefault("ROS_DOMAIN_ID", "187")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # before numpy is loaded (by the imports in record()): see "Arithmetic" above
    os.environ["OPENBLAS_NUM_THREADS"] = os.environ["OMP_NUM_THREADS"] = "1"
    work = Path(tempfile.mkdtemp(prefix="coverage_small-"))
    bag = work / args.out.name
    try:
        seen = record(work, bag, args.after, args.timeout)
        print(f"run: {seen}")
        if any(seen["exit_codes"].values()):
            raise RuntimeError(f"a node did not exit cleanly: {seen['exit_codes']}")
        check(bag)
        if args.out.exists():
            shutil.rmtree(args.out)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(bag), str(args.out))
        print(f"wrote {args.out}")
        return 0
    except RuntimeError as exc:
        print(f"make_coverage_small: error: {exc} (logs in {work / 'logs'})", file=sys.stderr)
        args.keep = True
        return 1
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
