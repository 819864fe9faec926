"""Subscriptions no executor spins: the node takes their samples itself, at a moment it already has.

rclpy's EventsExecutor wakes its thread for every sample of every subscription it spins. A topic
whose samples are only needed at an instant the node already runs code in (the driver's tick) is
subscribed on a hidden helper node instead, which no executor spins, and taken there; DDS still
receives the samples into the reader's history (keep-last-1 on the control path: the newest waits).
The driver's commands carry the stamp of the state they answer, so a take sorts them exactly. A
topic without one can be taken early or late relative to the state it belongs to: the controller's
``torque_setpoint`` was tried and is delivered by the executor again (docs/performance.md, "Taken,
not delivered: measured and not kept").
"""

from __future__ import annotations

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

__all__ = ["TakenSubscription"]


class TakenSubscription:
    """A subscription to ``topic`` (resolved by ``node``) on the hidden helper ``_<node>_<suffix>``.

    The helper ignores the process-wide arguments: launch_ros's ``Node(name=...)`` and ``ros2 run -r
    __node:=X`` remap ``__node`` for the whole process, which would give the helper its owner's name.
    Its topic is the one the owner's own remappings resolve ``topic`` to.
    """

    def __init__(self, node: Node, suffix: str, msg_type: type, topic: str, qos: QoSProfile) -> None:
        self.topic = node.resolve_topic_name(topic)
        self._msg_type = msg_type
        self._helper = rclpy.create_node(
            f"_{node.get_name()}_{suffix}",
            namespace=node.get_namespace(),
            context=node.context,
            start_parameter_services=False,
            enable_rosout=False,
            use_global_arguments=False,
        )
        self.subscription: Subscription = self._helper.create_subscription(
            msg_type, self.topic, lambda _msg: None, qos
        )  # the callback is never called: no executor spins the helper

    def take(self) -> list[tuple[bytes, int]]:
        """The samples delivered since the last take, oldest first: ``(CDR bytes, reception stamp)``.

        The stamp is the DDS reception time (wall clock, ns; 0 where the rmw leaves it unset).
        """
        taken_all: list[tuple[bytes, int]] = []
        handle = self.subscription.handle
        with handle:
            while (taken := handle.take_message(self._msg_type, True)) is not None:
                data, info = taken
                taken_all.append((data, int(info.get("received_timestamp") or 0)))
        return taken_all

    def publisher_count(self) -> int:
        """Writers matched to the subscription now (a counter the rmw keeps; no graph query)."""
        return self.subscription.get_publisher_count()

    def destroy(self) -> None:
        """Destroy the helper node and its subscription."""
        self._helper.destroy_node()
