"""Recording files without a ROS graph: schemas, writer, reader, splitting, truncation, gaps."""

from __future__ import annotations

import dataclasses
import errno
import os

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from sea_control.core.scenario import load_scenarios
from sea_control.core.simulator import simulate
from sea_control.paths import scenario_dir
from sea_control.recording import (
    DefinitionNotFound,
    Recording,
    RecordingError,
    RecordingWriter,
    StampGaps,
    header_stamp_ns,
    message_definition,
    split_path,
    type_hash,
)
from sea_control.recording.simulated import write_sim_recording

SEP = "=" * 80 + "\n"


@pytest.fixture(scope="module")
def fig7_result():
    sc = next(iter(load_scenarios(scenario_dir() / "fig7_mrac_adaptation.yaml").values()))
    return simulate(dataclasses.replace(sc, duration=4.0))


@pytest.fixture(scope="module")
def fig7_file(fig7_result, tmp_path_factory):
    path = tmp_path_factory.mktemp("sim") / "fig7.mcap"
    write_sim_recording(fig7_result, path)
    return path


def test_schema_text_is_the_rosbag2_concatenation():
    text = message_definition("sensor_msgs/msg/JointState")
    own, header, time = text.split(SEP)
    assert "float64[] position" in own and own.endswith("\n\n")
    assert header.startswith("MSG: std_msgs/Header\n") and "builtin_interfaces/Time stamp" in header
    assert time.startswith("MSG: builtin_interfaces/Time\n") and "uint32 nanosec" in time
    diag = message_definition("diagnostic_msgs/msg/DiagnosticArray")
    names = [block.split("\n", 1)[0] for block in diag.split(SEP)[1:]]
    assert names == [
        "MSG: diagnostic_msgs/DiagnosticStatus",
        "MSG: diagnostic_msgs/KeyValue",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    assert type_hash("sensor_msgs/msg/JointState").startswith("RIHS01_")
    with pytest.raises(DefinitionNotFound):
        message_definition("no_such_msgs/msg/Nothing")


def test_simulator_recording_read_by_an_independent_reader(fig7_result, fig7_file):
    s = fig7_result.signals
    n = s["t"].size
    with open(fig7_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)
        counts = {
            summary.channels[cid].topic: k for cid, k in summary.statistics.channel_message_counts.items()
        }
        assert counts == {
            "/sea/joint_states": n,
            "/sea/torque_setpoint": n,
            "/sea/motor_command": n,
            "/sea/controller_state": n,
            "/diagnostics": n // 500,
        }
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr" and summary.schemas[ch.schema_id].encoding == "ros2msg"
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
            assert yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]["history"] == "keep_last"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        bag = yaml.safe_load(meta["rosbag2"]["serialized_metadata"])
        assert (
            bag["version"] == 9
            and bag["storage_identifier"] == "mcap"
            and bag["message_count"] == sum(counts.values())
        )
        assert {
            t["topic_metadata"]["name"]: t["message_count"] for t in bag["topics_with_message_count"]
        } == counts
        rows = {
            "/sea/joint_states": [],
            "/sea/motor_command": [],
            "/sea/torque_setpoint": [],
            "/sea/controller_state": [],
        }
        for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=False):
            if channel.topic in rows:
                rows[channel.topic].append(msg)
    js = rows["/sea/joint_states"]
    assert [m.name for m in js[:1]] == [["actuator", "load"]]
    assert np.array_equal([m.position[0] for m in js], s["theta_a"])
    assert np.array_equal([m.effort[1] for m in js], s["tau_l"])
    assert np.array_equal([m.effort[0] for m in rows["/sea/motor_command"]], s["command"])
    assert [(m.header.stamp.sec, m.header.stamp.nanosec) for m in rows["/sea/motor_command"]] == [
        (m.header.stamp.sec, m.header.stamp.nanosec) for m in js
    ]
    assert np.array_equal([m.data for m in rows["/sea/torque_setpoint"]], s["tau_ld"])
    cs = rows["/sea/controller_state"]
    assert cs[0].name[0] == "setpoint"
    assert np.array_equal([m.position[cs[0].name.index("theta_am")] for m in cs], s["ctrl.theta_am"])


def test_split_by_size_and_duration(tmp_path, fig7_result):
    js = fig7_result.signals
    for kwargs, min_files in (({"split_size": 60_000}, 3), ({"split_duration_ns": 1_000_000_000}, 4)):
        base = tmp_path / f"split_{min_files}.mcap"
        paths = _write_joint_states(base, js, chunk_size=8192, **kwargs)
        assert len(paths) >= min_files and paths == [split_path(base, i) for i in range(len(paths))]
        total = 0
        for p in paths:
            with open(p, "rb") as f:
                summary = make_reader(f).get_summary()  # every part is a complete file
            total += summary.statistics.message_count
        assert total == js["t"].size
        stamps = [header_stamp_ns(m.data) for m in Recording.open(paths).messages(decode=False)]
        assert stamps == sorted(stamps) and len(stamps) == js["t"].size


