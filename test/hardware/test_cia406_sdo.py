"""The CiA 406 encoder's SDO checks at configure, against the twin encoder's object dictionary."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Iterator

import pytest

from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia406_sdo import expected_mapping
from sea_control.hardware.errors import BackendError
from sea_control.hardware.lockstep import twin_config
from sea_control.hardware.twin import SeaTwin

ROTARY = {
    "encoder": {
        "node_id": 2,
        "counts_per_revolution": 131072.0,
        "offset_counts": 65536,
        "measuring_range": 131072,
    }
}
PARAMS = PlantParams(inertia=0.05, damping=0.1, stiffness=100.0, torque_limit=10.0)


def _pair(told: dict[str, Any] | None = None) -> tuple[SeaTwin, CanBackend]:
    """The twin encoder as ``ROTARY`` describes it; the backend told ``told`` about it (same channel)."""
    device = twin_config(ROTARY, 100.0, 1000.0, 0.005)
    backend = replace(device, encoder=replace(device.encoder, **(told or {})))
    return SeaTwin(SeaPlant(PARAMS, None, 1e-3), device).start(), CanBackend(backend)


@pytest.fixture
def pair() -> Iterator[list[tuple[SeaTwin, CanBackend]]]:
    made: list[tuple[SeaTwin, CanBackend]] = []
    yield made
    for twin, backend in made:
        backend.close()
        twin.stop()


def test_the_twin_encoder_holds_what_its_config_describes() -> None:
    config = CanBackendConfig.from_mapping({**ROTARY, "stiffness": 1.0}).encoder
    assert expected_mapping(config) == (0x60040020,)
    assert expected_mapping(replace(config, velocity_lsb=0.01)) == (0x60040020, 0x60300110)
    assert expected_mapping(replace(config, signed=True, measuring_range=None)) == (0x60100020,)


def test_configure_passes_and_sets_a_non_synchronous_tpdo_to_synchronous(pair) -> None:
    twin, backend = _pair()
    pair.append((twin, backend))
    twin.encoder_sdo.sdo[0x1800][2].raw = 0xFE  # event-driven, as some encoders ship
    backend.open()
    assert twin.encoder_sdo.sdo[0x1800][2].raw == 1


@pytest.mark.parametrize(
    ("told", "match"),
    [
        ({"counts_per_revolution": 65536.0}, "6001h measuring units per revolution 131072"),
        (
            {"signed": True, "measuring_range": None},
            "TPDO1 maps",
        ),  # same length, another object: only SDO tells
    ],
)
def test_configure_refuses_an_encoder_that_is_not_what_the_config_says(
    pair, told: dict[str, Any], match: str
) -> None:
    twin, backend = _pair(told)
    pair.append((twin, backend))
    with pytest.raises(BackendError, match=match):
        backend.open()
    assert backend.lifecycle.value == "closed"


def test_another_device_on_the_encoders_node_id_is_refused(pair) -> None:
    twin, backend = _pair()
    pair.append((twin, backend))
    twin.encoder_sdo.data_store.setdefault(0x1000, {})[0] = (0x00020192).to_bytes(4, "little")  # a drive
    with pytest.raises(BackendError, match="not a CiA 406 encoder"):
        backend.open()


def test_the_check_can_be_turned_off_for_an_encoder_without_sdo(pair) -> None:
    twin, backend = _pair({"counts_per_revolution": 65536.0})
    pair.append((twin, backend))
    backend = CanBackend(replace(backend.config, encoder_sdo_check=False))
    pair.append((twin, backend))
    backend.open()  # the mismatch goes unnoticed: that is what the check is for
