"""ROS parameters <-> core config objects.

The core's config dataclasses carry each field's description and range in
``dataclasses.field(metadata=...)`` (:func:`sea_control.core.params.param`);
these helpers declare one ROS parameter per field from that metadata, so
``ros2 param describe`` shows the same text and range the core validates.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from typing import Any, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

import sea_msgs_py as contract
from sea_control.core.errors import ConfigError
from sea_control.core.params import unset_value

__all__ = [
    "declare",
    "declare_config",
    "declare_executor_realtime",
    "declare_free_form",
    "check_overrides",
    "joint_names",
    "config_values",
    "nested_by_prefix",
    "descriptor",
]

# Parameters every rclpy node may be given without declaring them itself.
_ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")
_ROS_PREFIXES = ("qos_overrides.",)


def descriptor(
    description: str, lo: float | None = None, hi: float | None = None, kind: type = float
) -> ParameterDescriptor:
    """A ParameterDescriptor with a description and, for numbers, an inclusive range."""
    d = ParameterDescriptor(description=description)
    if kind is float and lo is not None and hi is not None and math.isfinite(lo) and math.isfinite(hi):
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if kind is int and lo is not None and hi is not None and math.isfinite(lo) and math.isfinite(hi):
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return d


def declare(node: Node, name: str, default: Any, desc: ParameterDescriptor) -> None:
    """Declare ``name`` with its descriptor; the params file's value (if any) wins over ``default``.

    A node that also auto-declares undeclared overrides (the driver, for the
    free-form ``load.*`` tree) has already declared ``name`` without a
    descriptor: it is declared again with one, so its range is checked.
    """
    if node.has_parameter(name):
        node.undeclare_parameter(name)
    node.declare_parameter(name, default, desc)


def declare_executor_realtime(node: Node) -> None:
    """Declare ``realtime.priority`` and ``realtime.cpu`` of a node whose executor thread does the work."""
    declare(
        node,
        "realtime.priority",
        0,
        descriptor(
            "SCHED_FIFO priority of the node's executor thread (0: off; refused -> warning); read at start",
            0,
            99,
            int,
        ),
    )
    declare(
        node,
        "realtime.cpu",
        -1,
        descriptor(
            "CPU to pin the executor thread to (-1: off; refused -> warning); read at start", -1, 1023, int
        ),
    )


def declare_config(node: Node, cls: type, prefix: str, defaults: Any = None) -> list[str]:
    """Declare ``<prefix>.<field>`` for every scalar field of config dataclass ``cls``.

    Defaults, descriptions and ranges come from the fields' :func:`~sea_control.core.params.param`
    metadata, the one place configuration is declared; a scalar field without it is a programming
    error. ``defaults`` (an instance of ``cls``) supplies the defaults instead, e.g. a nested
    config's own default; a None is declared as the field's ``unset`` value (a ROS parameter has
    no None). A value from the params file overrides the default (and is range-checked by rclpy on
    declaration). Returns the field names declared.
    """
    names = []
    for f in dataclasses.fields(cls):
        default = getattr(defaults, f.name) if defaults is not None else f.default
        if default is None:
            default = unset_value(f)
        if default is dataclasses.MISSING or not isinstance(default, (bool, int, float, str)):
            continue
        meta = f.metadata
        if "description" not in meta:
            raise TypeError(
                f"{cls.__name__}.{f.name} has no param() metadata: "
                "declare it with param(default, description)"
            )
        kind = bool if isinstance(default, bool) else type(default)
        desc = descriptor(meta["description"], meta.get("min"), meta.get("max"), kind)
        full = f"{prefix}.{f.name}" if prefix else f.name
        declare(node, full, default, desc)
        names.append(f.name)
    return names


def config_values(
    node: Node, prefix: str, names: list[str], overrides: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Current values of ``<prefix>.<name>`` as a plain dict, with ``overrides`` (bare names) on top."""
    out = {n: node.get_parameter(f"{prefix}.{n}" if prefix else n).value for n in names}
    out.update(overrides or {})
    return out


def nested_by_prefix(node: Node, prefix: str) -> dict[str, Any] | None:
    """Parameters ``<prefix>.a.b`` as ``{"a": {"b": value}}`` (None if there are none)."""
    flat = node.get_parameters_by_prefix(prefix)
    if not flat:
        return None
    out: dict[str, Any] = {}
    for name, p in flat.items():
        parts = name.split(".")
        d = out
        for part in parts[:-1]:
            d = d.setdefault(part, {})
        d[parts[-1]] = p.value  # type: ignore[union-attr]  # rclpy 7.1.6 annotates Parameters as their values
    return out


def joint_names(node: Node) -> tuple[str, str]:
    """The node's ``(actuator, load)`` joint names from its ``joint_prefix`` parameter (declared as
    read at start)."""
    if not node.has_parameter("joint_prefix"):
        node.declare_parameter(
            "joint_prefix",
            "",
            ParameterDescriptor(
                description=(
                    "Prefix of the joint names (e.g. 'left_': left_actuator, left_load), so several SEAs "
                    "share a graph; the same on the three nodes of one SEA; read at start"
                ),
                read_only=True,
            ),
        )
    prefix = str(node.get_parameter("joint_prefix").value)
    try:
        return contract.joint_names(prefix)
    except ValueError as err:
        raise ConfigError("joint_prefix", str(err)) from None


def _overrides(node: Node) -> dict[str, Parameter]:
    """Values given to this node by params files and ``-p`` (rclpy keeps them per node, matched by name)."""
    return dict(node._parameter_overrides)  # noqa: SLF001 -- rclpy has no public accessor (7.1.6)


def declare_free_form(node: Node, prefix: str) -> None:
    """Declare every ``<prefix>.*`` value the node was given (a tree whose keys depend on its content)."""
    for name, value in _overrides(node).items():
        if name.startswith(f"{prefix}.") and not node.has_parameter(name):
            node.declare_parameter(name, value.value)


def check_overrides(node: Node) -> None:
    """Refuse a parameter the node was given but does not declare: a typo must not be silently ignored.

    Raises :class:`ConfigError` naming the first unknown key, with the closest declared names.
    """
    declared = set(node._parameters)  # noqa: SLF001 -- as above
    unknown = sorted(
        k
        for k in _overrides(node)
        if k not in declared and k not in _ROS_PARAMETERS and not k.startswith(_ROS_PREFIXES)
    )
    if unknown:

        def hint(key: str) -> str:
            close = difflib.get_close_matches(key, sorted(declared), n=2, cutoff=0.6)
            return f"{key!r} (did you mean {' or '.join(repr(c) for c in close)}?)" if close else repr(key)

        names = ", ".join(hint(k) for k in unknown)
        raise ConfigError(
            unknown[0],
            f"{node.get_name()} has no parameter {names}; "
            f"'ros2 param list {node.get_fully_qualified_name()}' shows the declared ones",
        )
