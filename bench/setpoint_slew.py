"""Sizes ``setpoint_rate_limit``: peak motor command, spring torque and actuator speed after setpoint steps.

Offline, in lockstep: the core controllers of a shipped config against its plant (fixed load),
the command applied 1 or 2 ticks late (the live loop answers the previous tick, sometimes the
one before) and clamped at ``limits.torque`` as the driver does. Steps 0 -> +limit and
-limit -> +limit of ``setpoint_limit``, with and without the slew limit.
Run: ``python bench/setpoint_slew.py [rate ...]`` (docs/controller_safety.md quotes its output).
"""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

from sea_control.core.controllers import TorqueController, make_controller
from sea_control.core.loads import FixedLoad
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.core.scenario import params_file_nodes
from sea_control.core.setpoint import SlewLimiter

CONFIG = Path(__file__).resolve().parent.parent / "config"
LINEAR = "sea_linear_mrac_ipc.yaml"
"""The linear test bed; ``linear/*.yaml`` are overrides layered on it."""


def load_setup(*files: str) -> dict:
    """Params files of ``config/`` layered as ``--params-file`` does, in one file's shape."""
    nodes = params_file_nodes(*(yaml.safe_load((CONFIG / f).read_text()) for f in files))
    return {f"/**/{node}": {"ros__parameters": params} for node, params in nodes.items()}


def loop_parts(
    cfg: dict, name: str, rate: float, start: float
) -> tuple[SeaPlant, float, TorqueController, SlewLimiter]:
    """The config's plant (fixed load, at rest), the driver's torque clamp, controller ``name`` and a
    ramp from ``start``."""
    drv, ctl = cfg["/**/sea_driver"]["ros__parameters"], cfg["/**/sea_torque_controller"]["ros__parameters"]
    p = drv["plant"]
    plant = SeaPlant(
        PlantParams(inertia=p["inertia"], damping=p["damping"], stiffness=p["stiffness"], torque_limit=1e9),
        FixedLoad(),
        1e-3,
        4,
    )
    plant.reset()
    return (
        plant,
        float(drv["limits"]["torque"]),
        make_controller(name, ctl.get(name, {}), 1e-3),
        SlewLimiter(rate or 1e12, start),
    )


def run(
    cfg: dict, name: str, rate: float, start: float, end: float, delay: int
) -> tuple[float, float, float, int]:
    """Peak |command|, |spring torque|, |actuator speed| and clamped ticks in the 1.5 s after the step."""
    plant, clamp, controller, slew = loop_parts(cfg, name, rate, start)
    queue = [0.0] * delay
    peaks = [0.0, 0.0, 0.0]
    clamped = 0
    for k in range(3000):
        s = plant.measure()
        u = controller.step(s, slew.update(start if k < 1500 else end, 1e-3))
        if k >= 1500:
            peaks = [max(peaks[0], abs(u)), max(peaks[1], abs(s.tau_l)), max(peaks[2], abs(s.omega_a))]
            clamped += abs(u) > clamp
        queue.append(max(-clamp, min(clamp, u)))
        plant.step(queue.pop(0))
    return peaks[0], peaks[1], peaks[2], clamped


def main(rates: list[float]) -> None:
    cases = [
        ((LINEAR,), "mrac"),
        ((LINEAR, "linear/dob.yaml"), "dob"),
        ((LINEAR, "linear/pi.yaml"), "pi"),
        (("sea_rotary_knee.yaml",), "pi"),
    ]
    print("config controller delay rate step: peak command / spring torque / actuator speed, clamped ticks")
    for files, name in cases:
        cfg = load_setup(*files)
        file = files[-1]
        limit = float(cfg["/**/sea_torque_controller"]["ros__parameters"]["setpoint_limit"])
        for delay in (1, 2):
            for rate in rates:
                for start in (0.0, -limit):
                    u, t, v, n = run(cfg, name, rate, start, limit, delay)
                    print(
                        f"{file} {name} {delay} {rate or 'off':>5} {start:+g}->{limit:+g}: "
                        f"{u:9.1f} / {t:7.1f} / {v:6.2f}, {n}"
                    )


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [0.0, 2000.0, 1000.0, 500.0])
