"""``sea_driver``: the lifecycle node that owns the 1 kHz clock and the actuator.

It runs the lifecycle, the loop thread, ``~/estop``/``~/clear_estop`` and the parameter rules, and wires
the clock (:class:`~.loop_timing.DeadlineLoop`) and the statuses (:mod:`.driver_diagnostics`) to the
supervisor and the backend built at configure: :class:`~sea_control.hardware.twin.SeaTwin` behind
:class:`~sea_control.hardware.can_backend.CanBackend` (``twin``), ``CanBackend`` on hardware (``can``)
or :class:`~sea_control.hardware.plant_backend.PlantBackend` (``plant``).

- The loop thread takes ``motor_command`` itself, each tick, from a hidden helper node
  (``_<driver name>_commands``, :class:`~.taken.TakenSubscription`) that no executor spins: no
  hand-off to the executor at 1 kHz.
- Every safety decision is the ROS-free :class:`~sea_control.hardware.supervisor.SafetySupervisor`'s:
  the node feeds it commands and states and applies the torque it decides.
- A fault the loop catches is handed to the executor, which leaves through the lifecycle error path.

Reference: docs/nodes.md, "Driver"; docs/safety.md (the drive's own CAN timeout included).
"""

from __future__ import annotations

import gc
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

import sea_msgs_py as contract
from sea_control.core.errors import ConfigError
from sea_control.core.loads import layered_load_spec, make_load
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.core.types import SeaState
from sea_control.hardware.backend import Backend, Health, Lifecycle
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig, default_encoder
from sea_control.hardware.cia406 import Cia406Config
from sea_control.hardware.cia402 import Cia402Config
from sea_control.hardware.supervisor import Command, Outcome, SafetySupervisor, StateTimes
from sea_control.hardware.errors import BackendError
from sea_control.hardware.lockstep import twin_config
from sea_control.hardware.plant_backend import PlantBackend
from sea_control.hardware.twin import SeaTwin, TwinFaults

from .driver_params import WATCHDOG_MAX_S, refusal
from .process import realtime, run_node
from .diagnostics import publish_statuses
from .driver_diagnostics import DriverReport, DriverStats, driver_statuses
from .loop_timing import DeadlineLoop, LoopTiming, SlackQueue
from .params import (
    config_values,
    declare,
    declare_config,
    declare_free_form,
    descriptor,
    joint_names,
    nested_by_prefix,
)
from .sources import IDENTIFY_GRACE, UNKNOWN_NODE, GraphAnnouncer
from .taken import TakenSubscription
from .timers import PHASES, phased_timer

__all__ = ["SeaDriver", "BACKENDS", "DEPRECATED_BACKENDS", "main"]

BACKENDS = ("twin", "plant", "can")
"""``twin``: CAN path against the twin on a virtual bus; ``plant``: the core plant directly;
``can``: hardware."""

DEPRECATED_BACKENDS = {"sim": "twin"}
"""Old backend names still accepted, with a warning at configure."""

_TWIN_REPLY_TIMEOUT_S = 0.005
_COMMANDER_CHECK_S = 0.1
"""Period of the graph check of ``motor_command``'s publishers [s]."""
_SLACK_WAIT_S = 0.003
"""How long a housekeeping callback waits for the loop's idle time before it runs anyway [s]."""
_SLACK_OFFSET = 0.5
"""Where in the period it starts: after the controller's answer to the tick's state (p90 < 0.5 ms)."""
_STEP_PERIOD_S = 0.001
"""The step timer's period while housekeeping is queued: a step per loop period at most."""


