"""MRAC under driver-loop overruns: catch-up steps must not walk B̂ to its bound (bench_tick_loss.py)."""

import random
from pathlib import Path

import yaml

from sea_control.core.controllers import make_controller
from sea_control.core.impedance import ImpedanceController
from sea_control.core.scenario import scenario_from_mapping, scenario_from_params_file
from sea_control.core.setpoint import SlewLimiter
from sea_control.core.simulator import build_plant

CONFIG = Path(__file__).resolve().parents[2] / "config" / "sea_linear_mrac_ipc.yaml"


def _b_hat_after_overruns(
    freeze: int | None,
    wall: bool = False,
    robust: str | None = None,
    seconds: float = 10.0,
    rate: float = 150.0,
) -> float:
    """The live default config on the core plant; ``rate`` overruns per second skip one tick each.

    The stamps advance two periods, so the node steps one catch-up (``adapt=False``) before the sample,
    as ``_on_state`` does. The plant advances one period per tick that runs (a lockstep twin), or, with
    ``wall``, two, the skipped one under the held torque (hardware; the node's twin and plant backend).
    """
    spec = scenario_from_params_file(yaml.safe_load(CONFIG.read_text()), "overruns", seconds)
    if robust is not None:
        spec["controller"] = {**spec["controller"], "robust": robust}
    sc = scenario_from_mapping({**spec, "backend": "plant"}, "overruns")
    plant = build_plant(sc)
    plant.tabulate_load(seconds + 1.0)
    ctrl = make_controller(sc.controller_name, sc.controller_params, sc.dt)
    if freeze is not None:
        ctrl._catch_up_freeze = freeze
    assert sc.impedance is not None
    imp = ImpedanceController(sc.impedance, sc.dt)
    slew = SlewLimiter(sc.setpoint_rate_limit)
    rng = random.Random(1)
    u = 0.0
    for _ in range(int(round(seconds / sc.dt))):
        overrun = rng.random() < rate * sc.dt
        if overrun and wall:
            plant.step(u)  # the skipped period: the drive holds the last torque
        s = plant.measure()
        plant.step(u)  # the previous tick's answer, on time
        target = imp.step(s)
        if overrun:
            ctrl.step(s, slew.update(target, sc.dt), adapt=False)
        u = ctrl.step(s, slew.update(target, sc.dt))
    return float(ctrl.estimates()[1])


def test_catch_up_steps_after_overruns_do_not_walk_the_damping_estimate_down() -> None:
    """15 % of ticks skipped (the stolen-CPU live runs: 770-875 Hz): without the freeze after a catch-up
    B̂ falls from 10 to ~2.3 in 10 s (−50 within 60 s on the twin); with it, it stays at 10."""
    assert _b_hat_after_overruns(0) < 5.0
    assert abs(_b_hat_after_overruns(None) - 10.0) < 1.0


def test_on_a_plant_that_keeps_wall_time_overruns_do_not_walk_the_estimate_even_unfrozen() -> None:
    """The drift above is the lockstep plant's: hardware moves on through an overrun, and so do the
    driver node's twin and plant backend (hardware/wall_periods.py). There the paper's Eq. (17)
    (``robust: none``) and the robust law without its freeze both keep B̂ near the plant's 10."""
    assert abs(_b_hat_after_overruns(0, wall=True) - 10.0) < 1.0
    assert abs(_b_hat_after_overruns(None, wall=True, robust="none") - 10.0) < 2.0
    assert _b_hat_after_overruns(None, wall=False, robust="none") < -20.0  # lockstep, for contrast
