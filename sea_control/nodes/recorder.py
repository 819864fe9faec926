"""``sea_recorder``: records the suite's topics into an MCAP file that rosbag2 and MCAP tools open.

Key decisions:

- subscriptions are raw (``raw=True``): the CDR bytes DDS delivers go into the file, never deserialized;
- they sit in a callback group the executor never runs: every ``poll_period`` the recorder takes the
  queued messages itself, in batches (one callback per message cost about half a core); the executor
  serves only the timers and the parameter services;
- the suite's own topics are subscribed at start, before any publisher exists, the rest by discovery;
- every thread of the recorder is put back to normal scheduling, off the control nodes' real-time budget.

The file layout is :mod:`sea_control.recording`'s; a SIGKILL leaves the completed chunks readable
(:mod:`sea_control.recording.writer`).

Reference: docs/recording.md, "What a recording holds" and "Recording".
"""

from __future__ import annotations

import importlib
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.callback_groups import CallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

import sea_msgs_py as contract
from sea_control.recording import (
    SEA_METADATA,
    RecordingError,
    RecordingWriter,
    StampGaps,
    header_stamp_ns,
    message_definition,
)
from sea_control.recording.rosbag2 import qos_profile

from .diagnostics import publish_statuses, status
from .params import check_overrides
from .process import build_node, normal_scheduling, stop_on_signals

__all__ = ["SeaRecorder", "TopicCount", "message_class", "qos_to_dict", "main"]

_IGNORED = ("/parameter_events",)
_ROSOUT = "/rosout"


def qos_to_dict(qos: QoSProfile) -> dict[str, Any]:
    """An rclpy QoS profile in rosbag2's version 9 layout
    (:func:`~sea_control.recording.rosbag2.qos_profile`)."""
    return qos_profile(
        qos.history.name.lower(),
        int(qos.depth),
        qos.reliability.name.lower(),
        qos.durability.name.lower(),
        deadline_ns=qos.deadline.nanoseconds,
        lifespan_ns=qos.lifespan.nanoseconds,
        liveliness=qos.liveliness.name.lower(),
        liveliness_lease_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


def message_class(type_name: str) -> type:
    """The Python message class of ``pkg/msg/Type`` (imports its package)."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class _TakenDirectly(CallbackGroup):
    """A callback group the executor never runs: the recorder takes these subscriptions' messages itself."""

    def can_execute(self, entity: Any) -> bool:
        return False

    def beginning_execution(self, entity: Any) -> bool:
        return False

    def ending_execution(self, entity: Any) -> None:
        return None


@dataclass
class TopicCount:
    """Per-topic counts: received (and written) messages, and gaps for periodic stamped topics."""

    received: int = 0
    gaps: StampGaps | None = None

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"received": self.received}
        if self.gaps is not None:
            out.update(self.gaps.summary())
        return out


