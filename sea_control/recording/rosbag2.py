"""The rosbag2 conventions an MCAP file needs so ``ros2 bag info/play`` treat it as a bag.

rosbag2_storage_mcap (Jazzy, bag metadata version 9) writes:

- header profile ``ros2``; schemas ``ros2msg`` named ``pkg/msg/Type``; channels
  with message encoding ``cdr`` and channel metadata ``offered_qos_profiles``
  (the YAML text of the publishers' QoS list, used by ``ros2 bag play`` to offer
  the same QoS) and ``topic_type_hash`` (``RIHS01_...``);
- a metadata record named ``rosbag2`` whose ``serialized_metadata`` value is
  the YAML of ``BagMetadata`` (version, duration, start, message counts per
  topic, files, ``ros_distro``), written when the bag is closed.

The layout is that of rosbag2's ``YAML::convert`` specialisations on the jazzy
branch (``rosbag2_storage/include/rosbag2_storage/yaml.hpp`` and
``rosbag2_storage/src/rosbag2_storage/qos.cpp``): from version 9 on, a QoS
profile spells its policies as rmw's strings (``keep_last``, ``best_effort``,
``transient_local``...), durations as ``{sec, nsec}``, and the bag metadata
holds ``offered_qos_profiles`` as a YAML *sequence* (before 9: a string of
YAML). The channel metadata stays a string in every version.

A QoS profile here is a plain dict in exactly that version 9 layout
(:func:`default_qos`, :func:`qos_profile`), so this module needs no rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import yaml

__all__ = [
    "PROFILE",
    "SCHEMA_ENCODING",
    "MESSAGE_ENCODING",
    "METADATA_NAME",
    "BAG_VERSION",
    "TopicInfo",
    "FileInfo",
    "duration",
    "default_qos",
    "qos_profile",
    "qos_yaml",
    "parse_qos_yaml",
    "bag_metadata",
    "bag_metadata_yaml",
]

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
METADATA_NAME = "rosbag2"
BAG_VERSION = 9
_INFINITE_NS = 9223372036854775807
_INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
# rmw's policy names (rmw/src/qos_string_conversions.c) by the enum values bags before version 9 store.
_POLICIES = {
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"},
    "reliability": {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"},
    "durability": {
        0: "system_default",
        1: "transient_local",
        2: "volatile",
        3: "unknown",
        4: "best_available",
    },
    "liveliness": {
        0: "system_default",
        1: "automatic",
        3: "manual_by_topic",
        4: "unknown",
        5: "best_available",
    },
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")


@dataclass
class TopicInfo:
    """One recorded topic: what ``topics_with_message_count`` lists."""

    name: str
    type: str
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


@dataclass
class FileInfo:
    """One file of a bag: what ``files`` lists."""

    path: str
    start_ns: int
    end_ns: int
    message_count: int


def duration(ns: int) -> dict[str, int]:
    """A duration [ns] as rmw_time_t ``{sec, nsec}`` (infinite -> RMW_DURATION_INFINITE)."""
    if ns >= _INFINITE_NS:
        return dict(_INFINITE)
    return {"sec": int(ns) // 1_000_000_000, "nsec": int(ns) % 1_000_000_000}


def qos_profile(
    history: str,
    depth: int,
    reliability: str,
    durability: str,
    *,
    deadline_ns: int = 0,
    lifespan_ns: int = 0,
    liveliness: str = "automatic",
    liveliness_lease_ns: int = 0,
    avoid_ros_namespace_conventions: bool = False,
) -> dict[str, Any]:
    """One QoS profile in the version 9 layout (policy names as rmw spells them, durations in ns)."""
    for key, value in (
        ("history", history),
        ("reliability", reliability),
        ("durability", durability),
        ("liveliness", liveliness),
    ):
        if value not in _POLICIES[key].values():
            raise ValueError(
                f"{key}: {value!r} is not one of {', '.join(sorted(set(_POLICIES[key].values())))}"
            )
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": duration(deadline_ns),
        "lifespan": duration(lifespan_ns),
        "liveliness": liveliness,
        "liveliness_lease_duration": duration(liveliness_lease_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def default_qos(reliable: bool = True, depth: int = 10) -> dict[str, Any]:
    """Keep last ``depth``, volatile, unspecified deadline/lifespan/liveliness lease."""
    return qos_profile("keep_last", depth, "reliable" if reliable else "best_effort", "volatile")


def qos_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """``offered_qos_profiles`` channel metadata: ``YAML::Dump`` of the profile sequence (``[]`` if none)."""
    return yaml.safe_dump([dict(p) for p in profiles], sort_keys=False) if profiles else "[]"


def parse_qos_yaml(text: str) -> list[dict[str, Any]]:
    """Channel metadata ``offered_qos_profiles`` of any bag version -> profiles in the version 9 layout.

    Bags before version 9 store the policies as rmw enum values; they are named here, as rosbag2's
    decoder does when it detects an integer ``history``.

    Raises
    ------
    ValueError
        The text is not a YAML list of QoS profiles (names the entry and field).
    """
    data = yaml.safe_load(text) if text and text.strip() else []
    if not isinstance(data, list):
        raise ValueError(f"offered_qos_profiles: expected a YAML list, got {type(data).__name__}")
    out = []
    for i, p in enumerate(data):
        try:
            names = {}
            for key, table in _POLICIES.items():
                value = p[key]
                names[key] = table[value] if isinstance(value, int) else str(value)
            ns = {k: int(p[k]["sec"]) * 1_000_000_000 + int(p[k]["nsec"]) for k in _DURATIONS}
            out.append(
                qos_profile(
                    names["history"],
                    int(p["depth"]),
                    names["reliability"],
                    names["durability"],
                    deadline_ns=ns["deadline"],
                    lifespan_ns=ns["lifespan"],
                    liveliness=names["liveliness"],
                    liveliness_lease_ns=ns["liveliness_lease_duration"],
                    avoid_ros_namespace_conventions=bool(p["avoid_ros_namespace_conventions"]),
                )
            )
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"offered_qos_profiles[{i}]: {type(err).__name__} {err}") from None
    return out


def bag_metadata(
    topics: Sequence[TopicInfo],
    files: Sequence[FileInfo],
    ros_distro: str = "jazzy",
    custom_data: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """``BagMetadata`` as rosbag2 Jazzy's ``YAML::convert<BagMetadata>::encode`` lays it out (version 9).

    ``files`` are all the bag's files so far and ``topics`` carry the counts over all of them, as
    rosbag2's SequentialWriter hands them to the storage when it closes a file.
    """
    start = min((f.start_ns for f in files), default=0)
    end = max((f.end_ns for f in files), default=0)
    count = sum(f.message_count for f in files)
    return {
        "version": BAG_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": MESSAGE_ENCODING,
                    "offered_qos_profiles": [dict(p) for p in t.offered_qos_profiles],
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                "duration": {"nanoseconds": max(0, f.end_ns - f.start_ns)},
                "message_count": f.message_count,
            }
            for f in files
        ],
        "custom_data": dict(custom_data or {}),
        "ros_distro": ros_distro,
    }


def bag_metadata_yaml(
    topics: Sequence[TopicInfo],
    files: Sequence[FileInfo],
    ros_distro: str = "jazzy",
    custom_data: Mapping[str, str] | None = None,
) -> str:
    """``serialized_metadata`` of the ``rosbag2`` metadata record (:func:`bag_metadata` as YAML)."""
    return yaml.safe_dump(bag_metadata(topics, files, ros_distro, custom_data), sort_keys=False)
