"""Experiment: which wire effect walks the MRAC's B̂ on the CAN path with the fixed load.

Runs ``fixed_twin_d1`` of ``config/scenarios/robustness_mrac.yaml`` (the driver's CAN
path against the twin, 1 tick, fixed load, 10 N / 0.5 Hz sine) in variants::

    nice -n 10 .venv/bin/python bench/bench_torque_code.py                # 120 s each, ~2 min
    nice -n 10 .venv/bin/python bench/bench_torque_code.py --duration 600

- ``shipped``: the shipped block (dead zone with the 0.44 N torque code);
- ``no_code``: ``torque_resolution: 0`` (the dead zone from the sensors alone, as before);
- ``exact_torque``: as ``no_code``, but the twin applies the unquantised command (the
  backend's wanted torque, patched into the twin's latched command: possible only
  because both run in this process; no drive can do it);
- ``nearest``: as ``no_code``, each command rounded to the nearest code, no error feedback;
- ``truncated``: as ``no_code``, the reference encoder's truncation, no error feedback;
- ``dz<N>``: as ``no_code`` with ``dead_zone_sigmas: N``.

An experiment, not a test: it prints one JSON line per variant (B̂ min/end and at
seven instants, tracking RMS of the first and last 10 s, wall time).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from sea_control.core.scenario import load_scenarios
from sea_control.hardware.lockstep import simulate_scenario
from sea_control.hardware.mit_drive import MitDrive
from sea_control.hardware.mit_protocol import MitCommand
from sea_control.hardware.twin_mit import MitTwinDrive

SWEEP = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "robustness_mrac.yaml"
VARIANTS = ("shipped", "no_code", "exact_torque", "nearest", "truncated", "dz6.1")

_frame = MitDrive._command  # the drive adapter's torque command, in motor N m
_drive = MitTwinDrive._on_frame  # the twin drive's reception of a command frame
_wanted: dict[str, float] = {}


def _exact_frame(self: MitDrive, torque: float):  # type: ignore[no-untyped-def]
    _wanted["tau"] = torque  # motor N m, unquantised
    return _frame(self, torque)


def _exact_drive(self: MitTwinDrive, data: bytes) -> None:
    _drive(self, data)
    if len(data) == 8 and self.command.torque != 0.0 and "tau" in _wanted:
        self.command = MitCommand(0.0, 0.0, 0.0, 0.0, _wanted["tau"])


def _nearest_frame(self: MitDrive, torque: float):  # type: ignore[no-untyped-def]
    code = self.limits.step("torque")  # one code [motor N m]
    return _frame(self, torque + 0.5 * code if torque else torque)  # the encoder floors: +1/2 = nearest


def run(name: str, duration: float) -> dict:
    """One variant: patch what it needs, simulate, restore, summarise."""
    sc = load_scenarios(SWEEP, duration=duration)["robustness_mrac/fixed_twin_d1"]
    ctrl, can = dict(sc.controller_params), dict(sc.can)
    if name != "shipped":
        ctrl["torque_resolution"] = 0.0
    if name.startswith("dz"):
        ctrl["dead_zone_sigmas"] = float(name[2:])
    if name in ("exact_torque", "nearest", "truncated"):
        can["torque_error_feedback"] = False
    MitDrive._command = {"exact_torque": _exact_frame, "nearest": _nearest_frame}.get(name, _frame)
    MitTwinDrive._on_frame = _exact_drive if name == "exact_torque" else _drive
    try:
        t0 = time.perf_counter()
        r = simulate_scenario(dataclasses.replace(sc, controller_params=ctrl, can=can))
        wall = time.perf_counter() - t0
    finally:
        MitDrive._command, MitTwinDrive._on_frame = _frame, _drive
        _wanted.clear()
    b = r["ctrl.b_hat"]
    err = r["tau_l"] - r["tau_ld"]
    w = int(round(10.0 / sc.dt))
    return {
        "variant": name,
        "duration_s": duration,
        "wall_s": round(wall, 1),
        "b_min": round(float(b.min()), 2),
        "b_end": round(float(b[-1]), 2),
        "b_at": [round(float(b[int(i)]), 2) for i in np.linspace(0, len(b) - 1, 7)],
        "rms_first10_N": round(float(np.sqrt(np.mean(err[:w] ** 2))), 4),
        "rms_last10_N": round(float(np.sqrt(np.mean(err[-w:] ** 2))), 4),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--duration", type=float, default=120.0, help="simulated seconds per variant (default 120)"
    )
    ap.add_argument(
        "variants", nargs="*", default=list(VARIANTS), help=f"variants (default: {' '.join(VARIANTS)})"
    )
    args = ap.parse_args(argv)
    for name in args.variants:
        print(json.dumps(run(name, args.duration)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
