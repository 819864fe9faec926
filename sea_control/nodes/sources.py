"""Which nodes publish on an input topic, and whether this node should trust it.

rclpy 7.1.6 cannot tell one sample's publisher: the message info its
executors hand to a callback carries no publisher GID (only the timestamps and
sequence numbers), and the C++ ``EventsExecutor`` the nodes spin on fails on
callbacks that take message info at all. So identity is checked on the ROS
graph instead: a topic is *trusted* while every publisher on it belongs to the
accepted node (by node name). Samples cannot be sorted once a stranger
publishes, so a node must then drop them all.

Two reads make that tight and cheap:

- every 20 ms (a timer, ~50 us a topic) :meth:`SourceGuard.refresh` reads the
  topic's publishers from the graph and, when they are all the accepted node,
  *vets* the subscription's matched-writer count at that moment;
- per sample, :meth:`SourceGuard.accept` compares the subscription's matched
  writer count (a counter the rmw keeps, no graph query) with the vetted one.
  DDS delivers no sample from a writer before it is matched, so a new
  publisher's first sample is already refused, before any graph read names it
  (8 to 15 samples of 1 kHz topics arrived in that gap in the node tests, and the
  graph check alone would have used them). A writer leaving lowers
  the count and refuses nothing.

An endpoint the graph lists before its node's name is known (rmw's
``_NODE_NAME_UNKNOWN_``, normal for a moment after discovery) is *unidentified*:
its samples are refused like a stranger's, but for the first
:data:`IDENTIFY_GRACE` seconds diagnostics say WARN, not ERROR. A writer that
stays unnamed longer (a bare DDS writer, no ROS node) is a stranger. The
graph itself is not secured by this: a stranger can take the accepted node's
name. See docs/controller_safety.md (SROS2 enclaves).

Across hosts the names can be lost for good: a partition longer than the DDS lease drops the
remote participant, rmw forgets its node names, and when it is rediscovered its last graph message
is not delivered again (seen with Fast DDS 2.14.5 and rmw_fastrtps 8.4.3: data flowed, the
publisher stayed ``_NODE_NAME_UNKNOWN_``, its samples refused). :class:`GraphAnnouncer` makes every
publisher a guard reads re-announce its node when it gains a subscriber (docs/deployment.md).
"""

from __future__ import annotations

import time

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from std_msgs.msg import Empty

from .timers import phased_timer

__all__ = ["IDENTIFY_GRACE", "UNKNOWN_NODE", "SourceGuard", "GraphAnnouncer"]

#: Seconds an endpoint may stay unnamed in the graph (discovery in progress) before it counts as a
#: stranger. Its samples are refused meanwhile, so waiting costs nothing but the report; a restarted
#: controller stayed unnamed for more than 1 s on a loaded machine.
IDENTIFY_GRACE = 5.0

UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
"""rmw_dds_common's node name for an endpoint whose node is not known yet."""


