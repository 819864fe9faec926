"""The driver's safety logic without ROS: whatever the command, the decided torque is safe."""

from __future__ import annotations

import math

import pytest

from sea_control.core.types import SeaState
from sea_control.hardware.supervisor import Outcome, SafetySupervisor

MS = 1_000_000


def _supervisor() -> SafetySupervisor:
    return SafetySupervisor(
        torque_limit=60.0, deflection_limit=0.05, velocity_limit=0.9, watchdog_ns=19 * MS, speed_edge=1.0
    )


def _state(deflection: float = 0.0, omega_a: float = 0.0, omega_l: float = 0.0) -> SeaState:
    return SeaState(0.0, deflection, omega_a, 0.0, omega_l, 0.0, 0.0)


def test_zero_torque_while_not_enabled_or_latched_whatever_the_command() -> None:
    s = _supervisor()
    command = (30.0, 5, 1, 0)
    assert s.decide(False, command, MS, 5).torque == 0.0
    s.emergency_stop()
    d = s.decide(True, command, MS, 5)
    assert (d.torque, d.outcome) == (0.0, Outcome.OFF)
    assert s.clear() == "e-stop"
    s.latch_fault("deflection")
    assert s.decide(True, command, MS, 5).torque == 0.0 and s.latched


def test_the_watchdog_trips_once_per_outage_and_a_fresh_command_rearms_it() -> None:
    s = _supervisor()
    first = s.decide(True, None, 100 * MS, 0)
    assert (first.torque, first.outcome, first.tripped, first.age_ns) == (0.0, Outcome.STALE, True, None)
    assert not s.decide(True, None, 101 * MS, 0).tripped  # the same outage
    old = s.decide(True, (5.0, 1, 1, 80 * MS), 100 * MS, 1)  # answers a state 20 ms old: beyond 19 ms
    assert (old.torque, old.outcome, old.age_ns) == (0.0, Outcome.STALE, 20 * MS)
    fresh = s.decide(True, (5.0, 2, 2, 90 * MS), 100 * MS, 2)
    assert (fresh.torque, fresh.outcome) == (5.0, Outcome.ON_TIME) and not s.watchdog_tripped
    assert s.decide(True, None, 102 * MS, 3).tripped, "a new outage trips again"


def test_new_commands_are_on_time_or_late_and_a_repeat_is_counted_as_such() -> None:
    s = _supervisor()
    assert s.decide(True, (1.0, 10, 1, 0), MS, 10).outcome is Outcome.ON_TIME
    assert s.decide(True, (1.0, 10, 1, 0), MS, 11).outcome is Outcome.REPEATED
    assert s.decide(True, (2.0, 10, 2, 0), MS, 12).outcome is Outcome.LATE  # answers an older state


@pytest.mark.parametrize(
    "asked, applied", [(75.0, 60.0), (-1e9, -60.0), (math.nan, 0.0), (math.inf, 60.0), (59.9, 59.9)]
)
def test_the_clamp_holds_whatever_the_controller_asks(asked: float, applied: float) -> None:
    d = _supervisor().decide(True, (asked, 1, 1, 0), MS, 1)
    assert d.torque == applied and d.clamped == (asked != 59.9)


def test_a_tightened_limit_applies_at_the_next_decision() -> None:
    s = _supervisor()
    s.torque_limit = 10.0
    assert s.decide(True, (30.0, 1, 1, 0), MS, 1).torque == 10.0


@pytest.mark.parametrize(
    "state, why",
    [
        (_state(deflection=0.06), "spring deflection"),
        (_state(omega_a=-0.95), "speed"),
        (_state(omega_l=0.95), "speed"),
    ],
)
def test_a_state_beyond_a_limit_latches_a_fault_once_until_cleared(state: SeaState, why: str) -> None:
    s = _supervisor()
    assert s.check(_state(deflection=0.04)) is None and not s.latched
    reason = s.check(state)
    assert reason and why in reason and s.fault == reason
    assert s.check(state) is None, "latched once"
    assert s.clear() == f"nothing latched; fault '{reason}'" and not s.latched


def test_a_speed_reading_pinned_at_the_drives_range_edge_is_a_fault() -> None:
    reason = _supervisor().check(_state(omega_a=0.5), velocity_pinned=True)
    assert reason and "pinned at the drive's range edge +-1" in reason


def test_a_backend_fault_replaces_a_latched_fault_and_a_rearm_keeps_the_estop() -> None:
    s = SafetySupervisor(torque_limit=10.0, watchdog_ns=20_000_000)
    assert s.latch_fault("deflection beyond the limit") and not s.latch_fault("a second commander")
    s.latch_backend_fault("backend fault (DeviceTimeout): drive silent")
    assert s.fault == "backend fault (DeviceTimeout): drive silent"  # the backend's is what stopped
    s.emergency_stop()
    s.watchdog_tripped = True
    s.rearm()
    assert s.fault is None and not s.watchdog_tripped
    assert s.estop and s.decide(True, (5.0, 1, 1, 0), 1, 0).torque == 0.0  # the e-stop outlives a rearm
