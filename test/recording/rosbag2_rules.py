"""What rosbag2 Jazzy's reader requires of a bag's metadata, transcribed from its source, per version.

rosbag2 is not installable from PyPI, so the tests check our files against these rules instead of
running ``ros2 bag info``. Each function mirrors one decoder of ros2/rosbag2, branch jazzy (commit
64717ee8, 2024-10-16), and raises :class:`Rejected` where the C++ would throw (yaml-cpp's
``BadConversion``/``InvalidNode`` or a ``std::runtime_error``):

- :func:`decode_bag_metadata`: ``YAML::convert<BagMetadata>::decode`` and the ``TopicInformation``,
  ``TopicMetadata``, ``FileInformation`` decoders in ``rosbag2_storage/include/rosbag2_storage/yaml.hpp``
  (fields by version: compression >= 3, ``offered_qos_profiles`` a YAML string for 4..8 and a sequence
  from 9, ``files`` >= 5, ``custom_data`` >= 6, ``type_description_hash`` >= 7, ``ros_distro`` >= 8);
- :func:`decode_qos_vector` / :func:`decode_qos`: ``convert<std::vector<rclcpp::QoS>>`` and
  ``convert<rclcpp::QoS>::decode`` in ``rosbag2_storage/src/rosbag2_storage/qos.cpp`` (integer
  ``history`` means the version 8 enum layout, otherwise rmw's policy names; durations ``{sec, nsec}``);
- :func:`read_mcap_metadata`: ``MCAPStorage::read_metadata`` in
  ``rosbag2_storage_mcap/src/mcap_storage.cpp`` (the ``rosbag2`` metadata record found through the
  summary's metadata index, its ``serialized_metadata``, the Statistics record, a schema for every
  channel, each channel's ``offered_qos_profiles`` decoded with the record's version).

Stricter than rosbag2 in one place, on purpose: a policy name that is neither rmw's nor ``unknown`` is
refused here, while rmw's ``*_from_str`` would quietly take it for ``unknown``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from mcap.reader import make_reader

__all__ = [
    "Rejected",
    "decode_bag_metadata",
    "decode_qos",
    "decode_qos_vector",
    "qos_vector_from_string",
    "read_mcap_metadata",
]

# rmw's names, and "unknown", which rosbag2's encoder writes for an UNKNOWN policy (e.g. the history
# Fast DDS reports for a remote publisher).
_NAMES = {
    "history": {"system_default", "keep_last", "keep_all", "unknown"},
    "reliability": {"system_default", "reliable", "best_effort", "best_available", "unknown"},
    "durability": {"system_default", "transient_local", "volatile", "best_available", "unknown"},
    "liveliness": {"system_default", "automatic", "manual_by_topic", "best_available", "unknown"},
}
_HISTORY_KEEP_LAST = 1


class Rejected(ValueError):
    """rosbag2 Jazzy would throw here; ``str(err)`` says where and why."""


def _get(node: Any, key: str, where: str) -> Any:
    if not isinstance(node, dict):
        raise Rejected(f"{where}: expected a map, got {type(node).__name__}")
    if key not in node:
        raise Rejected(f"{where}.{key}: missing (yaml-cpp InvalidNode)")
    return node[key]


def _string(node: Any, key: str, where: str) -> str:
    value = _get(node, key, where)
    if isinstance(value, (dict, list)) or value is None:
        raise Rejected(f"{where}.{key}: as<std::string> of a {type(value).__name__}")
    return str(value)


def _int(node: Any, key: str, where: str, unsigned: bool = False) -> int:
    value = _get(node, key, where)
    if isinstance(value, bool) or not isinstance(value, int) or (unsigned and value < 0):
        raise Rejected(f"{where}.{key}: {value!r} is not an {'unsigned ' if unsigned else ''}integer")
    return value


def _bool(node: Any, key: str, where: str) -> bool:
    value = _get(node, key, where)
    if not isinstance(value, bool):
        raise Rejected(f"{where}.{key}: {value!r} is not a bool")
    return value


def _sequence(node: Any, key: str, where: str) -> list[Any]:
    value = _get(node, key, where)
    if not isinstance(value, list):
        raise Rejected(f"{where}.{key}: decode of a {type(value).__name__} where a sequence is required")
    return value


def _time(node: Any, key: str, where: str) -> int:
    value = _get(node, key, where)
    return _int(value, "sec", f"{where}.{key}", True) * 1_000_000_000 + _int(
        value, "nsec", f"{where}.{key}", True
    )


def decode_qos(node: Any, where: str) -> dict[str, Any]:
    """``convert<rclcpp::QoS>::decode``: one profile (integer history -> version 8 enums, else names)."""
    history = _get(node, "history", where)
    if isinstance(history, int) and not isinstance(history, bool) and 0 <= history <= 3:
        policies = {
            "history": history,
            **{k: _int(node, k, where) for k in ("reliability", "durability", "liveliness")},
        }
    else:
        policies = {
            k: _string(node, k, where) for k in ("history", "reliability", "durability", "liveliness")
        }
        for key, value in policies.items():
            if value not in _NAMES[key]:
                raise Rejected(f"{where}.{key}: {value!r} is not an rmw {key} policy name")
    out: dict[str, Any] = dict(policies)
    if policies["history"] in ("keep_last", _HISTORY_KEEP_LAST):
        out["depth"] = _int(node, "depth", where)
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        out[key] = _time(node, key, where)
    out["avoid_ros_namespace_conventions"] = _bool(node, "avoid_ros_namespace_conventions", where)
    return out


def decode_qos_vector(node: Any, where: str) -> list[dict[str, Any]]:
    """``convert<std::vector<rclcpp::QoS>>::decode``: the node must be a sequence."""
    if not isinstance(node, list):
        raise Rejected(f"{where}: decode of a {type(node).__name__} where a sequence is required")
    return [decode_qos(p, f"{where}[{i}]") for i, p in enumerate(node)]


def qos_vector_from_string(text: str, where: str) -> list[dict[str, Any]]:
    """``to_rclcpp_qos_vector``: an empty string is no profiles, otherwise YAML of a sequence."""
    if not isinstance(text, str):
        raise Rejected(f"{where}: as<std::string> of a {type(text).__name__}")
    return [] if text == "" else decode_qos_vector(yaml.safe_load(text), where)


def _topic(node: Any, version: int, where: str) -> dict[str, Any]:
    out = {k: _string(node, k, where) for k in ("name", "type", "serialization_format")}
    if version >= 9:
        out["offered_qos_profiles"] = decode_qos_vector(
            _get(node, "offered_qos_profiles", where), f"{where}.offered_qos_profiles"
        )
    elif version >= 4:
        out["offered_qos_profiles"] = qos_vector_from_string(
            _get(node, "offered_qos_profiles", where), f"{where}.offered_qos_profiles"
        )
    if version >= 7:
        out["type_description_hash"] = _string(node, "type_description_hash", where)
    return out


def decode_bag_metadata(node: Any, where: str = "metadata") -> dict[str, Any]:
    """``convert<BagMetadata>::decode``: the decoded fields, or :class:`Rejected`."""
    version = _int(node, "version", where)
    out: dict[str, Any] = {
        "version": version,
        "storage_identifier": _string(node, "storage_identifier", where),
        "duration": _int(_get(node, "duration", where), "nanoseconds", f"{where}.duration", True),
        "starting_time": _int(
            _get(node, "starting_time", where), "nanoseconds_since_epoch", f"{where}.starting_time", True
        ),
        "message_count": _int(node, "message_count", where, True),
    }
    topics = []
    for i, t in enumerate(_sequence(node, "topics_with_message_count", where)):
        w = f"{where}.topics_with_message_count[{i}]"
        topics.append(
            {
                "topic_metadata": _topic(_get(t, "topic_metadata", w), version, f"{w}.topic_metadata"),
                "message_count": _int(t, "message_count", w, True),
            }
        )
    out["topics_with_message_count"] = topics
    paths = _sequence(node, "relative_file_paths", where)
    out["relative_file_paths"] = [_string({"p": p}, "p", f"{where}.relative_file_paths") for p in paths]
    if version >= 3:
        out["compression_format"] = _string(node, "compression_format", where)
        out["compression_mode"] = _string(node, "compression_mode", where)
    if version >= 5:
        files = []
        for i, f in enumerate(_sequence(node, "files", where)):
            w = f"{where}.files[{i}]"
            files.append(
                {
                    "path": _string(f, "path", w),
                    "starting_time": _int(_get(f, "starting_time", w), "nanoseconds_since_epoch", w, True),
                    "duration": _int(_get(f, "duration", w), "nanoseconds", w, True),
                    "message_count": _int(f, "message_count", w, True),
                }
            )
        out["files"] = files
    if version >= 6:
        custom = _get(node, "custom_data", where)
        if custom is not None and not isinstance(custom, dict):  # yaml-cpp iterates a null node as empty
            raise Rejected(f"{where}.custom_data: a {type(custom).__name__} is not a map")
        out["custom_data"] = {str(k): _string(custom, k, f"{where}.custom_data") for k in (custom or {})}
    if version >= 8:
        out["ros_distro"] = _string(node, "ros_distro", where)
    return out


def read_mcap_metadata(path: str | Path) -> dict[str, Any]:
    """``MCAPStorage::read_metadata`` on one file: the bag metadata ``ros2 bag info`` would print."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise Rejected(f"{path}: no Statistics record (statistics().value() throws)")
        if not any(i.name == "rosbag2" for i in summary.metadata_indexes):
            raise Rejected(f"{path}: no metadata index for a 'rosbag2' record")
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
    meta: dict[str, Any] = {"version": 8}  # rosbag2's assumption without serialized_metadata
    for record in records:
        text = record.metadata.get("serialized_metadata", "")
        if text:
            meta = decode_bag_metadata(yaml.safe_load(text), f"{path}: rosbag2.serialized_metadata")
    stats = summary.statistics
    topics = []
    for channel_id, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        if schema is None:
            raise Rejected(f"{path}: could not find schema for topic {channel.topic}")
        qos = (
            qos_vector_from_string(
                channel.metadata["offered_qos_profiles"], f"{path}: channel {channel.topic}"
            )
            if "offered_qos_profiles" in channel.metadata
            else []
        )
        topics.append(
            {
                "name": channel.topic,
                "type": schema.name,
                "serialization_format": channel.message_encoding,
                "offered_qos_profiles": qos,
                "type_description_hash": channel.metadata.get("topic_type_hash", ""),
                "message_count": stats.channel_message_counts.get(channel_id, 0),
            }
        )
    meta.update(
        message_count=stats.message_count,
        starting_time=stats.message_start_time,
        duration=stats.message_end_time - stats.message_start_time,
        topics=topics,
    )
    return meta
