"""Which nodes publish on an input topic, and whether this node should trust it.

rclpy 7.1.6 cannot tell one sample's publisher: the message info its
executors hand to a callback carries no publisher GID (only the timestamps and
sequence numbers), and the C++ ``EventsExecutor`` the nodes spin on fails on
callbacks that take message info at all. So identity is checked on the ROS
graph instead: a topic is *trusted* while every publisher on it belongs to the
accepted node (by node name; an endpoint whose node is not yet known counts as
a stranger). Samples cannot be sorted once a stranger publishes, so a node
must then drop them all. :class:`SourceGuard` answers that per sample from
the publishers read by :meth:`SourceGuard.refresh`, which the node calls from
a timer every 20 ms (~50 us a topic): a stranger's samples can be used for up
to that long after it appeared. The graph itself is not secured
by this: a stranger can take the accepted node's name. See
docs/controller_safety.md (SROS2 enclaves).
"""

from __future__ import annotations

from rclpy.node import Node

__all__ = ["SourceGuard"]


class SourceGuard:
    """Publishers of ``topic`` against the one accepted node ``accepted`` (a node name, any namespace)."""

    def __init__(self, node: Node, topic: str, accepted: str) -> None:
        self._node = node
        self.topic = node.resolve_topic_name(topic)
        self.accepted = accepted
        self.publishers: list[str] = []  # fully qualified node names of the publishers, as last read
        self.strangers: list[str] = []
        self.last_stranger = ""
        self.trusted = False
        self.refresh()

    def set_accepted(self, name: str) -> None:
        """Accept ``name`` from now on (a parameter change)."""
        self.accepted = name
        self.refresh()

    def refresh(self) -> bool:
        """Reread the topic's publishers from the graph; return whether the topic is trusted."""
        infos = self._node.get_publishers_info_by_topic(self.topic)
        names = [f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos]
        self.publishers = names
        self.strangers = [n for n, i in zip(names, infos) if i.node_name != self.accepted]
        if self.strangers:
            self.last_stranger = ", ".join(sorted(set(self.strangers)))
        self.trusted = bool(infos) and not self.strangers
        return self.trusted

    def accept(self) -> bool:
        """Per sample: may this sample be used? False while any stranger publishes on the topic.

        Answers from the last :meth:`refresh` (the owner calls it every 20 ms from a
        timer): a graph query per sample inside a subscription callback starved the
        EventsExecutor's delivery of that subscription (a restarted controller got no
        joint_states at all).
        """
        return self.trusted

    def describe(self) -> str:
        """One line for diagnostics: the strangers and the accepted node, or '' when trusted."""
        if self.strangers:
            return f"{self.topic} from {', '.join(sorted(set(self.strangers)))} besides the accepted {self.accepted}: samples dropped"
        if not self.publishers:
            return f"no publisher on {self.topic} (accepted: {self.accepted})"
        return ""
