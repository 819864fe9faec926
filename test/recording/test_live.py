"""The recorder and replay nodes as processes on a real DDS graph (isolated domain, localhost)."""

from __future__ import annotations

import resource
import signal
import time
from pathlib import Path
from typing import Callable

import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from sea_control.recording import Recording, repair

from publisher_node import expected
from recording_harness import wait_for

# Not a topic of the contract: the recorder finds it by discovery and subscribes reliable, as every
# publisher (the test's) offers reliable. (The contract's topics are subscribed at start with the
# contract's QoS, best effort for joint_states, which loses what a reliable publisher sends before matching.)
TOPIC = "/sea/test_states"
RECORDER = "sea_control.nodes.recorder"


def _recorder(procs, out: Path, *params: str, preexec=None):
    args = [
        "--ros-args",
        "-p",
        f"output:={out}",
        "-p",
        "expected_rates:=[test_states=1000]",
        *[x for p in params for x in ("-p", p)],
    ]
    return procs(RECORDER, *args, preexec=preexec)


def _alive(proc) -> bool:
    assert proc.alive(), proc.output()
    return True


def _resume(probe) -> None:
    """Call the paused replay's ~/resume (it answers once its subscribers are matched)."""
    from std_srvs.srv import Trigger

    client = probe.node.create_client(Trigger, "/sea_replay/resume")
    try:
        assert client.wait_for_service(timeout_sec=30.0), "no /sea_replay/resume service"
        future = client.call_async(Trigger.Request())
        wait_for(future.done, 30.0, "the answer of /sea_replay/resume")
        assert future.result().success
    finally:
        probe.node.destroy_client(client)


def _check_content(msg, k: int, period_ns: int = 1_000_000) -> None:
    e = expected(k, period_ns)
    assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == e["stamp_ns"]
    assert list(msg.name) == e["name"]
    assert (
        list(msg.position) == e["position"]
        and list(msg.velocity) == e["velocity"]
        and list(msg.effort) == e["effort"]
    )


def test_live_round_trip_counts_and_contents(procs, tmp_path, publisher_script):
    out = tmp_path / "live.mcap"
    n = 1500
    rec = _recorder(procs, out)
    pub = procs(publisher_script, TOPIC, str(n), "1000")
    assert pub.wait(40.0) == 0, pub.output()
    assert rec.stop(signal.SIGINT) == 0, rec.output()
    assert f"{TOPIC}: received {n} of {n} expected (0 lost;" in rec.output()
    # Independent reader: the plain mcap reader with the mcap-ros2-support decoder, via the summary.
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        channel = next(c for c in summary.channels.values() if c.topic == TOPIC)
        assert channel.message_encoding == "cdr" and summary.schemas[channel.schema_id].encoding == "ros2msg"
        assert summary.statistics.channel_message_counts[channel.id] == n
        decoded = [
            (m, d) for _, _, m, d in reader.iter_decoded_messages(topics=[TOPIC], log_time_order=False)
        ]
    assert len(decoded) == n
    assert _rosbags_counts(out)[TOPIC] == n
    for k, (raw, msg) in enumerate(decoded):
        _check_content(msg, k)
        assert raw.log_time >= raw.publish_time > 0


def test_sigkill_leaves_completed_chunks_readable(procs, tmp_path, publisher_script):
    out = tmp_path / "killed.mcap"
    rec = _recorder(procs, out, "chunk_size:=16384")
    pub = procs(publisher_script, TOPIC, "0", "1000", "--forever")
    wait_for(
        lambda: _alive(rec) and out.exists() and out.stat().st_size > 100_000, 40.0, "several chunks on disk"
    )
    rec.stop(signal.SIGKILL)
    pub.stop(signal.SIGTERM)
    with pytest.raises(McapError):  # no summary: a seeking reader refuses the file
        with open(out, "rb") as f:
            list(make_reader(f).iter_messages())
    recording = Recording.open(out)
    messages = list(recording.messages(topics=[TOPIC]))
    assert recording.truncated, "a killed recording must be reported as cut short"
    assert len(messages) > 500
    first = (
        messages[0].message.header.stamp.sec * 1_000_000_000
        + messages[0].message.header.stamp.nanosec
        - expected(0, 1_000_000)["stamp_ns"]
    ) // 1_000_000
    for i, m in enumerate(messages):
        _check_content(m.message, first + i)
    fixed = tmp_path / "repaired.mcap"
    assert repair(out, fixed)[TOPIC] == len(messages)
    with open(fixed, "rb") as f:  # complete again: summary, indexes, rosbag2 metadata
        reader = make_reader(f)
        assert reader.get_summary().statistics.message_count >= len(messages)
        assert "rosbag2" in {m.name for m in reader.iter_metadata()}


