"""Benchmark of the recording path: the live recorder at suite rates, and offline analysis time.

Run from the repository root (about 2.5 min with the defaults)::

    .venv/bin/python bench/bench_recorder.py
    .venv/bin/python bench/bench_recorder.py --duration 10 --analysis-minutes 1   # quick
    .venv/bin/python bench/bench_recorder.py --json /tmp/recorder.json

A benchmark, not a test: it asserts nothing, prints what it measured and writes
it as JSON (default ``bench/results/recorder.json``).

1. Live recording. A publisher process stands in for the suite and publishes
   its topics with their types, layouts, QoS and rates for ``--duration`` s:
   ``joint_states``, ``motor_command``, ``torque_setpoint`` at 1 kHz (absolute
   deadlines), ``controller_state`` and ``passivity_state`` at 100 Hz (the
   nodes' default decimation 10), three ``/diagnostics`` statuses at 2 Hz each.
   It starts once the ``sea_recorder`` process (defaults: zstd, 256 KiB chunks)
   has subscribed to every topic (by discovery) and prints how many messages it
   published per topic. Reported: messages lost per topic (published − recorded
   from the recorder's exit report) and the ``joint_states`` stamp gaps; the
   recorder's CPU over the publishing window (psutil user+system time of the
   recorder process / wall time, in % of one core); file size per minute.
2. Analysis time. A ``--analysis-minutes`` (default 10) simulator run of the
   Table II baseline scenario is written as a recording (internals at the live
   decimation of 10) and read back with ``load_run`` + ``analyze_runs``, as
   ``sea analyze`` does; reported are the write and analysis wall times.

Everything runs on this machine only (localhost discovery, own ROS domain).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import platform
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ENV = {
    "ROS_DOMAIN_ID": str(os.getpid() % 50 + 180),
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    "FASTRTPS_DEFAULT_PROFILES_FILE": str(REPO / "config" / "fastdds_localhost.xml"),
}


# --------------------------------------------------------------------------- the suite stand-in
def publish_suite(duration: float) -> None:
    """Publisher process: the suite's topics at their rates, once the recorder subscribed to all."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    import sea_msgs_py as c
    from sea_control.core.types import SeaState
    from sea_control.nodes.diagnostics import publish_statuses, status

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_suite", namespace=c.NAMESPACE)
    pubs = {
        "js": node.create_publisher(JointState, c.JOINT_STATES, c.STATE_QOS),
        "cmd": node.create_publisher(JointState, c.MOTOR_COMMAND, c.COMMAND_QOS),
        "sp": node.create_publisher(Float64, c.TORQUE_SETPOINT, c.SETPOINT_QOS),
        "cs": node.create_publisher(JointState, c.CONTROLLER_STATE, c.INTERNALS_QOS),
        "ps": node.create_publisher(JointState, c.PASSIVITY_STATE, c.INTERNALS_QOS),
        "diag": node.create_publisher(DiagnosticArray, c.DIAGNOSTICS, c.DIAGNOSTICS_QOS),
    }
    deadline = time.monotonic() + 60.0
    while not all(p.get_subscription_count() >= 1 for p in pubs.values()):
        if time.monotonic() > deadline:
            print("recorder did not subscribe to every topic within 60 s", flush=True)
            raise SystemExit(3)
        time.sleep(0.01)
    ctrl = {
        k: 0.0
        for k in (
            "setpoint",
            "theta_ad",
            "theta_am",
            "omega_am",
            "error_position",
            "error_velocity",
            "j_hat",
            "b_hat",
            "k_hat",
            "mu1_hat",
            "mu2_hat",
            "command",
        )
    }
    imp = {k: 0.0 for k in ("energy", "f", "stiffness_rendered", "damping_rendered", "tau_ld", "tau_l_prime")}
    counts = {k: 0 for k in pubs}
    js = cmd = cs = ps = None
    sp = Float64()
    period = 1_000_000
    n = int(duration * 1000)
    start = time.monotonic_ns() + period
    print(f"publishing {time.time_ns()}", flush=True)
    for k in range(n):
        due = start + k * period
        remaining = due - time.monotonic_ns()
        if remaining > 0:
            time.sleep(remaining * 1e-9)
        stamp = time.time_ns()
        x = 1e-3 * (k % 1000)
        js = c.state_to_msg(SeaState(0.0, x, 0.1, x / 2, 0.05, 1.0, 2.0), stamp, js)
        pubs["js"].publish(js)
        sp.data = x
        pubs["sp"].publish(sp)
        cmd = c.command_to_msg(x, js.header.stamp, cmd)
        pubs["cmd"].publish(cmd)
        counts["js"] += 1
        counts["sp"] += 1
        counts["cmd"] += 1
        if k % 10 == 0:
            cs = c.internals_to_msg({**ctrl, "theta_am": x}, js.header.stamp, cs)
            pubs["cs"].publish(cs)
            ps = c.internals_to_msg({**imp, "energy": x}, js.header.stamp, ps)
            pubs["ps"].publish(ps)
            counts["cs"] += 1
            counts["ps"] += 1
        if k % 500 == 0:
            for name in ("sea_driver: loop", "sea_torque_controller", "sea_impedance"):
                st = status(name, DiagnosticStatus.OK, "ok", ticks=k, overruns=0, mean_rate_hz=1000.0)
                publish_statuses(node, pubs["diag"], st)
                counts["diag"] += 1
    print(f"done {time.time_ns()}", flush=True)
    print("published " + json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


# --------------------------------------------------------------------------- 1. live recording
TOPICS = {
    "js": "/sea/joint_states",
    "cmd": "/sea/motor_command",
    "sp": "/sea/torque_setpoint",
    "cs": "/sea/controller_state",
    "ps": "/sea/passivity_state",
    "diag": "/diagnostics",
}


def bench_live(duration: float, workdir: Path) -> dict:
    import psutil

    out = workdir / "bench.mcap"
    env = {**os.environ, **ENV}
    rec = subprocess.Popen(
        [sys.executable, "-m", "sea_control.nodes.recorder", "--ros-args", "-p", f"output:={out}"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    pub = subprocess.Popen(
        [sys.executable, __file__, "--publisher", str(duration)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    proc = psutil.Process(rec.pid)
    lines = []
    cpu0 = t0 = None
    for line in pub.stdout:  # type: ignore[union-attr]
        lines.append(line)
        if line.startswith("publishing"):
            cpu0, t0 = proc.cpu_times(), time.monotonic()
        elif line.startswith("done"):
            cpu1, t1 = proc.cpu_times(), time.monotonic()
    pub.wait()
    published = json.loads(next(x for x in lines if x.startswith("published {"))[len("published ") :])
    rec.send_signal(signal.SIGINT)
    report, _ = rec.communicate(timeout=60)
    received = {
        m.group(1): int(m.group(2)) for m in re.finditer(r"sea_recorder: (\S+): received (\d+)", report)
    }
    gaps = re.search(
        r"/sea/joint_states: received \d+ of (\d+) expected \((\d+) lost; (\d+) stamp steps", report
    )
    cpu_s = (cpu1.user - cpu0.user) + (cpu1.system - cpu0.system)  # type: ignore[union-attr]
    wall = t1 - t0  # type: ignore[operator]
    size = out.stat().st_size
    from sea_control.recording import Recording

    # /diagnostics in the file also holds the recorder's own status: count only the stand-in's.
    received["/diagnostics"] = sum(
        1
        for m in Recording.open(out).messages(topics=["/diagnostics"])
        if m.message.status[0].name != "sea_recorder"
    )
    lost = {TOPICS[k]: published[k] - received.get(TOPICS[k], 0) for k in published}
    return {
        "duration_s": duration,
        "published": {TOPICS[k]: v for k, v in published.items()},
        "recorded": received,
        "lost": lost,
        "lost_total": sum(lost.values()),
        "joint_states_stamps": {
            "expected": int(gaps.group(1)),
            "lost": int(gaps.group(2)),
            "steps_over_1.8_periods": int(gaps.group(3)),
        }
        if gaps
        else None,
        "recorder_cpu_percent_of_core": 100.0 * cpu_s / wall,
        "file_bytes": size,
        "file_mib_per_minute": size / 2**20 / (duration / 60.0),
        "recorder_exit": rec.returncode,
    }


# --------------------------------------------------------------------------- 2. analysis time
def bench_analysis(minutes: float, workdir: Path) -> dict:
    from sea_control.analysis.runs import analyze_runs, load_run
    from sea_control.core.scenario import load_scenarios
    from sea_control.core.simulator import simulate
    from sea_control.recording.simulated import write_sim_recording

    sc = load_scenarios(REPO / "config" / "scenarios" / "table2_ipc_settings.yaml")["table2/baseline"]
    sc = dataclasses.replace(sc, duration=60.0 * minutes)
    path = workdir / "analysis.mcap"
    t0 = time.perf_counter()
    result = simulate(sc)
    t1 = time.perf_counter()
    write_sim_recording(result, path, internals_decimation=10)
    t2 = time.perf_counter()
    run = load_run(path)
    t3 = time.perf_counter()
    analyze_runs([run])
    t4 = time.perf_counter()
    return {
        "recorded_minutes": minutes,
        "messages": sum(run.counts.values()),
        "file_mib": path.stat().st_size / 2**20,
        "simulate_s": t1 - t0,
        "write_s": t2 - t1,
        "read_s": t3 - t2,
        "metrics_s": t4 - t3,
        "analysis_s": t4 - t2,
    }


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--publisher":
        publish_suite(float(sys.argv[2]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds of live publishing (default 60)")
    ap.add_argument(
        "--analysis-minutes", type=float, default=10.0, help="length of the analysed recording (default 10)"
    )
    ap.add_argument("--json", default=str(REPO / "bench" / "results" / "recorder.json"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        live = bench_live(args.duration, Path(tmp))
        print(json.dumps({"live": live}, indent=2), flush=True)
        analysis = bench_analysis(args.analysis_minutes, Path(tmp))
        print(json.dumps({"analysis": analysis}, indent=2), flush=True)
    env = {
        "timestamp": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "load_average_at_end": os.getloadavg(),
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"environment": env, "live": live, "analysis": analysis}, indent=2))
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