class SeaRecorder(Node):
    """Raw-subscription recorder of the suite's topics."""

    def __init__(self) -> None:
        super().__init__("sea_recorder")
        default_out = time.strftime("sea_%Y%m%d_%H%M%S.mcap", time.gmtime())
        d = ParameterDescriptor
        self.declare_parameter("output", default_out, d(description="MCAP file to write", read_only=True))
        self.declare_parameter(
            "topics",
            [""],
            d(
                description="Topics to record; empty: everything under namespace plus /diagnostics",
                read_only=True,
            ),
        )
        self.declare_parameter(
            "namespace",
            contract.NAMESPACE,
            d(description="Namespace recorded when topics is empty", read_only=True),
        )
        self.declare_parameter(
            "expected_rates",
            [f"{contract.JOINT_STATES}=1000"],
            d(description="topic=Hz of stamped periodic topics whose gaps are counted", read_only=True),
        )
        self.declare_parameter(
            "compression", "zstd", d(description="Chunk compression: zstd, lz4 or none", read_only=True)
        )
        self.declare_parameter(
            "chunk_size",
            256 * 1024,
            d(description="Uncompressed chunk size [bytes]; the most a SIGKILL can lose", read_only=True),
        )
        self.declare_parameter(
            "split_size",
            0,
            d(description="Start a new file after this many bytes (0: never)", read_only=True),
        )
        self.declare_parameter(
            "split_duration",
            0.0,
            d(description="Start a new file after this many seconds (0: never)", read_only=True),
        )
        self.declare_parameter(
            "queue_depth", 1000, d(description="Queue depth of each subscription", read_only=True)
        )
        self.declare_parameter(
            "poll_period", 0.005, d(description="How often queued messages are taken [s]", read_only=True)
        )
        self.declare_parameter(
            "discovery_period", 0.5, d(description="How often new topics are looked for [s]", read_only=True)
        )
        self.declare_parameter(
            "diagnostics_period",
            1.0,
            d(description="Period of the recorder's /diagnostics status [s]", read_only=True),
        )
        check_overrides(self)  # a typo in a parameter name is an error, before any file is touched
        p = self.get_parameter
        self.output = str(p("output").value)
        self._namespace = str(p("namespace").value).rstrip("/") or "/"
        self._explicit = [self._absolute(t) for t in p("topics").value if t]
        self._rates = self._parse_rates(list(p("expected_rates").value))
        self._depth = int(p("queue_depth").value)
        self.poll_period = float(p("poll_period").value)
        self._direct = _TakenDirectly()
        self._batch: list[tuple[int, int, str, bytes, TopicCount]] = []
        self.failed: str | None = None
        self.counts: dict[str, TopicCount] = {}
        self._subs: dict[str, Any] = {}
        self.writer = RecordingWriter(
            self.output,
            compression=str(p("compression").value),
            chunk_size=int(p("chunk_size").value),
            split_size=int(p("split_size").value),
            split_duration_ns=int(float(p("split_duration").value) * 1e9),
            metadata={SEA_METADATA: {"source": "sea_recorder", "namespace": self._namespace}},
        )
        self._diag_pub = self.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS, contract.DIAGNOSTICS_QOS
        )
        self._unregistered: dict[str, str] = {}  # subscribed at start, no channel yet: topic -> type
        for topic, (type_name, qos) in self._suite_topics().items():
            self._subscribe(topic, type_name, qos)
        self._unmatched = set(self._unregistered)  # subscribed at start, no publisher matched yet
        self._discover()
        self.create_timer(float(p("discovery_period").value), self._discover)
        self._match_timer = self.create_timer(0.05, self._note_matches)
        self.create_timer(float(p("diagnostics_period").value), self._publish_diagnostics)
        self._demoted_threads = normal_scheduling()  # off the control path: no real-time budget (process.py)
        self.get_logger().info(f"recording to {self.output}")

    # ------------------------------------------------------------------ topics
    def _absolute(self, name: str) -> str:
        return name if name.startswith("/") else f"{self._namespace.rstrip('/')}/{name}"

    def _parse_rates(self, entries: list[str]) -> dict[str, float]:
        rates = {}
        for entry in entries:
            if not entry:
                continue
            topic, sep, hz = entry.rpartition("=")
            try:
                rate = float(hz)
            except ValueError:
                rate = 0.0
            if not sep or not topic or not rate > 0:
                raise ValueError(f"expected_rates: {entry!r} is not topic=Hz with Hz > 0")
            rates[self._absolute(topic)] = rate
        return rates

    def _wanted(self, topic: str) -> bool:
        if self._explicit:
            return topic in self._explicit
        if topic.startswith(_IGNORED):
            return False
        ns = self._namespace.rstrip("/")
        return topic in (contract.DIAGNOSTICS, _ROSOUT) or topic.startswith(ns + "/")

    def _suite_topics(self) -> dict[str, tuple[str, QoSProfile]]:
        """The contract's topics of the recorded namespace: ``{topic: (type, subscription QoS)}``."""

        def qos(reliable: bool, latched: bool = False) -> QoSProfile:
            return QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self._depth,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            )

        ns = self._namespace
        topics = {t.qualified(ns): (t.type_name, qos(t.reliable)) for t in contract.TOPICS}
        topics |= {
            # rcl_lifecycle publishes transition_event reliable and volatile
            contract.qualified("~/transition_event", ns, contract.DRIVER_NODE): (
                "lifecycle_msgs/msg/TransitionEvent",
                qos(True),
            ),
            # rcl's rosout publishers are transient local (depth 1000, lifespan 10 s): a recorder that
            # matches late still gets the last 10 s of every node's log
            _ROSOUT: ("rcl_interfaces/msg/Log", qos(True, latched=True)),
        }
        return {t: v for t, v in topics.items() if self._wanted(t)}

    def _discover(self) -> None:
        if self.failed:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or not self._wanted(topic) or len(types) != 1:
                continue
            self._subscribe(topic, types[0])

    def _subscribe(self, topic: str, type_name: str, qos: QoSProfile | None = None) -> None:
        """Subscribe to ``topic``: with ``qos`` at once (its channel is registered when the first message
        arrives), otherwise once it has a publisher, with a QoS that matches every publisher's offer."""
        offered = []
        if qos is None:
            offered = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
            if not offered:
                return  # only subscribers so far; the next discovery pass looks again
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
            latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self._depth,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
            )
        try:
            msg_type = message_class(type_name)
            message_definition(type_name)  # the schema must exist before the first message does
            if offered:
                self.writer.add_topic(topic, type_name, [qos_to_dict(q) for q in offered])
            else:
                self._unregistered[topic] = type_name
        except (ImportError, AttributeError, LookupError, ValueError) as err:
            self.get_logger().warning(f"not recording {topic} ({type_name}): {err}")
            self._subs[topic] = None
            return
        except RecordingError as err:
            self._fail(err)
            return
        rate = self._rates.get(topic)
        count = TopicCount(gaps=StampGaps(int(round(1e9 / rate))) if rate else None)
        self.counts[topic] = count
        self._subs[topic] = self.create_subscription(
            msg_type, topic, self._callback(topic, count), qos, raw=True, callback_group=self._direct
        )
        reliable = qos.reliability == ReliabilityPolicy.RELIABLE
        self.get_logger().info(
            f"recording {topic} ({type_name}, {'reliable' if reliable else 'best effort'})"
        )

    def _note_matches(self) -> None:
        """Log when a topic subscribed at start first matches a publisher: from then on its messages are
        recorded (a volatile message published earlier, e.g. a transition, never reaches the recorder)."""
        for topic in list(self._unmatched):
            sub = self._subs.get(topic)
            n = sub.get_publisher_count() if sub is not None else 0
            if n or sub is None:
                self._unmatched.discard(topic)
            if n:
                self.get_logger().info(f"matched {topic} ({n} publisher{'s' if n > 1 else ''})")
        if not self._unmatched:
            self._match_timer.cancel()

    def _register_channels(self, topics: set[str]) -> None:
        """Channels of subscribed-at-start topics whose first messages arrived, with the offers known now."""
        for topic in topics:
            offered = [qos_to_dict(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
            self.writer.add_topic(topic, self._unregistered.pop(topic), offered)

    def _callback(self, topic: str, count: TopicCount):  # type: ignore[no-untyped-def]
        """The subscription's callback: queue the message for :meth:`take_all` to write in log-time order."""
        batch = self._batch

        def on_message(data: bytes, info: dict[str, int]) -> None:
            batch.append((info["received_timestamp"], info["source_timestamp"], topic, data, count))

        return on_message

    def take_all(self) -> int:
        """Take every queued message of every subscription and write them in log-time order; returns
        how many."""
        batch = self._batch
        for sub in list(self._subs.values()):
            if sub is None:
                continue
            with sub.handle:
                take, msg_type, callback = sub.handle.take_message, sub.msg_type, sub.callback
                while True:
                    taken = take(msg_type, True)
                    if taken is None:
                        break
                    callback(*taken)
        n = len(batch)
        if n > 1:
            batch.sort(key=lambda item: item[0])
        write = self.writer.write
        try:
            if self._unregistered:
                self._register_channels({item[2] for item in batch} & self._unregistered.keys())
            for log_time, publish_time, topic, data, count in batch:
                write(topic, data, log_time, publish_time)
                count.received += 1
                if count.gaps is not None:
                    count.gaps.add(header_stamp_ns(data))
        except RecordingError as err:
            self._fail(err)
        batch.clear()
        return n

    def _fail(self, err: RecordingError) -> None:
        """Stop recording after a write error: drop the subscriptions, say why once."""
        if self.failed:
            return
        self.failed = str(err)
        self.get_logger().error(f"recording stopped: {err}")
        for sub in self._subs.values():
            if sub is not None:
                self.destroy_subscription(sub)
        self._subs = {t: None for t in self._subs}
        self._publish_diagnostics()

    # ------------------------------------------------------------------ reporting
    def report(self) -> dict[str, dict[str, Any]]:
        """Received (and, for periodic stamped topics, expected and lost) per topic."""
        return {topic: c.summary() for topic, c in sorted(self.counts.items())}

    def _publish_diagnostics(self) -> None:
        self._demoted_threads += normal_scheduling()  # a reception thread Fast DDS started since
        values: dict[str, Any] = {
            "demoted_threads": self._demoted_threads,
            "file": self.output,
            "bytes": self.writer.bytes_written if not self.failed else 0,
            "topics": len(self.counts),
            "messages": sum(c.received for c in self.counts.values()),
        }
        lost = 0
        for topic, summary in self.report().items():
            for key, v in summary.items():
                values[f"{topic}.{key}"] = v
            lost += summary.get("lost", 0)
        if self.failed:
            level, message = DiagnosticStatus.ERROR, f"recording stopped: {self.failed}"
        elif lost:
            level, message = (
                DiagnosticStatus.WARN,
                (
                    f"recording; {lost} samples missing from periodic topics "
                    "(lost, or never published: see the driver's skipped_ticks)"
                ),
            )
        else:
            level, message = DiagnosticStatus.OK, f"recording {len(self.counts)} topics"
        publish_statuses(self, self._diag_pub, status("sea_recorder", level, message, **values))

    def spin(self, stopping: threading.Event) -> None:
        """Serve timers and services, and take queued messages every ``poll_period``, until ``stopping``."""
        executor = SingleThreadedExecutor()
        executor.add_node(self)
        try:
            while not stopping.is_set() and rclpy.ok():
                executor.spin_once(timeout_sec=self.poll_period)
                self.take_all()
        finally:
            executor.remove_node(self)
            executor.shutdown()

    def drain(self, quiet: float = 0.1, limit: float = 2.0) -> None:
        """Take what is still queued after a stop request, until ``quiet`` s pass without a message."""
        deadline = time.monotonic() + limit
        quiet_since = time.monotonic()
        while time.monotonic() < deadline and not self.failed:
            if self.take_all():
                quiet_since = time.monotonic()
            elif time.monotonic() - quiet_since >= quiet:
                break
            time.sleep(0.005)

    def finish(self) -> int:
        """Close the file and print the per-topic report; the exit status (0 ok, 1 failed)."""
        try:
            paths = self.writer.close()
        except RecordingError as err:
            self.failed = self.failed or str(err)
            paths = []
        for topic, s in self.report().items():
            line = f"{topic}: received {s['received']}"
            if "expected" in s:
                line += (
                    f" of {s['expected']} expected ({s['lost']} lost; "
                    f"{s['gaps']} stamp steps over 1.8 periods)"
                )
            print(f"sea_recorder: {line}", flush=True)
        if self.failed:
            print(f"sea_recorder: error: {self.failed}", file=sys.stderr, flush=True)
            return 1
        print(f"sea_recorder: wrote {', '.join(str(p) for p in paths)}", flush=True)
        return 0


def main(args: list[str] | None = None) -> None:
    """Run ``sea_recorder`` until SIGINT/SIGTERM (or a write error), then finish the file."""
    # Handlers first: a signal during the (slow) start-up ends the recording once the node is built.
    with stop_on_signals() as stopping:
        node = build_node(SeaRecorder, "sea_recorder", args, errors=(RecordingError, ValueError))

        def stop_when_failed() -> None:
            if node.failed:
                stopping.set()

        node.create_timer(0.1, stop_when_failed)
        node.spin(stopping)
        node.drain()
    status = node.finish()
    node.destroy_node()
    rclpy.try_shutdown()
    raise SystemExit(status)


if __name__ == "__main__":
    main()
