"""Our MCAP files against rosbag2 Jazzy's own decoding rules (:mod:`rosbag2_rules`), per version.

rosbag2 is not on PyPI; the rules are transcribed from its jazzy source. The rules are first shown
to accept what rosbag2 itself wrote (a version 8 bag of its test resources) and what another
version 9 writer writes (rosbags), and to refuse the layout our writer used to emit (version 9 with
``offered_qos_profiles`` as a YAML string), so a pass on our files means something.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from sea_control.core.scenario import load_scenarios
from sea_control.core.simulator import simulate
from sea_control.paths import scenario_dir
from sea_control import cdr
from sea_control.recording import RecordingWriter, repair, split_path
from sea_control.recording.rosbag2 import default_qos, parse_qos_yaml, qos_profile
from sea_control.recording.simulated import write_sim_recording

from rosbag2_rules import Rejected, decode_bag_metadata, qos_vector_from_string, read_mcap_metadata

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def sim_file(tmp_path_factory):
    sc = next(iter(load_scenarios(scenario_dir() / "fig7_mrac_adaptation.yaml").values()))
    path = tmp_path_factory.mktemp("bag") / "fig7.mcap"
    write_sim_recording(simulate(dataclasses.replace(sc, duration=1.0)), path)
    return path


def _record(path: Path) -> dict:
    with open(path, "rb") as f:
        records = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    assert len(records) == 1
    return yaml.safe_load(records[0].metadata["serialized_metadata"])


def test_rules_accept_what_rosbag2_wrote_and_refuse_a_string_qos_at_version_9():
    node = yaml.safe_load((DATA / "rosbag2_jazzy_v8_metadata.yaml").read_text())[
        "rosbag2_bagfile_information"
    ]
    decoded = decode_bag_metadata(node)
    assert decoded["version"] == 8 and decoded["message_count"] == 10
    qos = decoded["topics_with_message_count"][1]["topic_metadata"]["offered_qos_profiles"]
    assert qos[0]["reliability"] == 1 and qos[0]["deadline"] == 9223372036854775807
    # The same metadata claiming version 9 (what our writer wrote before): rosbag2 throws.
    with pytest.raises(Rejected, match="offered_qos_profiles: decode of a str where a sequence is required"):
        decode_bag_metadata({**node, "version": 9})


def test_rules_accept_another_version_9_writer(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    qos = Qos(
        QosHistory.KEEP_LAST,
        1,
        QosReliability.BEST_EFFORT,
        QosDurability.VOLATILE,
        QosTime(0, 0),
        QosTime(0, 0),
        QosLiveliness.AUTOMATIC,
        QosTime(0, 0),
        False,
    )
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/x", "std_msgs/msg/Float64", typestore=store, offered_qos_profiles=[qos])
        w.write(conn, 5, cdr.encode_float64(1.0))
    node = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topic = decode_bag_metadata(node)["topics_with_message_count"][0]["topic_metadata"]
    assert topic["offered_qos_profiles"][0]["reliability"] == "best_effort"


def test_our_record_decodes_as_rosbag2_jazzy_reads_it(sim_file):
    node = _record(sim_file)
    assert node["version"] == 9
    decoded = decode_bag_metadata(node)
    info = read_mcap_metadata(sim_file)  # what `ros2 bag info fig7.mcap` computes
    counts = {t["name"]: t["message_count"] for t in info["topics"]}
    assert counts["/sea/joint_states"] == 1000 and decoded["message_count"] == info["message_count"] == sum(
        counts.values()
    )
    assert {
        t["topic_metadata"]["name"]: t["message_count"] for t in decoded["topics_with_message_count"]
    } == counts
    assert (
        decoded["relative_file_paths"] == ["fig7.mcap"]
        and decoded["files"][0]["message_count"] == info["message_count"]
    )
    assert decoded["duration"] == info["duration"] and decoded["starting_time"] == info["starting_time"]
    assert decoded["ros_distro"] == "jazzy" and decoded["storage_identifier"] == "mcap"
    for t in decoded["topics_with_message_count"]:
        meta = t["topic_metadata"]
        channel = next(c for c in info["topics"] if c["name"] == meta["name"])
        assert (
            meta["offered_qos_profiles"] == channel["offered_qos_profiles"]
            and len(channel["offered_qos_profiles"]) == 1
        )
        assert meta["type_description_hash"].startswith("RIHS01_") and meta["serialization_format"] == "cdr"
    js = next(c for c in info["topics"] if c["name"] == "/sea/joint_states")["offered_qos_profiles"][0]
    assert js == {
        "history": "keep_last",
        "depth": 1,
        "reliability": "best_effort",
        "durability": "volatile",
        "liveliness": "automatic",
        "deadline": 0,
        "lifespan": 0,
        "liveliness_lease_duration": 0,
        "avoid_ros_namespace_conventions": False,
    }


def test_split_files_each_hold_the_bag_so_far(tmp_path):
    base = tmp_path / "split.mcap"
    w = RecordingWriter(base, split_duration_ns=1_000_000_000)
    w.add_topic("/x", "std_msgs/msg/Float64", [default_qos(False, 1)])
    for k in range(30):
        t = 1_000_000_000 + k * 100_000_000
        w.write("/x", cdr.encode_float64(float(k)), t, t)
    paths = w.close()
    assert paths == [split_path(base, i) for i in range(3)]
    seen = 0
    for i, p in enumerate(paths):
        decoded = decode_bag_metadata(_record(p))
        assert decoded["relative_file_paths"] == [q.name for q in paths[: i + 1]]
        seen += decoded["files"][-1]["message_count"]
        assert (
            decoded["message_count"]
            == seen
            == read_mcap_metadata(p)["message_count"]
            + sum(read_mcap_metadata(q)["message_count"] for q in paths[:i])
        )
    assert seen == 30


def test_qos_layout_of_every_policy_and_an_old_channel_is_converted(tmp_path):
    infinite = qos_profile(
        "keep_all",
        0,
        "reliable",
        "transient_local",
        deadline_ns=2**63 - 1,
        lifespan_ns=1_500_000_000,
        liveliness="manual_by_topic",
        liveliness_lease_ns=2**63 - 1,
    )
    assert infinite["deadline"] == {"sec": 9223372036, "nsec": 854775807} and infinite["lifespan"] == {
        "sec": 1,
        "nsec": 500_000_000,
    }
    with pytest.raises(ValueError, match="reliability: 'sometimes' is not one of"):
        qos_profile("keep_last", 1, "sometimes", "volatile")
    # A channel of a version 8 bag (enum values), as repair may copy it, becomes the version 9 layout.
    old = (
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 0\n    nsec: 0\n"
        "  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n"
        "  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
        "  avoid_ros_namespace_conventions: false"
    )
    (converted,) = parse_qos_yaml(old)
    assert (converted["history"], converted["reliability"], converted["durability"]) == (
        "unknown",
        "reliable",
        "volatile",
    )
    with pytest.raises(ValueError, match=r"offered_qos_profiles\[0\]: KeyError 'reliability'"):
        parse_qos_yaml("- history: keep_last\n")
    path = tmp_path / "q.mcap"
    w = RecordingWriter(path)
    w.add_topic("/q", "std_msgs/msg/Float64", [infinite])
    w.add_topic("/none", "std_msgs/msg/Float64")
    w.write("/q", cdr.encode_float64(1.0), 10, 10)
    w.close()
    info = read_mcap_metadata(path)
    by_name = {t["name"]: t for t in info["topics"]}
    assert by_name["/none"]["offered_qos_profiles"] == []
    assert by_name["/q"]["offered_qos_profiles"][0]["history"] == "keep_all"
    assert qos_vector_from_string(yaml.safe_dump([infinite]), "x")[0]["deadline"] == 2**63 - 1
    fixed = tmp_path / "fixed.mcap"
    repair(path, fixed)
    assert read_mcap_metadata(fixed)["topics"] == info["topics"]
