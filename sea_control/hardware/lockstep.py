"""A scenario run through the driver's own CAN path: the CAN backend against the twin, in lockstep.

``sea sim`` on a params file whose driver runs ``backend: twin`` (or ``can``)
uses this, so the run carries what the live loop's samples carry and the core
plant alone does not: the MIT wire's 12-bit torque and 16/12-bit position and
velocity codes, the CiA 406 encoder's counts, the deflection-derived load
velocity. The driver node's ``twin`` backend takes its config from :func:`twin_config`
as well (it opens and enables the backend through its lifecycle, not through
:func:`twin_backend`). The MRAC's live B̂ drift reproduced here and not on the
plant (docs/mrac_robustness.md).
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from sea_control.core.plant import SeaPlant
from sea_control.core.scenario import Scenario
from sea_control.core.simulator import SimResult, build_plant, simulate

from .can_backend import CanBackend
from .can_config import CanBackendConfig
from .twin import SeaTwin, TwinFaults

__all__ = ["simulate_scenario", "twin_backend", "twin_config"]

#: Reply timeout against the twin offline: the synchronous twin answers within the send call, so it
#: only bounds a twin bug (a CiA 402 drive gets 5 ms: a tick waiting longer would delay the heartbeat
#: its consumer watches, which the config refuses).
_OFFLINE_REPLY_TIMEOUT_S = 0.5
_OFFLINE_REPLY_TIMEOUT_CIA402_S = 0.005


def twin_config(
    can: Mapping[str, Any],
    stiffness: float,
    rate_hz: float,
    reply_timeout_s: float | None = None,
    channel: str | None = None,
) -> CanBackendConfig:
    """The driver's ``can`` block as the ``twin`` backend uses it: a virtual channel of its own.

    ``sea twin`` serves the same twin to another process (:mod:`~sea_control.hardware.twin_server`).
    ``reply_timeout_s`` defaults to the offline one.

    Raises
    ------
    ConfigError
        Naming the offending ``can.*`` field.
    """
    if reply_timeout_s is None:
        reply_timeout_s = (
            _OFFLINE_REPLY_TIMEOUT_CIA402_S if can.get("drive") == "cia402" else _OFFLINE_REPLY_TIMEOUT_S
        )
    values = {
        **can,
        "stiffness": stiffness,
        "rate_hz": rate_hz,
        "interface": "virtual",
        "bus_options": "",
        "channel": channel or f"sea_twin_{uuid.uuid4().hex}",
        "reply_timeout_s": reply_timeout_s,
    }
    return CanBackendConfig.from_mapping(values, prefix="can")


@contextmanager
def twin_backend(
    plant: SeaPlant, config: CanBackendConfig, faults: TwinFaults | None = None
) -> Iterator[CanBackend]:
    """The twin started on ``plant`` and a CAN backend opened and enabled against it; both closed after."""
    twin = SeaTwin(plant, config, faults, config.drive_can_timeout_s, synchronous=True).start()
    backend = CanBackend(config)
    try:
        backend.open()
        backend.enable()
        yield backend
    finally:
        backend.close()
        twin.stop()


def simulate_scenario(sc: Scenario, progress: Callable[[float], None] | None = None) -> SimResult:
    """Run ``sc`` on its ``backend``: the core plant directly, or the CAN path against the twin."""
    if sc.backend == "plant":
        return simulate(sc, progress)
    plant = build_plant(sc)
    with twin_backend(plant, twin_config(sc.can, sc.plant.stiffness, 1.0 / sc.dt)) as backend:
        result = simulate(sc, progress, backend=backend, plant=plant)
        result.meta["can"] = dict(backend.health())  # lost replies, clamps, saturations of the run
    return result
