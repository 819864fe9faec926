"""Helpers of the backend tests: the twin and a CanBackend on a fresh virtual channel."""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sea_control.core.loads import Load
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.core.types import SeaState
from sea_control.hardware.backend import Backend
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.twin import SeaTwin, TwinFaults

__all__ = ["PARAMS", "Rig", "RigFactory", "build_rig", "run", "wait_until"]

PARAMS = PlantParams(inertia=0.05, damping=0.5, stiffness=400.0, torque_limit=18.0)
"""A small rotary SEA whose torque limit equals the AK80-9's MIT range."""


@dataclass
class Rig:
    """A twin and a backend that talk over one virtual channel."""

    twin: SeaTwin
    backend: CanBackend
    config: CanBackendConfig


RigFactory = Callable[..., Rig]


def build_rig(
    faults: TwinFaults | None = None,
    params: PlantParams = PARAMS,
    load: Load | None = None,
    start: bool = True,
    drive_can_timeout_s: float = 0.0,
    synchronous: bool = True,
    **config: Any,
) -> Rig:
    """A twin (started unless ``start=False``) and a closed backend; ``config`` sets CanBackendConfig fields.

    ``drive_can_timeout_s`` is the drive's CAN watchdog (0: off), set in the
    config as the driver states it; the twin runs what the config says;
    ``synchronous=False`` makes the twin answer from its own receiving thread.

    Defaults differ from the driver's: a 0.5 s reply timeout, so that thread
    scheduling on a loaded test machine never looks like a lost reply (a
    timely answer does not wait for it).
    """
    values: dict[str, Any] = {
        "stiffness": params.stiffness,
        "reply_timeout_s": 0.5,
        "open_timeout_s": 0.5,
        "drive_can_timeout_s": drive_can_timeout_s,
    }
    values.update(config)
    cfg = CanBackendConfig(channel=f"test-{uuid.uuid4().hex}", **values)
    twin = SeaTwin(SeaPlant(params, load, cfg.period), cfg, faults, synchronous=synchronous)
    if start:
        twin.start()
    return Rig(twin, CanBackend(cfg), cfg)


def run(backend: Backend, taus: list[float]) -> list[SeaState]:
    """Exchange each torque in turn; return the samples."""
    return [backend.exchange(tau) for tau in taus]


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
