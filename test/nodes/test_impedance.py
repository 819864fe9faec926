"""The whole suite on the Table II baseline (cascaded PI + iPC, Z_d s = 2K, moved load).

With the iPC on, the observed physical energy E_P stays above its bound
(E_P(0) = 0, E_L = 1 mJ; allowed: -E_L) while the rendered impedance blends toward Z_d*; with
the iPC switched off live, the SEA renders Z_d s = 2K > K and E_P goes
negative: the interface is no longer passive.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import sea_msgs_py as contract
from sea_node_harness import TABLE2_BASELINE, wait_for

NODE = contract.IMPEDANCE_NODE
K = 1075.0
E_LOWER = 0.001  # e_lower of the linear test bed [J]
LOAD_PERIOD_SAMPLES = 1800  # joint_states in one 2-s period of the load's 0.5 Hz cosine, allowing 10 % loss


@pytest.fixture
def baseline(make_suite, probe):
    suite = make_suite(TABLE2_BASELINE)
    passivity = probe.record(contract.PASSIVITY_STATE)
    states = probe.record(contract.JOINT_STATES)
    yield suite, passivity, states
    passivity.close()
    states.close()


def energies(passivity, since: float) -> list[dict[str, float]]:
    return [contract.msg_to_internals(m) for m in passivity.since(since)]


def rendered_stiffness(samples) -> float:
    """Slope of −F_L against x_L (Sec. IV-C: Zs = −F_L/x_L), least squares."""
    x = np.array([m.position[1] for m in samples])
    f = np.array([m.effort[1] for m in samples])
    return float(np.polyfit(x, -f, 1)[0])


def out_of_the_loop(probe, stale_before: int) -> str:
    """Why the iPC was not in control since activation ("" if it was): the motor zeroed by the
    driver's watchdog (beyond the one trip at activation, before the first answer), or the
    controller rendering a setpoint older than its ``setpoint_timeout``."""
    now = time.monotonic()
    trips = int(probe.diag("sea_driver: commands", after=now)["watchdog_trips"])
    stale = int(probe.diag("sea_torque_controller", after=now)["stale_setpoint_samples"]) - stale_before
    why = [f"{trips - 1} watchdog trips"] if trips > 1 else []
    return ", ".join(why + ([f"{stale} samples with a stale setpoint"] if stale > 0 else []))


def test_ipc_keeps_energy_above_bound_and_off_does_not(make_suite, probe) -> None:
    """E_P(0) = 0 and the iPC renders Z_d* below E_L = 1 mJ; the live loop's delays let E_P dip a
    little below 0 (-0.6 mJ seen on a loaded machine), never below -E_L, while the iPC is in control.

    When it is not (a stall on a loaded machine: the driver's watchdog zeroed the motor, or the
    controller held a setpoint beyond its timeout), the held force does work against the moving
    load that no impedance law can see: one gate run saw -2.7 mJ with a watchdog trip, and an
    offline 200 ms blind spell gives -3 mJ (docs/controller_safety.md). Such a run does not
    test the claim: it is reported and the suite started afresh, up to three times; a run in
    which the iPC was in control and E_P fell below -E_L fails at once.
    """
    skipped = []
    for _ in range(3):
        suite = make_suite(TABLE2_BASELINE)
        passivity = probe.record(contract.PASSIVITY_STATE)
        states = probe.record(contract.JOINT_STATES)
        stale_before = int(
            probe.diag("sea_torque_controller", after=time.monotonic())["stale_setpoint_samples"]
        )
        start = time.monotonic()
        wait_for(
            lambda: len(passivity.since(start)) > 400, 20.0, "4 s of passivity_state"
        )  # 2 load periods at 100 Hz
        on = energies(passivity, start)
        lowest = min(e["energy"] for e in on)
        if lowest >= -E_LOWER:
            break
        why = out_of_the_loop(probe, stale_before)
        assert why, f"with the iPC on and in control, E_P must stay above -E_L: {lowest * 1e3:.2f} mJ"
        skipped.append(f"E_P {lowest * 1e3:.2f} mJ with {why}")
        passivity.close()
        states.close()
        suite.stop()
    else:
        raise AssertionError(f"the iPC was out of the loop in every run: {'; '.join(skipped)}")
    assert all(107.5 - 1e-6 <= e["stiffness_rendered"] <= 2150.0 + 1e-6 for e in on)
    assert max(e["f"] for e in on) > 0.5, "the iPC should be blending toward Z_d* on this run"

    [result] = probe.set_params(NODE, {"ipc_enabled": False})
    assert result.successful, result.reason
    # Samples are told apart by their stamp (taken by the driver): one stamped after the change
    # returned was computed with the iPC off, however late this probe receives it.
    off_ns = time.time_ns()

    def off() -> list[dict[str, float]]:
        return [contract.msg_to_internals(m) for m in passivity.stamped_after(off_ns)]

    # E_P swings by ~60 mJ within each load period (spring energy) and drifts down by about
    # 2 mJ per period (measured): the active 2K rendering generates energy. Wait for the drift
    # to take E_P below -2 E_L; with the iPC on, E_P never gets there (checked above).
    wait_for(
        lambda: min((e["energy"] for e in off()), default=0.0) < -2 * E_LOWER,
        40.0,
        "E_P < -2 E_L: Z_d s = 2K > K without the iPC must lose passivity",
    )
    assert all(e["f"] == 0.0 and e["stiffness_rendered"] == 2150.0 for e in off()), "iPC off renders Z_d"
    # The drift can cross the bound within a fraction of a second (when E_P sat near -E_L): fit
    # the rendered stiffness over a whole load period (2 s at 1 kHz) of Z_d, however long that takes.
    window = wait_for(
        lambda: (lambda ms: ms if len(ms) >= LOAD_PERIOD_SAMPLES else None)(states.stamped_after(off_ns)),
        30.0,
        f"{LOAD_PERIOD_SAMPLES} joint_states with the iPC off",
    )
    assert rendered_stiffness(window) == pytest.approx(2 * K, rel=0.15)
    assert probe.diag("sea_driver: safety", after=time.monotonic())["level"] == 0
    [result] = probe.set_params(NODE, {"ipc_enabled": True})
    assert result.successful
    passivity.close()
    states.close()


def test_impedance_parameter_changes(baseline, probe) -> None:
    _, passivity, _ = baseline
    names = ["e_lower", "e_upper", "stiffness"]
    before = probe.get_params(NODE, names)
    [result] = probe.set_params(NODE, {"e_lower": 0.06})  # E_L >= E_U = 0.05
    assert not result.successful and "E_L" in result.reason, result.reason
    [result] = probe.set_params(NODE, {"stiffness": -5.0})
    assert not result.successful and "range" in result.reason.lower(), result.reason
    [result] = probe.set_params(NODE, {"reference.type": "square"})
    assert not result.successful and "unknown signal" in result.reason, result.reason
    assert probe.get_params(NODE, names) == before
    # A valid change is observable in passivity_state at once.
    results = probe.set_params(NODE, {"stiffness_star": 300.0, "ipc_enabled": False, "stiffness": 900.0})
    assert all(r.successful for r in results), [r.reason for r in results]
    at = time.monotonic() + 0.05
    wait_for(
        lambda: any(e["stiffness_rendered"] == 900.0 for e in energies(passivity, at)),
        5.0,
        "rendered stiffness 900",
    )
    diag = probe.diag("sea_impedance", after=time.monotonic())
    # The out-of-range value is refused by rclpy's descriptor check before the node sees it.
    assert int(diag["rejected_changes"]) >= 2 and "signal" in diag["last_rejected_change"]
