"""A loop stall during a whole-range setpoint ramp: the peak command afterwards, offline.

Usage::

    .venv/bin/python bench/setpoint_stall.py

The −40 → +40 N step of ``test_setpoint_steps_of_the_whole_limit_stay_off_the_clamp``, ramped at
500 N/s, command applied 2 ticks late, on the linear test bed with a fixed load. At ``at`` ms into
the ramp the loop stalls for ``stall`` ticks: the plant runs on under the torque last applied,
then the controller steps once per missed tick with the newest measurement (``adapt=False``), as
the node does after a gap shorter than its state timeout. Prints the peak |command| and the ticks
beyond the driver's clamp (docs/controller_safety.md).
"""

from __future__ import annotations

import yaml

from setpoint_slew import CONFIG, loop_parts

RATE = 500.0  # N/s, the shipped setpoint_rate_limit
DELAY = 2  # ticks


def run(cfg: dict, name: str, stall: int, at: int) -> tuple[float, int]:
    """Peak |command| and clamped ticks over the 1.5 s after the step, with a stall ``at`` ticks into it."""
    plant, clamp, controller, slew = loop_parts(cfg, name, RATE, -40.0)
    queue, held, peak, clamped, k = [0.0] * DELAY, 0.0, 0.0, 0, 0
    while k < 3000:
        target = -40.0 if k < 1500 else 40.0
        if stall and k == 1500 + at:
            for _ in range(stall):  # the loop stalls: the drive holds the torque last applied
                plant.step(held)
                k += 1
            s = plant.measure()
            for _ in range(stall):  # the node's catch-up steps with the newest measurement
                controller.step(s, slew.update(target, 1e-3), adapt=False)
        s = plant.measure()
        u = controller.step(s, slew.update(target, 1e-3))
        if k >= 1500:
            peak, clamped = max(peak, abs(u)), clamped + (abs(u) > clamp)
        queue.append(max(-clamp, min(clamp, u)))
        held = queue.pop(0)
        plant.step(held)
        k += 1
    return peak, clamped


def main() -> None:
    print("config controller stall: peak command [N] / clamped ticks, by the stall's start into the 160 ms ramp")
    for file, name in (("sea_linear_pi.yaml", "pi"), ("sea_linear_dob.yaml", "dob")):
        cfg = yaml.safe_load((CONFIG / file).read_text())
        for stall in (0, 5, 10, 15, 20):
            cells = "  ".join(f"{at:3d} ms: {pk:5.1f}/{n}" for at in (20, 60, 100, 140) for pk, n in [run(cfg, name, stall, at)])
            print(f"{file} {name} {stall:2d} ticks  {cells}")


if __name__ == "__main__":
    main()
