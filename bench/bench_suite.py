"""Benchmark the live suite on the simulated twin, from the driver's own traces.

Usage::

    .venv/bin/python bench/bench_suite.py [--duration 60] [--config sea_linear_mrac_ipc.yaml]
        [--override realtime/two_cpus.yaml ...] [--json out/bench_suite.json]
        [--record out/soak.mcap] [--hog 2] [--pause 10] [--no-realtime]
        [--param sea_driver:realtime.cpu:=1 ...]

Starts driver, torque controller and impedance node (as ``ros2 run`` would, in
a private ROS domain on localhost with the shipped Fast DDS profile),
activates the driver, warms up, then re-activates it so the driver's
statistics cover only the measured window, and runs for ``--duration``
seconds. It reports, from the driver's ``/diagnostics`` (its traced
histograms, not the benchmark's own clock): loop period error and wake-up
lateness p50/p99/max, mean rate, the fraction of active ticks that applied a
command answering the previous tick's state, state->command latency
(command arrival minus the stamp of the state it answers) and sample->apply
latency p50/p99/max, late/missing/invalid counts, overruns; per node CPU
(% of one core) and resident memory (psutil), the part of the driver's CPU the
simulated CAN devices took (the twin answers in the driver's loop thread), the
CPU time the hypervisor stole from this VM meanwhile (/proc/stat, context for a
noisy host); and, from the internals topics at 100 Hz, the RMS torque tracking
error (whole run, first and last 10 s), the minimum observed energy E_P against
−E_L, and each MRAC estimate's min/max with the fraction of samples on a
projection bound. Beside it, in the same window, the machine's own limit:
``cyclictest -m -p <driver loop priority> -i 1000`` (a bare SCHED_FIFO Python sleep
loop where rt-tests is absent), its fraction of wake-ups within 1 ms of the deadline
and the suite's answered-tick fraction minus it, and the mean rate it allows a loop that skips
a wake-up later than a period (the driver's, docs/safety.md "Stalls"), against the suite's; and a
fixed CPU-bound reference loop
timed at the start, for the host's relative speed. ``--record PATH`` runs ``sea_recorder``
beside the nodes (the soak of docs/performance.md: ``--duration 300 --record out/soak.mcap``);
``--hog N`` loads N CPUs at normal priority over the measured window (``stress-ng --cpu N``, or
Python loops); ``--pause MS`` stops the three nodes together (SIGSTOP, SIGCONT) for MS ms every
``--pause-every`` s (default 5) over the measured window, the host pauses a VM shows now and then
(docs/mrac_robustness.md, "Host pauses"); ``--no-realtime`` asks no SCHED_FIFO anywhere (the
nodes' priorities 0, the Fast DDS profile without its real-time reception threads);
``--override FILE`` adds a params file after ``--config`` (repeatable; e.g. the 2-CPU thread
placement ``realtime/two_cpus.yaml``), and ``--param NODE:NAME:=VALUE`` sets one parameter of one
node after them.
Prints a table and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import psutil

REPO = Path(__file__).resolve().parents[1]
DOMAIN_ID = os.getpid() % 100 + 1
os.environ.update(
    {
        "ROS_DOMAIN_ID": str(DOMAIN_ID),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(REPO / "config" / "fastdds_localhost.xml"),
    }
)

import rclpy  # noqa: E402  (after the environment is set)
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

import sea_msgs_py as contract  # noqa: E402
from sea_control.nodes.lifecycle_client import LifecycleClient  # noqa: E402

__all__ = ["main", "run"]

#: The controller's counters the window's table reports (differences over the window).
CONTROLLER_COUNTS = ("states", "missed_states", "stalls", "setpoint_misses")
NODES = {"sea_driver": "driver", "sea_torque_controller": "torque_controller", "sea_impedance": "impedance"}


class Monitor:
    """Bench-side node: diagnostics (low rate) and internals (100 Hz), spun in a thread."""

    def __init__(self) -> None:
        # Not sys.argv: rcl would read --param's NODE:NAME:=VALUE as a (deprecated) remap rule.
        rclpy.init(args=[])
        self.node = rclpy.create_node("sea_bench", namespace=contract.NAMESPACE)
        self.diag: dict[str, dict[str, str]] = {}
        self.tracking: list[tuple[float, float, float]] = []  # (arrival, τL,d − τL, τL,d)
        self.estimates: dict[str, list[float]] = {"j_hat": [], "b_hat": [], "k_hat": []}
        self.energy: list[float] = []
        self.e_lower = math.nan
        self.measuring = False
        self.node.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS, self._on_diag, contract.DIAGNOSTICS_QOS
        )
        self.node.create_subscription(
            JointState, contract.CONTROLLER_STATE, self._on_controller, contract.INTERNALS_QOS
        )
        self.node.create_subscription(
            JointState, contract.PASSIVITY_STATE, self._on_passivity, contract.INTERNALS_QOS
        )
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            self.diag[st.name] = {kv.key: kv.value for kv in st.values} | {
                "message": st.message,
                "_t": time.monotonic(),
            }

    def _on_controller(self, msg: JointState) -> None:
        if self.measuring:
            v = contract.msg_to_internals(msg)
            self.tracking.append((time.monotonic(), v["setpoint"] - v["spring_torque"], v["setpoint"]))
            for name, values in self.estimates.items():
                if name in v:
                    values.append(v[name])

    def _on_passivity(self, msg: JointState) -> None:
        if self.measuring:
            v = contract.msg_to_internals(msg)
            self.energy.append(v["energy"])
            self.e_lower = v.get("e_lower", math.nan)

    def lifecycle(self, *steps: str) -> None:
        """Request transitions from a helper node (this node is spun by the thread)."""
        helper = rclpy.create_node("sea_bench_lifecycle")
        try:
            client = LifecycleClient(helper, f"{contract.NAMESPACE}/{contract.DRIVER_NODE}")
            for step in steps:
                if not client.change(step, timeout=60.0):
                    raise RuntimeError(f"driver refused {step}")
        finally:
            helper.destroy_node()

    def fresh_diag(self, name: str, after: float, timeout: float = 10.0) -> dict[str, str]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            d = self.diag.get(name)
            if d and d["_t"] > after:
                return d
            time.sleep(0.05)
        raise TimeoutError(f"no diagnostics {name!r}")

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown()


#: ``--no-realtime``: every node's SCHED_FIFO request off (the Fast DDS threads' too, see run()).
NO_REALTIME = {
    "sea_driver": ["realtime.priority:=0", "realtime.executor_priority:=0"],
    "sea_torque_controller": ["realtime.priority:=0"],
    "sea_impedance": ["realtime.priority:=0"],
}


def start_nodes(
    config: Path,
    log_dir: Path,
    record: Path | None = None,
    params: dict[str, list[str]] | None = None,
    env: dict[str, str] | None = None,
    overrides: tuple[Path, ...] = (),
) -> dict[str, subprocess.Popen]:
    """Start the nodes (``overrides``: params files after ``config``; ``params``: extra ``name:=value``
    per node, after them)."""
    procs = {}
    for name, module in NODES.items():
        log = open(log_dir / f"{name}.log", "wb")
        cmd = [
            sys.executable,
            "-m",
            f"sea_control.nodes.{module}",
            "--ros-args",
            "-r",
            f"__ns:={contract.NAMESPACE}",
            "--params-file",
            str(config),
        ]
        for override in overrides:
            cmd += ["--params-file", str(override)]
        for assignment in (params or {}).get(name, []):
            cmd += ["-p", assignment]
        procs[name] = subprocess.Popen(
            cmd,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env={**os.environ, **(env or {})},
        )
    if record is not None:
        log = open(log_dir / "sea_recorder.log", "wb")
        cmd = [
            sys.executable,
            "-m",
            "sea_control.nodes.recorder",
            "--ros-args",
            "-p",
            f"output:={record}",
            "-p",
            f"namespace:={contract.NAMESPACE}",
        ]
        procs["sea_recorder"] = subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
    return procs


def mrac_bounds(config: Path) -> dict[str, tuple[float, float]]:
    """Projection bounds of the MRAC estimates in ``config`` (defaults where it sets none)."""
    import yaml

    from sea_control.core.controllers import MracConfig

    raw = yaml.safe_load(config.read_text()) or {}
    block = next(
        (
            v["ros__parameters"].get("mrac", {})
            for k, v in raw.items()
            if str(k).endswith("sea_torque_controller")
        ),
        {},
    )
    c = MracConfig(**block)
    return {"j_hat": (c.j_min, c.j_max), "b_hat": (c.b_min, c.b_max), "k_hat": (c.k_min, c.k_max)}


def _rms(values: list[float]) -> float:
    return math.sqrt(sum(e * e for e in values) / len(values)) if values else math.nan


def stop_nodes(procs: dict[str, subprocess.Popen]) -> None:
    """Driver first (it zeroes torque), the recorder last; SIGKILL whatever does not stop."""
    for name in sorted(procs, key=lambda n: (n != "sea_driver", n == "sea_recorder")):
        p = procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def cpu_steal_seconds() -> float:
    """Time this VM's CPUs waited for the hypervisor (/proc/stat ``steal``), summed over CPUs [s]."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return math.nan


