"""Topic and service names of the suite, in one place.

Nodes use the relative names below and are started in the namespace
:data:`NAMESPACE` (``--ros-args -r __ns:=/sea``), so two SEAs can run side by
side in two namespaces. ``/diagnostics`` is absolute, as ROS tools expect.
"""

from __future__ import annotations

__all__ = [
    "NAMESPACE",
    "JOINT_STATES",
    "MOTOR_COMMAND",
    "TORQUE_SETPOINT",
    "CONTROLLER_STATE",
    "PASSIVITY_STATE",
    "DIAGNOSTICS",
    "DRIVER_NODE",
    "TORQUE_CONTROLLER_NODE",
    "IMPEDANCE_NODE",
    "ESTOP_SERVICE",
    "CLEAR_ESTOP_SERVICE",
    "qualified",
]

NAMESPACE = "/sea"

JOINT_STATES = "joint_states"
"""sensor_msgs/JointState, driver -> all, 1 kHz (layout: :mod:`sea_msgs_py.joint_state`)."""
MOTOR_COMMAND = "motor_command"
"""sensor_msgs/JointState, torque controller -> driver: name ``actuator``, effort τA, stamp of the
answered state."""
TORQUE_SETPOINT = "torque_setpoint"
"""std_msgs/Float64, impedance node or user -> torque controller: desired load torque τL,d."""
CONTROLLER_STATE = "controller_state"
"""sensor_msgs/JointState, self-describing internals of the torque controller
(:mod:`sea_msgs_py.internals`)."""
PASSIVITY_STATE = "passivity_state"
"""sensor_msgs/JointState, self-describing internals of the impedance node: E_P, f(E_P), rendered Z."""
DIAGNOSTICS = "/diagnostics"
"""diagnostic_msgs/DiagnosticArray from every node, ~2 Hz."""

DRIVER_NODE = "sea_driver"
TORQUE_CONTROLLER_NODE = "sea_torque_controller"
IMPEDANCE_NODE = "sea_impedance"

ESTOP_SERVICE = "~/estop"
"""std_srvs/Trigger on the driver: zero torque now, latched until cleared."""
CLEAR_ESTOP_SERVICE = "~/clear_estop"
"""std_srvs/Trigger on the driver: release the e-stop (and a latched limit fault)."""


def qualified(name: str, namespace: str = NAMESPACE, node: str = DRIVER_NODE) -> str:
    """Fully qualified name of a relative topic or private (``~/``) service.

    >>> qualified("joint_states")
    '/sea/joint_states'
    >>> qualified("~/estop")
    '/sea/sea_driver/estop'
    """
    if name.startswith("/"):
        return name
    ns = namespace.rstrip("/")
    if name.startswith("~/"):
        return f"{ns}/{node}/{name[2:]}"
    return f"{ns}/{name}"
