"""Holding a law while the driver applies its own torque: no wind-up, bumpless resume.

The loop emulates the live suite's: the driver applies zero torque for 1 s
(inactive or e-stopped) while the setpoint stays at 10 N, then applies the
controller's commands again.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

from sea_control.core.controllers import SubstitutionDetector, make_controller
from sea_control.core.plant import PlantParams, SeaPlant

TABLE1 = PlantParams(inertia=0.5, damping=10.0, stiffness=1075.0, torque_limit=100.0)
SETPOINT = 10.0
HOLD = range(1000, 2000)  # ticks during which the driver applies zero torque


def run(name: str, hold: bool, delay: int = 0) -> tuple[np.ndarray, list[np.ndarray]]:
    """(applied torque, spring torque) per tick, and MRAC's φ at the hold's start and end.

    ``delay``: extra ticks between a command and the tick that applies it (loop, bus).
    """
    controller = make_controller(name)
    plant = SeaPlant(TABLE1, None, 1e-3, 4)
    detector = SubstitutionDetector()
    queue = collections.deque([0.0] * delay)
    command, log, phis = 0.0, [], []
    for k in range(3000):
        queue.append(command)
        due = queue.popleft()
        plant.step(0.0 if k in HOLD else due)
        state = plant.measure()
        held = hold and detector.substituted(state.tau_a)
        if held:
            controller.hold(state.tau_a, state)
        command = controller.step(state, SETPOINT)
        detector.sent(command)
        log.append((state.tau_a, state.tau_l))
        if k in (HOLD.start - 1, HOLD.stop - 1) and name == "mrac":
            phis.append(np.array(controller.phi))
    return np.array(log), phis


@pytest.mark.parametrize("name", ["pi", "dob", "mrac"])
def test_resume_after_a_zero_torque_hold_is_bumpless(name: str) -> None:
    log, _ = run(name, hold=True)
    assert log[HOLD.start - 1, 1] == pytest.approx(SETPOINT, rel=0.01), "tracking before the hold"
    after = log[HOLD.stop : HOLD.stop + 100]
    assert np.abs(after[:, 0]).max() < 3 * SETPOINT, "the first 100 ms after resuming must not step"
    assert abs(log[HOLD.stop, 0]) < 0.5 * SETPOINT, "the first applied command continues from zero"


@pytest.mark.parametrize("name", ["pi", "dob"])
def test_without_hold_the_integrators_wind_up(name: str) -> None:
    """What the hold prevents: the wound-up command applies as a step to the torque limit."""
    log, _ = run(name, hold=False)
    assert np.abs(log[HOLD.stop : HOLD.stop + 100, 0]).max() >= 0.99 * TABLE1.torque_limit


def test_mrac_keeps_its_estimates_through_a_hold() -> None:
    _, (before, end) = run("mrac", hold=True)
    assert np.array_equal(before, end), "Eq. (17) must not adapt to a torque that was not applied"
    _, (before, end) = run("mrac", hold=False)
    assert np.abs(end - before).max() > 0.2 * np.abs(before).max(), "without the hold the estimates drift"


def test_detector_matches_recent_commands_only() -> None:
    d = SubstitutionDetector(depth=3)
    assert not d.substituted(5.0), "nothing sent yet: no evidence"
    for c in (1.0, 2.0, 3.0, 4.0):
        d.sent(c)
    assert not d.substituted(2.0) and not d.substituted(4.0 + 1e-9)
    assert d.substituted(1.0), "older than depth"
    assert d.substituted(0.0) and d.substituted(60.0)
    assert not d.substituted(float("nan")), "a non-finite measurement is no evidence"
    d.clear()
    assert not d.substituted(0.0)
    with pytest.raises(ValueError):
        SubstitutionDetector(depth=0)


@pytest.mark.parametrize("delay", [1, 2, 3])
@pytest.mark.parametrize("name", ["pi", "dob", "mrac"])
def test_a_delayed_loop_leaves_the_hold_and_tracks_again(name: str, delay: int) -> None:
    """With commands applied 1-3 ticks late, the first delayed command ends the hold."""
    log, _ = run(name, hold=True, delay=delay)
    # MRAC's own transient from rest reaches 35 N at 3 ticks; without the hold, 84 N and more.
    assert np.abs(log[HOLD.stop : HOLD.stop + 100, 0]).max() < 0.5 * TABLE1.torque_limit
    assert log[-1, 1] == pytest.approx(SETPOINT, rel=0.1), "tracking 1 s after resuming"
