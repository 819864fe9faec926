"""The CiA 406 encoder's SDO checks at configure, against the twin encoder's object dictionary."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import pytest
from twin_rig import RigFactory

from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia406 import Cia406Config
from sea_control.hardware.cia406_sdo import expected_mapping
from sea_control.hardware.errors import BackendError

ROTARY = {
    "encoder": {
        "node_id": 2,
        "counts_per_revolution": 131072.0,
        "offset_counts": 65536,
        "measuring_range": 131072,
    }
}
"""The twin encoder of these tests (the backend's default encoder, as a ``can`` block)."""


def _encoder() -> Cia406Config:
    return CanBackendConfig.from_mapping({**ROTARY, "stiffness": 1.0}).encoder


def test_the_twin_encoder_holds_what_its_config_describes() -> None:
    config = _encoder()
    assert expected_mapping(config) == (0x60040020,)
    assert expected_mapping(replace(config, velocity_lsb=0.01)) == (0x60040020, 0x60300110)
    assert expected_mapping(replace(config, signed=True, measuring_range=None)) == (0x60100020,)


def test_configure_passes_and_sets_a_non_synchronous_tpdo_to_synchronous(make_rig: RigFactory) -> None:
    rig = make_rig(encoder=_encoder())
    rig.twin.encoder_sdo.sdo[0x1800][2].raw = 0xFE  # event-driven, as some encoders ship
    rig.backend.open()
    assert rig.twin.encoder_sdo.sdo[0x1800][2].raw == 1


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
    make_rig: RigFactory, told: dict[str, Any], match: str
) -> None:
    rig = make_rig(encoder=_encoder(), told={"encoder": told})
    with pytest.raises(BackendError, match=match):
        rig.backend.open()
    assert rig.backend.lifecycle.value == "closed"


def test_another_device_on_the_encoders_node_id_is_refused(make_rig: RigFactory) -> None:
    rig = make_rig(encoder=_encoder())
    rig.twin.encoder_sdo.data_store.setdefault(0x1000, {})[0] = (0x00020192).to_bytes(4, "little")  # a drive
    with pytest.raises(BackendError, match="not a CiA 406 encoder"):
        rig.backend.open()


def test_the_check_can_be_turned_off_for_an_encoder_without_sdo(make_rig: RigFactory) -> None:
    rig = make_rig(
        encoder=_encoder(), told={"encoder": {"counts_per_revolution": 65536.0}}, encoder_sdo_check=False
    )
    rig.backend.open()  # the mismatch goes unnoticed: that is what the check is for
