"""ROS 2 message definitions as rosbag2 writes them into MCAP ``ros2msg`` schemas.

rosbag2_storage_mcap stores, per type, the type's own ``.msg`` text followed by
each dependency not yet written, depth first in sorted order, each preceded by
a line of 80 ``=`` and ``MSG: pkg/Type``. Readers (``ros2 bag play``, Foxglove,
mcap-ros2-support) rebuild the type from that text alone, so a recording opens
on a machine without our interfaces installed. The ``.msg`` files are read from
the installed ``share/<pkg>/msg/`` directories (``AMENT_PREFIX_PATH``, then this
interpreter's prefix), which is all the ROS 2 wheels ship; no rclpy needed.
"""

from __future__ import annotations

import functools
import json
import os
import re
import sys
from pathlib import Path

__all__ = [
    "DefinitionNotFound",
    "SEPARATOR",
    "interface_file",
    "message_definition",
    "type_hash",
    "normalise_type",
]

SEPARATOR = "=" * 80 + "\n"
_PRIMITIVES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)
# Field types as rosbag2 finds them: first token of a line, optionally followed by [..].
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:msg/)?([a-zA-Z][a-zA-Z0-9_]*)$")


class DefinitionNotFound(LookupError):
    """No installed ``.msg`` file for a type; ``str(err)`` names the type and where it looked."""


def normalise_type(name: str) -> tuple[str, str]:
    """``"sensor_msgs/msg/JointState"`` or ``"sensor_msgs/JointState"`` ->
    ``("sensor_msgs", "JointState")``."""
    m = _TYPE_NAME.match(name)
    if not m:
        raise DefinitionNotFound(f"not a ROS 2 message type name: {name!r} (expected pkg/msg/Type)")
    return m.group(1), m.group(2)


def _share_dirs() -> list[Path]:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [Path(p) / "share" for p in prefixes]


def interface_file(type_name: str, suffix: str = ".msg") -> Path:
    """The installed interface file of a message type (``.msg`` or ``.json``)."""
    pkg, name = normalise_type(type_name)
    dirs = _share_dirs()
    for share in dirs:
        path = share / pkg / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise DefinitionNotFound(f"no {pkg}/msg/{name}{suffix} under {', '.join(str(d) for d in dirs)}")


def _dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Full ``ros2msg`` schema text of ``type_name``: its ``.msg`` then every dependency once.

    Raises
    ------
    DefinitionNotFound
        The type, or one of its dependencies, has no installed ``.msg`` file.
    """
    seen: set[str] = set()

    def text_of(name: str, depth: int) -> str:
        if depth == 0:
            raise DefinitionNotFound(f"dependency chain of {type_name} too deep")
        pkg, _ = normalise_type(name)
        text = interface_file(name).read_text()
        out = text
        for dep in _dependencies(text, pkg):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + SEPARATOR + f"MSG: {dep}\n" + text_of(dep, depth - 1)
        return out

    return text_of(type_name, 50)


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The type's ``RIHS01_...`` description hash from its installed ``.json`` ("" if not shipped)."""
    pkg, name = normalise_type(type_name)
    try:
        data = json.loads(interface_file(type_name, ".json").read_text())
    except (DefinitionNotFound, ValueError):
        return ""
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == f"{pkg}/msg/{name}":
            return str(entry.get("hash_string", ""))
    return ""
