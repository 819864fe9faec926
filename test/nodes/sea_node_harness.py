"""Launch-style test harness: real node processes, real DDS, an in-test probe node.

:class:`Suite` starts the node executables the way ``ros2 run`` would
(``python -m sea_control.nodes.<module> --ros-args -r __ns:=/sea
--params-file ...``) in the session's own ``ROS_DOMAIN_ID`` with localhost
discovery and the shipped Fast DDS profile, waits for them by discovery
(node names, topics and services appear) and stops them, checking that no
process is left. :class:`Probe` is a node in the test process, spun in a
background thread, that records topics, publishes, and calls services. The
generic pieces (environment, polling, processes, the spun node) are the
shared ones of ``test/ros_support.py``.
"""

from __future__ import annotations

import collections
import os
import signal
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable

import psutil
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

import sea_msgs_py as contract
from ros_support import REPO, Proc, SpunNode, ros_environment, wait_for
from sea_control.nodes.lifecycle_client import ATTEMPT_TIMEOUT, LifecycleClient
from sea_control.nodes.suite_files import suite_params_files

__all__ = [
    "REPO",
    "CONFIG",
    "ros_environment",
    "wait_for",
    "Probe",
    "Recorder",
    "Commander",
    "fresh_diag",
    "NodeProcess",
    "Suite",
    "nested",
]

CONFIG = REPO / "config"
LINEAR = "sea_linear_mrac_ipc.yaml"
"""The linear test bed (MRAC + iPC); the other linear setups are overrides applied after it."""
LINEAR_PI = (LINEAR, "linear/pi.yaml")
LINEAR_DOB = (LINEAR, "linear/dob.yaml")
TABLE2_BASELINE = (LINEAR, "linear/table2_baseline.yaml")
READY_TIMEOUT = 90.0  # generous: the machine may be shared with other busy sessions
LEASE_S = 3.0  # the shipped Fast DDS profiles' participant lease (config/fastdds_*.xml)
SILENT_START_S = 30.0  # a node that printed nothing for this long is taken as hung (see Suite.wait_ready)
MODULES = {"driver": "driver", "controller": "torque_controller", "impedance": "impedance"}
NODE_NAMES = {
    "driver": contract.DRIVER_NODE,
    "controller": contract.TORQUE_CONTROLLER_NODE,
    "impedance": contract.IMPEDANCE_NODE,
}
OWN_ENDPOINTS = {  # the service each role serves and the topic it publishes: its readiness, and its stop
    "driver": ("change_state", contract.JOINT_STATES),
    "controller": ("set_parameters", contract.MOTOR_COMMAND),
    "impedance": ("set_parameters", contract.TORQUE_SETPOINT),
}


