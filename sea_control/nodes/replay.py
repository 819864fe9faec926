"""``sea_replay``: publishes a recording's messages on their topics with their original timing.

The stored bytes are published as they are (never deserialized), in log-time order through a 0.5 s
reorder window, on absolute deadlines of the monotonic clock, each topic with the QoS its publishers
offered when it was recorded (``offered_qos_profiles``), as ``ros2 bag play`` does.

Reference: docs/recording.md, "Replay" (parameters, ``~/resume``, exit status).
"""

from __future__ import annotations

import heapq
import threading
import time
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from sea_control.recording import RecordedMessage, Recording
from sea_control.recording.rosbag2 import parse_qos_yaml

from .params import check_overrides
from .process import build_node, stop_on_signals
from .recorder import message_class

__all__ = ["SeaReplay", "offered_qos", "main"]

_REORDER_NS = 500_000_000


def offered_qos(text: str) -> QoSProfile:
    """The QoS to offer from a channel's ``offered_qos_profiles`` YAML (reliable if absent).

    Reliability and durability are the recorded publishers'; the depth is at least
    100, so a burst after a late wake-up is not overwritten before a reliable
    subscriber acknowledged it.
    """
    profiles = parse_qos_yaml(text)
    if not profiles:
        return QoSProfile(depth=100)
    reliable = all(p["reliability"] == "reliable" for p in profiles)
    latched = all(p["durability"] == "transient_local" for p in profiles)
    depth = max(100, *(int(p["depth"]) for p in profiles))  # room for a catch-up burst
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def _input_paths(value: Any) -> list[str]:
    """The ``input`` parameter (a string or a list of strings) as a list of non-empty paths."""
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, (list, tuple)) or not all(isinstance(x, str) for x in items):
        raise ValueError(f"input: expected a file name or a list of file names, got {value!r}")
    return [x for x in items if x]


