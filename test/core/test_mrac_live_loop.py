"""MRAC on the live loop's irregular sampling: estimates survive a state gap, catch-up steps do not adapt."""

import math

import pytest

from sea_control.core.controllers import make_controller
from sea_control.core.types import SeaState

K = 1075.0


def _state(th_a: float, om_a: float, th_l: float = 0.0) -> SeaState:
    return SeaState(0.0, th_a, om_a, th_l, 0.0, 0.0, K * (th_a - th_l))


def _adapted(robust: str):
    """An MRAC whose estimates have moved away from the initial ones (0.5 s of a 10 N, 2 Hz sine)."""
    c = make_controller("mrac", {"robust": robust, "command_delay": 1, "leakage": 0.0})
    for k in range(500):
        t = k * 1e-3
        c.step(
            _state(0.004 * math.sin(12.0 * t), 0.05 * math.cos(12.0 * t)), 10.0 * math.sin(4 * math.pi * t)
        )
    assert c.phi != list(c._phi0)
    return c


@pytest.mark.parametrize("robust", ["none", "sigma"])
def test_estimates_survive_a_state_gap(robust: str) -> None:
    """continue_from (the node's re-alignment after a gap) keeps φ̂ and aligns the model to the measurement."""
    c = _adapted(robust)
    phi = list(c.phi)
    s = _state(0.003, 0.02, 0.001)
    c.continue_from(0.0, s)
    assert c.phi == phi
    assert (c.model.position, c.model.velocity) == (0.003, 0.02)


@pytest.mark.parametrize("robust", ["none", "sigma"])
def test_no_adaptation_while_the_command_decays_from_the_torque_applied_in_a_gap(robust: str) -> None:
    """After a gap the command is w·φ (Eq. 7) plus a bumpless offset from the applied torque: its errors
    answer the offset, not φ̂, so Eq. (17) stays frozen until the offset has decayed (5 × 50 ms)."""
    c = _adapted(robust)
    phi = list(c.phi)
    c.continue_from(0.0, _state(0.003, 0.02))  # the driver applied 0 (watchdog); the law asks ~5 N
    for k in range(250):
        c.step(_state(0.003 + 1e-5 * k, 0.03), 5.0)  # errors the law would adapt on
    assert c.phi == phi
    for _ in range(10):
        c.step(_state(0.0036, 0.05), 5.0)
    assert c.phi != phi  # and adaptation resumes


def test_a_fresh_controller_takes_over_from_its_initial_estimates() -> None:
    c = make_controller("mrac")
    c.continue_from(2.0, _state(0.003, 0.02))
    assert c.phi == list(c._phi0) and c.estimates()[:3] == pytest.approx((0.5, 10.0, K))


def test_non_finite_estimates_fall_back_to_the_initial_ones_on_alignment() -> None:
    c = _adapted("sigma")
    c.phi[1] = math.nan
    c.continue_from(0.0, _state(0.0, 0.0))
    assert c.phi == list(c._phi0)


@pytest.mark.parametrize("robust", ["none", "sigma", "e_mod"])
def test_repeated_measurements_in_catch_up_steps_do_not_adapt(robust: str) -> None:
    """The node steps the law once per missed tick with the newest measurement: only the model advances."""
    c = _adapted(robust)
    phi = list(c.phi)
    model = (c.model.position, c.model.velocity)
    s = _state(0.0036, 0.05)
    for _ in range(3):
        c.step(s, 5.0, adapt=False)
    assert c.phi == phi
    assert (c.model.position, c.model.velocity) != model


def test_catch_up_matches_the_paper_law_adapting_once() -> None:
    """robust none: k catch-up steps then one real step = one Eq. (17) update with the advanced model."""
    a, b = _adapted("none"), _adapted("none")
    s = _state(0.0036, 0.05)
    for _ in range(3):
        a.step(s, 5.0, adapt=False)
        b.model.advance(5.0 / K)  # θA,d = τL,d / K + θL, θL = 0
    a.step(s, 5.0)
    b.step(s, 5.0)
    assert a.phi == pytest.approx(b.phi, rel=1e-12, abs=1e-12)


def test_delay_aligned_history_restarts_after_catch_up_steps() -> None:
    """robust: the errors that answer missed ticks answer a held command, so Eq. (17) is frozen for the
    settling time of the error dynamics after a catch-up (80 samples at 10 Hz, ζ = 1), and then the
    d+1 real samples the history needs do not adapt (their regressor w[k−d−1] is unknown), the next
    does."""
    c = make_controller(
        "mrac", {"robust": "sigma", "command_delay": 2, "leakage": 0.0, "dead_zone_sigmas": 0.0}
    )
    s = _state(0.004, 0.05)
    for _ in range(10):
        c.step(s, 5.0)
    c.step(s, 5.0, adapt=False)
    phi = list(c.phi)
    assert c._catch_up_freeze == 80
    for _ in range(80 + 3):  # frozen, then d + 1 = 3
        c.step(s, 5.0)
    assert c.phi == phi
    c.step(s, 5.0)
    assert c.phi != phi
