"""Self-describing, stamped internals topics (``controller_state``, ``passivity_state``).

Both use sensor_msgs/JointState so every ROS tool can plot them without an
interface package: ``name`` holds the field names, ``position`` their values,
``velocity`` and ``effort`` stay empty, and ``stamp`` is the stamp of the
``joint_states`` sample the values were computed from. Key order is stable
for a given controller, so a recorder can build columns from the first
message.

``controller_state`` fields are :data:`CONTROLLER_STATE_LEADING`: ``setpoint``
(the τL,d used), ``spring_torque`` (the measured τL of the answered sample),
``applied_torque`` (the τA the driver applied in that sample) and
``sample_interval`` (seconds since the previous sample's stamp: the loop's
period as the controller sees it, late and missed samples included), followed by the
core controller's ``telemetry()`` keys, which end with ``command`` (the τA
sent): for MRAC ``theta_ad``, the reference-model state ``theta_am``,
``omega_am``, the errors ``error_position``, ``error_velocity`` and the
physical estimates ``j_hat``, ``b_hat``, ``k_hat``, ``mu1_hat``, ``mu2_hat``;
for DOB ``theta_ad``, ``theta_am``, ``omega_am`` and the disturbance estimate
``disturbance``; for PI ``omega_d``, ``integral_torque``, ``integral_velocity``.
The node publishes every ``internals_decimation``-th sample.

``passivity_state`` fields are the impedance controller's ``telemetry()``
keys: ``energy`` (observed E_P, Eq. 27), ``f`` (the iPC blend f(E_P), Eq. 30),
``stiffness_rendered`` and ``damping_rendered`` (K'_d, B'_d), ``tau_ld`` (the
τL,d published), ``tau_l_prime`` (τ'_L, Eq. 23) and the iPC's region
``e_lower``, ``e_upper`` (E_L, E_U).
"""

from __future__ import annotations

from typing import Mapping

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from .joint_state import InvalidMessage

__all__ = ["CONTROLLER_STATE_LEADING", "internals_to_msg", "msg_to_internals"]

#: The fields ``controller_state`` starts with, before the controller's telemetry.
CONTROLLER_STATE_LEADING = ("setpoint", "spring_torque", "applied_torque", "sample_interval")


def internals_to_msg(values: Mapping[str, float], stamp: Time, msg: JointState | None = None) -> JointState:
    """Pack ``{field: value}`` into a JointState (names = fields, position = values)."""
    msg = msg if msg is not None else JointState()
    msg.header.stamp = stamp
    names = list(values)
    if list(msg.name) != names:
        msg.name = names
    msg.position = [float(v) for v in values.values()]
    return msg


def msg_to_internals(msg: JointState) -> dict[str, float]:
    """Unpack an internals message into ``{field: value}``."""
    if len(msg.name) != len(msg.position):
        raise InvalidMessage(f"{len(msg.name)} names but {len(msg.position)} values")
    return dict(zip(msg.name, msg.position))
