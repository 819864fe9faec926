"""A loop stall during a whole-range setpoint ramp: the peak command afterwards, offline.

Usage::

    .venv/bin/python bench/setpoint_stall.py          # peaks by stall length and start, delay 2
    .venv/bin/python bench/setpoint_stall.py --scan   # worst peak per delay and stall length

The −40 → +40 N step of ``test_setpoint_steps_of_the_whole_limit_stay_off_the_clamp``, ramped at
500 N/s, command applied 2 ticks late, on the linear test bed with a fixed load. At ``at`` ms into
the ramp the loop stalls for ``stall`` ticks: the plant runs on under the torque last applied,
then the controller steps once per missed tick with the newest measurement (``adapt=False``), as
the node does after a gap shorter than its state timeout. Prints the peak |command| and the ticks
beyond the driver's clamp (docs/controller_safety.md). ``--scan`` takes, for each command delay
(1-3 ticks) and stall length, the worst peak over stall starts every 2 ms through the first 400 ms
after the step (the 160 ms ramp and the settling after it): the table of "A loop stall in a ramp".
"""

from __future__ import annotations

import sys


from setpoint_slew import LINEAR, load_setup, loop_parts

RATE = 500.0  # N/s, the shipped setpoint_rate_limit
DELAY = 2  # ticks


def run(
    cfg: dict, name: str, stall: int, at: int, rate: float = RATE, delay: int = DELAY
) -> tuple[float, int]:
    """Peak |command| and clamped ticks over the 1.5 s after the step, with a stall ``at`` ticks into it."""
    plant, clamp, controller, slew = loop_parts(cfg, name, rate, -40.0)
    queue, held, peak, clamped, k = [0.0] * delay, 0.0, 0.0, 0, 0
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
    print(
        "config controller stall: peak command [N] / clamped ticks, by the stall's start into the 160 ms ramp"
    )
    for file, name in (("linear/pi.yaml", "pi"), ("linear/dob.yaml", "dob")):
        cfg = load_setup(LINEAR, file)
        for stall in (0, 5, 10, 15, 20):
            cells = "  ".join(
                f"{at:3d} ms: {pk:5.1f}/{n}"
                for at in (20, 60, 100, 140)
                for pk, n in [run(cfg, name, stall, at)]
            )
            print(f"{file} {name} {stall:2d} ticks  {cells}")


def scan() -> None:
    stalls = (1, 2, 3, 4, 5, 6, 8, 10, 15, 20)
    print("worst peak |command| [N] over stall starts 0-398 ms (every 2 ms), by stall length [ticks]")
    print("config controller delay  " + "  ".join(f"{n:>5d}" for n in stalls))
    for file, name in (
        ("linear/pi.yaml", "pi"),
        ("linear/dob.yaml", "dob"),
        (LINEAR, "mrac"),
    ):
        cfg = load_setup(LINEAR, file)
        for delay in (1, 2, 3):
            worst = [
                max(run(cfg, name, stall, at, RATE, delay)[0] for at in range(0, 400, 2)) for stall in stalls
            ]
            print(f"{file} {name} {delay}  " + "  ".join(f"{w:5.1f}" for w in worst), flush=True)


if __name__ == "__main__":
    scan() if "--scan" in sys.argv[1:] else main()