def _write_joint_states(path, s, **kwargs):
    from rclpy.serialization import serialize_message

    import sea_msgs_py as contract
    from sea_control.core.types import SeaState

    w = RecordingWriter(path, **kwargs)
    w.add_topic("/sea/joint_states", "sensor_msgs/msg/JointState")
    msg = None
    for k in range(s["t"].size):
        stamp = 1_000_000_000 + int(round(s["t"][k] * 1e9))
        msg = contract.state_to_msg(
            SeaState(
                *(float(s[c][k]) for c in ("t", "theta_a", "omega_a", "theta_l", "omega_l", "tau_a", "tau_l"))
            ),
            stamp,
            msg,
        )
        w.write("/sea/joint_states", serialize_message(msg), stamp, stamp)
    return w.close()


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_other_compressions(tmp_path, fig7_result, compression):
    paths = _write_joint_states(tmp_path / "c.mcap", fig7_result.signals, compression=compression)
    with open(paths[0], "rb") as f:
        summary = make_reader(f).get_summary()
    assert {c.compression for c in summary.chunk_indexes} == {"" if compression == "none" else compression}
    assert summary.statistics.message_count == fig7_result.signals["t"].size


def test_truncated_file_yields_the_complete_chunks(tmp_path, fig7_result):
    path = _write_joint_states(tmp_path / "full.mcap", fig7_result.signals, chunk_size=16384)[0]
    data = path.read_bytes()
    full = [header_stamp_ns(m.data) for m in Recording.open(path).messages(decode=False)]
    previous = -1
    for cut in (len(data) // 4, len(data) // 2, len(data) - 100):
        cut_path = tmp_path / f"cut_{cut}.mcap"
        cut_path.write_bytes(data[:cut])
        rec = Recording.open(cut_path)
        stamps = [header_stamp_ns(m.data) for m in rec.messages()]
        assert rec.truncated and stamps == full[: len(stamps)]
        assert len(stamps) > previous
        previous = len(stamps)
    assert previous > 0.8 * len(full)


def test_write_errors_name_the_file_and_the_reason(tmp_path):
    with pytest.raises(RecordingError, match="cannot create recording .*missing.*No such file"):
        RecordingWriter(tmp_path / "missing" / "x.mcap")
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    try:
        if os.geteuid() != 0:  # root ignores directory permissions
            with pytest.raises(RecordingError, match="Permission denied"):
                RecordingWriter(ro / "x.mcap")
    finally:
        os.chmod(ro, 0o700)
    with pytest.raises(RecordingError, match="No space left on device") as err:
        RecordingWriter("/dev/full")
    assert err.value.errno == errno.ENOSPC


def test_stamp_gaps_count_missing_samples():
    g = StampGaps(period_ns=1_000_000)
    stamps = [k * 1_000_000 + (30_000 if k % 2 else -20_000) for k in range(100) if k not in (10, 11, 12, 50)]
    for s in stamps:
        g.add(s)
    assert g.summary() == {"received": 96, "expected": 100, "lost": 4, "gaps": 2, "out_of_order": 0}
    g.add(stamps[-1] - 5)
    assert g.out_of_order == 1


def test_fast_decoders_agree_with_the_generic_decoder(fig7_file):
    from sea_control import cdr

    n = 0
    for m in Recording.open(fig7_file).messages():
        if m.type == "sensor_msgs/msg/JointState":
            d = m.message
            assert cdr.joint_state(m.data) == (
                d.header.stamp.sec * 1_000_000_000 + d.header.stamp.nanosec,
                list(d.name),
                tuple(d.position),
                tuple(d.velocity),
                tuple(d.effort),
            )
            n += 1
        elif m.type == "std_msgs/msg/Float64":
            assert cdr.float64(m.data) == m.message.data
    assert n > 0
    with pytest.raises(cdr.UnsupportedEncoding):
        cdr.joint_state(b"\x00\x00\x00\x00" + bytes(40))  # big-endian CDR


def test_replay_input_is_a_file_or_a_list_of_files():
    from sea_control.nodes.replay import _input_paths

    assert _input_paths("run.mcap") == ["run.mcap"]
    assert _input_paths(["run.mcap", "run_1.mcap", ""]) == ["run.mcap", "run_1.mcap"]
    with pytest.raises(ValueError, match="input: expected a file name or a list of file names, got 5"):
        _input_paths(5)