def test_unwritable_path_is_a_clear_error(procs, tmp_path):
    rec = _recorder(procs, tmp_path / "missing_dir" / "x.mcap")
    assert rec.wait(30.0) == 2
    assert "cannot create recording" in rec.output() and "No such file or directory" in rec.output()


def test_write_error_mid_recording_stops_only_the_recorder(procs, tmp_path, publisher_script):
    """A file-size limit makes writes fail part-way (as a full disk does); the publisher is unaffected."""
    out = tmp_path / "limited.mcap"

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))

    rec = _recorder(procs, out, "chunk_size:=16384", preexec=limit)
    pub = procs(publisher_script, TOPIC, "0", "1000", "--forever")
    assert rec.wait(60.0) == 1, rec.output()
    assert "recording stopped" in rec.output() and "File too large" in rec.output()
    assert pub.alive(), "the publisher (the control loop's stand-in) must keep running"
    assert pub.stop(signal.SIGTERM) == 0
    assert len(list(Recording.open(out).messages(topics=[TOPIC]))) > 100


def test_replay_reproduces_the_recorded_messages(procs, tmp_path, publisher_script, probe):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    out = tmp_path / "to_replay.mcap"
    n = 400
    rec = _recorder(procs, out)
    assert procs(publisher_script, TOPIC, str(n), "1000").wait(40.0) == 0
    assert rec.stop(signal.SIGINT) == 0
    received: list[JointState] = []
    sub = probe.node.create_subscription(
        JointState,
        "/replayed/joint_states",
        received.append,
        QoSProfile(depth=n, reliability=ReliabilityPolicy.RELIABLE),
    )
    try:
        replay = procs(
            "sea_control.nodes.replay",
            "--ros-args",
            "-p",
            f"input:=[{out}]",
            "-p",
            f"topics:=[{TOPIC}]",
            "-p",
            f"remap:=[{TOPIC}=/replayed/joint_states]",
            "-p",
            "rate:=2.0",
            "-p",
            "wait_for_subscribers:=1",
            "-p",
            "start_paused:=true",
        )
        wait_for(lambda: _alive(replay) and sub.get_publisher_count() >= 1, 30.0, "the replay's publisher")
        _resume(probe)
        assert replay.wait(40.0) == 0, replay.output()
        wait_for(lambda: len(received) >= n, 10.0, f"{n} replayed messages")
    finally:
        probe.node.destroy_subscription(sub)
    assert f"published {n} messages" in replay.output()
    for k, msg in enumerate(received):
        _check_content(msg, k)