def nested(flat: dict[str, Any]) -> dict[str, Any]:
    """``{"limits.torque": 1}`` -> ``{"limits": {"torque": 1}}`` (params-file form)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        d = out
        parts = key.split(".")
        for part in parts[:-1]:
            d = d.setdefault(part, {})
        d[parts[-1]] = value
    return out


class Recorder:
    """Messages of one topic with their arrival time (monotonic), newest last."""

    def __init__(self, probe: "Probe", topic: str, msg_type: type, qos: QoSProfile, maxlen: int) -> None:
        self.messages: collections.deque = collections.deque(maxlen=maxlen)
        self._probe = probe
        self._topic = topic
        self._sub = probe.node.create_subscription(msg_type, topic, self._on_msg, qos)

    def _on_msg(self, msg: Any) -> None:
        self.messages.append((time.monotonic(), msg))

    def since(self, t: float) -> list[Any]:
        """Messages that arrived after monotonic time ``t``."""
        return [m for (a, m) in list(self.messages) if a > t]

    def stamped_after(self, wall_ns: int) -> list[Any]:
        """Messages whose header stamp is later than ``wall_ns`` (a sample taken after that moment).

        Unlike arrival times, this does not depend on how late this probe's executor delivers.
        """
        return [m for (_, m) in list(self.messages) if contract.stamp_to_ns(m.header.stamp) > wall_ns]

    def latest(self) -> Any:
        return self.messages[-1][1] if self.messages else None

    def wait_count(self, n: int, after: float, timeout: float = 20.0) -> list[Any]:
        """Wait until ``n`` messages arrived after ``after``; return them (the failure says how many came)."""
        try:
            return wait_for(
                lambda: (lambda ms: ms if len(ms) >= n else None)(self.since(after)),
                timeout,
                f"{n} messages on {self._topic}",
            )
        except AssertionError as err:
            raise AssertionError(f"{err}; got {len(self.since(after))}") from None

    def close(self) -> None:
        self._probe.node.destroy_subscription(self._sub)


class Probe(SpunNode):
    """The test-side node in namespace ``/sea``: records topics, publishes, calls services, keeps
    diagnostics."""

    def __init__(self, domain_id: int) -> None:
        super().__init__("sea_test_probe", domain_id, contract.NAMESPACE)
        self.diagnostics: dict[str, Any] = {}
        self._lifecycle: dict[str, LifecycleClient] = {}
        self.node.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS, self._on_diagnostics, contract.DIAGNOSTICS_QOS
        )

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            self.diagnostics[st.name] = (time.monotonic(), st)

    # --------------------------------------------------------------- topics
    def record(
        self, topic: str, msg_type: type = JointState, qos: QoSProfile | int = 50, maxlen: int = 20000
    ) -> Recorder:
        if isinstance(qos, int):
            qos = QoSProfile(
                depth=qos, reliability=contract.STATE_QOS.reliability, history=contract.STATE_QOS.history
            )
        return Recorder(self, topic, msg_type, qos, maxlen)

    def publisher(self, topic: str, msg_type: type, qos: QoSProfile):
        return self.node.create_publisher(msg_type, topic, qos)

    def publisher_count(self, topic: str) -> int:
        return self.node.count_publishers(contract.qualified(topic))

    def diag(self, name: str, after: float = 0.0, timeout: float = 10.0) -> dict[str, str]:
        """Values (plus ``level`` and ``message``) of the newest status ``name`` received after ``after``."""

        def fresh() -> Any:
            item = self.diagnostics.get(name)
            return item if item and item[0] > after else None

        _, st = wait_for(fresh, timeout, f"diagnostics {name!r}")
        values = {kv.key: kv.value for kv in st.values}
        values["level"] = int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level)
        values["message"] = st.message
        return values

    # --------------------------------------------------------------- services
    def call(self, srv_type: type, name: str, request: Any, timeout: float = 10.0) -> Any:
        """Call a service, asking again after each lost answer (only for requests that may repeat).

        A fresh client's first answer can be dropped by Fast DDS while the server has not matched
        its response reader (see :mod:`sea_control.nodes.lifecycle_client`): each attempt waits
        ``ATTEMPT_TIMEOUT``, then the same request goes again, until ``timeout``.
        """
        client = self.node.create_client(srv_type, name)
        deadline = time.monotonic() + timeout
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise AssertionError(f"service {name} did not appear within {timeout:g} s")
            attempts = 0
            while time.monotonic() < deadline:
                attempts += 1
                future = client.call_async(request)
                _wait_done(future, min(ATTEMPT_TIMEOUT, max(0.0, deadline - time.monotonic())))
                if future.done():
                    return future.result()
                client.remove_pending_request(future)
            raise AssertionError(f"no answer from {name} within {timeout:g} s ({attempts} attempts)")
        finally:
            self.node.destroy_client(client)

    def trigger(self, name: str) -> Trigger.Response:
        return self.call(Trigger, contract.qualified(name), Trigger.Request())

    def lifecycle_client(self, node: str = contract.DRIVER_NODE) -> LifecycleClient:
        """The package's own lifecycle client (lost answers recovered), waiting on this probe's spin."""
        key = f"{contract.NAMESPACE}/{node}"
        if key not in self._lifecycle:
            self._lifecycle[key] = LifecycleClient(self.node, key, wait=lambda f, t: _wait_done(f, t))
        return self._lifecycle[key]

    def lifecycle(self, transition: str, node: str = contract.DRIVER_NODE) -> bool:
        return self.lifecycle_client(node).change(transition, 30.0)

    def lifecycle_state(self, node: str = contract.DRIVER_NODE) -> str:
        return self.lifecycle_client(node).get(10.0)

    def set_params(self, node: str, values: dict[str, Any]) -> list[Any]:
        """Set parameters one by one (as ``ros2 param set`` does); return the SetParametersResults."""
        request = SetParameters.Request()
        request.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        return list(self.call(SetParameters, f"{contract.NAMESPACE}/{node}/set_parameters", request).results)

    def get_params(self, node: str, names: Iterable[str]) -> dict[str, Any]:
        names = list(names)
        request = GetParameters.Request(names=names)
        response = self.call(GetParameters, f"{contract.NAMESPACE}/{node}/get_parameters", request)
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}


def _wait_done(future: Any, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.005)


def fresh_diag(probe, name: str, accept: Callable[[dict], bool], what: str, timeout: float = 10.0) -> dict:
    """The first status ``name`` received from now on that ``accept`` takes (the last one seen on failure)."""
    seen: list[dict] = []

    def check() -> dict | None:
        seen.append(probe.diag(name, after=time.monotonic() - 0.01))
        return seen[-1] if accept(seen[-1]) else None

    try:
        return wait_for(check, timeout, what, period=0.1)
    except AssertionError as err:
        raise AssertionError(f"{err}; last status: {seen[-1] if seen else None}") from None


class Commander:
    """Publishes ``tau`` at 100 Hz from ``node``, stamped with the newest joint_states stamp."""

    def __init__(self, node, states) -> None:
        self.tau: float | None = None
        self._states = states
        self._pub = node.create_publisher(JointState, contract.MOTOR_COMMAND, contract.COMMAND_QOS)
        self._node = node
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.01):
            latest = self._states.latest()
            if self.tau is not None and latest is not None:
                self._pub.publish(contract.command_to_msg(self.tau, latest.header.stamp))

    def publish(self, msg: JointState) -> None:
        self._pub.publish(msg)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self._node.destroy_publisher(self._pub)


class NodeProcess(Proc):
    """One node executable, started as ``ros2 run`` would, its output appended to ``<role>.log`` (kept
    over restarts)."""

    def __init__(self, role: str, params_files: list[Path], env: dict[str, str], log_dir: Path) -> None:
        self.role = role
        cmd = [
            sys.executable,
            "-m",
            f"sea_control.nodes.{MODULES[role]}",
            "--ros-args",
            "-r",
            f"__ns:={contract.NAMESPACE}",
        ]
        for f in params_files:
            cmd += ["--params-file", str(f)]
        super().__init__(cmd, log_dir / f"{role}.log", env)


class Suite:
    """Some of the suite's nodes, started from a config file plus per-test overrides."""

    def __init__(
        self,
        probe: Probe,
        env: dict[str, str],
        config: str | tuple[str, ...],
        roles: Iterable[str] = ("driver", "controller", "impedance"),
        overrides: dict[str, dict[str, Any]] | None = None,
        activate: bool = True,
        log_dir: Path | None = None,
        extra_files: Iterable[str] = (),
    ) -> None:
        self.probe = probe
        self.env = env
        # Logs and override files: under the test's tmp_path (pytest keeps the last three runs).
        self.tmp = Path(tempfile.mkdtemp(prefix="suite_", dir=log_dir))
        # A whole suite's file, then its overrides and extra_files: later files override (ROS 2).
        first, *more = (config,) if isinstance(config, str) else config
        roles = tuple(roles)
        self.files = suite_params_files(first, [*more, *extra_files], CONFIG, driver="driver" in roles)
        backend = os.environ.get("SEA_TEST_BACKEND")  # run the whole node suite on another backend
        if backend:
            overrides = {**(overrides or {})}
            overrides["driver"] = {"backend": backend, **overrides.get("driver", {})}
        if overrides:
            extra = {
                f"/**/{NODE_NAMES[role]}": {"ros__parameters": nested(values)}
                for role, values in overrides.items()
            }
            path = self.tmp / "overrides.yaml"
            path.write_text(yaml.safe_dump(extra))
            self.files.append(path)
        self.processes: dict[str, NodeProcess] = {}
        self._killed: set[str] = set()  # roles stopped by kill() and not started since
        try:
            for role in roles:
                self.start(role)
            for role in roles:
                self.wait_ready(role)
            if activate and "driver" in self.processes:
                if "controller" in self.processes:
                    self.wait_vetted()
                assert probe.lifecycle("configure"), self.processes["driver"].output()
                assert probe.lifecycle("activate"), self.processes["driver"].output()
        except BaseException:
            self.stop()
            raise

    def wait_vetted(self) -> None:
        """Until the driver's own graph check has vetted the controller, before configure (as
        ``run_suite.sh``'s autostart waits): then activate follows configure at once, with commands
        from the first tick and the load where configure left it (docs/controller_safety.md)."""
        assert self.probe.lifecycle_client().await_commander(READY_TIMEOUT), (
            f"the driver did not vet the controller's publisher in {READY_TIMEOUT:g} s"
        )

    def start(self, role: str) -> NodeProcess:
        proc = NodeProcess(role, self.files, self.env, self.tmp)
        self.processes[role] = proc
        return proc

    def wait_ready(self, role: str) -> None:
        """Discovery-based readiness: the node's name, a server of its own service and a publisher of
        its topic are visible."""
        proc = self.processes[role]
        seen = {"in the graph": False, "its service": False, "its publisher": False}  # the last check

        def ready() -> bool:
            if not proc.alive():
                raise AssertionError(f"{role} exited with {proc.popen.returncode}:\n{proc.output()}")
            seen["in the graph"] = self.in_graph(role)
            if not seen["in the graph"]:
                return False
            seen["its service"] = self.serving(role)
            seen["its publisher"] = self.probe.publisher_count(OWN_ENDPOINTS[role][1]) > 0
            return seen["its service"] and seen["its publisher"]

        try:
            wait_for(ready, SILENT_START_S, f"{role} to appear in the ROS graph", period=0.05)
            return
        except AssertionError:
            if proc.output().strip():  # it is starting, slowly: give it the rest of the time
                try:
                    wait_for(
                        ready,
                        READY_TIMEOUT - SILENT_START_S,
                        f"{role} to appear in the ROS graph",
                        period=0.05,
                    )
                    return
                except AssertionError as err:
                    raise AssertionError(f"{err} (last seen: {seen}); its output:\n{proc.output()}") from None
        # Silent for SILENT_START_S: a start that hangs before its first line (three gate runs, always a
        # driver started again right after one stopped; cause not found). Its stacks say where; then
        # one fresh start, reported.
        stacks = self._stacks(proc)
        warnings.warn(
            f"{role} printed nothing in {SILENT_START_S:g} s and was started again; its stacks:\n{stacks}",
            stacklevel=1,
        )
        proc.stop(signal.SIGKILL)
        proc = self.start(role)
        try:
            wait_for(ready, READY_TIMEOUT, f"{role} to appear in the ROS graph (second start)", period=0.05)
        except AssertionError as err:
            raise AssertionError(
                f"{err}; the first start's stacks:\n{stacks}\nthe second's output:\n"
                f"{proc.output() or '(nothing)'}"
            ) from None

    @staticmethod
    def _stacks(proc: NodeProcess) -> str:
        """The Python stacks a hung node prints on SIGUSR1 (faulthandler, registered by run_node)."""
        before = proc.output()
        proc.popen.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
        return proc.output()[len(before) :] or "(none: it hangs before run_node, or in C with the GIL held)"

    def restart(self, role: str) -> None:
        """Start ``role`` again; after a :meth:`kill`, only once the dead node has left the graph.

        That is the documented restart after a crash (docs/safety.md, "Restarting a node after a
        crash"): a replacement that comes up within the dead participant's lease (3 s in the shipped
        profiles) reuses its shared-memory port, and Fast DDS 2.14 then sometimes never delivers the
        driver's ``joint_states`` to it (eProsima/Fast-DDS#5053): 3 of 40 immediate restarts here.
        """
        if role in self._killed:
            self._killed.discard(role)
            wait_for(
                lambda: not self.serving(role),
                LEASE_S + 5.0,
                f"the killed {NODE_NAMES[role]}'s service to leave the graph (its lease)",
                period=0.05,
            )
        self.start(role)
        self.wait_ready(role)

    def kill(self, role: str) -> None:
        self.processes[role].stop(signal.SIGKILL)
        self._killed.add(role)

    def in_graph(self, role: str) -> bool:
        """Whether the probe sees ``role``'s node (its name, in the suite's namespace) on the graph."""
        return (NODE_NAMES[role], contract.NAMESPACE) in self.probe.node.get_node_names_and_namespaces()

    def serving(self, role: str) -> bool:
        """Whether the probe sees ``role``'s own service (:data:`OWN_ENDPOINTS`).

        Counted among the servers DDS endpoint discovery reports (the probe's own clients of it are
        not servers), never looked up by node name: a stopped node's name can stay in a peer's graph
        as a ghost (docs/testing.md, "Ghost nodes"), and a query by that name then answers for the
        ghost, which has no endpoints.
        """
        service = f"{contract.NAMESPACE}/{NODE_NAMES[role]}/{OWN_ENDPOINTS[role][0]}"
        return self.probe.node.count_services(service) > 0

    def stop(self) -> dict[str, int]:
        """SIGTERM every process (driver first, so it zeroes torque first), check none is left, and
        wait until the probe no longer sees the services of the nodes that were running.

        Then a node started next under the same name is not taken for the stopped one. Through the
        node's service, not its name: a stopped driver's name stayed in the probe's graph as a ghost
        in CI runs under a CPU hog (docs/testing.md, "Ghost nodes"). The wait is bounded and warns.
        """
        codes = {}
        running = [role for role, proc in self.processes.items() if proc.alive()]  # not stopped before
        for role in sorted(self.processes, key=lambda r: r != "driver"):
            codes[role] = self.processes[role].stop(signal.SIGTERM, 10.0)
        pids = [p.popen.pid for p in self.processes.values()]
        left = [
            pid
            for pid in pids
            if psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
        ]
        assert not left, f"processes left running: {left}"
        for role in running:
            try:
                wait_for(
                    lambda: not self.serving(role),  # noqa: B023 (called before the loop moves on)
                    LEASE_S + 5.0,
                    f"the stopped {NODE_NAMES[role]}'s service to leave the graph",
                    period=0.05,
                )
            except AssertionError as err:
                # Not this test's failure; a start after this one says what it sees.
                warnings.warn(str(err), stacklevel=1)
        return codes
