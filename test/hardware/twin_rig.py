"""Helpers of the backend tests: the twin and a CanBackend on a fresh virtual channel."""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

from sea_control.core.loads import Load
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.core.types import SeaState
from sea_control.hardware.backend import Backend
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia402 import Cia402Config
from sea_control.hardware.cia406 import Cia406Config
from sea_control.hardware.errors import BackendFault
from sea_control.hardware.twin import SeaTwin, TwinFaults
from sea_control.hardware.twin_cia402 import Cia402TwinDrive

__all__ = [
    "CIA402",
    "CIA402_CONSUMER_MS",
    "LINEAR_PARAMS",
    "PARAMS",
    "Rig",
    "RigFactory",
    "build_rig",
    "fault_within",
    "run",
    "wait_until",
]

PARAMS = PlantParams(inertia=0.05, damping=0.5, stiffness=400.0, torque_limit=18.0)
"""A small rotary SEA whose torque limit equals the AK80-9's MIT range."""

LINEAR_PARAMS = PlantParams(inertia=0.5, damping=10.0, stiffness=1075.0, torque_limit=100.0)
"""The linear bed (with :data:`CIA402`): a ball screw, 1075 N/m, 100 N."""

CIA402: dict[str, Any] = {
    "drive": "cia402",
    "transmission": 0.02,
    "encoder_measures": "deflection",
    "encoder": Cia406Config(node_id=2, counts_per_metre=1e6, signed=True),
    "open_timeout_s": 2.0,
}
"""Config fields of a CiA 402 drive (node 3) on the linear bed: 0.02 m per motor radian, a signed
1 µm/count deflection encoder (node 2). ``build_rig(params=LINEAR_PARAMS, **CIA402)``. Configure's
SDO exchanges wait for canopen's listener thread and the twin's: on a loaded machine (two CPU hogs)
0.5 s was not always enough for one answer, so the rig allows 2 s (a drive answers in ~1 ms)."""

CIA402_CONSUMER_MS = 2000
"""The CiA 402 rig's heartbeat consumer time (1016h) unless a test sets ``cia402``: the driver's 25 ms
would fault the drive whenever this process stalls between two ticks on a loaded machine; tests of the
consumer itself state theirs."""


@dataclass
class Rig:
    """A twin and a backend that talk over one virtual channel.

    ``config`` is the backend's (what the driver was told); the twin's is ``twin.config``.
    """

    twin: SeaTwin
    backend: CanBackend
    config: CanBackendConfig

    @property
    def cia402(self) -> Cia402TwinDrive:
        """The twin's CiA 402 drive (a rig built with ``drive="cia402"``)."""
        drive = self.twin.cia402
        assert drive is not None, "not a CiA 402 rig: build it with drive='cia402'"
        return drive


RigFactory = Callable[..., Rig]


def build_rig(
    faults: TwinFaults | None = None,
    params: PlantParams = PARAMS,
    load: Load | None = None,
    start: bool = True,
    drive_can_timeout_s: float = 0.0,
    synchronous: bool = True,
    told: Mapping[str, Any] | None = None,
    clock: Callable[[], float] | None = None,
    **config: Any,
) -> Rig:
    """A twin (started unless ``start=False``) and a closed backend; ``config`` sets CanBackendConfig fields.

    ``drive_can_timeout_s`` is the drive's CAN watchdog (0: off), set in the
    config as the driver states it; the twin runs what the config says;
    ``synchronous=False`` makes the twin answer from its own receiving thread; ``clock`` makes its plant
    keep that clock's time (lockstep without).
    ``told`` makes the backend's config differ from the twin's (a device that is not what the
    driver was told): fields to replace, a mapping for a block replacing fields within it, e.g.
    ``told={"cia402": {"rated_torque_mnm": 500}}``.

    Defaults differ from the driver's: a 0.5 s reply timeout, so that thread
    scheduling on a loaded test machine never looks like a lost reply (a
    timely answer does not wait for it); a CiA 402 drive's heartbeat consumer of
    :data:`CIA402_CONSUMER_MS`.
    """
    values: dict[str, Any] = {
        "stiffness": params.stiffness,
        "reply_timeout_s": 0.5,
        "open_timeout_s": 0.5,
        "drive_can_timeout_s": drive_can_timeout_s,
    }
    if config.get("drive") == "cia402":
        values["cia402"] = Cia402Config(heartbeat_consumer_ms=CIA402_CONSUMER_MS)
    values.update(config)
    cfg = CanBackendConfig(channel=f"test-{uuid.uuid4().hex}", **values)
    twin = SeaTwin(SeaPlant(params, load, cfg.period), cfg, faults, synchronous=synchronous, clock=clock)
    if start:
        twin.start()
    backend_cfg = cfg if told is None else _told(cfg, told)
    return Rig(twin, CanBackend(backend_cfg), backend_cfg)


def _told(config: CanBackendConfig, told: Mapping[str, Any]) -> CanBackendConfig:
    """``config`` with the fields of ``told`` replaced (a mapping: fields of that block)."""
    changes = {
        name: replace(getattr(config, name), **value) if isinstance(value, Mapping) else value
        for name, value in told.items()
    }
    return replace(config, **changes)


def run(backend: Backend, taus: list[float]) -> list[SeaState]:
    """Exchange each torque in turn; return the samples."""
    return [backend.exchange(tau) for tau in taus]


def fault_within(backend: Backend, ticks: int, tau: float) -> BackendFault:
    """Exchange ``tau`` until a fault is raised (at most ``ticks`` ticks) and return it."""
    for _ in range(ticks):
        try:
            backend.exchange(tau)
        except BackendFault as fault:
            return fault
    raise AssertionError(f"no fault within {ticks} ticks")


def wait_until(condition: Callable[[], bool], timeout: float, what: str) -> None:
    """Poll ``condition`` every 5 ms until it holds; fail naming ``what`` after ``timeout`` seconds.

    For a twin thread's reaction (its CAN timeout, a bus-off restart): on a loaded machine it can
    come late, so a test waits for it with a bound instead of sleeping a fixed time.
    """
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} did not happen within {timeout:g} s")
        time.sleep(0.005)
