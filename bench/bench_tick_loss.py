"""Lost answers and loop stalls of the live loop, offline and deterministic: the MRAC's B̂ under tick loss.

The live suite on a host whose hypervisor stole 25-44 % of a core applied an answer to the previous
tick on only 74-84 % of ticks, and the MRAC's B̂ went to its bound −50 N s/m (plant: +10). This runs
the default live config (``config/sea_linear_mrac_ipc.yaml``: MRAC + iPC, moving load, 1 kHz) in
lockstep, on the core plant or through the driver's CAN path against the twin, with the loss the live
loop has, modelled as the driver and the controller node handle it:

- driver (``sea_control/nodes/driver.py`` ``_tick``, ``hardware/supervisor.py`` ``decide``): each
  tick applies the newest command that has arrived since the previous tick (ON_TIME or LATE); none new:
  the previous command again (REPEATED); the newest answers a state older than the watchdog
  (20 ms minus one period on a CAN backend): zero (STALE). The sample's ``tau_a`` is the torque of
  the previous tick (``can_backend.py``);
- controller node (``nodes/torque_controller.py`` ``_on_state``): it sees a state or not; on one it
  counts the ticks since the previous one it saw: more than ``state_timeout`` (20 ms) is a gap
  (``continue_from`` the applied torque), else the missed ticks are stepped with ``adapt=False`` on
  this measurement; an applied torque that matches none of the last 8 commands sent
  (``SubstitutionDetector``) is a hold. Its answer to state k arrives before tick k+1, or, late,
  before tick k+2.

Loss patterns (seeded, so every run is the same): ``late`` p: each answer is late by one tick with
probability p (the driver repeats the previous command, then applies the late one); ``skip`` p: the
controller misses each state with probability p (no answer: REPEATED; the next state it sees is
caught up); ``stall`` r L: r stalls per second of L ticks (``a-b``: uniform) during which the
controller sees nothing; ``overrun`` r L: r driver-loop overruns per second, each skipping L ticks
(``DeadlineLoop``: no catch-up). Through an overrun the plant and the twin keep wall time, as the driver
node's do (``hardware/wall_periods.py``): they step the L skipped periods under the held torque, and the
node, counting ticks from the stamps, steps L catch-up steps. ``--lockstep`` gives the simulated SEA of
before, which advanced one period per tick that ran, so its time fell behind the stamps and the node
stepped catch-up steps the plant never had. Run from the repository root::

    .venv/bin/python bench/bench_tick_loss.py                       # every variant, 60 s, plant
    .venv/bin/python bench/bench_tick_loss.py --backend twin --only stall10_2-30
    .venv/bin/python bench/bench_tick_loss.py --backend twin --only live --freeze 0   # before the fix
    .venv/bin/python bench/bench_tick_loss.py --only overrun50_1 --set robust=none
    .venv/bin/python bench/bench_tick_loss.py --only overrun30_1-5 --lockstep --freeze 0

One JSON line per variant: the loss counts, B̂ (Ĵ, K̂) every 5 s, when B̂ first reached its bound,
the rms tracking error of the last 10 s relative to the rms desired torque, and the B̂ change of
the adapting samples by samples since the last catch-up. Deterministic on the core plant; through
the twin too, unless the host delays one exchange beyond the twin drive's wall-clock CAN timeout
(25 ms: ``can.twin_can_timeouts`` > 0; run one variant at a time on a loaded host).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sea_control.core.controllers import make_controller
from sea_control.core.controllers.hold import SubstitutionDetector
from sea_control.core.impedance import ImpedanceController
from sea_control.core.scenario import Scenario, scenario_from_mapping, scenario_from_params_file
from sea_control.core.setpoint import SlewLimiter
from sea_control.core.simulator import build_plant
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.lockstep import twin_config
from sea_control.hardware.twin import SeaTwin
from sea_control.hardware.wall_periods import WallPeriods

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "sea_linear_mrac_ipc.yaml"
WATCHDOG_TICKS = 19  # 20 ms watchdog less one period (CAN backends), in 1 ms ticks
STATE_TIMEOUT_TICKS = 20  # the controller's state_timeout 20 ms

_N = (0, 0)
#: name -> (late p, skip p, controller stalls per second, their length range [ticks],
#: driver overruns per second, the ticks each skips)
VARIANTS: dict[str, tuple[float, float, float, tuple[int, int], float, tuple[int, int]]] = {
    "none": (0.0, 0.0, 0.0, _N, 0.0, _N),
    "late0.05": (0.05, 0.0, 0.0, _N, 0.0, _N),
    "late0.1": (0.1, 0.0, 0.0, _N, 0.0, _N),
    "late0.2": (0.2, 0.0, 0.0, _N, 0.0, _N),
    "skip0.05": (0.0, 0.05, 0.0, _N, 0.0, _N),
    "skip0.1": (0.0, 0.1, 0.0, _N, 0.0, _N),
    "skip0.2": (0.0, 0.2, 0.0, _N, 0.0, _N),
    "stall2_2-30": (0.0, 0.0, 2.0, (2, 30), 0.0, _N),
    "stall10_2-30": (0.0, 0.0, 10.0, (2, 30), 0.0, _N),
    "stall10_2-15": (0.0, 0.0, 10.0, (2, 15), 0.0, _N),
    "stall10_21-30": (0.0, 0.0, 10.0, (21, 30), 0.0, _N),
    "overrun10_1": (0.0, 0.0, 0.0, _N, 10.0, (1, 1)),
    "overrun50_1": (0.0, 0.0, 0.0, _N, 50.0, (1, 1)),
    "overrun100_1": (0.0, 0.0, 0.0, _N, 100.0, (1, 1)),
    "overrun150_1": (0.0, 0.0, 0.0, _N, 150.0, (1, 1)),
    "overrun200_1": (0.0, 0.0, 0.0, _N, 200.0, (1, 1)),
    "overrun250_1": (0.0, 0.0, 0.0, _N, 250.0, (1, 1)),
    "overrun10_1-5": (0.0, 0.0, 0.0, _N, 10.0, (1, 5)),
    "overrun20_1-5": (0.0, 0.0, 0.0, _N, 20.0, (1, 5)),
    "overrun30_1-5": (0.0, 0.0, 0.0, _N, 30.0, (1, 5)),
    "overrun50_1-5": (0.0, 0.0, 0.0, _N, 50.0, (1, 5)),
    "overrun70_1-5": (0.0, 0.0, 0.0, _N, 70.0, (1, 5)),
    "overrun10_2-30": (0.0, 0.0, 0.0, _N, 10.0, (2, 30)),
    # the stolen-CPU runs: ~20 % of ticks without a fresh answer, the loop at ~830 Hz
    "live": (0.1, 0.05, 5.0, (2, 30), 60.0, (1, 5)),
}


def scenario(backend: str, duration: float, controller: dict[str, Any]) -> Scenario:
    spec = scenario_from_params_file(yaml.safe_load(CONFIG.read_text()), "tick_loss", duration)
    spec["backend"] = backend
    spec["controller"] = {**spec["controller"], **controller}
    return scenario_from_mapping(spec, "tick_loss")


def run(
    sc: Scenario,
    late: float,
    skip: float,
    stall_rate: float,
    stall_len: tuple[int, int],
    overrun_rate: float,
    overrun_len: tuple[int, int],
    seed: int,
    freeze: int | None = None,
    lockstep: bool = False,
) -> dict[str, Any]:
    rng = random.Random(seed)
    plant = build_plant(sc)
    plant.tabulate_load(sc.duration + 2 * sc.dt)
    ctrl = make_controller(sc.controller_name, sc.controller_params, sc.dt)
    if freeze is not None:  # 0: the law before the catch-up freeze (docs/mrac_robustness.md)
        ctrl._catch_up_freeze = freeze  # type: ignore[attr-defined]
    assert sc.impedance is not None
    imp = ImpedanceController(sc.impedance, sc.dt)
    slew = SlewLimiter(sc.setpoint_rate_limit)
    applied = SubstitutionDetector()
    n = int(round(sc.duration / sc.dt))
    stall_p, overrun_p = stall_rate * sc.dt, overrun_rate * sc.dt
    # Wall clock of each driver tick [periods]: an overrun skips ticks (DeadlineLoop: no catch-up), so
    # the stamps run ahead while the plant (and twin) advances one period per tick.
    wall: list[int] = []
    # Commands in flight: (arrival tick, seq, tau, tick of the state it answers); the driver's newest.
    inflight: deque[tuple[int, int, float, int]] = deque()
    newest: tuple[int, float, int] | None = None  # (seq, tau, state tick) of the newest arrived command
    applied_seq, seq, tau, last_seen = 0, 0, 0.0, -1
    stall_until = -1
    count = dict(on_time=0, late=0, repeated=0, stale=0, missed=0, gaps=0, holds=0, stalls=0, skipped_ticks=0)
    b_trace: list[list[float]] = []
    bound_t: float | None = None
    err2, ref2, b_min = 0.0, 0.0, float(sc.controller_params.get("b_min", -50.0))
    # B̂ change of the adapting samples by ticks since the last catch-up (missed ticks stepped) or hold.
    ages = (5, 20, 50, 100, 250)
    d_b = [0.0] * (len(ages) + 1)
    since = 10**9

    clock = [0.0]  # the simulated wall clock [s] the plant and the twin keep (unless lockstep)

    def loop(exchange: Any) -> None:
        nonlocal newest, applied_seq, seq, tau, last_seen, stall_until, bound_t, err2, ref2, since
        holds0 = 0
        for k in range(n):
            now = wall[-1] + 1 if wall else 0
            if overrun_p > 0 and rng.random() < overrun_p:
                skipped = rng.randint(*overrun_len)
                now += skipped
                count["skipped_ticks"] += skipped
            wall.append(now)
            clock[0] = now * sc.dt
            while inflight and inflight[0][0] <= k:  # the driver takes the newest command arrived
                _, sq, u, j = inflight.popleft()
                if newest is None or sq > newest[0]:
                    newest = (sq, u, j)
            if newest is None or now - wall[newest[2]] > WATCHDOG_TICKS:
                tau = 0.0
                count["stale"] += 1
            elif newest[0] != applied_seq:
                applied_seq, tau = newest[0], newest[1]
                count["on_time" if newest[2] == k - 1 else "late"] += 1
            else:
                count["repeated"] += 1  # tau: the previous tick's again
            s = exchange(tau)
            tau_ld_imp = imp.step(s)  # the impedance node answers every state
            if k >= stall_until and stall_p > 0 and rng.random() < stall_p:
                stall_until = k + rng.randint(*stall_len)
                count["stalls"] += 1
            if k < stall_until or (skip > 0 and rng.random() < skip):
                continue  # the controller does not see this state
            elapsed = now - wall[last_seen] if last_seen >= 0 else 0  # stamps: wall time
            gap = elapsed > STATE_TIMEOUT_TICKS
            last_seen = k
            missed = 0 if gap else max(0, elapsed - 1)
            if gap:
                count["gaps"] += 1
                applied.clear()
                ctrl.continue_from(s.tau_a, s)
            if not gap and applied.substituted(s.tau_a):
                ctrl.hold(s.tau_a, s)
                count["holds"] += 1
                missed = 0
            count["missed"] += missed
            for _ in range(missed):
                ctrl.step(s, slew.update(tau_ld_imp, sc.dt), adapt=False)
            since = 0 if missed or gap or count["holds"] != holds0 else since + 1
            holds0 = count["holds"]
            b0 = ctrl.estimates()[1]  # type: ignore[attr-defined]
            u = ctrl.step(s, slew.update(tau_ld_imp, sc.dt))
            applied.sent(u)
            seq += 1
            inflight.append((k + (2 if late > 0 and rng.random() < late else 1), seq, u, k))
            j_hat, b_hat, k_hat = ctrl.estimates()[:3]  # type: ignore[attr-defined]
            d_b[sum(since >= a for a in ages)] += b_hat - b0
            if bound_t is None and b_hat <= b_min + 1e-9:
                bound_t = k * sc.dt
            if k % 5000 == 0 or k == n - 1:
                b_trace.append([round(k * sc.dt, 1), round(b_hat, 2), round(j_hat, 3), round(k_hat, 0)])
            if k * sc.dt >= sc.duration - 10.0:
                err2 += (s.tau_l - tau_ld_imp) ** 2
                ref2 += tau_ld_imp**2

    health: dict[str, Any] = {}
    wall_clock = None if lockstep else (lambda: clock[0])
    if sc.backend == "plant":
        periods = WallPeriods(sc.dt, wall_clock)
        held = [0.0]

        def plant_exchange(u: float) -> Any:
            for _ in range(periods.due() - 1):  # the periods the driver skipped, under the held torque
                plant.step(held[0])
            s = plant.measure()  # sampled before this tick's command acts, as on the CAN path
            plant.step(u)
            held[0] = u
            return s

        loop(plant_exchange)
    else:
        config = twin_config(sc.can, sc.plant.stiffness, 1.0 / sc.dt)
        twin = SeaTwin(
            plant, config, None, config.drive_can_timeout_s, synchronous=True, clock=wall_clock
        ).start()
        backend = CanBackend(config)  # as lockstep.twin_backend, keeping the twin for its counts
        try:
            backend.open()
            backend.enable()
            loop(backend.exchange)
            health = {k: v for k, v in backend.health().items() if k.startswith(("lost.", "late.")) and v}
            # The twin drive's CAN watchdog runs on wall time: a host that delays an exchange > 25 ms
            # zeroes the torque, so only then does a twin run depend on the host.
            health["twin_can_timeouts"] = twin.counts["can_timeouts"]
        finally:
            backend.close()
            twin.stop()
    answered = count["on_time"] / n
    return {
        "answered_previous_tick": round(answered, 3),
        **count,
        "b_hat_at_bound_s": bound_t,
        "rms_rel_error_last10s": round(float(np.sqrt(err2 / ref2)) if ref2 > 0 else float("nan"), 3),
        "d_b_hat_by_ticks_since_catch_up": {f"<{a}": round(v, 2) for a, v in zip((*ages, "inf"), d_b)},
        "trace_t_b_j_k": b_trace,
        **({"can": health} if health else {}),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--backend", choices=("plant", "twin"), default="plant")
    ap.add_argument("--only", nargs="*", default=None, help="variant names (default: all)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--freeze",
        type=int,
        default=None,
        help="samples the robust law freezes Eq. (17) after a catch-up (default: the law's; 0: as before)",
    )
    ap.add_argument("--set", nargs="*", default=[], help="mrac overrides key=value (e.g. robust=none)")
    ap.add_argument(
        "--lockstep",
        action="store_true",
        help="the simulated SEA advances one period per tick that runs (as before wall_periods.py)",
    )
    args = ap.parse_args(argv)
    overrides: dict[str, Any] = {}
    for kv in args.set:
        key, value = kv.split("=", 1)
        overrides[key] = yaml.safe_load(value)
    sc = scenario(args.backend, args.duration, overrides)
    for name in args.only or list(VARIANTS):
        t0 = time.perf_counter()
        out = run(sc, *VARIANTS[name], args.seed, args.freeze, args.lockstep)
        row = {"variant": name, "backend": args.backend, "duration_s": args.duration, "seed": args.seed}
        row |= {"lockstep": True} if args.lockstep else {}
        row |= {"mrac": overrides} if overrides else {}
        row |= {"catch_up_freeze": args.freeze} if args.freeze is not None else {}
        row |= out | {"wall_s": round(time.perf_counter() - t0, 1)}
        print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
