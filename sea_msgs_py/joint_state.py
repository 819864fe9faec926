"""The ``joint_states`` and ``motor_command`` layouts and their conversions.

``joint_states`` (sensor_msgs/JointState, driver -> all):

==========  ==========================================================
field       content
==========  ==========================================================
stamp       sample time (system clock) of the measurement
name        ``["actuator", "load"]``, each after the node's ``joint_prefix``
            (e.g. ``left_actuator``), so several SEAs can share one graph
position    ``[θA, θL]``   [rad or m]
velocity    ``[θ̇A, θ̇L]``  [rad/s or m/s]
effort      ``[τA applied, K(θA − θL)]``  [N·m or N]: the motor torque the
            driver applied during the sample period (after limits), and the
            spring torque τL
==========  ==========================================================

``motor_command`` (sensor_msgs/JointState, torque controller -> driver):
``name = ["actuator"]`` (with the prefix), ``effort = [τA]``, ``position`` and ``velocity``
empty; ``stamp`` copied from the ``joint_states`` sample it answers, so the
driver measures sample->apply latency and ages the command by it.

Everything crossing a node boundary is checked: a message with a wrong layout
or a NaN/inf value raises :class:`InvalidMessage` with a reason and is never
turned into a state or a torque.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple, Protocol, Sequence, TypeVar

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

__all__ = [
    "JointSample",
    "StateLike",
    "STATE_JOINTS",
    "COMMAND_JOINTS",
    "joint_names",
    "InvalidMessage",
    "stamp_to_ns",
    "ns_to_stamp",
    "state_to_msg",
    "msg_to_state",
    "command_to_msg",
    "msg_to_command",
    "check_finite",
]

STATE_JOINTS: tuple[str, str] = ("actuator", "load")
COMMAND_JOINTS: tuple[str] = ("actuator",)


class JointSample(NamedTuple):
    """One ``joint_states`` sample: its stamp ``t`` [s] and the six values of the layout above.

    The contract's own type, so that this package depends on no other: ``sea_control``'s
    ``SeaState`` has the same fields in the same order, and the conversions build either (``make``).
    """

    t: float
    theta_a: float
    omega_a: float
    theta_l: float
    omega_l: float
    tau_a: float
    tau_l: float


class StateLike(Protocol):
    """What a state to publish must have: a :class:`JointSample`'s fields (a ``SeaState`` has them)."""

    @property
    def theta_a(self) -> float: ...
    @property
    def omega_a(self) -> float: ...
    @property
    def theta_l(self) -> float: ...
    @property
    def omega_l(self) -> float: ...
    @property
    def tau_a(self) -> float: ...
    @property
    def tau_l(self) -> float: ...


S = TypeVar("S")
StateFactory = Callable[[float, float, float, float, float, float, float], S]
"""Builds a state from ``(t, θA, θ̇A, θL, θ̇L, τA, τL)``: :class:`JointSample`, or ``SeaState``."""


def joint_names(prefix: str = "") -> tuple[str, str]:
    """``(actuator, load)`` joint names under ``prefix``; ``""`` gives :data:`STATE_JOINTS`."""
    if prefix and not prefix.replace("_", "").isalnum():
        raise ValueError(f"joint prefix {prefix!r}: letters, digits and '_' only")
    return (f"{prefix}{STATE_JOINTS[0]}", f"{prefix}{STATE_JOINTS[1]}")


class InvalidMessage(ValueError):
    """A message that does not follow the documented layout; ``str(err)`` is the reason."""


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_stamp(ns: int, stamp: Time | None = None) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time (filled in place when given)."""
    stamp = stamp if stamp is not None else Time()
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)
    return stamp


def check_finite(values: Sequence[float], what: str) -> None:
    """Raise :class:`InvalidMessage` naming the first NaN/inf in ``values``."""
    for i, v in enumerate(values):
        if not math.isfinite(v):
            raise InvalidMessage(f"{what}[{i}] is {v!r}, must be finite")


def state_to_msg(
    state: StateLike, stamp_ns: int, msg: JointState | None = None, names: tuple[str, str] = STATE_JOINTS
) -> JointState:
    """Fill a ``joint_states`` message from a state (:class:`StateLike`).

    ``stamp_ns`` is the sample time on the system clock; pass the previous
    message as ``msg`` to reuse it (the 1 kHz loop does, to save allocations).
    """
    if msg is None:
        msg = JointState()
        msg.name = list(names)
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.position = [state.theta_a, state.theta_l]
    msg.velocity = [state.omega_a, state.omega_l]
    msg.effort = [state.tau_a, state.tau_l]
    return msg


def msg_to_state(
    msg: JointState,
    names: tuple[str, str] = STATE_JOINTS,
    make: StateFactory[S] = JointSample,  # type: ignore[assignment]
) -> S:
    """Check a ``joint_states`` message and convert it with ``make``; ``t`` is the stamp in seconds.

    Raises
    ------
    InvalidMessage
        Wrong joint names or order, arrays of the wrong length, NaN/inf.
    """
    if tuple(msg.name) != names:
        raise InvalidMessage(f"name must be {list(names)}, got {list(msg.name)}")
    for field in ("position", "velocity", "effort"):
        values = getattr(msg, field)
        if len(values) != 2:
            raise InvalidMessage(f"{field} must have 2 entries (actuator, load), got {len(values)}")
        check_finite(values, field)
    p, v, e = msg.position, msg.velocity, msg.effort
    t = stamp_to_ns(msg.header.stamp) * 1e-9
    return make(t, p[0], v[0], p[1], v[1], e[0], e[1])


def command_to_msg(
    tau_a: float, stamp: Time, msg: JointState | None = None, name: str = COMMAND_JOINTS[0]
) -> JointState:
    """Build a ``motor_command`` answering the state stamped ``stamp`` (``name``: the actuator joint)."""
    if msg is None:
        msg = JointState()
        msg.name = [name]
    msg.header.stamp = stamp
    msg.effort = [tau_a]
    return msg


def msg_to_command(msg: JointState, name: str = COMMAND_JOINTS[0]) -> tuple[float, int]:
    """Check a ``motor_command`` and return ``(τA, stamp_ns)``.

    Raises
    ------
    InvalidMessage
        Name not ``["actuator"]``, effort not exactly one value, position or
        velocity given, a NaN/inf value.
    """
    if tuple(msg.name) != (name,):
        raise InvalidMessage(f"name must be {[name]}, got {list(msg.name)}")
    if len(msg.effort) != 1:
        raise InvalidMessage(f"effort must have exactly 1 entry, got {len(msg.effort)}")
    if len(msg.position) or len(msg.velocity):
        raise InvalidMessage("position and velocity must be empty in a torque command")
    tau = msg.effort[0]
    if not math.isfinite(tau):
        raise InvalidMessage(f"effort[0] is {tau!r}, must be finite")
    return tau, stamp_to_ns(msg.header.stamp)