class SourceGuard:
    """Publishers of ``topic`` against the one accepted node ``accepted`` (a node name, any namespace).

    ``subscription`` (this node's subscription to ``topic``) enables the per-sample
    matched-writer check; without it (a topic this node only publishes on) the
    guard only reports.
    """

    def __init__(
        self, node: Node, topic: str, accepted: str, subscription: Subscription | None = None
    ) -> None:
        self._node = node
        self._subscription = subscription
        self.topic = node.resolve_topic_name(topic)
        self.accepted = accepted
        self.publishers: list[str] = []  # fully qualified node names of the publishers, as last read
        self.strangers: list[
            str
        ] = []  # named strangers, and endpoints unnamed for longer than IDENTIFY_GRACE
        self.unidentified = 0  # endpoints unnamed for less than IDENTIFY_GRACE
        self.last_stranger = ""
        self.trusted = False
        self._vetted = -1  # matched-writer count at the last trusted graph read
        self._unnamed_since: float | None = None
        self._stranger_since_report = False
        self.refresh()

    def set_accepted(self, name: str) -> None:
        """Accept ``name`` from now on (a parameter change)."""
        self.accepted = name
        self.refresh()

    def _matched(self) -> int:
        return self._subscription.get_publisher_count() if self._subscription is not None else 0

    def refresh(self) -> bool:
        """Reread the topic's publishers from the graph; return whether the topic is trusted."""
        matched = self._matched()  # read before the graph: a writer matched in between is not vetted
        infos = self._node.get_publishers_info_by_topic(self.topic)
        names = [f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos]
        unnamed = [n for n, i in zip(names, infos) if i.node_name == UNKNOWN_NODE]
        now = time.monotonic()
        if not unnamed:
            self._unnamed_since = None
        elif self._unnamed_since is None:
            self._unnamed_since = now
        overdue = self._unnamed_since is not None and now - self._unnamed_since > IDENTIFY_GRACE
        named_strangers = [
            n for n, i in zip(names, infos) if i.node_name not in (self.accepted, UNKNOWN_NODE)
        ]
        self.publishers = names
        self.strangers = named_strangers + (unnamed if overdue else [])
        self.unidentified = 0 if overdue else len(unnamed)
        if self.strangers:
            self.last_stranger = ", ".join(sorted(set(self.strangers)))
            self._stranger_since_report = True
        self.trusted = bool(infos) and not self.strangers and not unnamed
        if self._subscription is not None and self.trusted and matched > len(infos):
            self.trusted = False  # the rmw matched a writer the graph does not list yet
        self._vetted = matched if self.trusted else -1
        return self.trusted

    def accept(self) -> bool:
        """Per sample: may this sample be used? False while any stranger publishes on the topic.

        The graph answer is the last :meth:`refresh` (a graph query per sample inside a
        subscription callback starved the EventsExecutor's delivery of that
        subscription); the matched-writer count is read now, so a writer matched since
        that refresh is refused at its first sample (one that left is no risk).
        """
        return self.trusted and (
            self._subscription is None or self._subscription.get_publisher_count() <= self._vetted
        )

    def describe(self) -> str:
        """One line for diagnostics: the strangers and the accepted node, or '' when trusted."""
        if self.strangers:
            return (
                f"{self.topic} from {', '.join(sorted(set(self.strangers)))} "
                f"besides the accepted {self.accepted}: samples dropped"
            )
        if self.unidentified:
            return (
                f"{self.unidentified} publisher(s) of {self.topic} not identified yet (discovery): "
                "samples dropped"
            )
        if not self.publishers:
            return f"no publisher on {self.topic} (accepted: {self.accepted})"
        return ""

    def report(self, dropped: int) -> tuple[bool, str] | None:
        """Diagnostics entry ``(is_error, text)`` for ``dropped`` samples since the last report, or None.

        ERROR while a stranger publishes, or for samples dropped since a stranger was
        seen; WARN while a publisher is being identified (start-up), or for samples
        dropped only because of that.
        """
        stranger_seen, self._stranger_since_report = self._stranger_since_report, bool(self.strangers)
        if self.strangers:
            return True, self.describe()
        if self.unidentified:
            return False, self.describe()
        if dropped and stranger_seen:
            return True, f"{dropped} samples of {self.topic} dropped (from {self.last_stranger})"
        if dropped:
            return False, f"{dropped} samples of {self.topic} dropped while a publisher was identified"
        return None


class GraphAnnouncer:
    """Re-announces ``node`` on the ROS graph when a subscriber newly matches one of its watched publishers.

    Creating and destroying a throwaway publisher (on a private topic nobody subscribes to) makes
    rmw publish the node's graph message anew, with a sequence number a rediscovered host has not
    seen, so its :class:`SourceGuard` can name this node again. The matched-subscriber counts are
    polled every :attr:`PERIOD` s (a counter the rmw keeps): publisher event callbacks would do it
    without polling, but rclpy's EventsExecutor has open crashes with them (ros2/rclpy#1644).
    ``announcements`` counts the re-announcements (diagnostics). ``phase`` places the poll on the
    nodes' timer grid (:mod:`~sea_control.nodes.timers`).
    """

    TOPIC = "~/_graph_announce"
    PERIOD = 0.1

    def __init__(self, node: Node, phase: float) -> None:
        self._node = node
        self._watched: list[tuple[Publisher, list[int]]] = []
        self.announcements = 0
        phased_timer(node, self.PERIOD, self._poll, phase)

    def watch(self, publisher: Publisher) -> Publisher:
        """Re-announce whenever ``publisher`` gains a subscriber; returns it."""
        self._watched.append((publisher, [publisher.get_subscription_count()]))
        return publisher

    def _poll(self) -> None:
        gained = False
        for publisher, last in self._watched:
            count = publisher.get_subscription_count()
            gained |= count > last[0]
            last[0] = count
        if gained:
            self._node.destroy_publisher(self._node.create_publisher(Empty, self.TOPIC, 1))
            self.announcements += 1