class SeaDriver(LifecycleNode):
    """Lifecycle driver node: backend, 1 kHz loop, limits, watchdog, e-stop, tracing."""

    def __init__(self) -> None:
        super().__init__(contract.DRIVER_NODE, namespace=contract.NAMESPACE)  # -r __ns:=/x still wins
        self._declare_parameters()
        declare_free_form(self, "load")  # the load tree's keys depend on load.type; make_load checks them
        self._joints = joint_names(self)
        # joint_states published as CDR bytes (sea_msgs_py.wire)
        self._state_wire = contract.StateWire(self._joints, SeaState)
        self._command_wire = contract.CommandWire(self._joints[0])
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._plant: SeaPlant | None = None
        self._backend: Backend | None = None
        self._twin: SeaTwin | None = None
        self._backend_kind = "none"
        self._hardware_id = f"{self.get_fully_qualified_name()} (no backend)"
        self._backend_fault: BackendError | None = None
        self._health: Health = {}
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._active = False
        self._safety = SafetySupervisor()  # limits, watchdog, e-stop and fault latches (set at configure)
        self._command: Command | None = None  # (tau, stamp_ns, seq, state_mono_ns), replaced atomically
        self._state_times = StateTimes(0)
        self._command_seq = 0
        self._last_invalid = ""
        self._stats = DriverStats()
        self._loop = DeadlineLoop(1_000_000)  # replaced at configure (rate_hz, spin_wait_us)
        self._timeout_ns = 0
        self._last_state: SeaState | None = None
        self._rt_note = "not requested"
        phases = PHASES["driver"]
        # Names this node again to a host rediscovered after a partition.
        self._announcer = GraphAnnouncer(self, phases["announcer"])
        self._state_pub = self._announcer.watch(
            self.create_publisher(JointState, contract.JOINT_STATES, contract.STATE_QOS)
        )
        self._diag_pub = self.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS, contract.DIAGNOSTICS_QOS
        )
        # No executor spins the helper: the loop thread takes the commands (module docstring).
        self._commands = TakenSubscription(
            self, "commands", JointState, contract.MOTOR_COMMAND, contract.COMMAND_QOS
        )
        self._command_topic = self._commands.topic
        source = str(self.get_parameter("command_source").value)
        self._command_source = (
            source if source.startswith("/") else f"{self.get_namespace().rstrip('/')}/{source}"
        )
        self._commanders: list[str] = []
        self._unnamed_since: dict[bytes, float] = {}
        self._vetted_publishers = 0  # publishers the last graph check found to be command_source
        self._commander_problem: str | None = None
        # rclpy 7.1.6 raises out of the executor on a transition id the current state does not
        # have, which ended the process without its zero-torque step (ros2/rclpy#1209, fixed
        # upstream after 7.1.6): such a request is refused here and the node stays in its state.
        self._service_change_state.callback = self._refuse_unavailable(self._service_change_state.callback)
        self.create_service(Trigger, contract.ESTOP_SERVICE, self._on_estop)
        self.create_service(Trigger, contract.CLEAR_ESTOP_SERVICE, self._on_clear_estop)
        period = float(self.get_parameter("diagnostics_period").value)
        # The diagnostics and the commander check run in the loop's idle time, a step per call of
        # the step timer, which runs while they are queued (:meth:`_housekeeping_step`).
        self._housekeeping = SlackQueue()
        self._step_timer = self.create_timer(_STEP_PERIOD_S, self._housekeeping_step, autostart=False)
        phased_timer(
            self,
            period,
            lambda: self._queue("diagnostics", self._publish_diagnostics()),
            phases["diagnostics"],
        )
        phased_timer(self, 0.02, self._check_backend_fault, phases["backend_check"])
        phased_timer(
            self,
            _COMMANDER_CHECK_S,
            lambda: self._queue("commanders", self._check_commanders),
            phases["commanders"],
        )
        self.get_logger().info(
            f"driver ready: unconfigured, backend {self.get_parameter('backend').value!r} at configure"
        )

    # ------------------------------------------------------------------ parameters
    def _declare(
        self, name: str, default: Any, text: str, lo: float | None = None, hi: float | None = None
    ) -> None:
        kind = bool if isinstance(default, bool) else type(default)
        declare(self, name, default, descriptor(text, lo, hi, kind))

    def _declare_parameters(self) -> None:
        self._declare(
            "backend",
            "twin",
            "Hardware backend, read at configure: 'twin' (CAN path against the twin on a "
            "virtual bus; 'sim' is its deprecated name), 'plant' (core plant directly), "
            "'can' (hardware via can.*)",
        )
        self._declare("rate_hz", 1000.0, "Loop rate [Hz]; read at configure", 1.0, 10000.0)
        self._declare("substeps", 4, "Plant integration substeps per tick (twin and plant backends)", 1, 1000)
        self._declare(
            "wall_time",
            False,
            "Twin and plant backends, read at configure: step the plant by wall time through loop "
            "overruns, the skipped periods under the held torque, as hardware moves on (default: "
            "one period per tick)",
        )
        self._declare(
            "limits.torque",
            50.0,
            "Motor torque clamp |tau_A| <= limit (counted); tightening applies at once",
            0.0,
            1e6,
        )
        self._declare(
            "limits.deflection",
            0.05,
            "Spring deflection |theta_A - theta_L| beyond which the drive faults; tightening applies at once",
            0.0,
            1e6,
        )
        self._declare(
            "limits.velocity",
            2.0,
            "Actuator/load speed beyond which the drive faults (below what the drive "
            "can report, checked at configure); tightening applies at once",
            0.0,
            1e6,
        )
        self._declare(
            "watchdog_timeout",
            0.02,
            "Command age [s] (monotonic time since the state it answers was sampled) "
            "beyond which torque is zero; tightening applies at once",
            0.0005,
            WATCHDOG_MAX_S,
        )
        self._declare(
            "command_source",
            contract.TORQUE_CONTROLLER_NODE,
            "The one node allowed to publish motor_command "
            "(relative to the driver's namespace, or fully qualified); any other publisher on the topic is a "
            "latched fault (docs/safety.md); read at start",
        )
        self._declare("diagnostics_period", 0.5, "Period of /diagnostics reports [s]", 0.05, 60.0)
        self._declare(
            "spin_wait_us",
            0,
            "Busy-wait this long before each deadline for precision [us] (0: sleep only)",
            0,
            1000,
        )
        self._declare(
            "realtime.priority",
            0,
            "SCHED_FIFO priority of the loop thread (0: off; refused -> warning)",
            0,
            99,
        )
        self._declare(
            "realtime.cpu", -1, "CPU to pin the loop thread to (-1: off; refused -> warning)", -1, 1023
        )
        self._declare(
            "realtime.executor_priority",
            0,
            "SCHED_FIFO priority of the executor thread that takes commands and "
            "serves services (0: off; refused -> warning); read at start",
            0,
            99,
        )
        self._plant_fields = declare_config(self, PlantParams, "plant")
        self._can_fields = [n for n in declare_config(self, CanBackendConfig, "can") if n != "rate_hz"]
        self._cia402_fields = declare_config(self, Cia402Config, "can.cia402")
        self._encoder_fields = declare_config(self, Cia406Config, "can.encoder", defaults=default_encoder())
        self._twin_fields = declare_config(self, TwinFaults, "twin")
        self._declare(
            "twin.reply_timeout_s",
            _TWIN_REPLY_TIMEOUT_S,
            "Reply timeout of the CAN backend against the twin [s]",
            1e-5,
            1.0,
        )

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Accept a change only where it takes effect (:mod:`.driver_params`); apply tightened bounds
        at once."""
        configured = self._thread is not None
        for p in params:
            old = self.get_parameter(p.name).value if self.has_parameter(p.name) else None
            reason = refusal(p.name, old, p.value, configured, (*BACKENDS, *DEPRECATED_BACKENDS))
            if reason is not None:
                self.get_logger().warning(f"parameter change refused: {reason}")
                return SetParametersResult(successful=False, reason=reason)
        if configured:
            for p in params:
                self._apply_bound(p.name, float(p.value))
        return SetParametersResult(successful=True)

    def _apply_bound(self, name: str, value: float) -> None:
        """A tightened safety bound, in force from the loop's next tick (each is one attribute store)."""
        if name == "limits.torque":
            self._safety.torque_limit = value
        elif name == "limits.deflection":
            self._safety.deflection_limit = value
        elif name == "limits.velocity":
            self._safety.velocity_limit = value
        elif name == "watchdog_timeout":
            self._timeout_ns = int(value * 1e9)
            self._safety.watchdog_ns = max(
                self._timeout_ns - (self._period_ns if self._backend_kind != "plant" else 0), 0
            )
        self.get_logger().info(f"{name} tightened to {value:g}, in force now")

    def _device_id(self, kind: str, backend: Backend) -> str:
        """``hardware_id`` of the diagnostics: this device, distinct for every SEA on the graph."""
        if isinstance(backend, CanBackend):
            c = backend.config
            bus = "twin" if kind == "twin" else f"{c.interface}:{c.channel}"
            return (
                f"{bus} {backend.drive.label}, CiA 406 node {c.encoder.node_id} "
                f"({self.get_fully_qualified_name()})"
            )
        return f"plant ({self.get_fully_qualified_name()})"

    def _can_config(self, kind: str, stiffness: float, rate: float) -> CanBackendConfig:
        """The CanBackendConfig from can.* (``twin``: virtual channel of this process, twin reply timeout)."""
        values = config_values(self, "can", self._can_fields)
        values["encoder"] = config_values(self, "can.encoder", self._encoder_fields)
        values["cia402"] = config_values(self, "can.cia402", self._cia402_fields)
        values["stiffness"] = stiffness
        values["rate_hz"] = rate
        if kind == "twin":
            return twin_config(
                values,
                stiffness,
                rate,
                float(self.get_parameter("twin.reply_timeout_s").value),
                f"sea_twin_{os.getpid()}_{id(self):x}",
            )
        return CanBackendConfig.from_mapping(values, prefix="can")

    def _build_backend(self, kind: str, plant: SeaPlant, rate: float) -> tuple[Backend, SeaTwin | None]:
        """The backend of ``kind`` (the twin started for ``twin``); raises ConfigError on bad can.*/twin.*."""
        # wall_time: the simulated SEA keeps wall time through the loop's overruns, as hardware does
        # (docs/hardware.md, "The twin on the bus"); off, it advances one period per tick.
        clock = time.monotonic if self.get_parameter("wall_time").value else None
        if kind == "plant":
            return PlantBackend(plant, clock=clock), None
        config = self._can_config(kind, plant.params.stiffness, rate)
        twin = None
        if kind == "twin":
            faults = TwinFaults(**config_values(self, "twin", self._twin_fields))
            twin = SeaTwin(
                plant, config, faults, config.drive_can_timeout_s, synchronous=True, clock=clock
            ).start()
        return CanBackend(config), twin

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        kind = self.get_parameter("backend").value
        if kind in DEPRECATED_BACKENDS:
            self.get_logger().warning(
                f"backend: '{kind}' is the old name of '{DEPRECATED_BACKENDS[kind]}'; "
                "use the new name, the old one will be removed"
            )
            kind = DEPRECATED_BACKENDS[kind]
        if kind not in BACKENDS:
            self.get_logger().error(f"backend: unknown backend {kind!r} (available: {', '.join(BACKENDS)})")
            return TransitionCallbackReturn.FAILURE
        rate = float(self.get_parameter("rate_hz").value)
        self._safety.rearm()
        self._backend_fault = None
        try:
            params = PlantParams(**config_values(self, "plant", self._plant_fields))
            load = make_load(layered_load_spec(nested_by_prefix(self, "load")))
            plant = SeaPlant(params, load, 1.0 / rate, int(self.get_parameter("substeps").value))
            self._check_velocity_limit(kind, plant.params.stiffness, rate)
            backend, twin = self._build_backend(kind, plant, rate)
        except (ConfigError, TypeError, ValueError) as err:
            self.get_logger().error(f"configure refused: {err}")
            return TransitionCallbackReturn.FAILURE
        self._backend_kind = kind
        self._hardware_id = self._device_id(kind, backend)
        self._twin = twin
        try:
            backend.open()
        except BackendError as err:
            self._health = backend.health()
            if twin is not None:
                twin.stop()
                self._twin = None
            return self._backend_failed("configure", err)
        self._backend = backend
        self._health = backend.health()
        if isinstance(backend, CanBackend):
            b = backend.budget
            self.get_logger().info(
                f"CAN bus budget: {b.frames_per_tick} frames, {b.bits_per_tick} bits per tick, "
                f"{b.load_percent:.0f} % of {backend.config.bitrate / 1000:g} kbit/s at {rate:g} Hz"
            )
            if b.warning:
                self.get_logger().warning(b.warning)
            self._report_drive_timeout(backend, twin)
        self._plant = plant if kind != "can" else None
        self._period_ns = int(round(1e9 / rate))
        safety = self._safety
        safety.torque_limit = float(self.get_parameter("limits.torque").value)
        safety.deflection_limit = float(self.get_parameter("limits.deflection").value)
        safety.velocity_limit = float(self.get_parameter("limits.velocity").value)
        self._timeout_ns = int(float(self.get_parameter("watchdog_timeout").value) * 1e9)
        # On the CAN path a torque sent at this tick acts until the next sample (which reports
        # it): the watchdog must stop it one period earlier to keep the command's age at the
        # end of its application within watchdog_timeout. The plant backend applies at once.
        safety.watchdog_ns = max(self._timeout_ns - (self._period_ns if kind != "plant" else 0), 0)
        self._state_times = StateTimes(self._timeout_ns + self._period_ns)
        safety.speed_edge = (
            backend.config.measurable_speed if isinstance(backend, CanBackend) else float("inf")
        )
        self._loop = DeadlineLoop(self._period_ns, int(self.get_parameter("spin_wait_us").value) * 1000)
        self._active = False
        self._command = None
        self._last_state = None
        self._stats = DriverStats()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sea_driver_loop", daemon=True)
        self._thread.start()
        where = f"load {load}" if kind != "can" else f"{backend.config.interface}:{backend.config.channel}"  # type: ignore[attr-defined]
        self.get_logger().info(f"configured: {kind} backend at {rate:g} Hz, {where}")
        return TransitionCallbackReturn.SUCCESS

    def _check_velocity_limit(self, kind: str, stiffness: float, rate: float) -> None:
        """Refuse a ``limits.velocity`` the drive's reply cannot report: such a limit could never trip."""
        if kind == "plant":
            return
        limit = float(self.get_parameter("limits.velocity").value)
        edge = self._can_config(kind, stiffness, rate).measurable_speed
        if limit >= edge:
            model = self.get_parameter("can.mit_model").value
            ratio = self.get_parameter("can.transmission").value
            raise ConfigError(
                "limits.velocity",
                f"{limit:g} is not below {edge:g}, the largest speed the {model} reply "
                f"reports at can.transmission {ratio:g}: the limit could never trip; set it below {edge:g}",
            )

    def _report_drive_timeout(self, backend: CanBackend, twin: SeaTwin | None) -> None:
        """Say how the drive stops by itself if this loop stops; warn loudly when it does not (a dead
        driver would leave the torque on)."""
        timeout, how = backend.drive.own_timeout()
        self._drive_timeout = timeout
        if timeout > 0:
            self.get_logger().info(
                f"drive CAN timeout {timeout * 1e3:g} ms ({'run by the twin' if twin is not None else how})"
            )
            if timeout < float(self.get_parameter("watchdog_timeout").value):
                self.get_logger().warning(
                    f"drive CAN timeout {timeout * 1e3:g} ms is shorter than watchdog_timeout: "
                    "set it a few ticks above it (docs/safety.md)"
                )
        else:
            self.get_logger().warning(
                "DRIVE CAN TIMEOUT NOT SET (can.drive_can_timeout_s = 0): if this process dies or "
                "freezes, the drive keeps applying the last torque. Set the drive's CAN timeout a "
                "few ticks above watchdog_timeout and state it in can.drive_can_timeout_s (docs/safety.md)"
            )

    def _backend_failed(self, what: str, err: BackendError) -> TransitionCallbackReturn:
        """A backend call of a transition failed: record the fault, take the error path."""
        self._safety.latch_backend_fault(f"backend fault ({type(err).__name__}) at {what}: {err.message}")
        self._backend_fault = err
        self.get_logger().error(f"{self._safety.fault}; {err.hint}" if err.hint else self._safety.fault)
        return TransitionCallbackReturn.ERROR

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        reason = self._limit_violation() or self._commander_problem
        if reason:
            self.get_logger().error(f"activate refused: {reason}")
            return TransitionCallbackReturn.FAILURE
        if self._backend_fault is not None:
            return self._backend_failed("activate", self._backend_fault)
        # The new window's histograms first: their ~1.6 MB of zeroed bins take 1.6-2.7 ms offline
        # with the GIL held, which built after the enable would stall the loop right then.
        stats, timing = DriverStats(), LoopTiming()
        # Fewer, shorter collector pauses in the loop. Before the torque goes on: the full collection
        # holds the GIL for tens of ms, which stalled the loop at activation (the watchdog zeroed the
        # first commands; a CiA 402 drive missed the driver's heartbeat and faulted).
        gc.collect()
        gc.freeze()
        try:
            assert self._backend is not None
            self._backend.enable()
        except BackendError as err:
            return self._backend_failed("activate", err)
        self._safety.rearm()
        stats.started_ns = time.monotonic_ns()
        self._stats = stats
        self._loop.reset(timing)
        self._active = True
        self.get_logger().info("active: applying motor commands")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        if self._backend_fault is not None:
            return TransitionCallbackReturn.ERROR  # the fault already zeroed the torque: on_error closes
        try:
            if self._backend is not None:
                self._backend.disable()
        except BackendError as err:
            return self._backend_failed("deactivate", err)
        self.get_logger().info("inactive: holding zero torque")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return (
            TransitionCallbackReturn.ERROR
            if self._backend_fault is not None
            else TransitionCallbackReturn.SUCCESS
        )

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().error("error processing: releasing the backend; configure again to recover")
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        """Zero torque, let the loop apply it for a few ticks, stop the loop, drop the backend."""
        self._active = False
        if self._thread is not None:
            if self._thread.is_alive():
                self._await_zero_ticks(5)
            self._stop.set()
            self._thread.join(timeout=2.0)
            self._thread = None
        backend, twin = self._backend, self._twin
        self._backend = self._twin = None
        self._plant = None
        if backend is not None:
            try:
                backend.close()
            except BackendError as err:
                self.get_logger().error(f"closing the backend: {err}")
            self._health = backend.health()
        if twin is not None:
            twin.stop()
        if backend is not None:
            self.get_logger().info("backend released after zero torque")

    def _await_zero_ticks(self, n: int, timeout: float = 0.5) -> None:
        """Wait until the loop has run ``n`` ticks since the torque was zeroed, for at most ``timeout`` s.

        Counted, not timed: a loop stalled across a fixed wait (a CI run under a CPU hog) applied no
        zero-torque tick at all before the backend was released. The tick in progress when the
        torque was zeroed may have decided before, so it does not count.
        """
        stats, thread = self._stats, self._thread
        target = stats.ticks + n + 1
        end = time.monotonic() + timeout
        while (
            stats.ticks < target
            and thread is not None
            and thread.is_alive()
            and self._backend_fault is None
            and time.monotonic() < end
        ):
            time.sleep(self._period_ns * 1e-9)

    def destroy_node(self) -> None:
        """Destroy this node with its lifecycle state machine, then the command helper node.

        rclpy 7.1.6's ``LifecycleNode.destroy_node`` leaves the state machine, which holds the node's
        handle: the rcl node and the process's DDS participant then lived on to the interpreter's
        exit, where Fast DDS's static destructor tore the participant down under rmw's still running
        graph listener thread (SIGSEGV or a glibc heap abort at exit; docs/safety.md, "Stopping").
        The helper goes last: each node destroyed announces the participant's remaining nodes, and a
        peer that handles that announcement after the participant's removal keeps those names as a
        ghost (rmw_dds_common's graph cache), so the last announcement names only the hidden helper.
        """
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()
        self._commands.destroy()

    def _refuse_unavailable(self, change_state: Any) -> Any:
        """Wrap rclpy's ``change_state`` service callback: a transition id not available now is refused."""

        def guarded(request: Any, response: Any) -> Any:
            if not request.transition.label:  # a label rclpy resolves itself, refusing an unknown one
                available = {t[0]: t[1] for t in self._state_machine.available_transitions}
                if request.transition.id not in available:
                    self.get_logger().error(
                        f"transition {request.transition.id} refused: not available from "
                        f"'{self._state_machine.current_state[1]}' (available: "
                        f"{', '.join(f'{i} {label}' for i, label in available.items()) or 'none'})"
                    )
                    response.success = False
                    return response
            return change_state(request, response)

        return guarded

    def _queue(self, key: str, item: Iterator[None] | Callable[[], None]) -> None:
        """Queue housekeeping for the loop's idle time and start the step timer."""
        if self._housekeeping.add(key, item) and self._step_timer.is_canceled():
            self._step_timer.reset()

    def _housekeeping_step(self) -> None:
        """One step of the queued housekeeping, half a period after a tick that ended on time.

        Its ~0.1-0.4 ms of Python then falls in the loop's idle time, not across a deadline where
        the loop would wait for the GIL (:mod:`.loop_timing`), and after the other nodes' answer,
        whose CPU it would otherwise take. Between steps the executor serves the services.
        """
        loop = self._loop
        self._housekeeping.step(loop, _SLACK_WAIT_S, int(loop.period_ns * _SLACK_OFFSET))
        if not self._housekeeping.pending:
            self._step_timer.cancel()

    def _check_commanders(self) -> None:
        """Graph check: ``motor_command`` may only be published by the node ``command_source``; else
        latch a fault.

        rclpy 7.1.6 does not give a taken message's publisher, so a stranger's
        commands cannot be told apart and dropped: any publisher of another
        node zeroes the torque until it is gone and ``~/clear_estop`` is called.
        Until this check has vetted a newly matched publisher, the loop takes no
        commands (:meth:`_take_commands`). Several publishers under the
        controller's name (a restarted controller whose killed instance DDS has
        not yet timed out, ~20 s; or an impostor) are reported, not faulted
        (docs/safety.md).
        """
        infos = self.get_publishers_info_by_topic(self._command_topic)
        now = time.monotonic()
        names, unnamed = [], {}
        for i in infos:
            if i.node_name != UNKNOWN_NODE:
                names.append(f"{i.node_namespace.rstrip('/')}/{i.node_name}")
                continue
            # The rmw learns an endpoint's node after the endpoint (a restarted controller on a
            # loaded machine stayed unnamed > 1 s): wait for it; its commands are not taken
            # meanwhile (unvetted). One that never names its node (a plain DDS writer) is a stranger.
            gid = bytes(i.endpoint_gid)
            unnamed[gid] = self._unnamed_since.get(gid, now)
            if now - unnamed[gid] > IDENTIFY_GRACE:
                names.append(f"(a writer of no ROS node, gid {gid.hex()})")
        self._unnamed_since = unnamed
        self._commanders = names
        strangers = sorted(n for n in names if n != self._command_source)
        ours = len(names) - len(strangers)
        self._vetted_publishers = ours
        self._duplicates = ours if ours > 1 else 0
        problem = None
        if strangers:
            problem = (
                f"{self._command_topic} has publishers besides {self._command_source}: {', '.join(strangers)}"
            )
        self._commander_problem = problem
        if problem and self._backend is not None and self._safety.latch_fault(f"second commander: {problem}"):
            self.get_logger().error(
                f"FAULT: {self._safety.fault}: zero torque until it is gone and ~/clear_estop"
            )

    def _check_backend_fault(self) -> None:
        """Executor side of a fault the loop caught: leave active/inactive through the error path."""
        if self._backend_fault is None or self._backend is None:
            return
        label = self._state_machine.current_state[1]
        if label == "active":
            self.trigger_deactivate()
        elif label == "inactive":
            self.trigger_cleanup()

    # ------------------------------------------------------------------ inputs
    def _take_commands(self) -> None:
        """Take what ``motor_command`` delivered since the last tick (keep-last-1: the newest)."""
        # A publisher matched since the last graph check may be a stranger: take nothing from the
        # topic until the check has vetted it (at most one check period, plus discovery).
        unvetted = self._commands.publisher_count() > self._vetted_publishers
        for data, received_ns in self._commands.take():
            if unvetted:
                self._stats.unvetted += 1
                continue
            self._on_command(data, received_ns)

    def _on_command(self, data: bytes, arrival: int) -> None:
        """Validate one command and make it the newest unless it answers an older state than the current one.

        ``arrival`` (the DDS reception stamp, wall clock; 0 if the rmw leaves it
        unset) only traces the latency: the age is monotonic (:class:`StateTimes`).
        """
        try:
            tau, stamp_ns = self._command_wire.decode(data)
        except contract.InvalidMessage as err:
            self._stats.invalid += 1
            self._last_invalid = str(err)
            return
        sampled = self._state_times.sampled_at(stamp_ns)
        if sampled is None:  # too old to be applied, or not a stamp this driver published: never applied
            self._stats.unmatched += 1
            return
        current = self._command
        if current is not None and sampled < current[3]:  # an older answer never replaces a newer one
            self._stats.out_of_order += 1
            return
        if arrival:
            self._stats.command_latency.add(arrival - stamp_ns)
        self._command_seq += 1
        self._command = (tau, stamp_ns, self._command_seq, sampled)

    def _on_estop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._safety.emergency_stop()
        backend = self._backend
        if backend is not None:
            backend.emergency_stop()
        self.get_logger().warning("EMERGENCY STOP: zero torque until ~/clear_estop")
        response.success = True
        response.message = "emergency stop latched: zero torque until ~/clear_estop"
        return response

    def _on_clear_estop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        reason = self._limit_violation()
        if reason:
            response.success = False
            response.message = f"not cleared: {reason}"
            return response
        if self._backend_fault is not None:
            response.success = False
            response.message = (
                f"not cleared: {self._safety.fault}; the driver takes the error path, configure again"
            )
            return response
        if self._commander_problem:
            response.success = False
            response.message = f"not cleared: {self._commander_problem}"
            return response
        backend = self._backend
        if self._active and backend is not None and backend.lifecycle is Lifecycle.OPEN:
            try:
                backend.enable()  # the e-stop left motor mode
            except BackendError as err:
                response.success = False
                response.message = f"not cleared: {err}"
                return response
        was = self._safety.clear()
        self.get_logger().info(f"cleared: {was}")
        response.success = True
        response.message = f"cleared ({was})"
        return response

    def _limit_violation(self) -> str | None:
        """Why the last sampled state is outside the hard limits (None if within)."""
        return self._safety.violation(
            self._last_state, self._backend is not None and self._backend.velocity_pinned
        )

    # ------------------------------------------------------------------ the loop
    def _run(self) -> None:
        """The loop thread: real-time placement, then a tick per period until cleanup."""
        self._rt_note = realtime(
            self,
            int(self.get_parameter("realtime.priority").value),
            int(self.get_parameter("realtime.cpu").value),
        )
        self._loop.run(self._guarded_tick, self._stop)

    def _guarded_tick(self) -> None:
        """One tick; an exception latches zero torque (a backend failure must not leave torque applied)."""
        try:
            self._tick()
        except Exception as err:
            if not self.context.ok():
                self._stop.set()
            elif self._safety.latch_fault(f"backend error: {err!r}"):
                self.get_logger().error(f"backend error: {err!r}")

    def _backend_fault_in_loop(self, err: BackendError) -> None:
        """The backend faulted in a tick (it already commanded zero torque): latch, report, error path."""
        self._safety.latch_backend_fault(f"backend fault ({type(err).__name__}): {err.message}")
        self._backend_fault = err
        self._active = False
        self.get_logger().error(f"FAULT: {self._safety.fault}; {err.hint}: zero torque, error path")

    def _tick(self) -> None:
        """Apply the newest valid command (or zero), step the backend, sample, publish."""
        backend = self._backend
        if backend is None or self._backend_fault is not None:
            return
        st = self._stats
        self._take_commands()
        now = time.time_ns()  # the stamp of this tick's state (ROS time, for tracing and matching)
        mono = time.monotonic_ns()  # what ages commands (StateTimes)
        decision = self._safety.decide(self._active, self._command, mono, self._previous_stamp)
        outcome = decision.outcome
        if outcome is not Outcome.OFF:
            st.active_ticks += 1
        if outcome is Outcome.STALE:
            st.stale_ticks += 1
            if decision.tripped:
                st.watchdog_trips += 1
                age = (
                    "no command yet"
                    if decision.age_ns is None
                    else f"last command answers a state {decision.age_ns / 1e6:.1f} ms old"
                )
                self.get_logger().warning(
                    f"watchdog: {age} (timeout {self._timeout_ns / 1e6:g} ms): zero torque"
                )
        elif outcome is Outcome.REPEATED:
            st.missing += 1
        elif outcome is not Outcome.OFF:
            st.apply_latency.add(decision.age_ns or 0)
            if outcome is Outcome.ON_TIME:
                st.on_time += 1
            else:
                st.late += 1
        if decision.clamped:
            st.clamped += 1
        tau = decision.torque
        clock = time.perf_counter_ns
        t0 = clock()
        try:
            state = backend.exchange(tau)
        except BackendError as err:  # the backend already commanded zero torque
            self._backend_fault_in_loop(err)
            return
        t1 = clock()
        self._last_tau = tau
        self._last_state = state
        stamp = now  # the sampling instant: the CAN backend's SYNC goes out at the start of exchange()
        self._state_times.add(stamp, mono)
        self._state_pub.publish(self._state_wire.encode(state, stamp))
        st.exchange.add(t1 - t0)
        st.state_publish.add(clock() - t1)
        self._previous_stamp = stamp
        st.ticks += 1
        st.last_tick_ns = time.monotonic_ns()
        reason = self._safety.check(state, backend.velocity_pinned)
        if reason:
            self.get_logger().error(f"FAULT: {reason}: zero torque until ~/clear_estop")

    _drive_timeout = 0.0
    _duplicates = 0
    _last_tau = 0.0
    _previous_stamp = 0

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> Iterator[None]:
        """Report the loop, the commands, the latches and the backend (:mod:`.driver_diagnostics`).

        Steps of ~0.1-0.4 ms live, one per idle window of the loop (:meth:`_housekeeping_step`): the snapshot,
        each status, the publish.
        """
        backend = self._backend
        if backend is not None:
            self._health = backend.health()
        health = self._health
        if self._twin is not None:  # the simulated devices' share of this process's CPU
            health = {
                **health,
                "twin_cpu_s": round(self._twin.cpu_seconds, 3),
                "twin_can_timeouts": self._twin.counts["can_timeouts"],
                "twin_extra_periods": self._twin.periods.extra,
                "twin_dropped_periods": self._twin.periods.dropped,
            }
        name = self.get_fully_qualified_name()
        report = DriverReport(
            hardware_id=self._hardware_id,
            node=name,
            lifecycle="active" if self._active else ("inactive" if backend is not None else "unconfigured"),
            stats=self._stats,
            timing=self._loop.timing,
            safety=self._safety,
            health=health,
            backend_kind=self._backend_kind,
            backend_fault=self._backend_fault,
            drive_timeout_s=self._drive_timeout,
            budget_warn_percent=float(self.get_parameter("can.budget_warn_percent").value),
            watchdog_timeout_ns=self._timeout_ns,
            realtime=self._rt_note,
            transition_event_subscribers=self.count_subscribers(f"{name}/transition_event"),
            last_invalid=self._last_invalid,
            command_source=self._command_source,
            command_topic=self._command_topic,
            commanders=tuple(self._commanders),
            commander_problem=self._commander_problem,
            duplicates=self._duplicates,
            graph_announcements=self._announcer.announcements,
        )
        yield
        statuses = []
        for status in driver_statuses(report):
            statuses.append(status)
            yield
        publish_statuses(self, self._diag_pub, *statuses)


def main(args: list[str] | None = None) -> None:
    """Run ``sea_driver`` until SIGINT/SIGTERM; the loop applies zero torque before it stops."""
    sys.setswitchinterval(0.0005)  # hand the GIL to the loop thread quickly
    # realtime.priority/cpu are the loop thread's (applied in _run); the executor thread has its own.
    run_node(
        SeaDriver,
        "sea_driver",
        args,
        priority="realtime.executor_priority",
        cpu=None,
        on_stop=SeaDriver._release,
    )


if __name__ == "__main__":
    main()
