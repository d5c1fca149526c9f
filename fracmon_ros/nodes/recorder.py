"""``recorder``: record every topic of the graph into a rosbag2 bag (MCAP storage).

Parameters (all fixed at start-up):

``topics`` (string[], default empty = all)
    topics to record (relative names resolve in the node's namespace);
``exclude`` (string regex, default empty)
    topics matching it (``re.search``) are not recorded;
``output`` (string, default ``runs/<YYYYmmdd-HHMMSS>/bag``)
    bag directory to create; must not exist;
``discovery_period`` (s, default 0.5)
    how often the graph is searched for new topics (the publishers of recorded topics are
    counted again at every :data:`RECOUNT_EVERY`-th search if the graph's nodes changed, and
    at every :data:`FULL_RECOUNT_EVERY`-th in any case);
``flush_period`` (s, default 1.0)
    how often messages are put into complete MCAP chunks on disk (bounds the loss on SIGKILL);
``queue_depth`` (default 1000)
    keep-last depth of each subscription.

Each topic is subscribed raw (CDR bytes, written as received) once it has a publisher, with QoS
matched to its publishers (transient local for latched topics such as ``excitation/plan``, best
effort when any publisher is). Log time = reception wall time (ns since the epoch). The message
definitions are embedded (rosbags type store for standard types, the installed ``.msg`` files for
``fracmon_msgs`` and other custom types); the type hash recorded is the one the publisher
announces.

Nothing is lost silently (:mod:`fracmon_ros.bagio.loss`): per topic the recorder counts the
messages received and those missing — sequence and sample-index gaps of sample-block topics,
blocks published before its subscription existed, gaps in each publisher's middleware sequence
numbers on other topics, DDS *sample lost* events — and reports them on ``/diagnostics``
(``<ns>/recorder: recording``: OK, WARN once anything is missing, key-values per topic), in a
warning per affected topic, and in the bag: ``custom_data`` entry ``fracmon.loss`` (JSON, per
topic) of ``metadata.yaml``, which rosbag2 also stores in the MCAP file's ``rosbag2`` metadata
record.

Discovery subscribes first and registers the topics in the bag afterwards, volatile topics
before latched ones (whose history arrives anyway): under load, every millisecond between a
topic's appearance and its subscription is data that never reaches the bag.

Publishers: the loss record counts each publisher of a topic apart (``per_publisher``, by node
name), and a sample-block topic with several publishers (two producers interleaved in one
stream) is a warning and WARN on ``/diagnostics``, naming their nodes.

A full or failing disk: the first failed write stops the recording (what rosbag2's maintainers
settled on for ``ros2 bag record``: stop, say why, exit non-zero): ``/diagnostics`` goes ERROR
naming the reason, the subscriptions end, the bag is finished in place from what the last flush
put on disk (:meth:`~fracmon_ros.bagio.writer.BagWriter.finish_after_failure`: readable, final
``metadata.yaml``) with the record ``custom_data`` ``fracmon.write_failure`` (JSON: the reason,
the messages on disk per topic and, for sample-block topics, the sample index from which on
nothing was written, per publisher), and the recorder exits 1 with one line.  It does not go on
counting what it cannot write: a recorder that cannot record should say so and stop, not leave
a bag whose end silently lags the run.

SIGINT or SIGTERM: the recorder stops subscribing, takes what is still queued, closes the bag
(MCAP summary and footer, final ``metadata.yaml``), logs the message count per topic and exits 0.
SIGKILL: everything up to the last flush survives in complete chunks, with a provisional
``metadata.yaml``; ``fracmon bag recover`` turns it into a complete bag.
"""

from __future__ import annotations

import json
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.event_handler import (
    QoSMessageLostInfo,
    SubscriptionEventCallbacks,
    UnsupportedEventTypeError,
)
from rclpy.exceptions import InvalidHandle, ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rclpy.subscription import MessageInfo
from rclpy.topic_endpoint_info import TopicEndpointInfo

