"""``sea_torque_controller``: runs one core torque controller on every ``joint_states`` sample.

Each valid state goes through ``controller.step(state, tau_ld)`` and is answered at once on
``motor_command``, stamped with the state's stamp; τL,d is the newest ``torque_setpoint``, ramped by
:class:`~sea_control.core.setpoint.SlewLimiter`. Parameters are ``controller`` and ``<name>.<field>``
of each core config dataclass; the core validates live changes (``reconfigure``, :class:`ConfigError`)
and a ``controller`` switch takes over bumplessly (``continue_from``). Key decisions:

- the node keeps the driver's clock: a missed sample is stepped with the newest measurement (``adapt=False``);
- inputs are used only from ``state_source`` / ``setpoint_source``
  (:class:`~sea_control.nodes.sources.SourceGuard`);
- a torque the driver applies of its own (:class:`~sea_control.core.controllers.SubstitutionDetector`)
  holds the law (``controller.hold``) instead of winding it up.

Reference: docs/nodes.md, "Torque controller"; docs/controller_safety.md.
"""

from __future__ import annotations

import gc
import math
import time
from typing import Any

import scipy.signal  # noqa: F401  (the DOB's filter design: imported at start, not during a live switch to it)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

import sea_msgs_py as contract
from sea_control.core.controllers import (
    CONTROLLER_CONFIGS,
    SubstitutionDetector,
    TorqueController,
    make_controller,
)
from sea_control.core.errors import ConfigError
from sea_control.core.setpoint import SlewLimiter
from sea_control.core.ticks import TickCounter
from sea_control.core.types import SeaState

from .diagnostics import prefixed, publish_statuses, status
from .params import config_values, declare, declare_config, declare_executor_realtime, descriptor, joint_names
from .process import run_node
from .sources import GraphAnnouncer, SourceGuard
from .timers import PHASES, AfterStates
from .stats import Histogram

__all__ = ["SeaTorqueController", "main"]

#: No accepted joint_states for this long [s] is reported as an ERROR (driver stopped or dead).
STATES_STALE_AFTER = 0.2
#: A run of at least this many driver ticks in a row without a state (shorter than ``state_timeout``)
#: is counted as a stall (``stalls``): the drive held an old torque meanwhile. The cascaded PI can
#: reach the torque clamp after one during a whole-range ramp (docs/controller_safety.md).
STALL_TICKS = 3
#: Period [s] of the graph check of the input topics' publishers (the window a stranger's samples
#: may get through).
SOURCE_CHECK_PERIOD = 0.02


class SeaTorqueController(Node):
    """Torque controller node: joint_states + torque_setpoint -> motor_command."""

    def __init__(self) -> None:
        super().__init__(
            contract.TORQUE_CONTROLLER_NODE, namespace=contract.NAMESPACE
        )  # -r __ns:=/x still wins
        names = ", ".join(CONTROLLER_CONFIGS)
        declare(
            self,
            "controller",
            "mrac",
            ParameterDescriptor(
                description=f"Torque controller: one of {names}; switching while running is bumpless"
            ),
        )
        declare_executor_realtime(self)
        declare(
            self,
            "dt",
            1e-3,
            ParameterDescriptor(
                description="Control period the controllers are discretised with [s] (the driver's tick)",
                read_only=True,
            ),
        )
        declare(
            self,
            "state_timeout",
            0.02,
            descriptor(
                "A gap between states longer than this [s] (set it to the driver's watchdog_timeout) "
                "re-aligns the controller to the measured state and the applied torque",
                1e-4,
                10.0,
            ),
        )
        declare(
            self,
            "setpoint_timeout",
            0.1,
            descriptor(
                "A setpoint older than this [s] is replaced by 0 (zero interaction torque); 0 disables",
                0.0,
                3600.0,
            ),
        )
        declare(self, "setpoint_limit", 40.0, descriptor("Clamp on |tau_L,d| [N or N m] (counted)", 0.0, 1e6))
        declare(
            self,
            "setpoint_rate_limit",
            500.0,
            descriptor(
                "Slew limit on tau_L,d [N/s or N m/s]: a setpoint step is ramped at this rate "
                "(docs/controller_safety.md sizes it)",
                1.0,
                1e9,
            ),
        )
        declare(
            self,
            "state_source",
            contract.DRIVER_NODE,
            ParameterDescriptor(
                description=(
                    "Node name whose joint_states are accepted; while any other node publishes "
                    "joint_states, no sample is used (no command: the driver's watchdog zeroes the torque)"
                )
            ),
        )
        declare(
            self,
            "setpoint_source",
            contract.IMPEDANCE_NODE,
            ParameterDescriptor(
                description=(
                    "Node name whose torque_setpoint is accepted (e.g. the -n name of ros2 topic pub); "
                    "while any other node publishes on it, tau_L,d = 0"
                )
            ),
        )
        declare(
            self,
            "internals_decimation",
            10,
            descriptor("Publish controller_state every n-th sample", 1, 100000, int),
        )
        self._fields = {name: declare_config(self, cls, name) for name, cls in CONTROLLER_CONFIGS.items()}
        self._joints = joint_names(self)
        self._dt = float(self.get_parameter("dt").value)
        self._dt_ns = int(round(self._dt * 1e9))
        self._slew = SlewLimiter(float(self.get_parameter("setpoint_rate_limit").value))
        self._cache(
            {
                n: self.get_parameter(n).value
                for n in (
                    "state_timeout",
                    "setpoint_timeout",
                    "setpoint_limit",
                    "setpoint_rate_limit",
                    "internals_decimation",
                )
            }
        )
        name = self.get_parameter("controller").value
        self._controller: TorqueController = make_controller(name, self._gains(name), self._dt)
        self._name = name
        self._pending: TorqueController | None = None
        self._setpoint = 0.0
        self._setpoint_arrival: float | None = None
        self._setpoint_fresh = False  # a setpoint arrived since the previous sample
        self._last_stamp_ns: int | None = None
        self._ticks = TickCounter(self._dt_ns)
        # Per-hop trace of each answered state (docs/performance.md): stamp -> this callback (the
        # driver's exchange and publish, DDS, the executor, deserialisation), the law, the publish.
        self._hops = {name: Histogram(bin_ns=1_000) for name in ("state_delivery", "step", "command_publish")}
        self._count = {
            "states": 0,
            "commands": 0,
            "invalid_states": 0,
            "invalid_setpoints": 0,
            "clamped_setpoints": 0,
            "state_gaps": 0,
            "missed_states": 0,
            "stale_setpoint_samples": 0,
            "switches": 0,
            "rejected_changes": 0,
            "held_samples": 0,
            "rate_limited_samples": 0,
            "dropped_states": 0,
            "dropped_setpoints": 0,
            "out_of_order_states": 0,
            "setpoints": 0,
            "setpoint_misses": 0,
            "stalls": 0,
        }
        self._longest_missed_run = 0  # ticks, since the last report
        self._last_switch_step = 0.0  # |first command of the new law - what it continued from| per tick
        self._applied = SubstitutionDetector()
        self._held_stamp_ns = -(1 << 62)  # stamp of the last held sample
        self._last_reason = {"state": "", "setpoint": "", "parameter": ""}
        self._setpoint_stale = True
        self._internals_msg: JointState | None = None
        self._last_state_arrival: float | None = None
        self._reported: dict[str, int] = {}  # counts at the previous diagnostics
        phases = PHASES["controller"]
        # Names this node again to a host rediscovered after a partition.
        self._announcer = GraphAnnouncer(self, phases["announcer"])
        self._internals_pub = self.create_publisher(
            JointState, contract.CONTROLLER_STATE, contract.INTERNALS_QOS
        )
        self._diag_pub = self.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS, contract.DIAGNOSTICS_QOS
        )
        # The control path is read and written as CDR bytes (sea_msgs_py.wire): no rclpy message
        # objects per sample.
        self._state_wire = contract.StateWire(self._joints, SeaState)
        self._command_wire = contract.CommandWire(self._joints[0])
        # Housekeeping runs after a state was answered, not when the next one arrives (timers.py).
        housekeeping = AfterStates()
        states = self.create_subscription(
            JointState,
            contract.JOINT_STATES,
            housekeeping.after(self._on_state),
            contract.STATE_QOS,
            raw=True,
        )
        setpoints = self.create_subscription(
            Float64, contract.TORQUE_SETPOINT, self._on_setpoint, contract.SETPOINT_QOS, raw=True
        )
        self._state_guard = SourceGuard(
            self, contract.JOINT_STATES, self.get_parameter("state_source").value, states
        )
        self._setpoint_guard = SourceGuard(
            self, contract.TORQUE_SETPOINT, self.get_parameter("setpoint_source").value, setpoints
        )
        housekeeping.timer(self, 0.5, self._publish_diagnostics, phases["diagnostics"])
        housekeeping.timer(self, SOURCE_CHECK_PERIOD, self._refresh_sources, phases["sources"])
        self.add_on_set_parameters_callback(self._on_parameters)
        # Last: the driver's autostart vets this publisher on the graph before it activates, so it
        # must appear only once the node can answer (created first, it preceded the subscriptions by
        # 3 s on a starved host, and the driver ran 4 s on its watchdog's zero torque).
        self._cmd_pub = self._announcer.watch(
            self.create_publisher(JointState, contract.MOTOR_COMMAND, contract.COMMAND_QOS)
        )
        self.get_logger().info(f"controller {name} ready")
        gc.collect()
        gc.freeze()  # startup objects leave the collector's scans: shorter pauses at 1 kHz

    def _cache(self, values: dict[str, Any]) -> None:
        """Keep the per-sample settings in attributes (a get_parameter per sample costs CPU at 1 kHz)."""
        if "state_timeout" in values:
            self._state_timeout_ns = int(values["state_timeout"] * 1e9)
        if "setpoint_timeout" in values:
            self._setpoint_timeout = float(values["setpoint_timeout"])
        if "setpoint_limit" in values:
            self._setpoint_limit = float(values["setpoint_limit"])
        if "setpoint_rate_limit" in values:
            self._slew.rate = float(values["setpoint_rate_limit"])
        if "internals_decimation" in values:
            self._decimation = int(values["internals_decimation"])
        if "state_source" in values and hasattr(self, "_state_guard"):
            self._state_guard.set_accepted(str(values["state_source"]))
        if "setpoint_source" in values and hasattr(self, "_setpoint_guard"):
            self._setpoint_guard.set_accepted(str(values["setpoint_source"]))

    def _gains(self, name: str, changes: dict[str, Any] | None = None) -> dict[str, Any]:
        return config_values(self, name, self._fields[name], changes)

    # ------------------------------------------------------------------ parameters
    def _on_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate a batch of changes as a whole; apply it only if all of it is valid."""
        changes: dict[str, dict[str, Any]] = {}
        new_name = self._name
        for p in params:
            if p.name == "controller":
                new_name = p.value
            elif "." in p.name and p.name.split(".", 1)[0] in self._fields:
                prefix, field = p.name.split(".", 1)
                changes.setdefault(prefix, {})[field] = p.value
        successor: TorqueController | None = None
        where = ""
        try:
            if new_name not in CONTROLLER_CONFIGS:
                raise ConfigError(
                    "controller",
                    f"unknown controller {new_name!r} (choose from {', '.join(CONTROLLER_CONFIGS)})",
                )
            for prefix, fields in changes.items():  # every touched config is validated, running or not
                if prefix == self._name == new_name:
                    continue  # validated by reconfigure below
                where = f"{prefix}."
                candidate = make_controller(prefix, self._gains(prefix, fields), self._dt)
                successor = candidate if prefix == new_name != self._name else successor
            if new_name != self._name and successor is None:
                where = f"{new_name}."
                successor = make_controller(new_name, self._gains(new_name), self._dt)
            if new_name == self._name and self._name in changes:
                where = f"{self._name}."
                self._controller.reconfigure(changes[self._name])  # one executor: between two samples
        except ConfigError as err:
            self._count["rejected_changes"] += 1
            reason = str(err) if err.field == "controller" else f"{where}{err}"
            self._last_reason["parameter"] = reason
            self.get_logger().warning(f"parameter change refused: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        self._cache({p.name: p.value for p in params})
        if successor is not None:
            self._pending = successor
            self._name = new_name
            self.get_logger().info(f"switching to {new_name} at the next sample (bumpless)")
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def _refresh_sources(self) -> None:
        """Reread the input topics' publishers (a stranger replacing a dead source keeps the count)."""
        self._state_guard.refresh()
        trusted = self._setpoint_guard.trusted
        if not self._setpoint_guard.refresh() and trusted:
            self._setpoint_arrival = None  # the newest setpoint may be the stranger's: discard it

    def _on_setpoint(self, data: bytes) -> None:
        if not self._setpoint_guard.accept():  # a second source: no sample can be attributed
            self._count["dropped_setpoints"] += 1
            return
        try:
            value = contract.decode_float64(data)
        except contract.InvalidMessage as err:
            self._count["invalid_setpoints"] += 1
            self._last_reason["setpoint"] = str(err)
            return
        if not math.isfinite(value):
            self._count["invalid_setpoints"] += 1
            self._last_reason["setpoint"] = f"setpoint {value!r} is not finite; keeping {self._setpoint:g}"
            return
        limit = self._setpoint_limit
        if abs(value) > limit:
            self._count["clamped_setpoints"] += 1
            self._last_reason["setpoint"] = f"setpoint {value:g} clamped to +-{limit:g}"
            value = math.copysign(limit, value)
        self._setpoint = value
        self._setpoint_arrival = time.monotonic()
        self._count["setpoints"] += 1
        self._setpoint_fresh = True

    def _current_setpoint(self) -> float:
        """τL,d for this sample; a sample with no setpoint since the previous one is a miss (lost or
        late: counted)."""
        if not self._setpoint_fresh:
            self._count["setpoint_misses"] += 1
        self._setpoint_fresh = False
        timeout = self._setpoint_timeout
        arrival = self._setpoint_arrival
        stale = (
            arrival is None
            or (timeout > 0.0 and time.monotonic() - arrival > timeout)
            or not self._setpoint_guard.accept()
        )
        self._setpoint_stale = stale
        if stale:
            self._count["stale_setpoint_samples"] += 1
            return 0.0
        return self._setpoint

    def _on_state(self, data: bytes) -> None:
        """One sample: validate, (switch or re-align if due), step, publish the command at once."""
        entered = time.time_ns()  # wall clock, as the driver's stamp: the state's delivery time (hop trace)
        if not self._state_guard.accept():  # a stranger publishes states: none can be trusted
            self._count["dropped_states"] += 1
            return
        try:
            state, stamp_ns = self._state_wire.decode(data)
        except contract.InvalidMessage as err:
            self._count["invalid_states"] += 1
            self._last_reason["state"] = str(err)
            return
        if self._last_stamp_ns is not None and stamp_ns <= self._last_stamp_ns:
            self._count["out_of_order_states"] += 1  # a replayed or spoofed sample: not answered
            self._last_reason["state"] = f"stamp {stamp_ns} not after the previous {self._last_stamp_ns}"
            return
        self._count["states"] += 1
        if self._last_state_arrival is None:
            # Once: the operator (and the multi-host tests) can see when the loop closed here.
            self.get_logger().info(
                f"joint_states from {self._state_guard.accepted} arriving: publishing motor_command"
            )
        self._last_state_arrival = time.monotonic()
        controller = self._controller
        elapsed = stamp_ns - self._last_stamp_ns if self._last_stamp_ns is not None else 0
        gap = elapsed > self._state_timeout_ns
        self._last_stamp_ns = stamp_ns
        # Samples this node did not see (keep-last-1 while it was busy): the law is stepped once
        # per driver tick anyway, holding this measurement, so its clock (reference model,
        # integrators, adaptation) keeps the driver's time. Without this the MRAC, counting only
        # the samples it saw, settled ~20 % off at 30 % missed samples (lockstep check). Ticks are
        # counted on the driver's deadline grid: a late tick is not a lost one (core.ticks).
        missed = 0 if gap else self._ticks.ticks(elapsed) - 1
        if gap:
            self._ticks.reset()
            self._count["state_gaps"] += 1
            self._applied.clear()
        switched_from: float | None = None  # what a switch continues from (its step is reported)
        if self._pending is not None:  # bumpless switch, from the torque actually applied after a gap
            switched_from = state.tau_a if gap else controller.last_command
            self._pending.continue_from(switched_from, state)
            controller = self._controller = self._pending
            self._pending = None
            self._count["switches"] += 1
        elif gap:
            controller.continue_from(state.tau_a, state)
        held = not gap and self._applied.substituted(state.tau_a)
        if held:  # the driver applies its own torque
            controller.hold(state.tau_a, state)  # no wind-up; resume from the applied torque
            self._held_stamp_ns = stamp_ns
            self._count["held_samples"] += 1
            missed = 0
            switched_from = state.tau_a if switched_from is not None else None
        target = self._current_setpoint()
        if missed:
            self._count["missed_states"] += missed
            self._longest_missed_run = max(self._longest_missed_run, missed)
            if missed >= STALL_TICKS:
                self._count["stalls"] += 1
            for _ in range(missed):
                controller.step(
                    state, self._slew.update(target, self._dt), adapt=False
                )  # a repeated measurement: no adaptation
        tau_ld = self._slew.update(target, self._dt)
        if self._slew.limited:
            self._count["rate_limited_samples"] += 1
        tau = controller.step(state, tau_ld)
        if switched_from is not None:  # per driver tick, as the catch-up steps spread it
            self._last_switch_step = abs(tau - switched_from) / (missed + 1)
        if not math.isfinite(tau):
            self._last_reason["state"] = f"controller produced {tau!r}; not sent, controller re-aligned"
            controller.continue_from(state.tau_a, state)
            return
        command = self._command_wire.encode(tau, stamp_ns)
        computed = time.time_ns()
        self._cmd_pub.publish(command)
        hops = self._hops
        hops["state_delivery"].add(entered - stamp_ns)
        hops["step"].add(computed - entered)
        hops["command_publish"].add(time.time_ns() - computed)
        self._applied.sent(tau)
        self._count["commands"] += 1
        if self._count["states"] % self._decimation == 0:
            leading = (tau_ld, state.tau_l, state.tau_a, elapsed * 1e-9 if elapsed else self._dt)
            values = {**dict(zip(contract.CONTROLLER_STATE_LEADING, leading)), **controller.telemetry()}
            self._internals_msg = contract.internals_to_msg(
                values, contract.ns_to_stamp(stamp_ns), self._internals_msg
            )
            self._internals_pub.publish(self._internals_msg)

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        """ERROR for untrusted or missing states and a conflicting setpoint source; WARN for the rest."""
        c = self._count
        errors: list[str] = []
        warnings: list[str] = []
        now = time.monotonic()
        age = now - self._last_state_arrival if self._last_state_arrival is not None else math.inf
        if age > STATES_STALE_AFTER:
            since = f"for {age:.1f} s" if math.isfinite(age) else "yet"
            errors.append(f"no joint_states from {self._state_guard.accepted} {since}: no commands sent")
        for guard, dropped in (
            (self._state_guard, "dropped_states"),
            (self._setpoint_guard, "dropped_setpoints"),
        ):
            entry = guard.report(c[dropped] - self._reported.get(dropped, 0))
            self._reported[dropped] = c[dropped]
            if entry:
                (errors if entry[0] else warnings).append(entry[1])
        if c["out_of_order_states"] > self._reported.get("out_of_order_states", 0):
            warnings.append(
                f"{c['out_of_order_states']} states not newer than the previous one dropped "
                f"(last: {self._last_reason['state']})"
            )
        self._reported["out_of_order_states"] = c["out_of_order_states"]
        if c["invalid_states"]:
            warnings.append(
                f"{c['invalid_states']} invalid states rejected (last: {self._last_reason['state']})"
            )
        if c["invalid_setpoints"] or c["clamped_setpoints"]:
            warnings.append(
                f"{c['invalid_setpoints']} invalid / {c['clamped_setpoints']} clamped setpoints "
                f"(last: {self._last_reason['setpoint']})"
            )
        if self._setpoint_stale:
            warnings.append("setpoint stale or missing: using 0")
        if (
            self._last_stamp_ns is not None and self._last_stamp_ns - self._held_stamp_ns < 100_000_000
        ):  # within 0.1 s
            warnings.append("held: the driver applies its own torque (inactive, e-stop, watchdog or limit)")
        level = (
            DiagnosticStatus.ERROR if errors else DiagnosticStatus.WARN if warnings else DiagnosticStatus.OK
        )
        message = "; ".join(errors + warnings) or f"{self._name} running"
        st = status(
            "sea_torque_controller",
            level,
            message,
            controller=self._name,
            graph_announcements=self._announcer.announcements,
            setpoint=self._setpoint,
            setpoint_stale=self._setpoint_stale,
            last_rejected_change=self._last_reason["parameter"],
            last_command=self._controller.last_command,
            state_age_s=age,
            longest_missed_run=self._longest_missed_run,
            last_switch_step=self._last_switch_step,
            state_publishers=" ".join(self._state_guard.publishers),
            setpoint_publishers=" ".join(self._setpoint_guard.publishers),
            **c,
            **{
                k: v
                for name, h in self._hops.items()
                for k, v in prefixed(f"{name}_us", h.summary_us()).items()
            },
        )
        publish_statuses(self, self._diag_pub, st)
        self._longest_missed_run = 0


def main(args: list[str] | None = None) -> None:
    """Run ``sea_torque_controller`` until SIGINT/SIGTERM."""
    run_node(SeaTorqueController, "sea_torque_controller", args)


if __name__ == "__main__":
    main()