class SeaReplay(Node):
    """Publishes a recording with its original timing (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("sea_replay")
        d = ParameterDescriptor
        # dynamic_typing: a string or a string array, so -p input:=run.mcap and input:=[a.mcap, b.mcap]
        # both work
        self.declare_parameter(
            "input",
            [""],
            d(
                description="Recording: a file, a bag directory or a list of files in order",
                read_only=True,
                dynamic_typing=True,
            ),
        )
        self.declare_parameter("rate", 1.0, d(description="Playback speed factor", read_only=True))
        self.declare_parameter(
            "start_offset", 0.0, d(description="Skip this many seconds at the start [s]", read_only=True)
        )
        self.declare_parameter("loop", False, d(description="Start again at the end", read_only=True))
        self.declare_parameter(
            "topics", [""], d(description="Replay only these topics (empty: all)", read_only=True)
        )
        self.declare_parameter("remap", [""], d(description="from=to topic renames", read_only=True))
        self.declare_parameter(
            "clock", False, d(description="Publish /clock with the recorded time", read_only=True)
        )
        self.declare_parameter(
            "clock_period", 0.01, d(description="Minimum period of /clock messages [s]", read_only=True)
        )
        self.declare_parameter(
            "wait_for_subscribers",
            0,
            d(description="Wait until every topic has this many subscribers", read_only=True),
        )
        self.declare_parameter(
            "wait_timeout", 30.0, d(description="Longest wait for subscribers [s]", read_only=True)
        )
        self.declare_parameter(
            "start_paused", False, d(description="Start only when ~/resume is called", read_only=True)
        )
        check_overrides(self)  # a typo in a parameter name is an error, before any file is touched
        p = self.get_parameter
        paths = [Path(x) for x in _input_paths(p("input").value)]
        if not paths:
            raise ValueError("input: no recording given (-p input:=run.mcap)")
        self.recording = Recording.open(paths)
        self.rate = float(p("rate").value)
        if self.rate <= 0:
            raise ValueError(f"rate must be > 0, got {self.rate}")
        self.offset_ns = int(float(p("start_offset").value) * 1e9)
        self.loop = bool(p("loop").value)
        self.only = {t for t in p("topics").value if t}
        self.remap = dict(self._pair(e) for e in p("remap").value if e)
        self.clock_period_ns = int(float(p("clock_period").value) * 1e9)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if p("clock").value else None
        self.topic_publishers: dict[str, Any] = {}
        self.published = 0
        self.resumed = threading.Event()
        if not p("start_paused").value:
            self.resumed.set()
        self.create_service(Trigger, "~/resume", self._on_resume)
        self._prepare()

    @staticmethod
    def _pair(entry: str) -> tuple[str, str]:
        src, sep, dst = entry.partition("=")
        if not sep or not src or not dst:
            raise ValueError(f"remap: {entry!r} is not from=to")
        return src, dst

    def _prepare(self) -> None:
        """Create one publisher per replayed topic, with the recorded type and offered QoS."""
        for topic, type_name in self.recording.scan_channels().items():
            if self.only and topic not in self.only:
                continue
            try:
                msg_type = message_class(type_name)
            except (ImportError, AttributeError, ValueError) as err:
                self.get_logger().warning(
                    f"not replaying {topic}: no message class for {type_name!r} ({err})"
                )
                continue
            qos = offered_qos(self.recording.channel_metadata.get(topic, {}).get("offered_qos_profiles", ""))
            self.topic_publishers[topic] = self.create_publisher(msg_type, self.remap.get(topic, topic), qos)
        self.recording.truncated.clear()
        if not self.topic_publishers:
            raise ValueError(f"{', '.join(map(str, self.recording.paths))}: no topics to replay")

    def _on_resume(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = not self.resumed.is_set()
        response.message = "playing" if response.success else "already playing"
        self.resumed.set()
        return response

    def wait_for_subscribers(self, stopping: threading.Event) -> bool:
        """Wait by discovery until every publisher has ``wait_for_subscribers`` subscribers."""
        need = int(self.get_parameter("wait_for_subscribers").value)
        if need <= 0:
            return True
        deadline = time.monotonic() + float(self.get_parameter("wait_timeout").value)
        while not stopping.is_set():
            if all(pub.get_subscription_count() >= need for pub in self.topic_publishers.values()):
                return True
            if time.monotonic() > deadline:
                self.get_logger().error(f"not every topic reached {need} subscribers in time")
                return False
            time.sleep(0.01)
        return False

    def play(self, stopping: threading.Event) -> None:
        """Publish the recording (again and again with ``loop``) until it ends or ``stopping`` is set."""
        while not stopping.is_set():
            self._play_once(stopping)
            if not self.loop:
                return

    def _play_once(self, stopping: threading.Event) -> None:
        self._first: int | None = None
        self._start_wall = 0
        self._last_clock = -(1 << 62)
        pending: list[tuple[int, int, RecordedMessage]] = []
        for seq, m in enumerate(self.recording.messages(topics=list(self.topic_publishers), decode=False)):
            heapq.heappush(pending, (m.log_time, seq, m))
            while pending and pending[0][0] < m.log_time - _REORDER_NS:
                if not self._publish(heapq.heappop(pending)[2], stopping):
                    return
        while pending:
            if not self._publish(heapq.heappop(pending)[2], stopping):
                return
        for problem in self.recording.truncated:
            self.get_logger().warning(f"recording ends early: {problem}")
        self.recording.truncated.clear()

    def _publish(self, m: RecordedMessage, stopping: threading.Event) -> bool:
        """Wait until the message is due, publish it; False when ``stopping`` was set meanwhile."""
        if self._first is None:
            self._first = m.log_time + self.offset_ns
            self._start_wall = time.monotonic_ns()
        if m.log_time < self._first:
            return not stopping.is_set()
        due = self._start_wall + int((m.log_time - self._first) / self.rate)
        now = time.monotonic_ns()
        if stopping.wait((due - now) * 1e-9 if due > now else 0.0):
            return False
        if self.clock_pub is not None and m.log_time - self._last_clock >= self.clock_period_ns:
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(m.log_time, 1_000_000_000)
            self.clock_pub.publish(clock)
            self._last_clock = m.log_time
        self.topic_publishers[m.topic].publish(m.data)
        self.published += 1
        return True


def main(args: list[str] | None = None) -> None:
    """Run ``sea_replay``: publish the recording, then exit."""
    with stop_on_signals() as stopping:  # handlers first: a signal during start-up ends the replay cleanly
        node = build_node(SeaReplay, "sea_replay", args, errors=(OSError, ValueError))
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, name="sea_replay_services", daemon=True)
        spinner.start()
        if node.wait_for_subscribers(stopping):
            while not stopping.is_set() and not node.resumed.wait(0.05):
                pass
            node.play(stopping)
    print(f"sea_replay: published {node.published} messages", flush=True)
    executor.shutdown()
    spinner.join(5.0)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
