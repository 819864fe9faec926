"""Every topic of the suite as one :class:`Topic` (name, type, QoS, publisher): the recorder and the
offline simulator's recordings derive their topic tables from :data:`TOPICS`.
"""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.qos import QoSProfile, ReliabilityPolicy

from .qos import COMMAND_QOS, DIAGNOSTICS_QOS, INTERNALS_QOS, SETPOINT_QOS, STATE_QOS
from .topics import (
    CONTROLLER_STATE,
    DIAGNOSTICS,
    DRIVER_NODE,
    IMPEDANCE_NODE,
    JOINT_STATES,
    MOTOR_COMMAND,
    NAMESPACE,
    PASSIVITY_STATE,
    TORQUE_CONTROLLER_NODE,
    TORQUE_SETPOINT,
    qualified,
)

__all__ = ["Topic", "TOPICS", "topic"]


@dataclass(frozen=True)
class Topic:
    """One topic of the contract.

    Attributes
    ----------
    name
        Relative to the suite's namespace, absolute (``/diagnostics``), or private (``~/...``) to
        ``publisher``.
    type_name
        The ROS 2 type, e.g. ``sensor_msgs/msg/JointState``.
    qos
        The QoS its publisher offers (and the nodes subscribe with).
    publisher
        The node that publishes it (``""``: every node).
    """

    name: str
    type_name: str
    qos: QoSProfile
    publisher: str = ""

    def qualified(self, namespace: str = NAMESPACE) -> str:
        """The fully qualified name in ``namespace``."""
        return qualified(self.name, namespace, self.publisher or DRIVER_NODE)

    @property
    def reliable(self) -> bool:
        """Whether its publisher offers reliable delivery."""
        return bool(self.qos.reliability == ReliabilityPolicy.RELIABLE)


_JOINT_STATE = "sensor_msgs/msg/JointState"

TOPICS: tuple[Topic, ...] = (
    Topic(JOINT_STATES, _JOINT_STATE, STATE_QOS, DRIVER_NODE),
    Topic(TORQUE_SETPOINT, "std_msgs/msg/Float64", SETPOINT_QOS, IMPEDANCE_NODE),
    Topic(MOTOR_COMMAND, _JOINT_STATE, COMMAND_QOS, TORQUE_CONTROLLER_NODE),
    Topic(CONTROLLER_STATE, _JOINT_STATE, INTERNALS_QOS, TORQUE_CONTROLLER_NODE),
    Topic(PASSIVITY_STATE, _JOINT_STATE, INTERNALS_QOS, IMPEDANCE_NODE),
    Topic(DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTICS_QOS),
)
"""The suite's topics, in the order of one tick (state, setpoint, command), then internals."""


def topic(name: str) -> Topic:
    """The :class:`Topic` named ``name`` (as in :data:`TOPICS`); KeyError names the known ones."""
    for t in TOPICS:
        if t.name == name:
            return t
    raise KeyError(f"no topic {name!r} in the contract (known: {', '.join(t.name for t in TOPICS)})")