#: A bare SCHED_FIFO 1 kHz sleep loop, the stand-in for cyclictest where rt-tests is absent:
#: sleeps to absolute deadlines and prints one JSON line of wake-up lateness [us].
_SLEEP_LOOP = """
import json, os, sys, time
duration, priority = float(sys.argv[1]), int(sys.argv[2])
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
except OSError:
    pass
late, t = [], time.monotonic_ns()
end = t + int(duration * 1e9)
while t < end:
    t += 1_000_000
    time.sleep(max(t - time.monotonic_ns(), 0) * 1e-9)
    late.append((time.monotonic_ns() - t) / 1000.0)
print(json.dumps({"late_us": late}))
"""


def start_machine_limit(duration: float, priority: int, out: Path) -> tuple[str, subprocess.Popen]:
    """The machine's own 1 kHz real-time limit over the measured window, beside the suite.

    ``cyclictest -m -p PRIO -i 1000`` (Debian's rt-tests) where installed, at the driver
    loop's SCHED_FIFO priority; else :data:`_SLEEP_LOOP`. Read with :func:`machine_limit`.
    """
    if shutil.which("cyclictest"):
        cmd = [
            "cyclictest",
            "-m",
            "-p",
            str(priority),
            "-i",
            "1000",
            "-D",
            f"{int(math.ceil(duration))}",
            "-q",
            "-h",
            "20000",
            f"--json={out}",
        ]
        return "cyclictest", subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return "python sleep loop", subprocess.Popen(
        [sys.executable, "-c", _SLEEP_LOOP, str(duration), str(priority)],
        stdout=out.open("w"),
        stderr=subprocess.DEVNULL,
    )