from ..bagio import BagError, BagWriter, TypeDefinitions, default_output_path
from ..bagio.loss import LossTracker
from ..bagio.select import TopicFilter
from ..bagio.writer import BagWriteFailed, RecordedTopic
from ..ros.diagnostics import ERROR, OK, WARN, DiagnosticsReporter, Status
from ..ros.executors import DRAIN, PacedExecutor, auto_pace, entity_count
from ..ros.lifetime import (
    RECORDER_CLOSE_TIMEOUT,
    bounded_close,
    close_then_exit,
    close_timeout,
    die_with_parent,
)
from ..ros.node import FracmonNode
from ..ros.params import FIXED, declare_string_array, guard_fixed
from ..ros.runtime import (
    StopSignals,
    bag_qos,
    import_message_type,
    subscription_qos,
)
from ..ros.security import init_rclpy, report_security_failure
from ..ros.sources import node_of

__all__ = ["Recorder", "main"]

WAIT_INTERVAL = 0.1
"""Seconds between the starts of two executor waits while recording
(:class:`~fracmon_ros.ros.executors.PacedExecutor`): a recorder of a fleet's 500 topics
rebuilt its wait set (10-30 ms of CPU) for nearly every message, most of its CPU; now the
messages of 0.1 s are taken in one round (stamped with their reception time, so the bag does
not see the delay), and a round right away when a callback left messages queued (a batch of
:data:`DRAIN_BATCH` taken), so a fast topic is not held to 64 messages per round.  The least
interval: a recorder of many topics waits as a formation host does,
:func:`~fracmon_ros.ros.executors.auto_pace` of its entities when that is longer (1000 for a
fleet of 100 formations' responses and alerts: 0.13 s), since its waits still took two thirds
of its CPU at 0.1 s (py-spy, 100 formations on 2 hosts)."""


def recorder_pace(recorder: Recorder) -> float:
    """The executor interval for ``recorder``'s current subscriptions (:data:`WAIT_INTERVAL`)."""
    return max(WAIT_INTERVAL, auto_pace(entity_count([recorder])))

RECOUNT_EVERY = 4
"""Every how many discoveries the publishers of the topics already recorded are counted (new
publishers: QoS check, names, several block publishers); a new topic is found at every one.
Counting is a graph query per topic: a fleet's 500 topics twice a second were a quarter of
what was left of the recorder's CPU, and every 2 s still a fifth of it (py-spy, 100 formations
on 2 hosts), so a recount happens only when the graph's nodes (one query) differ from the last
recount's, or every :data:`FULL_RECOUNT_EVERY` searches: a publisher that a running node adds to
a topic already recorded changes no node, and is counted within that many searches."""

FULL_RECOUNT_EVERY = 60
"""Every how many discoveries the publishers are counted whether or not the nodes changed
(30 s at the default ``discovery_period``)."""

DRAIN_BATCH = DRAIN
"""Messages a subscription callback takes from its queue at most, besides its own: the paced
executor's own bound per round (it drains a ready subscription too; this callback's drain also
serves an executor without a pace, and the close)."""

TAKE_LIMIT = 0.5
"""Seconds after a stop signal during which the recorder still writes queued messages into the
bag (draining the executor, then each reader's queue); what the readers hold after that is taken
and counted as lost (``left_at_stop`` in ``fracmon.loss``), not written, and the close log says
so. Writing is not free (a 1.6 MB block costs milliseconds of CPU, seconds of wall time at load
40 on 2 cores), and the bag's summary must still be written inside the close budget
(``RECORDER_CLOSE_TIMEOUT``)."""


def _descriptor(description: str, *, low: float | None = None, high: float | None = None,
                integer: bool = False) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=description, additional_constraints=FIXED)
    if low is not None and high is not None:
        if integer:
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        else:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    return desc


