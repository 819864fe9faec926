"""Scenario files: one YAML file describes an experiment and its variants.

A scenario names a plant, a load, a torque controller, an optional impedance
controller with iPC, a torque setpoint signal and a duration. ``variants`` maps
names to overrides deep-merged onto the base, so one file holds e.g. all four
K̂/K trials of Fig. 8 for both controllers. Every key is checked: a typo or a
missing key raises :class:`ConfigError` naming the field and the file.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from .config import from_mapping, require
from .controllers import CONTROLLER_CONFIGS, make_controller
from .errors import ConfigError
from .impedance import ImpedanceConfig
from .loads import Load, layered_load_spec, make_load
from .plant import PlantParams
from .signals import layered_signal_spec, make_signal

__all__ = [
    "Scenario",
    "load_scenarios",
    "scenario_from_mapping",
    "scenario_from_params_file",
    "params_file_nodes",
    "MAX_COMMAND_DELAY",
    "SIM_BACKENDS",
]

#: Largest command delay [ticks] a scenario may ask for (the live loop runs at 1-3).
MAX_COMMAND_DELAY = 10


_TOP_KEYS = {
    "name",
    "description",
    "duration",
    "dt",
    "substeps",
    "command_delay",
    "backend",
    "can",
    "setpoint_rate_limit",
    "plant",
    "load",
    "controller",
    "setpoint",
    "impedance",
    "initial",
    "variants",
    "paper",
}

#: ``plant``: the core plant stepped directly; ``twin``: the driver's CAN backend against the
#: twin on a virtual bus, in lockstep (:func:`sea_control.hardware.lockstep.simulate_scenario`).
SIM_BACKENDS = ("plant", "twin")


@dataclass(frozen=True)
class Scenario:
    """One fully specified, validated simulation run."""

    name: str
    duration: float
    dt: float
    substeps: int
    command_delay: int
    plant: PlantParams
    load: Load
    controller_name: str
    controller_params: Mapping[str, Any]
    setpoint: Mapping[str, Any] | float
    impedance: ImpedanceConfig | None
    initial: Mapping[str, float] = field(default_factory=dict)
    description: str = ""
    paper: Mapping[str, Any] = field(default_factory=dict)
    backend: str = "plant"
    can: Mapping[str, Any] = field(default_factory=dict)  # the driver's can.* block (backend twin)
    setpoint_rate_limit: float = (
        0.0  # |dτL,d/dt| bound applied before the torque controller, as the node does (0: off)
    )


def _deep_merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """Merge ``over`` into a copy of ``base``; a sub-mapping with a different ``type`` replaces."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        replaces = isinstance(v, Mapping) and v.get("type") not in (
            None,
            (out.get(k) or {}).get("type") if isinstance(out.get(k), dict) else None,
        )
        if isinstance(v, Mapping) and isinstance(out.get(k), dict) and not replaces:
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def scenario_from_mapping(spec: Mapping[str, Any], name: str = "scenario") -> Scenario:
    """Validate one (already merged) scenario mapping."""
    unknown = sorted(set(spec) - _TOP_KEYS)
    if unknown:
        raise ConfigError(unknown[0], f"unknown key (known keys: {', '.join(sorted(_TOP_KEYS))})")
    for key in ("duration", "controller"):
        if key not in spec:
            raise ConfigError(key, "required key is missing")
    duration = spec["duration"]
    require(isinstance(duration, (int, float)) and duration > 0, "duration", "must be a number > 0 [s]")
    dt = spec.get("dt", 1e-3)
    require(isinstance(dt, (int, float)) and 0 < dt <= 0.1, "dt", "must be in (0, 0.1] s")
    substeps = spec.get("substeps", 4)
    require(isinstance(substeps, int) and substeps >= 1, "substeps", "must be an integer >= 1")
    delay = spec.get("command_delay", 1)
    require(
        isinstance(delay, int) and not isinstance(delay, bool) and 0 <= delay <= MAX_COMMAND_DELAY,
        "command_delay",
        f"must be an integer number of ticks in 0..{MAX_COMMAND_DELAY}, got {delay!r}",
    )
    backend = spec.get("backend", "plant")
    require(backend in SIM_BACKENDS, "backend", f"must be one of {', '.join(SIM_BACKENDS)}, got {backend!r}")
    require(
        backend == "plant" or delay >= 1,
        "command_delay",
        "must be >= 1 with backend twin (the driver applies a command at the exchange after its sample)",
    )
    rate_limit = spec.get("setpoint_rate_limit", 0.0)
    require(
        isinstance(rate_limit, (int, float)) and not isinstance(rate_limit, bool) and rate_limit >= 0,
        "setpoint_rate_limit",
        f"must be a number >= 0 [N/s or N m/s] (0: off), got {rate_limit!r}",
    )
    can = spec.get("can") or {}
    require(isinstance(can, Mapping), "can", "must be a mapping (the driver's can.* block)")
    plant = from_mapping(PlantParams, spec.get("plant"), prefix="plant")
    load = make_load(spec.get("load"))
    ctrl = dict(spec["controller"] or {})
    cname = ctrl.pop("type", None)
    if cname not in CONTROLLER_CONFIGS:
        raise ConfigError(
            "controller.type", f"unknown controller {cname!r} (choose from {', '.join(CONTROLLER_CONFIGS)})"
        )
    try:
        make_controller(cname, ctrl, dt)
    except ConfigError as err:
        raise ConfigError(f"controller.{err.field}", err.reason) from None
    setpoint = spec.get("setpoint", 0.0)
    try:
        make_signal(setpoint)
    except ConfigError as err:
        raise ConfigError(
            f"setpoint.{err.field}".replace("setpoint.signal", "setpoint"), err.reason
        ) from None
    imp = None
    if spec.get("impedance") is not None:
        imp = from_mapping(ImpedanceConfig, spec["impedance"], prefix="impedance")
    initial = dict(spec.get("initial") or {})
    bad = sorted(set(initial) - {"theta_a", "omega_a", "theta_l", "omega_l"})
    if bad:
        raise ConfigError(f"initial.{bad[0]}", "unknown key (known keys: omega_a, omega_l, theta_a, theta_l)")
    return Scenario(
        name=name,
        duration=float(duration),
        dt=float(dt),
        substeps=substeps,
        command_delay=delay,
        plant=plant,
        load=load,
        controller_name=cname,
        controller_params=ctrl,
        setpoint=setpoint,
        impedance=imp,
        initial=initial,
        description=str(spec.get("description", "")),
        paper=dict(spec.get("paper") or {}),
        backend=backend,
        can=dict(can),
        setpoint_rate_limit=float(rate_limit),
    )


