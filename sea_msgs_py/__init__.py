"""The message contract of sea_control: topic names, QoS, layouts and conversions.

Every node and test imports names, QoS profiles and conversions from here, so
the contract lives in one place; :data:`TOPICS` lists every topic with its type and QoS. It
imports no other package of this repository: the nodes and the core depend on it, never the
reverse. Standard message types only (sensor_msgs, std_msgs, diagnostic_msgs): no interface build
step, every ROS tool reads them.
"""

from .internals import CONTROLLER_STATE_LEADING, internals_to_msg, msg_to_internals
from .joint_state import (
    COMMAND_JOINTS,
    STATE_JOINTS,
    InvalidMessage,
    JointSample,
    StateLike,
    check_finite,
    command_to_msg,
    joint_names,
    msg_to_command,
    msg_to_state,
    ns_to_stamp,
    stamp_to_ns,
    state_to_msg,
)
from .registry import TOPICS, Topic, topic
from .qos import COMMAND_QOS, DIAGNOSTICS_QOS, INTERNALS_QOS, SETPOINT_QOS, STATE_QOS
from .topics import (
    CLEAR_ESTOP_SERVICE,
    CONTROLLER_STATE,
    DIAGNOSTICS,
    DRIVER_NODE,
    ESTOP_SERVICE,
    IMPEDANCE_NODE,
    JOINT_STATES,
    MOTOR_COMMAND,
    NAMESPACE,
    PASSIVITY_STATE,
    TORQUE_CONTROLLER_NODE,
    TORQUE_SETPOINT,
    qualified,
)
from .wire import CommandWire, JointStateLayout, StateWire, decode_float64, encode_float64

__all__ = [
    "CLEAR_ESTOP_SERVICE",
    "COMMAND_JOINTS",
    "CommandWire",
    "COMMAND_QOS",
    "CONTROLLER_STATE",
    "DIAGNOSTICS",
    "DIAGNOSTICS_QOS",
    "DRIVER_NODE",
    "ESTOP_SERVICE",
    "IMPEDANCE_NODE",
    "INTERNALS_QOS",
    "InvalidMessage",
    "JointSample",
    "StateLike",
    "JointStateLayout",
    "JOINT_STATES",
    "MOTOR_COMMAND",
    "NAMESPACE",
    "PASSIVITY_STATE",
    "SETPOINT_QOS",
    "STATE_JOINTS",
    "STATE_QOS",
    "StateWire",
    "TORQUE_CONTROLLER_NODE",
    "TORQUE_SETPOINT",
    "TOPICS",
    "Topic",
    "topic",
    "check_finite",
    "command_to_msg",
    "decode_float64",
    "encode_float64",
    "joint_names",
    "internals_to_msg",
    "CONTROLLER_STATE_LEADING",
    "msg_to_command",
    "msg_to_internals",
    "msg_to_state",
    "ns_to_stamp",
    "qualified",
    "stamp_to_ns",
    "state_to_msg",
]
