"""Bus budget against a hand calculation, and the warning when a setup cannot fit its tick rate.

Hand calculation for 1 Mbit/s, one MIT drive and one CiA 406 encoder (TPDO
with position and speed, 6 bytes), one tick:

==================  ===  ===============  ==============================  =====
frame               n    47 + 8n nominal  stuff bits floor((33 + 8n)/4)   total
==================  ===  ===============  ==============================  =====
SYNC 0x080          0    47               8                               55
MIT command         8    111              24                              135
MIT reply           6    95               20                              115
TPDO1               6    95               20                              115
==================  ===  ===============  ==============================  =====

420 bits (348 nominal) per tick: 420 µs on the wire, 42 % of the bus at 1 kHz.
With a 4-byte TPDO (position only) it is 400 bits, 40 %.
"""

from __future__ import annotations

import logging

import pytest
from twin_rig import RigFactory

from sea_control.hardware.budget import bus_budget, frame_bits
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia406 import Cia406Config

WITH_SPEED = Cia406Config(node_id=2, counts_per_revolution=131072.0, signed=True, velocity_lsb=1e-3)


@pytest.mark.parametrize(
    ("dlc", "nominal", "worst"), [(0, 47, 55), (2, 63, 75), (4, 79, 95), (6, 95, 115), (8, 111, 135)]
)
def test_frame_bits(dlc: int, nominal: int, worst: int) -> None:
    assert frame_bits(dlc, stuffing=False) == nominal
    assert frame_bits(dlc) == worst


def test_frame_bits_rejects_fd_lengths() -> None:
    with pytest.raises(ValueError):
        frame_bits(9)


def test_budget_of_one_drive_and_one_encoder_at_1_mbit_matches_the_hand_calculation() -> None:
    budget = CanBackend(CanBackendConfig(stiffness=1.0, encoder=WITH_SPEED)).budget
    assert (budget.frames_tx, budget.frames_rx, budget.frames_per_tick) == (2, 2, 4)
    assert budget.bits_per_tick == 55 + 135 + 115 + 115 == 420
    assert budget.bits_per_tick_nominal == 47 + 111 + 95 + 95 == 348
    assert budget.bus_time_us == pytest.approx(420.0)
    assert budget.load_percent == pytest.approx(42.0)
    assert budget.fits and budget.warning is None
    position_only = CanBackend(CanBackendConfig(stiffness=1.0)).budget
    assert position_only.bits_per_tick == 400 and position_only.load_percent == pytest.approx(40.0)


def test_a_setup_that_cannot_fit_says_so() -> None:
    slow = bus_budget((8, 0), (6, 6), 250_000, 1000.0)
    assert slow.load_percent == pytest.approx(168.0) and not slow.fits
    assert slow.warning is not None and "cannot fit 1000 Hz at 250 kbit/s" in slow.warning
    tight = bus_budget((8, 0), (6, 6), 500_000, 1000.0)
    assert tight.fits and tight.load_percent == pytest.approx(84.0)
    assert tight.warning is not None and "little room" in tight.warning


def test_open_logs_the_budget_warning_and_health_shows_the_numbers(
    make_rig: RigFactory, caplog: pytest.LogCaptureFixture
) -> None:
    rig = make_rig(bitrate=250_000, encoder=WITH_SPEED)
    with caplog.at_level(logging.WARNING, logger="sea_control.hardware.can_backend"):
        rig.backend.open()
    assert any("cannot fit" in r.message for r in caplog.records)
    rig.backend.exchange(0.0)
    health = rig.backend.health()
    assert health["budget.bits_per_tick"] == 420 and health["budget.load_percent"] == pytest.approx(168.0)
    assert health["budget.frames_per_tick"] == 4
    assert health["load.frames_last_tick"] == 4 and health["load.bits_last_tick"] == 420


def test_open_warns_when_the_reply_timeout_is_shorter_than_the_wire_time(
    make_rig: RigFactory, caplog: pytest.LogCaptureFixture
) -> None:
    rig = make_rig(reply_timeout_s=0.0003)
    with caplog.at_level(logging.WARNING, logger="sea_control.hardware.can_backend"):
        rig.backend.open()
    assert any("shorter than the tick's 400 µs on the wire" in r.message for r in caplog.records)