#: How ``sea sim`` runs a params file of each driver backend: the CAN backends (``sim``, and
#: ``can``, whose drive the twin models) through the twin. The driver applies an answer at the
#: exchange after its sample (1 tick) on every backend; on the twin a command then acts over the
#: period after that exchange, as on an AK drive (checked with an impulse, test/hardware).
SIM_BACKEND_OF = {"plant": "plant", "twin": "twin", "sim": "twin", "can": "twin"}

_NODES = ("sea_driver", "sea_torque_controller", "sea_impedance")


def _is_params_file(raw: Mapping[str, Any]) -> bool:
    return any(isinstance(k, str) and k.split("/")[-1] in _NODES for k in raw)


def _merge_parameters(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``over`` on ``base`` parameter by parameter, as ROS layers params files."""
    out = dict(base)
    for k, v in over.items():
        out[k] = (
            _merge_parameters(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else v
        )
    return out


def params_file_nodes(*raws: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Each suite node's ``ros__parameters`` from params files given in order, as ``--params-file``
    layers them.

    A later file overrides an earlier one parameter by parameter; sections are
    matched by node name (``/**/sea_driver``, ``/sea/sea_driver`` and
    ``sea_driver`` are one node).
    """
    nodes: dict[str, dict[str, Any]] = {}
    for raw in raws:
        for key, value in raw.items():
            node = str(key).split("/")[-1]
            if node in _NODES:
                nodes[node] = _merge_parameters(
                    nodes.get(node, {}), (value or {}).get("ros__parameters") or {}
                )
    return nodes


def scenario_from_params_file(
    raw: Mapping[str, Any], name: str, duration: float = 60.0, overrides: Sequence[Mapping[str, Any]] = ()
) -> dict[str, Any]:
    """A scenario mapping from a live params file (``config/sea_*.yaml``), its blocks as they are.

    ``overrides`` are further params files layered on it as ``--params-file`` does
    (``config/linear/pi.yaml``).

    Plant and load from ``sea_driver`` (torque limit: the smaller of the plant's and the
    driver's ``limits.torque``, which the driver clamps to), its backend as
    :data:`SIM_BACKEND_OF` says (``twin``, its old name ``sim``, and ``can``: the CAN path against the
    twin, with the ``can`` block), the controller node's ``setpoint_rate_limit``, the running
    ``controller`` with its block from
    ``sea_torque_controller``, and ``sea_impedance`` as the impedance (node-level
    ``realtime`` dropped). Simulates the configuration about to run on hardware.
    """
    nodes = params_file_nodes(raw, *overrides)
    missing = [n for n in _NODES if n not in nodes]
    if missing:
        raise ConfigError(
            f"/**/{missing[0]}", "a params file needs the driver, torque controller and impedance sections"
        )
    drv, ctl, imp = nodes["sea_driver"], nodes["sea_torque_controller"], dict(nodes["sea_impedance"])
    backend = drv.get("backend", "twin")
    if backend not in SIM_BACKEND_OF:
        raise ConfigError(
            "sea_driver.backend", f"unknown backend {backend!r} (choose from {', '.join(SIM_BACKEND_OF)})"
        )
    plant = dict(drv.get("plant") or {})
    limit = (drv.get("limits") or {}).get("torque")
    if limit is not None:
        plant["torque_limit"] = min(float(limit), float(plant.get("torque_limit", limit)))
    kind = ctl.get("controller", "mrac")
    imp.pop("realtime", None)
    if "reference" in imp:
        imp["reference"] = layered_signal_spec(imp["reference"])
    return {
        "name": name,
        "duration": duration,
        "dt": 1.0 / float(drv.get("rate_hz", 1000.0)),
        "substeps": int(drv.get("substeps", 4)),
        "command_delay": 1,
        "backend": SIM_BACKEND_OF[backend],
        "can": dict(drv.get("can") or {}),
        "setpoint_rate_limit": float(ctl.get("setpoint_rate_limit", 0.0)),
        "plant": plant,
        "load": layered_load_spec(drv.get("load")),
        "controller": {"type": kind, **dict(ctl.get(kind) or {})},
        "impedance": imp,
        "description": f"live params file {name} (backend {backend})",
    }


def load_scenarios(
    path: str | Path, duration: float | None = None, overrides: Sequence[str | Path] = ()
) -> dict[str, Scenario]:
    """Read a scenario file, or a live params file; returns one Scenario per variant (or the base alone).

    ``duration`` overrides the file's (a params file has none: 60 s by default). ``overrides``:
    params files layered on a live params file (``--params-file`` order).

    Raises
    ------
    ConfigError
        Naming the field (``variants.<name>.<field>`` for a variant) and the file.
    """
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError("file", "no such scenario file", str(path)) from None
    except yaml.YAMLError as err:
        raise ConfigError("file", f"not valid YAML: {err}", str(path)) from None
    if not isinstance(raw, dict):
        raise ConfigError("file", "a scenario file must be a mapping", str(path))
    if overrides and not _is_params_file(raw):
        raise ConfigError("file", "overrides apply to a live params file, not a scenario file", str(path))
    layers = [yaml.safe_load(Path(o).read_text()) or {} for o in overrides]
    if _is_params_file(raw):
        try:
            spec = scenario_from_params_file(raw, path.stem, 60.0 if duration is None else duration, layers)
            return {path.stem: scenario_from_mapping(spec, path.stem)}
        except ConfigError as err:
            raise err.with_source(str(path)) from None
    if duration is not None:
        raw = {**raw, "duration": duration}
    base = {k: v for k, v in raw.items() if k != "variants"}
    name = str(raw.get("name", path.stem))
    variants = raw.get("variants")
    out: dict[str, Scenario] = {}
    try:
        if not variants:
            out[name] = scenario_from_mapping(base, name)
            return out
        if not isinstance(variants, dict):
            raise ConfigError("variants", "must map variant names to overrides")
    except ConfigError as err:
        raise err.with_source(str(path)) from None
    for vname, over in variants.items():
        try:
            if not isinstance(over, dict):
                raise ConfigError("", "must be a mapping of overrides")
            merged = _deep_merge(base, over)
            out[f"{name}/{vname}"] = scenario_from_mapping(merged, f"{name}/{vname}")
        except ConfigError as err:
            raise err.with_source(str(path), prefix=f"variants.{vname}") from None
    return out