@dataclass
class _Recording:
    """One subscribed topic: its subscription, its bag topic (set right after subscribing) and
    the QoS it was subscribed with."""

    name: str
    typename: str
    subscription: object
    reliability: ReliabilityPolicy
    durability: DurabilityPolicy
    publishers: int
    topic: RecordedTopic | None = None
    take_queued: Callable[[int], int] | None = None
    """Write up to n messages still queued on the subscription; returns how many."""


@dataclass
class _Pending:
    """A topic selected for recording whose subscription is about to be created."""

    name: str
    typename: str
    cls: type
    publishers: list[TopicEndpointInfo]

    @property
    def latched(self) -> bool:
        return all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                   for p in self.publishers)


class Recorder(FracmonNode):
    """Subscribes to every (selected) topic it discovers and writes it to :attr:`bag`."""

    FIXED_PARAMETERS = frozenset({"topics", "exclude", "output", "discovery_period",
                                  "flush_period", "queue_depth"})
    """All of its parameters: fixed at start-up (setting one to its value is accepted)."""

    def __init__(self, node_name: str = "recorder", **kwargs: object) -> None:
        super().__init__(node_name, **kwargs)
        guard_fixed(self, lambda name: name in self.FIXED_PARAMETERS)
        topics = declare_string_array(self, "topics",
                                      _descriptor("topics to record; empty = every topic"))
        exclude = self.declare_parameter(
            "exclude", "", _descriptor("regex: matching topics are not recorded")).value
        output = self.declare_parameter(
            "output", "", _descriptor("bag directory (default runs/<time>/bag)")).value
        discovery = self.declare_parameter(
            "discovery_period", 0.5,
            _descriptor("seconds between graph searches", low=0.05, high=60.0)).value
        flush = self.declare_parameter(
            "flush_period", 1.0,
            _descriptor("seconds between flushes to disk", low=0.1, high=3600.0)).value
        self.queue_depth = self.declare_parameter(
            "queue_depth", 1000,
            _descriptor("keep-last depth of each subscription", low=1, high=100000,
                        integer=True)).value
        self.wants = TopicFilter((self.resolve_topic_name(t) for t in topics if t), exclude)
        """Whether a topic is selected by ``topics`` and ``exclude``."""
        self._types = TypeDefinitions()
        self.bag = BagWriter(output or default_output_path(),
                             custom_data={"fracmon.recorder": self.get_fully_qualified_name()})
        self.bag.open()
        self._recording: dict[str, _Recording] = {}
        self._skipped: dict[str, str] = {}
        self._warned: set[tuple[str, ...]] = set()
        self.loss = LossTracker()
        """Received and missing messages per topic."""
        self._loss_reported: dict[str, tuple[int, int, int]] = {}
        self._loss_json = ""
        self.lost_events: str = "supported"
        """Whether the RMW reports DDS sample-lost events (else why not)."""
        self.failure: str | None = None
        """Why writing to the bag failed (then the recording stops)."""
        self.unwritten: Counter[str] = Counter()
        """Messages received after the failed write, per topic (not in the bag)."""
        self._take_until: float | None = None
        """Monotonic time after which queued messages are no longer taken (set by :meth:`drain`;
        None while recording)."""
        self.left_queued = 0
        """Messages still queued when :data:`TAKE_LIMIT` ran out (taken, counted as lost, not
        written)."""
        self.stop_requested: Callable[[], bool] = lambda: False
        """Whether a stop signal came (set by :func:`main`): a callback taking a batch of queued
        messages ends it then, so the main loop notices the signal at once (a batch of 64 large
        blocks is seconds of writing on a loaded machine); :meth:`drain` takes the rest, for
        :data:`TAKE_LIMIT` seconds."""
        self.hurry: Callable[[], None] = lambda: None
        """Called when a callback stopped at its batch limit (set by :func:`main` to the
        executor's :meth:`~fracmon_ros.ros.executors.PacedExecutor.hurry`)."""
        self._durable_positions: dict[str, dict[str, int]] = {}
        self._block_publishers: dict[str, list[str]] = {}
        """Block topics with several publishers: their nodes."""
        self._discoveries = 0
        self._counted_nodes: frozenset[tuple[str, str]] = frozenset()
        self._unnamed: set[str] = set()
        """Topics with a publisher whose node name the graph did not know yet."""
        self.get_logger().info(f"recording to {self.bag.path}")
        self.diagnostics = DiagnosticsReporter(self, hardware_id="recorder")
        self.diagnostics.add("recording", self.status)
        self._discovery_timer = self.create_timer(discovery, self.discover)
        self._flush_timer = self.create_timer(flush, self.flush)

    # -- topic selection and subscription -----------------------------------------------------
    def discover(self) -> None:
        """Subscribe to selected topics that appeared since the last search."""
        if not self.bag.is_open:
            return
        pending: list[_Pending] = []
        self._discoveries += 1
        recount = self._recount_due()
        for name in list(self._unnamed):
            self._note_publishers(name, self.get_publishers_info_by_topic(name))
        for name, types in self.get_topic_names_and_types():
            if name in self._skipped or not self.wants(name):
                continue
            recording = self._recording.get(name)
            if recording is not None:
                if not recount:
                    continue
                count = self.count_publishers(name)
                if count != recording.publishers:  # only then ask for the QoS of each
                    recording.publishers = count
                    publishers = self.get_publishers_info_by_topic(name)
                    self._check_publishers(recording, publishers)
                    self._note_publishers(name, publishers)
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if publishers:
                item = self._select(name, types, publishers)
                if item is not None:
                    pending.append(item)
        # subscribe first (volatile topics first: their messages are gone if we are late),
        # register in the bag (the slow part) afterwards; no callback runs in between
        pending.sort(key=lambda p: p.latched)
        started = [self._subscribe(item) for item in pending]
        for recording, item in zip(started, pending, strict=True):
            self._register(recording, item.publishers)

    def _recount_due(self) -> bool:
        """Whether this discovery counts the recorded topics' publishers again (see
        :data:`RECOUNT_EVERY`)."""
        if self._discoveries % RECOUNT_EVERY:
            return False
        nodes = frozenset(self.get_node_names_and_namespaces())
        changed, self._counted_nodes = nodes != self._counted_nodes, nodes
        return changed or self._discoveries % FULL_RECOUNT_EVERY == 0

    def _warn_once(self, key: tuple[str, ...], text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def _select(self, name: str, types: Sequence[str],
                publishers: list[TopicEndpointInfo]) -> _Pending | None:
        typename = types[0]
        if len(types) > 1:
            self._warn_once(("types", name),
                            f"{name} has several types {list(types)}; recording {typename}")
        try:
            cls = import_message_type(typename)
        except ValueError as exc:
            self._skipped[name] = str(exc)
            self.get_logger().warning(f"not recording {name}: {exc}")
            return None
        return _Pending(name, typename, cls, publishers)

    def _subscribe(self, item: _Pending) -> _Recording:
        qos = subscription_qos(item.publishers, self.queue_depth)
        recording = _Recording(item.name, item.typename, None, qos.reliability, qos.durability,
                               len(item.publishers))
        self.loss.add_topic(item.name, item.typename)
        # given callbacks come with rclpy's default handlers unless told otherwise (FracmonNode
        # drops them only when none are given); _check_publishers warns about QoS itself
        events = SubscriptionEventCallbacks(message_lost=self._lost_handler(item.name),
                                            use_default_callbacks=False)
        try:
            recording.subscription = self.create_subscription(
                item.cls, item.name, self._writer_for(recording), qos, raw=True,
                event_callbacks=events)
        except UnsupportedEventTypeError as exc:
            self.lost_events = f"unsupported by this RMW ({exc})"
            self._warn_once(("lost-events",), f"DDS sample-lost events are {self.lost_events}; "
                            "loss is detected from sequence gaps only")
            recording.subscription = self.create_subscription(
                item.cls, item.name, self._writer_for(recording), qos, raw=True)
        self._recording[item.name] = recording
        return recording

    def _register(self, recording: _Recording, publishers: list[TopicEndpointInfo]) -> None:
        name, typename = recording.name, recording.typename
        hashes = sorted({str(p.topic_type_hash) for p in publishers if p.topic_type == typename
                         and str(p.topic_type_hash).startswith("RIHS01_")})
        try:
            definition = self._types.definition(typename)
        except BagError as exc:
            definition = None
            self.get_logger().warning(f"{name}: recording without message definition: {exc}")
        announced = hashes[0] if hashes else None
        if definition is not None and announced and announced != definition.rihs01:
            self.get_logger().warning(
                f"{name}: the publisher's type hash {announced} differs from the hash of the "
                f"embedded definition of {typename} ({definition.rihs01}, from "
                f"{definition.source}); recording the publisher's")
        if definition is None and announced is None:
            self._skipped[name] = "no definition and no type hash"
            self.get_logger().warning(f"not recording {name}: no definition and no type hash")
            self.destroy_subscription(recording.subscription)
            del self._recording[name]
            return
        self._note_publishers(name, publishers)
        recording.topic = self.bag.add_topic(
            name, definition, typename=typename,
            offered_qos=[bag_qos(p.qos_profile) for p in publishers], type_hash=announced)
        self.get_logger().info(
            f"recording {name} [{typename}] {recording.reliability.name.lower()}, "
            f"{recording.durability.name.lower()}")

    def _check_publishers(self, recording: _Recording,
                          publishers: list[TopicEndpointInfo]) -> None:
        reliability, durability, name = recording.reliability, recording.durability, \
            recording.name
        for pub in publishers:
            offered = pub.qos_profile
            if (reliability == ReliabilityPolicy.RELIABLE
                    and offered.reliability != ReliabilityPolicy.RELIABLE) or (
                    durability == DurabilityPolicy.TRANSIENT_LOCAL
                    and offered.durability != DurabilityPolicy.TRANSIENT_LOCAL):
                who = f"{pub.node_namespace.rstrip('/')}/{pub.node_name}"
                self._warn_once(
                    ("qos", name, who),
                    f"{name}: new publisher {who} offers {offered.reliability.name.lower()}, "
                    f"{offered.durability.name.lower()}, incompatible with the recording "
                    f"subscription; its messages are not recorded")

    def _note_publishers(self, name: str, publishers: list[TopicEndpointInfo]) -> None:
        """Name each publisher in the loss record; warn on a block topic with several."""
        nodes = sorted(node_of(p) or "(node not yet known)" for p in publishers)
        self._unnamed.discard(name)
        for pub in publishers:
            if node_of(pub):
                self.loss.labels[bytes(pub.endpoint_gid)] = node_of(pub)
            else:  # discovered before its node: ask again at the next discovery
                self._unnamed.add(name)
        if name in self.loss.topics and self.loss.is_blocks(name) and len(publishers) > 1:
            self._block_publishers[name] = nodes
            self._warn_once(("publishers", name, *nodes),
                            f"{name}: {len(nodes)} publishers of sample blocks ({', '.join(nodes)})"
                            "; their streams are interleaved in the bag (counted apart in "
                            "fracmon.loss)")
        else:
            self._block_publishers.pop(name, None)

    def _writer_for(self, recording: _Recording) -> Callable[[bytes, MessageInfo], None]:
        write, observe, name = self.bag.write, self.loss.observe, recording.name

        def handle(data: bytes, info: MessageInfo) -> None:
            topic = recording.topic
            if topic is None:  # its registration failed: the subscription is being removed
                return
            if self.failure is not None:
                self.unwritten[name] += 1
                return
            try:
                write(topic, info.get("received_timestamp") or time.time_ns(), data)
            except BagWriteFailed as exc:
                self._write_failed(exc)
                self.unwritten[name] += 1
                return
            gid = info.get("publisher_gid")
            problem = observe(name, data, gid["data"] if gid else b"",
                              info.get("publication_sequence_number"))
            if problem is not None:
                self._warn_once(("undecodable", name),
                                f"{name}: a message is not a readable sample block ({problem});"
                                " recorded as received, not counted for loss")

        def take_queued(limit: int) -> int:
            sub, done = recording.subscription, 0
            try:
                with sub.handle:
                    while done < limit:
                        if self._take_until is None and self.stop_requested():
                            break  # the main loop ends now; drain() goes on
                        taken = sub.handle.take_message(sub.msg_type, True)
                        if taken is None:
                            break
                        if self._take_until is not None and time.monotonic() > self._take_until:
                            self.loss.not_written(name)  # out of time: counted, not written
                            self.left_queued += 1
                        else:
                            handle(*taken)
                        done += 1
                    else:
                        self.hurry()  # more may be queued: the next round at once
            except InvalidHandle:  # destroyed meanwhile (shutting down)
                pass
            return done

        def on_message(data: bytes, info: MessageInfo) -> None:
            # The executor costs more per message than writing it: take what else is queued
            # on this subscription here (a bounded batch, so other topics get their turn).
            handle(data, info)
            take_queued(DRAIN_BATCH)

        recording.take_queued = take_queued
        return on_message

    def _lost_handler(self, name: str) -> Callable[[QoSMessageLostInfo], None]:
        def on_lost(info: QoSMessageLostInfo) -> None:
            self.loss.message_lost(name, info.total_count_change)

        return on_lost

    # -- loss reporting -------------------------------------------------------------------------
    def flush(self) -> None:
        """Put the loss counts into the bag's metadata, flush the bag and warn about topics
        that lost something since the last flush."""
        if self.failure is not None:
            return
        self._update_loss()
        try:
            self.bag.flush()
        except BagWriteFailed as exc:
            self._write_failed(exc)
            return
        self._durable_positions = {name: self.loss.next_indices(name)
                                   for name in self.loss.topics if self.loss.is_blocks(name)}

    def _write_failed(self, exc: BagWriteFailed) -> None:
        """The first failed write: stop (the main loop finishes the bag and exits)."""
        if self.failure is not None:
            return
        self.failure = exc.reason
        self._discovery_timer.cancel()
        self._flush_timer.cancel()
        self.get_logger().error(f"{exc}; stopping the recording")
        self.diagnostics.publish_now()

    def finish_after_failure(self) -> str:
        """After a failed write: end the subscriptions, finish the bag with what is on disk
        and the failure record; returns the one line to exit with."""
        for recording in self._recording.values():
            self.destroy_subscription(recording.subscription)
        self._recording.clear()
        on_disk = dict(self.bag.durable)
        record = {
            "reason": self.failure, "messages_on_disk": on_disk,
            "not_written_from": {
                name: {"message": on_disk.get(name, 0),
                       **({"sample_index": self._durable_positions.get(name, {})}
                          if self.loss.is_blocks(name) else {})}
                for name in self.loss.topics},
            "received_after_failure": dict(self.unwritten)}
        self.diagnostics.publish_now()
        counts = self.bag.finish_after_failure({"fracmon.write_failure": json.dumps(
            record, separators=(",", ":"), sort_keys=True), "fracmon.loss": self.loss.to_json()})
        return (f"{self.bag.path}: write failed ({self.failure}); recording stopped, the bag "
                f"holds {sum(counts.values())} messages written before the failure "
                "(fracmon.write_failure in its metadata says from where on nothing was written)")

    def _update_loss(self) -> None:
        text = self.loss.to_json()
        if text != self._loss_json and self.bag.is_open:
            self._loss_json = text
            self.bag.set_custom_data("fracmon.loss", text)
        for name, loss in self.loss.missing().items():
            now = (loss.lost, loss.lost_samples, loss.before_start)
            if self._loss_reported.get(name) != now:
                self._loss_reported[name] = now
                self.get_logger().warning(f"{name}: {self._describe_loss(name)}")

    def _describe_loss(self, name: str) -> str:
        loss = self.loss.topic(name)
        parts = []
        if loss.lost:
            parts.append(f"{loss.lost} messages lost while recording")
        if loss.lost_samples:
            parts.append(f"{loss.lost_samples} samples missing")
        if loss.before_start:
            parts.append(f"{loss.before_start} blocks ({loss.before_start_samples} samples) "
                         "published before the first one received")
        return f"{'; '.join(parts)} (received {loss.received})"

    def status(self) -> Status:
        """``/diagnostics``: OK while nothing is missing, WARN once anything is (or a block
        topic has several publishers), ERROR once a write failed."""
        topics = self.loss.topics
        values: dict[str, object] = {
            "topics": len(topics), "received": sum(t.received for t in topics.values()),
            "lost": sum(t.lost for t in topics.values()),
            "lost_samples": sum(t.lost_samples for t in topics.values()),
            "before_start": sum(t.before_start for t in topics.values()),
            "dds_sample_lost_events": self.lost_events, "bag": str(self.bag.path)}
        for name, loss in sorted(topics.items()):
            values[f"{name}: received"] = loss.received
            values[f"{name}: lost"] = loss.lost
            if self.loss.is_blocks(name):
                values[f"{name}: lost_samples"] = loss.lost_samples
                values[f"{name}: before_start"] = loss.before_start
        for name in topics:
            values[f"{name}: publishers"] = self.loss.publishers(name)
        if self.failure is not None:
            values["write_failure"] = self.failure
            return Status(ERROR, f"write failed: {self.failure}; recording stopped with "
                          f"{sum(self.bag.durable.values())} messages on disk", values)
        several = "; ".join(f"{len(nodes)} publishers of sample blocks on {name} "
                            f"({', '.join(nodes)})"
                            for name, nodes in sorted(self._block_publishers.items()))
        missing = self.loss.missing()
        if not missing:
            if several:
                return Status(WARN, several, values)
            return Status(OK, f"recording {len(topics)} topics, nothing lost", values)
        lost = sum(t.lost for t in missing.values())
        early = sum(t.before_start for t in missing.values())
        text = (f"{lost} messages lost on {sum(1 for t in missing.values() if t.lost)} topics"
                if lost else "no message lost while recording")
        if early:
            text += f"; {early} blocks published before the first one received"
        return Status(WARN, f"{text}; {several}" if several else text, values)

    # -- shutdown -------------------------------------------------------------------------------
    @property
    def message_total(self) -> int:
        """Messages written so far."""
        return sum(self.bag.counts.values())

    def drain(self, executor: SingleThreadedExecutor, idle: float = 0.1,
              limit: float = 0.5) -> None:
        """Stop discovery and take the messages still queued: spin until nothing arrived for
        ``idle`` seconds (at most ``limit`` seconds); from now on queued messages are taken for
        :data:`TAKE_LIMIT` seconds at most (here and in :meth:`close`)."""
        self._discovery_timer.cancel()
        self._flush_timer.cancel()
        if isinstance(executor, PacedExecutor):
            executor.interval = 0.0  # stopping: take what is queued at once
        self._take_until = time.monotonic() + TAKE_LIMIT
        deadline = time.monotonic() + min(limit, TAKE_LIMIT)
        last, quiet_since = self.message_total, time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - quiet_since < idle:
            executor.spin_once(timeout_sec=0.02)
            if self.message_total != last:
                last, quiet_since = self.message_total, time.monotonic()

    def close(self) -> dict[str, int]:
        """Close the bag and log what was recorded and what was lost; returns the counts per
        topic."""
        for recording in self._recording.values():
            # whatever is still in the reader's queue goes into the bag, not away with it
            if recording.take_queued is not None:
                recording.take_queued(self.queue_depth)
            self.destroy_subscription(recording.subscription)
        self._recording.clear()
        self._update_loss()
        self.diagnostics.publish_now()
        counts = self.bag.close()
        log = self.get_logger()
        log.info(f"recorded {sum(counts.values())} messages on {len(counts)} topics "
                 f"to {self.bag.path}")
        for name, count in sorted(counts.items()):
            if name in self.loss.missing():
                log.warning(f"  {name}: {count} — {self._describe_loss(name)}")
            else:
                log.info(f"  {name}: {count}")
        for name, why in sorted(self._skipped.items()):
            log.info(f"  {name}: not recorded ({why})")
        if self.left_queued:
            log.warning(f"{self.left_queued} messages still queued {TAKE_LIMIT:g} s after the "
                        "stop signal are not in the bag (so that it closes in time); counted as "
                        "lost (left_at_stop)")
        return counts


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``recorder``; exit status 0 after a clean stop, 2 on bad parameters, 1 on
    a bag error or after a failed write (the bag finished with what was on disk); closing (drain,
    bag, node) is bounded like every node's (:func:`~fracmon_ros.ros.lifetime.close_then_exit`),
    with its own budget (status 3 after ``RECORDER_CLOSE_TIMEOUT``, 4 s: the bag is closed
    first), and the process ends right after it. Returns only when rclpy could not be
    initialised (2)."""
    if not init_rclpy(argv, "recorder"):
        return 2
    stop = StopSignals()
    die_with_parent()
    recorder: Recorder | None = None
    executor: SingleThreadedExecutor | None = None
    budget = close_timeout(RECORDER_CLOSE_TIMEOUT)
    refused = False
    try:
        try:
            recorder = Recorder()
        except (BagError, ValueError, ParameterException) as exc:
            print(f"recorder: error: {exc}", file=sys.stderr)
            refused = True
        except Exception as exc:
            if not report_security_failure(exc, "recorder"):
                raise
            refused = True
        if recorder is not None:
            recorder.stop_requested = lambda: stop.requested is not None
            executor = PacedExecutor(WAIT_INTERVAL)
            recorder.hurry = executor.hurry
            executor.add_node(recorder)
            topics = 0
            while stop.requested is None and rclpy.ok() and recorder.failure is None:
                if len(recorder._recording) != topics:  # new subscriptions: a new pace
                    topics = len(recorder._recording)
                    executor.interval = recorder_pace(recorder)
                executor.spin_once(timeout_sec=0.1)
    except BaseException:  # a bug: still finish the bag, then let Python report it (status 1)
        with bounded_close("recorder", budget):
            _close(recorder, executor, stop)
        raise

    def close() -> int:
        status = _close(recorder, executor, stop)
        return 2 if refused else status

    # the bag closed and the node gone, the process ends at once (ros/lifetime.py)
    close_then_exit("recorder", close, budget)


def _close(recorder: Recorder | None, executor: SingleThreadedExecutor | None,
           stop: StopSignals) -> int:
    """Drain, close the bag, destroy the node, shut rclpy down; the exit status."""
    status = 0
    try:
        if recorder is not None and recorder.failure is not None:
            print(f"recorder: error: {recorder.finish_after_failure()}", file=sys.stderr)
            status = 1
        elif recorder is not None and executor is not None:
            recorder.get_logger().info(f"{stop.name or 'shutdown'}: closing the bag")
            recorder.drain(executor)
            recorder.close()
    except BagError as exc:
        print(f"recorder: error: {exc}", file=sys.stderr)
        status = 1
    finally:
        if recorder is not None:
            if recorder.bag.is_open:  # stopped by an unexpected error: still finish the bag
                try:
                    recorder.bag.close()
                except BagError:
                    recorder.bag.abort()
            recorder.diagnostics.wait_delivered()  # the last status, an ERROR after a failure
            recorder.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