def start_hog(workers: int, duration: float) -> tuple[str, list[subprocess.Popen]]:
    """CPU-bound load at normal priority on ``workers`` CPUs for ``duration`` s (``stress-ng --cpu``,
    else Python loops)."""
    seconds = str(int(math.ceil(duration)))
    if shutil.which("stress-ng"):
        return f"stress-ng --cpu {workers}", [
            subprocess.Popen(
                ["stress-ng", "--cpu", str(workers), "--timeout", seconds],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        ]
    loop = (
        "import sys, time\nend = time.monotonic() + float(sys.argv[1])\n"
        "while time.monotonic() < end:\n    sum(range(1000))"
    )
    return f"{workers} Python busy loops", [
        subprocess.Popen([sys.executable, "-c", loop, seconds]) for _ in range(workers)
    ]


class HostPauses:
    """Stops ``pids`` together for ``ms`` every ``every`` s in a thread (a host pause); always resumes."""

    def __init__(self, pids: list[int], ms: float, every: float) -> None:
        self._pids, self._ms, self._every = pids, ms, every
        self._stop = threading.Event()
        self.count = 0
        self._thread = threading.Thread(target=self._run, name="host_pauses", daemon=True)
        self._thread.start()

    def _signal(self, sig: int) -> None:
        for pid in self._pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass

    def _run(self) -> None:
        while not self._stop.wait(self._every):
            try:
                self._signal(signal.SIGSTOP)
                time.sleep(self._ms / 1e3)
            finally:
                self._signal(signal.SIGCONT)
            self.count += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self._signal(signal.SIGCONT)


def stripped_profile(log_dir: Path) -> Path:
    """The shipped Fast DDS profile without its SCHED_FIFO reception threads (``--no-realtime``)."""
    text = (REPO / "config" / "fastdds_localhost.xml").read_text()
    out = log_dir / "fastdds_no_realtime.xml"
    out.write_text(
        re.sub(r"<default_reception_threads>.*?</default_reception_threads>", "", text, flags=re.S)
    )
    return out


def machine_limit(tool: str, proc: subprocess.Popen, out: Path) -> dict[str, Any]:
    """Wait for :func:`start_machine_limit`'s run; the fraction of wake-ups within 1 ms and the max."""
    proc.wait(60)
    if tool == "cyclictest":
        thread = json.loads(out.read_text())["thread"]["0"]
        hist = {int(k): v for k, v in thread["histogram"].items()}
        within = sum(v for k, v in hist.items() if k < 1000)
        return {
            "tool": tool,
            "cycles": thread["cycles"],
            "within_1ms_fraction": within / thread["cycles"],
            "max_us": float(thread["max"]),
        }
    late = json.loads(out.read_text())["late_us"]
    return {
        "tool": tool,
        "cycles": len(late),
        "within_1ms_fraction": sum(v < 1000.0 for v in late) / len(late),
        "max_us": max(late),
    }


def hop_breakdown(
    loop: dict[str, str], ctl: dict[str, str], cmd: dict[str, str]
) -> dict[str, dict[str, float]]:
    """Each hop of an answered state, in order: p50/p99/mean where traced; the DDS hops are what
    the traces leave, by means.

    The state's stamp is taken before the exchange, so the controller's ``state_delivery``
    (stamp -> its callback) holds the driver's exchange and publish; the driver's
    command latency (stamp -> reception of the answer) holds everything. The
    controller's traces cover its whole run (warm-up included), the driver's the window.
    """

    def traced(d: dict[str, str], key: str) -> dict[str, float]:
        return {k: _f(d, f"{key}_{k}") for k in ("p50", "p99", "mean")}

    exchange, publish = traced(loop, "exchange_us"), traced(loop, "state_publish_us")
    step, command = traced(ctl, "step_us"), traced(ctl, "command_publish_us")
    delivery, total = _f(ctl, "state_delivery_us_mean"), traced(cmd, "command_latency_us")
    return {
        "driver: CAN exchange (twin inside)": exchange,
        "driver: state conversion + publish": publish,
        "DDS + executor + deserialisation to the controller": {
            "mean": delivery - exchange["mean"] - publish["mean"]
        },
        "controller: validation + law": step,
        "controller: command conversion + publish": command,
        "DDS to the driver's reader (reception stamp)": {
            "mean": total["mean"] - delivery - step["mean"] - command["mean"]
        },
        "total: state stamp -> command received": total,
    }


def _params_file(name: str) -> Path:
    """A params file named on the command line: a path, else a name in config/."""
    path = Path(name)
    return path.resolve() if path.is_file() else REPO / "config" / name


def _config_name(path: Path) -> str:
    """A params file as named on the command line: relative to config/ where it lies there."""
    config_dir = REPO / "config"
    return str(path.relative_to(config_dir)) if path.is_relative_to(config_dir) else str(path)


def loop_priority(config: Path) -> int:
    """The driver loop's SCHED_FIFO priority in ``config`` (``realtime.priority``; 50 if unset)."""
    import yaml

    from sea_control.core.scenario import params_file_nodes

    driver = params_file_nodes(yaml.safe_load(config.read_text()) or {}).get("sea_driver", {})
    return int((driver.get("realtime") or {}).get("priority", 50)) or 50


def reference_loop_ms() -> float:
    """Best of 5 of a fixed CPU-bound Python loop [ms]: the host's relative speed, timed in the same run."""
    best = math.inf
    for _ in range(5):
        t = time.perf_counter()
        sum(i * i % 7 for i in range(1_000_000))
        best = min(best, time.perf_counter() - t)
    return best * 1e3


def _f(d: dict[str, str], key: str) -> float:
    try:
        return float(d[key])
    except (KeyError, ValueError):
        return math.nan


def run(
    duration: float,
    config: Path,
    warmup: float = 3.0,
    record: Path | None = None,
    params: dict[str, list[str]] | None = None,
    realtime: bool = True,
    hog: int = 0,
    overrides: tuple[Path, ...] = (),
    pause: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """Run the suite (and the recorder, given ``record``) and return the measured numbers.

    ``overrides`` are params files after ``config`` (the MRAC bounds and the loop priority are read
    from ``config`` alone); ``params`` adds ``name:=value`` per node; ``realtime=False`` turns every
    SCHED_FIFO request off; ``hog`` loads that many CPUs at normal priority over the measured window;
    ``pause`` ``(ms, every)`` stops the three nodes for ms every ``every`` s over it.
    """
    reference_ms = reference_loop_ms()
    log_dir = Path(tempfile.mkdtemp(prefix="sea_bench_"))
    params = {
        name: [*(params or {}).get(name, []), *([] if realtime else NO_REALTIME[name])] for name in NODES
    }
    env = {} if realtime else {"FASTRTPS_DEFAULT_PROFILES_FILE": str(stripped_profile(log_dir))}
    procs = start_nodes(config, log_dir, record, params, env, overrides)
    hog_tool, hogs = "", []
    pauses: HostPauses | None = None
    monitor = Monitor()
    try:
        monitor.lifecycle("configure", "activate")
        time.sleep(warmup)
        monitor.lifecycle("deactivate", "activate")  # the driver resets its statistics on activation
        ps = {name: psutil.Process(p.pid) for name, p in procs.items()}
        cpu0 = {name: sum(p.cpu_times()[:2]) for name, p in ps.items()}
        rss_max = {name: 0 for name in ps}
        twin0 = _f(monitor.fresh_diag("sea_driver: backend", time.monotonic()), "twin_cpu_s")
        ctl0 = monitor.fresh_diag("sea_torque_controller", time.monotonic())  # its counts run from start
        steal0 = cpu_steal_seconds()
        limit_out = log_dir / "machine_limit.json"
        limit_tool, limit_proc = start_machine_limit(duration, loop_priority(config), limit_out)
        if hog:
            hog_tool, hogs = start_hog(hog, duration)
        t0 = time.monotonic()
        monitor.measuring = True
        if pause:
            pauses = HostPauses([procs[name].pid for name in NODES], *pause)
        while time.monotonic() - t0 < duration:
            time.sleep(1.0)
            for name, p in ps.items():
                rss_max[name] = max(rss_max[name], p.memory_info().rss)
        if pauses is not None:
            pauses.close()
        monitor.measuring = False
        wall = time.monotonic() - t0
        steal = (cpu_steal_seconds() - steal0) / wall * 100.0
        cpu = {name: (sum(p.cpu_times()[:2]) - cpu0[name]) / wall * 100.0 for name, p in ps.items()}
        loop = monitor.fresh_diag("sea_driver: loop", time.monotonic())
        cmd = monitor.fresh_diag("sea_driver: commands", time.monotonic())
        ctl = monitor.fresh_diag("sea_torque_controller", time.monotonic())
        twin_cpu = (
            (_f(monitor.fresh_diag("sea_driver: backend", time.monotonic()), "twin_cpu_s") - twin0)
            / wall
            * 100.0
        )
        limit = machine_limit(limit_tool, limit_proc, limit_out)
    finally:
        if pauses is not None:
            pauses.close()  # never leave a node stopped
        for h in hogs:
            h.kill()
            h.wait()
        monitor.close()
        stop_nodes(procs)
    tracking = [e for _, e, _ in monitor.tracking]
    first = [(e, d) for t, e, d in monitor.tracking if t - t0 <= 10.0]
    last = [(e, d) for t, e, d in monitor.tracking if t - t0 >= wall - 10.0]

    def relative(window: list[tuple[float, float]]) -> float:
        """RMS error over RMS desired torque: the iPC raises τL,d over the first ~20 s, so the raw RMS
        grows with it."""
        return _rms([e for e, _ in window]) / _rms([d for _, d in window]) if window else math.nan

    bounds = mrac_bounds(config)
    estimates = {name: {"min": min(v), "max": max(v)} for name, v in monitor.estimates.items() if v}
    on_bound = 0
    if monitor.estimates["b_hat"]:
        rows = list(zip(*(monitor.estimates[n] for n in bounds)))
        on_bound = sum(
            any(not lo + 1e-9 < x < hi - 1e-9 for x, (lo, hi) in zip(row, bounds.values())) for row in rows
        ) / len(rows)
    ticks = _f(loop, "ticks")
    result = {
        "config": config.name,
        "overrides": [_config_name(o) for o in overrides],
        "params": {name: p for name, p in params.items() if p},
        "realtime": realtime,
        "hog": hog_tool,
        "host_pauses": (
            {"count": pauses.count, "ms": pause[0], "every_s": pause[1]}
            if pauses is not None and pause
            else None
        ),
        "duration_s": wall,
        "ticks": ticks,
        "mean_rate_hz": _f(loop, "mean_rate_hz"),
        "period_error_us": {k: _f(loop, f"period_error_us_{k}") for k in ("p50", "p99", "max")},
        "lateness_us": {k: _f(loop, f"lateness_us_{k}") for k in ("p50", "p99", "max")},
        "ticks_started_within_100us": _f(loop, "on_time_fraction_100us"),
        # Wake-ups later than 300 us, and how many of them the driver's own housekeeping (diagnostics,
        # commander check) held up by running across the deadline (docs/performance.md).
        "late_wakeups": {k: _f(loop, k) for k in ("late_wakeups_300us", "late_behind_housekeeping")},
        "housekeeping_us": {k: _f(loop, f"housekeeping_us_{k}") for k in ("p50", "p99", "max")},
        "overruns": _f(loop, "overruns"),
        "skipped_ticks": _f(loop, "skipped_ticks"),
        # Overruns whose next tick started at once, late, instead of being skipped (loop_timing.py).
        "late_starts": _f(loop, "late_starts"),
        "answered_previous_tick_fraction": _f(cmd, "answered_previous_tick_fraction"),
        "machine_limit": limit,
        "hops": hop_breakdown(loop, ctl, cmd),
        # Where the driver's missing answers come from: states the controller counted as missed
        # (keep-last-1 replaced them while it was busy or preempted; the driver's skipped ticks are
        # counted too), against answers that came too late.
        "controller_window": {k: _f(ctl, k) - _f(ctl0, k) for k in CONTROLLER_COUNTS},
        "answered_minus_machine_limit_pp": (
            _f(cmd, "answered_previous_tick_fraction") - limit["within_1ms_fraction"]
        )
        * 100.0,
        # A loop that skips a wake-up later than a period (the driver's) can tick at most this often.
        "machine_rate_hz": limit["within_1ms_fraction"] * 1000.0,
        "reference_loop_ms": reference_ms,
        "state_to_command_latency_us": {k: _f(cmd, f"command_latency_us_{k}") for k in ("p50", "p99", "max")},
        "sample_to_apply_latency_us": {k: _f(cmd, f"apply_latency_us_{k}") for k in ("p50", "p99", "max")},
        "commands": {
            k: _f(cmd, k)
            for k in ("on_time", "late", "missing", "invalid", "stale_ticks", "watchdog_trips", "clamped")
        },
        "cpu_percent_of_one_core": cpu,
        "twin_cpu_percent_of_one_core": twin_cpu,  # part of sea_driver's; NaN without the CAN twin
        "steal_percent_of_one_core": steal,
        "rss_max_mib": {name: v / 2**20 for name, v in rss_max.items()},
        "tracking_rms_error": _rms(tracking),
        "tracking_rms_first_last_10s": [_rms([e for e, _ in first]), _rms([e for e, _ in last])],
        "tracking_relative_rms_first_last_10s": [relative(first), relative(last)],
        "min_energy_j": min(monitor.energy) if monitor.energy else math.nan,
        "e_lower_j": monitor.e_lower,
        "estimates": estimates,
        "estimate_on_bound_fraction": on_bound,
        "recording": str(record) if record else "",
        "logs": str(log_dir),
    }
    return result


def table(r: dict[str, Any]) -> str:
    def trio(d: dict[str, float]) -> str:
        return " / ".join(f"{d[k]:.0f}" for k in ("p50", "p99", "max"))

    rows = [
        ("config", " + ".join([r["config"], *r.get("overrides", [])])),
        ("parameters added", "; ".join(f"{n}: {' '.join(p)}" for n, p in r["params"].items()) or "none"),
        ("SCHED_FIFO requested / CPU hog", f"{'yes' if r['realtime'] else 'no'} / {r['hog'] or 'none'}"),
        (
            "host pauses (all three nodes stopped)",
            f"{p['count']} x {p['ms']:g} ms, every {p['every_s']:g} s"
            if (p := r.get("host_pauses"))
            else "none",
        ),
        ("duration [s]", f"{r['duration_s']:.1f}"),
        ("mean rate [Hz]", f"{r['mean_rate_hz']:.2f}"),
        ("period error p50/p99/max [us]", trio(r["period_error_us"])),
        ("wake-up lateness p50/p99/max [us]", trio(r["lateness_us"])),
        ("ticks started within 100 us", f"{r['ticks_started_within_100us'] * 100:.2f} %"),
        (
            "wake-ups later than 300 us / behind housekeeping",
            "{late_wakeups_300us:.0f} / {late_behind_housekeeping:.0f}".format(**r["late_wakeups"]),
        ),
        ("driver housekeeping callbacks p50/p99/max [us]", trio(r["housekeeping_us"])),
        (
            "overruns / skipped ticks / ticks started late instead",
            f"{r['overruns']:.0f} / {r['skipped_ticks']:.0f} / {r['late_starts']:.0f}",
        ),
        (
            "ticks applying an answer to the previous tick",
            f"{r['answered_previous_tick_fraction'] * 100:.2f} %",
        ),
        (
            f"machine limit: {r['machine_limit']['tool']} wake-ups within 1 ms (same window)",
            (
                f"{r['machine_limit']['within_1ms_fraction'] * 100:.2f} % of {r['machine_limit']['cycles']}, "
                f"max {r['machine_limit']['max_us']:.0f} us"
            ),
        ),
        ("  suite minus machine limit", f"{r['answered_minus_machine_limit_pp']:+.2f} percentage points"),
        (
            "  mean rate the machine allows (its wake-ups within 1 ms a second)",
            f"{r['machine_rate_hz']:.2f} Hz; suite minus it "
            f"{r['mean_rate_hz'] - r['machine_rate_hz']:+.2f} Hz",
        ),
        ("reference CPU loop (host speed; smaller is faster)", f"{r['reference_loop_ms']:.1f} ms"),
        ("state->command latency p50/p99/max [us]", trio(r["state_to_command_latency_us"])),
        ("sample->apply latency p50/p99/max [us]", trio(r["sample_to_apply_latency_us"])),
        (
            "commands late / missing / invalid / stale ticks",
            " / ".join(f"{r['commands'][k]:.0f}" for k in ("late", "missing", "invalid", "stale_ticks")),
        ),
        (
            "  controller: missed states (skipped ticks incl.) / stalls / ticks without a new setpoint",
            " / ".join(
                f"{r['controller_window'][k]:.0f}" for k in ("missed_states", "stalls", "setpoint_misses")
            ),
        ),
        *(
            (
                f"CPU {n} [% of a core] / RSS [MiB]",
                f"{r['cpu_percent_of_one_core'][n]:.1f} / {r['rss_max_mib'][n]:.0f}",
            )
            for n in NODES
        ),
        ("  of which the simulated CAN devices (twin)", f"{r['twin_cpu_percent_of_one_core']:.1f}"),
        ("CPU stolen by the hypervisor [% of a core]", f"{r['steal_percent_of_one_core']:.1f}"),
        ("torque tracking RMS error [N or N m]", f"{r['tracking_rms_error']:.4f}"),
        ("  first / last 10 s", " / ".join(f"{v:.4f}" for v in r["tracking_rms_first_last_10s"])),
        (
            "  relative to RMS tau_L,d, first / last 10 s",
            " / ".join(f"{v:.4f}" for v in r["tracking_relative_rms_first_last_10s"]),
        ),
        ("minimum E_P [J] (bound -E_L)", f"{r['min_energy_j']:.5f} ({-r['e_lower_j']:.4f})"),
        (
            "watchdog trips / clamped commands",
            f"{r['commands']['watchdog_trips']:.0f} / {r['commands']['clamped']:.0f}",
        ),
        *((f"{n} min .. max", f"{v['min']:.4g} .. {v['max']:.4g}") for n, v in r["estimates"].items()),
        ("samples with an estimate on a bound", f"{r['estimate_on_bound_fraction'] * 100:.2f} %"),
    ]
    width = max(len(k) for k, _ in rows)
    table = "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
    hops = ["", f"{'per hop of an answered state [us]':<54s}{'p50':>9s}{'p99':>9s}{'mean':>9s}"]
    for name, v in r["hops"].items():
        traced = "".join(f"{v[k]:9.1f}" if k in v else " " * 9 for k in ("p50", "p99"))
        hops.append(f"  {name:<52s}{traced}{v['mean']:9.1f}")
    return table + "\n".join(hops)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="measured seconds (default 60)")
    parser.add_argument(
        "--config", default="sea_linear_mrac_ipc.yaml", help="params file (path or name in config/)"
    )
    parser.add_argument(
        "--json", default=str(REPO / "out" / "bench_suite.json"), help="where to write the JSON result"
    )
    parser.add_argument(
        "--override",
        action="append",
        default=[],
        metavar="FILE",
        help="a params file after --config (a path or a name in config/; repeatable)",
    )
    parser.add_argument("--record", help="also run sea_recorder, writing this MCAP file")
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NODE:NAME:=VALUE",
        help="a parameter for one node after the params file, e.g. sea_driver:realtime.cpu:=1 (repeatable)",
    )
    parser.add_argument(
        "--no-realtime", action="store_true", help="no SCHED_FIFO anywhere (nodes and Fast DDS threads)"
    )
    parser.add_argument(
        "--hog",
        type=int,
        default=0,
        metavar="N",
        help="load N CPUs at normal priority over the measured window",
    )
    parser.add_argument(
        "--pause",
        type=float,
        default=0.0,
        metavar="MS",
        help="stop the three nodes together for MS ms every --pause-every s (a host pause)",
    )
    parser.add_argument("--pause-every", type=float, default=5.0, metavar="S", help="default 5")
    opts = parser.parse_args(argv)
    config = _params_file(opts.config)
    overrides = tuple(_params_file(o) for o in opts.override)
    for override in overrides:
        if not override.is_file():
            parser.error(f"--override {override}: no such params file (a path, or a name in config/)")
    params: dict[str, list[str]] = {}
    for item in opts.param:
        node, _, assignment = item.partition(":")
        if node not in NODES or ":=" not in assignment:
            parser.error(f"--param {item!r}: expected NODE:NAME:=VALUE with NODE one of {', '.join(NODES)}")
        params.setdefault(node, []).append(assignment)
    result = run(
        opts.duration,
        config,
        record=Path(opts.record).resolve() if opts.record else None,
        params=params,
        realtime=not opts.no_realtime,
        hog=opts.hog,
        overrides=overrides,
        pause=(opts.pause, opts.pause_every) if opts.pause > 0 else None,
    )
    print(table(result))
    out = Path(opts.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