def _replay_into_impedance(procs, probe, path, last_stamp: int) -> dict[int, dict[str, float]]:
    """Start a fresh sea_impedance, replay ``path``'s joint_states into it, return its passivity_state
    by stamp."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    outputs: dict[int, dict[str, float]] = {}

    def on_state(msg: JointState) -> None:
        outputs[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = dict(
            zip(msg.name, msg.position)
        )

    sub = probe.node.create_subscription(
        JointState,
        "/sea/passivity_state",
        on_state,
        QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    from diagnostic_msgs.msg import DiagnosticArray

    statuses: list[dict[str, str]] = []
    diag = probe.node.create_subscription(
        DiagnosticArray,
        "/diagnostics",
        lambda m: statuses.extend(
            {kv.key: kv.value for kv in st.values} for st in m.status if st.name == "sea_impedance"
        ),
        50,
    )
    try:
        # The replay publishes the driver's joint_states: the impedance node must accept it as their source.
        imp = procs(
            "sea_control.nodes.impedance",
            "--ros-args",
            "-r",
            "__ns:=/sea",
            "-p",
            "internals_decimation:=1",
            "-p",
            "state_source:=sea_replay",
        )
        wait_for(
            lambda: _alive(imp) and sub.get_publisher_count() >= 1,
            30.0,
            "the impedance node's passivity_state",
        )
        replay = procs(
            "sea_control.nodes.replay",
            "--ros-args",
            "-p",
            f"input:=[{path}]",
            "-p",
            "topics:=[/sea/joint_states]",
            "-p",
            "rate:=0.1",
            "-p",
            "wait_for_subscribers:=1",
            "-p",
            "start_paused:=true",
        )
        wait_for(
            lambda: _alive(replay) and probe.node.count_publishers("/sea/joint_states") >= 1,
            30.0,
            "the replay's publisher",
        )
        # The node uses states only from its state_source, checked on the graph: resume once its own
        # graph shows the replay by name (its diagnostics list the publishers it sees), or the first
        # samples are dropped.
        wait_for(
            lambda: any("/sea_replay" in st.get("state_publishers", "") for st in statuses),
            30.0,
            "the impedance node to see the replay as its state source",
        )
        _resume(probe)
        assert replay.wait(60.0) == 0, replay.output()
        # The last sample can go unanswered like any other (the depth-1 queue): then the outputs are
        # complete once nothing more came for a while, and the caller compares what was answered.
        _wait_quiet(outputs, lambda: last_stamp in outputs, 5.0)
        imp.stop(signal.SIGTERM)
    finally:
        probe.node.destroy_subscription(sub)
        probe.node.destroy_subscription(diag)
    return outputs


def _wait_quiet(outputs: dict, done: Callable[[], bool], timeout: float, quiet: float = 1.0) -> None:
    """Until ``done()``, or ``outputs`` stopped growing for ``quiet`` s, or ``timeout`` s passed."""
    deadline = time.monotonic() + timeout
    size, since = len(outputs), time.monotonic()
    while not done() and time.monotonic() < deadline:
        time.sleep(0.05)
        if len(outputs) != size:
            size, since = len(outputs), time.monotonic()
        elif time.monotonic() - since > quiet:
            return


def test_replaying_joint_states_into_the_impedance_node_reproduces_its_outputs(procs, tmp_path, probe):
    """Simulator recording -> sea_replay -> the real sea_impedance node: the same passivity_state, sample
    by sample.

    ``joint_states`` is best effort into a depth-1 queue in the node: on a loaded machine a late wake-up
    of the replay publishes due samples back to back and the node keeps only the last, after which its
    observed energy legitimately differs. So a difference is a failure unless a sample went unanswered
    before it; a run that loses a sample within the first 100 is repeated (up to three runs), as that says
    nothing about the node.
    """
    import dataclasses

    import numpy as np

    from sea_control.core.scenario import load_scenarios
    from sea_control.core.simulator import simulate
    from sea_control.paths import scenario_dir
    from sea_control.recording.simulated import write_sim_recording

    sc = load_scenarios(scenario_dir() / "table2_ipc_settings.yaml")["table2/baseline"]
    result = simulate(dataclasses.replace(sc, duration=0.2))
    n = result["t"].size
    start_ns = 1_700_000_000_000_000_000
    path = tmp_path / "sim.mcap"
    write_sim_recording(result, path, start_ns=start_ns)
    for _ in range(3):
        outputs = _replay_into_impedance(procs, probe, path, start_ns + int(round(result["t"][-1] * 1e9)))
        stamps = sorted(outputs)
        index = np.array([int(round((s - start_ns) / 1e6)) for s in stamps])
        unanswered = np.flatnonzero(index != np.arange(index.size))
        first_missing = int(unanswered[0]) if unanswered.size else n
        for key in ("energy", "f", "tau_ld", "stiffness_rendered"):
            same = np.isclose(
                [outputs[s][key] for s in stamps], result[f"imp.{key}"][index], rtol=1e-9, atol=1e-12
            )
            first_diff = int(index[np.argmin(same)]) if not np.all(same) else n
            assert first_diff >= first_missing, (
                f"{key} differs at sample {first_diff} "
                f"though samples 0..{first_missing - 1} were all answered"
            )
        if first_missing >= min(100, n):
            return
    raise AssertionError(f"three runs lost a sample within the first 100 (last: sample {first_missing})")


def test_replay_start_offset_rate_and_clock(procs, tmp_path, probe):
    """start_offset skips the beginning, rate speeds up, /clock carries the recorded time."""
    import dataclasses

    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from sea_control.core.scenario import load_scenarios
    from sea_control.core.simulator import simulate
    from sea_control.paths import scenario_dir
    from sea_control.recording.simulated import write_sim_recording

    sc = next(iter(load_scenarios(scenario_dir() / "fig7_mrac_adaptation.yaml").values()))
    start_ns = 1_700_000_000_000_000_000
    path = tmp_path / "fig7.mcap"
    write_sim_recording(simulate(dataclasses.replace(sc, duration=1.0)), path, start_ns=start_ns)
    states: list[int] = []
    clocks: list[int] = []
    qos = QoSProfile(depth=2000, reliability=ReliabilityPolicy.BEST_EFFORT)
    subs = [
        probe.node.create_subscription(
            JointState,
            "/sea/joint_states",
            lambda m: states.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
            qos,
        ),
        probe.node.create_subscription(
            Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 100
        ),
    ]
    try:
        replay = procs(
            "sea_control.nodes.replay",
            "--ros-args",
            "-p",
            f"input:={path}",
            "-p",
            "start_offset:=0.6",
            "-p",
            "rate:=2.0",
            "-p",
            "clock:=true",
            "-p",
            "start_paused:=true",
            "-p",
            "topics:=[/sea/joint_states, /sea/motor_command]",
        )
        wait_for(
            lambda: (
                _alive(replay) and subs[0].get_publisher_count() >= 1 and subs[1].get_publisher_count() >= 1
            ),
            30.0,
            "the replay's publishers",
        )
        _resume(probe)
        assert replay.wait(30.0) == 0, replay.output()
        wait_for(
            lambda: len(states) >= 380 and clocks and clocks[-1] >= start_ns + 990_000_000,
            5.0,
            "the replayed tail",
        )
    finally:
        for sub in subs:
            probe.node.destroy_subscription(sub)
    assert "published 800 messages" in replay.output()  # 400 joint_states + 400 motor_command from t = 0.6 s
    assert min(states) >= start_ns + 600_000_000 and len(set(states)) == len(states) <= 400
    assert clocks == sorted(clocks) and clocks[0] >= start_ns + 600_000_000 and len(clocks) >= 20


def _trigger(probe, service: str) -> str:
    """Call an idempotent std_srvs/Trigger service; a call is repeated if its answer does not come.

    wait_for_service only says the server was discovered; its response can still be dropped if the
    server has not matched the client's response reader yet (seen once on a loaded machine).
    """
    from std_srvs.srv import Trigger

    client = probe.node.create_client(Trigger, service)
    try:
        assert client.wait_for_service(timeout_sec=30.0), f"no {service}"
        for _ in range(3):
            future = client.call_async(Trigger.Request())
            try:
                wait_for(future.done, 10.0, f"the answer of {service}")
                return future.result().message
            except AssertionError:
                client.remove_pending_request(future)
        raise AssertionError(f"three calls of {service} went unanswered")
    finally:
        probe.node.destroy_client(client)


def test_recording_shows_the_runs_transitions_faults_and_estop(procs, tmp_path, probe, capsys):
    """The recorder started first, as run_suite.sh does, has the driver's lifecycle from configure on.

    ``discovery_period`` is 30 s, so a recorder that only subscribed what its discovery passes find
    (as before) would see the driver's topics long after the run; the suite's topics are subscribed
    at start, and the driver's transitions, its limit fault and the e-stop (in /rosout and
    /diagnostics) are in the file and in ``sea analyze``'s events. ``transition_event`` is volatile:
    a transition published before the driver's publisher matched the recorder is lost, so the
    transitions are requested once the recorder says it matched (what run_suite.sh must wait for
    too); the lifecycle state the driver reports in /diagnostics is in the events in any case.
    """
    import json

    from sea_control.cli import main as sea
    from sea_control.paths import config_dir

    import sea_msgs_py as contract
    from sensor_msgs.msg import JointState

    out = tmp_path / "lifecycle.mcap"
    rec = _recorder(procs, out, "discovery_period:=30.0")
    wait_for(lambda: _alive(rec) and "recording to" in rec.output(), 30.0, "the recorder's subscriptions")
    # The probe plays the (runaway) controller: the driver's one accepted commander.
    driver = procs(
        "sea_control.nodes.driver",
        "--ros-args",
        "-r",
        "__ns:=/sea",
        "--params-file",
        str(config_dir() / "sea_linear_mrac_ipc.yaml"),
        "--params-file",
        str(config_dir() / "linear" / "table2_baseline.yaml"),
        "-p",
        "command_source:=/recording_test_probe",
    )
    wait_for(
        lambda: _alive(rec) and "matched /sea/sea_driver/transition_event" in rec.output(),
        60.0,
        "the recorder to match the driver's transition_event",
    )
    lifecycle = "sea_control.nodes.lifecycle_client"
    up = procs(lifecycle, "--node", "/sea/sea_driver", "--timeout", "60", "configure", "activate")
    assert up.wait(90.0) == 0, up.output() + driver.output()
    # Full torque answering every sample (a runaway controller): the spring passes its deflection or
    # speed limit.
    pub = probe.node.create_publisher(JointState, "/sea/motor_command", contract.COMMAND_QOS)
    # The fault comes within a few ms of full torque: the recorder must have matched this publisher first.
    wait_for(
        lambda: pub.get_subscription_count() >= 2,
        30.0,
        "the driver and the recorder to match the probe's commands",
    )
    sub = probe.node.create_subscription(
        JointState,
        "/sea/joint_states",
        lambda m: pub.publish(contract.command_to_msg(60.0, m.header.stamp)),
        contract.STATE_QOS,
    )
    try:
        wait_for(lambda: _alive(driver) and "FAULT:" in driver.output(), 30.0, "the driver's limit fault")
        assert "beyond limit" in driver.output(), driver.output()  # the limit, not a commander fault
    finally:
        probe.node.destroy_subscription(sub)
        probe.node.destroy_publisher(pub)
    assert "emergency stop latched" in _trigger(probe, "/sea/sea_driver/estop")
    from diagnostic_msgs.msg import DiagnosticArray

    loop_states: list[str] = []
    diag = probe.node.create_subscription(
        DiagnosticArray,
        "/diagnostics",
        lambda m: loop_states.extend(s.message for s in m.status if s.name == "sea_driver: loop"),
        50,
    )
    try:
        down = procs(lifecycle, "--node", "/sea/sea_driver", "--timeout", "30", "deactivate")
        assert down.wait(60.0) == 0, down.output()
        n = len(loop_states)  # the recorder, too, gets a status saying inactive before the driver stops
        wait_for(
            lambda: any(m.startswith("inactive") for m in loop_states[n:]),
            30.0,
            "the driver to report inactive",
        )
    finally:
        probe.node.destroy_subscription(diag)
    assert driver.stop(signal.SIGINT) == 0, driver.output()
    assert rec.stop(signal.SIGINT) == 0, rec.output()
    assert sea(["analyze", str(out), "--json"]) == 0
    events = json.loads(capsys.readouterr().out)["runs"]["lifecycle"]["events"]
    transitions = [e["message"] for e in events if e["status"] == "/sea/sea_driver lifecycle"]
    assert transitions == [
        "unconfigured -> configuring",
        "configuring -> inactive",
        "inactive -> activating",
        "activating -> active",
        "active -> deactivating",
        "deactivating -> inactive",
    ], events
    reported = [
        e["message"]
        for e in events
        if e["status"] == "sea_driver: loop" and e["message"].startswith("lifecycle")
    ]
    states = [
        m.split()[-1] for m in reported
    ]  # "lifecycle active" (first seen), "lifecycle active -> inactive"
    assert "active" in states and states[-1] == "inactive" and "active" in states[:-1], reported
    logged = [(e["level"], e["message"]) for e in events if e["status"] == "sea.sea_driver"]
    assert any(level == "ERROR" and message.startswith("FAULT: ") for level, message in logged), logged
    assert any(level == "WARN" and message.startswith("EMERGENCY STOP") for level, message in logged), logged
    times = [e["log_time_ns"] for e in events]
    assert times == sorted(times)
    # Every message as DDS delivered it (motor_command with empty arrays included) opens in rosbags.
    counts = _rosbags_counts(out)
    assert counts == _mcap_counts(out)
    assert counts["/sea/motor_command"] > 0 and counts["/sea/sea_driver/transition_event"] == 6


def _mcap_counts(path: Path) -> dict[str, int]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}


def _rosbags_counts(path: Path) -> dict[str, int]:
    """Deserialize every message with rosbags (types from the file's own definitions); count per topic."""
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = {}
    with AnyReader([path]) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts
