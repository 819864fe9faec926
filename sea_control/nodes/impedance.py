"""``sea_impedance``: impedance law (Eq. 22) with passivity observer (Eq. 27) and iPC (Eq. 30).

On each ``joint_states`` sample it steps the core
:class:`~sea_control.core.impedance.ImpedanceController` and publishes τL,d on ``torque_setpoint``
and its passivity state on ``passivity_state`` (layout in :mod:`sea_msgs_py.internals`). Parameters
are the fields of :class:`ImpedanceConfig` and the ``reference.*`` path; the core validates a live
change as a whole new config. States are used only from ``state_source``
(:class:`~sea_control.nodes.sources.SourceGuard`) and only if newer than the previous one.

Reference: docs/nodes.md, "Impedance node"; docs/controller_safety.md.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

import sea_msgs_py as contract
from sea_control.core.config import from_mapping
from sea_control.core.errors import ConfigError
from sea_control.core.impedance import ImpedanceConfig, ImpedanceController
from sea_control.core.signals import Constant, Multisine, OffsetCosine, Sine
from sea_control.core.types import SeaState

from .diagnostics import publish_statuses, status
from .params import config_values, declare, declare_config, declare_executor_realtime, descriptor, joint_names
from .process import run_node
from .sources import GraphAnnouncer, SourceGuard
from .timers import PHASES, AfterStates

__all__ = ["SeaImpedance", "REFERENCE_SIGNALS", "main"]

#: No accepted joint_states for this long [s] is reported as an ERROR (driver stopped or dead).
STATES_STALE_AFTER = 0.2

REFERENCE_SIGNALS: dict[str, type] = {
    "constant": Constant,
    "sine": Sine,
    "offset_cosine": OffsetCosine,
    "multisine": Multisine,
}
_REFERENCE_FIELDS: dict[str, tuple[float, str]] = {
    "level": (0.0, "constant: level [m or rad]"),
    "amplitude": (0.0, "sine/offset_cosine/multisine: amplitude [m or rad]"),
    "frequency": (0.5, "sine/offset_cosine: frequency [Hz]"),
    "offset": (0.0, "sine/offset_cosine: offset [m or rad]"),
    "phase": (0.0, "sine: phase [rad]"),
    "f_min": (0.1, "multisine: lowest frequency [Hz]"),
    "f_max": (8.0, "multisine: highest frequency [Hz]"),
}


class SeaImpedance(Node):
    """Impedance node: joint_states -> torque_setpoint + passivity_state."""

    def __init__(self) -> None:
        super().__init__(contract.IMPEDANCE_NODE, namespace=contract.NAMESPACE)  # -r __ns:=/x still wins
        self._fields = declare_config(self, ImpedanceConfig, "")
        self._joints = joint_names(self)
        declare(
            self,
            "reference.type",
            "constant",
            ParameterDescriptor(
                description=f"Reference path theta_L,d: one of {', '.join(REFERENCE_SIGNALS)}"
            ),
        )
        for name, (default, text) in _REFERENCE_FIELDS.items():
            declare(self, f"reference.{name}", default, descriptor(text))
        declare_executor_realtime(self)
        declare(
            self,
            "dt",
            1e-3,
            ParameterDescriptor(description="Sample period [s] (the driver's tick)", read_only=True),
        )
        declare(
            self,
            "internals_decimation",
            10,
            descriptor("Publish passivity_state every n-th sample", 1, 100000, int),
        )
        declare(
            self,
            "state_source",
            contract.DRIVER_NODE,
            ParameterDescriptor(
                description=(
                    "Node name whose joint_states are accepted; while any other node publishes "
                    "joint_states, no setpoint is published"
                )
            ),
        )
        config = from_mapping(
            ImpedanceConfig, {**config_values(self, "", self._fields), "reference": self._reference_spec()}
        )
        self._law = ImpedanceController(config, float(self.get_parameter("dt").value))
        self._t0: float | None = None
        self._decimation = int(self.get_parameter("internals_decimation").value)
        self._count = {
            "states": 0,
            "setpoints": 0,
            "invalid_states": 0,
            "rejected_changes": 0,
            "dropped_states": 0,
            "out_of_order_states": 0,
            "state_gaps": 0,
        }
        self._longest_gap_s = 0.0  # longest gap between accepted states since the last report
        self._reported: dict[str, int] = {}  # counts at the previous diagnostics
        self._last_stamp_ns: int | None = None
        self._last_state_arrival: float | None = None
        self._output_guard = SourceGuard(
            self, contract.TORQUE_SETPOINT, contract.IMPEDANCE_NODE
        )  # a second source of our output
        self._last_reason = {"state": "", "parameter": ""}
        self._internals_msg: JointState | None = None
        phases = PHASES["impedance"]
        # Names this node again to a host rediscovered after a partition.
        self._announcer = GraphAnnouncer(self, phases["announcer"])
        self._setpoint_pub = self._announcer.watch(
            self.create_publisher(Float64, contract.TORQUE_SETPOINT, contract.SETPOINT_QOS)
        )
        self._internals_pub = self.create_publisher(
            JointState, contract.PASSIVITY_STATE, contract.INTERNALS_QOS
        )
        self._diag_pub = self.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS, contract.DIAGNOSTICS_QOS
        )
        # The control path is read and written as CDR bytes (sea_msgs_py.wire): no rclpy message
        # objects per sample.
        self._state_wire = contract.StateWire(self._joints, SeaState)
        # Housekeeping runs after a state was answered, not when the next one arrives (timers.py).
        housekeeping = AfterStates()
        states = self.create_subscription(
            JointState,
            contract.JOINT_STATES,
            housekeeping.after(self._on_state),
            contract.STATE_QOS,
            raw=True,
        )
        self._state_guard = SourceGuard(
            self, contract.JOINT_STATES, self.get_parameter("state_source").value, states
        )
        housekeeping.timer(self, 0.5, self._publish_diagnostics, phases["diagnostics"])
        # 20 ms: the window a stranger's samples may get through.
        housekeeping.timer(self, 0.02, self._state_guard.refresh, phases["sources"])
        self.add_on_set_parameters_callback(self._on_parameters)
        self.get_logger().info(f"impedance ready: {config}")
        gc.collect()
        gc.freeze()  # startup objects leave the collector's scans: shorter pauses at 1 kHz

    def _reference_spec(self, changes: dict[str, Any] | None = None) -> dict[str, Any] | float:
        """The reference signal spec from ``reference.*`` (with pending ``changes``)."""
        values = {n: self.get_parameter(f"reference.{n}").value for n in ("type", *_REFERENCE_FIELDS)}
        values.update(changes or {})
        kind = values["type"]
        if kind not in REFERENCE_SIGNALS:
            raise ConfigError(
                "reference.type", f"unknown signal {kind!r} (choose from {', '.join(REFERENCE_SIGNALS)})"
            )
        fields = {f.name for f in dataclasses.fields(REFERENCE_SIGNALS[kind]) if f.init}
        return {"type": kind, **{k: v for k, v in values.items() if k in fields}}

    def _on_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate the batch as one new config; apply it at the next sample or refuse it with the reason."""
        changes: dict[str, Any] = {}
        reference: dict[str, Any] = {}
        for p in params:
            if p.name.startswith("reference."):
                reference[p.name.split(".", 1)[1]] = p.value
            elif p.name in self._fields:
                changes[p.name] = p.value
        try:
            if reference:
                changes["reference"] = self._reference_spec(reference)
            if changes:
                self._law.reconfigure(changes)  # one executor: between two samples
        except ConfigError as err:
            self._count["rejected_changes"] += 1
            self._last_reason["parameter"] = str(err)
            self.get_logger().warning(f"parameter change refused: {err}")
            return SetParametersResult(successful=False, reason=str(err))
        for p in params:
            if p.name == "internals_decimation":
                self._decimation = int(p.value)
            elif p.name == "state_source":
                self._state_guard.set_accepted(str(p.value))
        return SetParametersResult(successful=True)

    def _on_state(self, data: bytes) -> None:
        """One sample: validate, observe E_P, blend, publish τL,d at once."""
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
            self._count["out_of_order_states"] += 1  # replayed or spoofed: E_P must not integrate it
            self._last_reason["state"] = f"stamp {stamp_ns} not after the previous {self._last_stamp_ns}"
            return
        self._last_stamp_ns = stamp_ns
        now = time.monotonic()
        if self._last_state_arrival is None:
            # Once: the operator (and the multi-host tests) can see when the loop closed here.
            self.get_logger().info(
                f"joint_states from {self._state_guard.accepted} arriving: publishing torque_setpoint"
            )
        elif now - self._last_state_arrival > STATES_STALE_AFTER:
            # An outage shorter than the 2 Hz report period would otherwise go unreported.
            self._count["state_gaps"] += 1
            self._longest_gap_s = max(self._longest_gap_s, now - self._last_state_arrival)
        self._last_state_arrival = now
        if self._t0 is None:
            self._t0 = state.t
        s = state
        state = SeaState(s.t - self._t0, s.theta_a, s.omega_a, s.theta_l, s.omega_l, s.tau_a, s.tau_l)
        self._setpoint_pub.publish(contract.encode_float64(self._law.step(state)))
        self._count["states"] += 1
        self._count["setpoints"] += 1
        if self._count["states"] % self._decimation == 0:
            self._internals_msg = contract.internals_to_msg(
                self._law.telemetry(), contract.ns_to_stamp(stamp_ns), self._internals_msg
            )
            self._internals_pub.publish(self._internals_msg)

    def _publish_diagnostics(self) -> None:
        """ERROR for untrusted or missing states and a second torque_setpoint source; WARN for the rest."""
        c = self._count
        cfg = self._law.config
        errors: list[str] = []
        warnings: list[str] = []
        age = (
            time.monotonic() - self._last_state_arrival if self._last_state_arrival is not None else math.inf
        )
        if age > STATES_STALE_AFTER:
            since = f"for {age:.1f} s" if math.isfinite(age) else "yet"
            errors.append(
                f"no joint_states from {self._state_guard.accepted} {since}: no setpoints published"
            )
        entry = self._state_guard.report(c["dropped_states"] - self._reported.get("dropped_states", 0))
        if entry:
            (errors if entry[0] else warnings).append(entry[1])
        self._output_guard.refresh()
        if self._output_guard.strangers:
            errors.append(
                f"second torque_setpoint source {self._output_guard.last_stranger}: "
                "the controller accepts only one"
            )
        if c["out_of_order_states"] > self._reported.get("out_of_order_states", 0):
            warnings.append(
                f"{c['out_of_order_states']} states not newer than the previous one dropped "
                f"(last: {self._last_reason['state']})"
            )
        if c["invalid_states"]:
            warnings.append(
                f"{c['invalid_states']} invalid states rejected (last: {self._last_reason['state']})"
            )
        if c["state_gaps"] > self._reported.get("state_gaps", 0):
            warnings.append(
                f"{c['state_gaps'] - self._reported.get('state_gaps', 0)} gaps in joint_states over "
                f"{STATES_STALE_AFTER:g} s since the last report (longest {self._longest_gap_s:.2f} s): "
                "no setpoints published meanwhile"
            )
            self._longest_gap_s = 0.0
        degraded = self._law.degraded_intervals
        if degraded > self._reported.get("degraded_intervals", 0):
            warnings.append(
                f"degraded timing: {degraded - self._reported.get('degraded_intervals', 0)} sample intervals "
                f"longer than {cfg.degraded_interval * 1e3:g} ms since the last report; "
                "rendering Z_d* meanwhile"
            )
        self._reported["degraded_intervals"] = degraded
        self._reported.update(
            dropped_states=c["dropped_states"],
            out_of_order_states=c["out_of_order_states"],
            state_gaps=c["state_gaps"],
        )
        level = (
            DiagnosticStatus.ERROR if errors else DiagnosticStatus.WARN if warnings else DiagnosticStatus.OK
        )
        message = "; ".join(errors + warnings) or "running"
        st = status(
            "sea_impedance",
            level,
            message,
            graph_announcements=self._announcer.announcements,
            energy=self._law.energy,
            f=self._law.f,
            ipc_enabled=cfg.ipc_enabled,
            stiffness_rendered=self._law.k_rendered,
            last_rejected_change=self._last_reason["parameter"],
            degraded_intervals=degraded,
            state_age_s=age,
            state_publishers=" ".join(self._state_guard.publishers),
            **c,
        )
        publish_statuses(self, self._diag_pub, st)


def main(args: list[str] | None = None) -> None:
    """Run ``sea_impedance`` until SIGINT/SIGTERM."""
    run_node(SeaImpedance, "sea_impedance", args)


if __name__ == "__main__":
    main()
