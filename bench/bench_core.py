"""Benchmark of the ROS-free core: per-step cost of each hot path and offline real-time factor.

Run from the repository root (about 10 s)::

    .venv/bin/python bench/bench_core.py
    .venv/bin/python bench/bench_core.py --quick              # smoke run
    .venv/bin/python bench/bench_core.py --json /tmp/core.json

A benchmark, not a test: it asserts nothing; it prints distributions from a
single run and writes them as JSON (default ``bench/results/core.json``).

1. Per-step cost [µs], p50/p99/max of 20,000 calls after 2,000 warm-up calls,
   each call timed on its own with ``time.perf_counter_ns``. Inputs are the
   ``SeaState`` samples of a closed loop recorded first: the Table II rig
   (``table2_ipc_settings.yaml``: servo-driven load, iPC on) with the controller
   under test, so friction sign, MRAC projection and iPC blend take their
   usual branches. The samples are replayed into fresh controllers, which thus
   go through the closed loop's internal states. The plant is replayed with the
   recorded actuator torques, without a tabulated load as the live driver runs
   it; the fixed-load plant row replays a Fig. 8 MRAC loop. "MRAC + iPC" is
   the pair a 1 kHz node runs every cycle (target <= 20 µs), also given as a
   share of the 1 ms period. The garbage collector stays on, as in a node.
2. Offline simulator real-time factor (simulated / wall time) of the eight
   Fig. 8 variants (``fig8_dob_vs_mrac.yaml``, 10 s each) from
   ``simulate().wall_time`` (set-up and logging included), three runs each:
   best and median per variant and their medians (target >= 100x).

``--quick`` times 2,000 calls and runs each variant once for 1 s only, so its
real-time factors carry more set-up overhead and are not comparable.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import gc
import json
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from sea_control.core.controllers import TorqueController, make_controller
from sea_control.core.impedance import ImpedanceController
from sea_control.core.scenario import Scenario, load_scenarios
from sea_control.core.signals import make_signal
from sea_control.core.simulator import build_plant, simulate
from sea_control.core.types import SeaState

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_JSON = ROOT / "bench" / "results" / "core.json"
SCENARIO_DIR = ROOT / "config" / "scenarios"
RIG_FILE = SCENARIO_DIR / "table2_ipc_settings.yaml"
FIG8_FILE = SCENARIO_DIR / "fig8_dob_vs_mrac.yaml"
PERIOD_US = 1000.0  # 1 kHz control period
PAIR_TARGET_US = 20.0
RTF_TARGET = 100.0


@dataclass(frozen=True)
class Settings:
    """How much to measure: full run or smoke run."""

    steps: int  # timed calls per component
    warmup: int  # untimed calls before them
    repeats: int  # simulate() runs per Fig. 8 variant
    sim_duration: float | None  # None: the scenario's own duration


FULL = Settings(steps=20_000, warmup=2_000, repeats=3, sim_duration=None)
QUICK = Settings(steps=2_000, warmup=200, repeats=1, sim_duration=1.0)


@dataclass(frozen=True)
class Recording:
    """One closed loop: the samples, τL,d on each (iPC or setpoint), and the torques applied to the plant."""

    scenario: Scenario
    states: list[SeaState]
    tau_ld: list[float]
    applied: list[float]


# --------------------------------------------------------------------------- inputs


def record(sc: Scenario, ticks: int) -> Recording:
    """Run ``ticks`` cycles of the scenario's closed loop in the simulator's order."""
    plant = build_plant(sc)
    ctrl = make_controller(sc.controller_name, sc.controller_params, sc.dt)
    imp = ImpedanceController(sc.impedance, sc.dt) if sc.impedance is not None else None
    setpoint = make_signal(sc.setpoint)
    states: list[SeaState] = []
    tau_ld: list[float] = []
    applied: list[float] = []
    pending = 0.0
    for _ in range(ticks):
        s = plant.measure()
        tld = imp.step(s) if imp is not None else setpoint.value(s.t)
        u = ctrl.step(s, tld)
        tau = pending if sc.command_delay == 1 else u
        plant.step(tau)
        pending = u
        states.append(s)
        tau_ld.append(tld)
        applied.append(tau)
    return Recording(sc, states, tau_ld, applied)


def ipc_branches(rec: Recording) -> dict[str, float]:
    """Share of samples in each region of f(E_P) (Eq. 30) when the iPC replays ``rec``."""
    imp = impedance_for(rec)
    fs = np.empty(len(rec.states))
    for i, s in enumerate(rec.states):
        imp.step(s)
        fs[i] = imp.f
    return {
        "f=0": float(np.mean(fs == 0.0)),
        "0<f<1": float(np.mean((fs > 0) & (fs < 1))),
        "f=1": float(np.mean(fs == 1.0)),
    }


# --------------------------------------------------------------------------- timing


def time_calls(fn: Callable[..., Any], args: Sequence[tuple], warmup: int) -> np.ndarray:
    """Time ``fn(*a)`` for each ``a`` in order; return the durations [ns] after the warm-up."""
    clock = time.perf_counter_ns
    out = [0] * len(args)
    for i, a in enumerate(args):
        t0 = clock()
        fn(*a)
        out[i] = clock() - t0
    return np.array(out[warmup:], dtype=np.int64)


def time_plant(rec: Recording, warmup: int) -> tuple[np.ndarray, np.ndarray]:
    """Replay the applied torques into a fresh plant; durations [ns] of ``step`` and ``measure``."""
    plant = build_plant(rec.scenario)
    step, measure, clock = plant.step, plant.measure, time.perf_counter_ns
    n = len(rec.applied)
    t_step, t_measure = [0] * n, [0] * n
    for i, u in enumerate(rec.applied):
        t0 = clock()
        step(u)
        t1 = clock()
        measure()
        t_step[i], t_measure[i] = t1 - t0, clock() - t1
    return np.array(t_step[warmup:], dtype=np.int64), np.array(t_measure[warmup:], dtype=np.int64)


def _noop(*_: object) -> None:
    """Stand-in step: the cost of the timing harness itself."""


def controller_for(rec: Recording) -> TorqueController:
    """A fresh instance of the recording's torque controller."""
    sc = rec.scenario
    return make_controller(sc.controller_name, sc.controller_params, sc.dt)


def impedance_for(rec: Recording) -> ImpedanceController:
    """A fresh instance of the recording's impedance controller."""
    assert rec.scenario.impedance is not None
    return ImpedanceController(rec.scenario.impedance, rec.scenario.dt)


def mrac_ipc_cycle(ctrl: TorqueController, imp: ImpedanceController) -> Callable[[SeaState], float]:
    """One node cycle: the iPC's τL,d from the sample, then the torque controller on it."""

    def cycle(state: SeaState) -> float:
        return ctrl.step(state, imp.step(state))

    return cycle


def summarise(ns: np.ndarray) -> dict[str, float]:
    """Distribution of durations given in ns, in µs."""
    us = ns / 1000.0
    return {
        "n": int(us.size),
        "p50_us": float(np.percentile(us, 50)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "mean_us": float(us.mean()),
    }


def bench_steps(cfg: Settings) -> dict[str, Any]:
    """Per-call cost distributions of every hot path (part 1) and the pair's share of a period (part 3)."""
    ticks = cfg.warmup + cfg.steps
    rig = load_scenarios(RIG_FILE)
    recs = {
        name: record(rig[f"table2/{variant}"], ticks)
        for name, variant in (("mrac", "mrac"), ("dob", "dob"), ("pi", "baseline"))
    }
    fig8 = record(load_scenarios(FIG8_FILE)["fig8/mrac_k1.0"], ticks)
    mrac = recs["mrac"]
    with_tau = {name: list(zip(r.states, r.tau_ld)) for name, r in recs.items()}
    only_state = [(s,) for s in mrac.states]
    plant_step, plant_measure = time_plant(mrac, cfg.warmup)
    fixed_step, _ = time_plant(fig8, cfg.warmup)
    rows = [
        ("harness floor (no-op call)", "-", time_calls(_noop, with_tau["mrac"], cfg.warmup)),
        (
            "MRAC step",
            mrac.scenario.name,
            time_calls(controller_for(mrac).step, with_tau["mrac"], cfg.warmup),
        ),
        (
            "DOB step",
            recs["dob"].scenario.name,
            time_calls(controller_for(recs["dob"]).step, with_tau["dob"], cfg.warmup),
        ),
        (
            "PI step",
            recs["pi"].scenario.name,
            time_calls(controller_for(recs["pi"]).step, with_tau["pi"], cfg.warmup),
        ),
        (
            "Impedance step (iPC on)",
            mrac.scenario.name,
            time_calls(impedance_for(mrac).step, only_state, cfg.warmup),
        ),
        (
            "MRAC + iPC (1 kHz cycle)",
            mrac.scenario.name,
            time_calls(mrac_ipc_cycle(controller_for(mrac), impedance_for(mrac)), only_state, cfg.warmup),
        ),
        ("plant step (servo, 4 substeps)", mrac.scenario.name, plant_step),
        ("plant step (fixed, 1 step)", fig8.scenario.name, fixed_step),
        ("plant measure", mrac.scenario.name, plant_measure),
    ]
    components = [{"component": c, "states_from": src, **summarise(ns)} for c, src, ns in rows]
    pair = next(r for r in components if r["component"].startswith("MRAC + iPC"))
    return {
        "steps": cfg.steps,
        "warmup": cfg.warmup,
        "ipc_branch_share": ipc_branches(mrac),
        "components": components,
        "mrac_ipc_period_share_percent": {
            "period_us": PERIOD_US,
            "p50": 100.0 * pair["p50_us"] / PERIOD_US,
            "p99": 100.0 * pair["p99_us"] / PERIOD_US,
        },
        "mrac_ipc_target_us": PAIR_TARGET_US,
        "mrac_ipc_p50_within_target": pair["p50_us"] <= PAIR_TARGET_US,
        "mrac_ipc_p99_within_target": pair["p99_us"] <= PAIR_TARGET_US,
    }


# --------------------------------------------------------------------------- simulator


def bench_rtf(cfg: Settings) -> dict[str, Any]:
    """Wall time and real-time factor of each Fig. 8 variant over ``cfg.repeats`` runs (part 2)."""
    variants = []
    for name, sc in load_scenarios(FIG8_FILE).items():
        if cfg.sim_duration is not None:
            sc = dataclasses.replace(sc, duration=cfg.sim_duration)
        walls = [simulate(sc).wall_time for _ in range(cfg.repeats)]
        rtfs = [sc.duration / w for w in walls]
        variants.append(
            {
                "variant": name,
                "duration_s": sc.duration,
                "wall_s": walls,
                "wall_best_s": min(walls),
                "wall_median_s": statistics.median(walls),
                "rtf_best": max(rtfs),
                "rtf_median": statistics.median(rtfs),
            }
        )
    median_rtf = statistics.median(v["rtf_median"] for v in variants)
    return {
        "repeats": cfg.repeats,
        "variants": variants,
        "median_of_rtf_best": statistics.median(v["rtf_best"] for v in variants),
        "median_of_rtf_median": median_rtf,
        "rtf_target": RTF_TARGET,
        "median_within_target": median_rtf >= RTF_TARGET,
    }


# --------------------------------------------------------------------------- report


def _verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def format_steps(res: dict[str, Any]) -> str:
    head = f"{'component':<33}{'states from':<17}{'p50':>8}{'p99':>8}{'max':>9}"
    lines = [
        (
            f"Per-step cost [µs]: {res['steps']} calls each after {res['warmup']} warm-up, "
            "perf_counter_ns per call"
        ),
        head,
        "-" * len(head),
    ]
    for r in res["components"]:
        lines.append(
            f"{r['component']:<33}{r['states_from']:<17}{r['p50_us']:>8.2f}{r['p99_us']:>8.2f}{r['max_us']:>9.1f}"
        )
    share = res["mrac_ipc_period_share_percent"]
    b = res["ipc_branch_share"]
    lines += [
        (
            f"MRAC + iPC target <= {res['mrac_ipc_target_us']:g} µs: "
            f"p50 {_verdict(res['mrac_ipc_p50_within_target'])}, "
            f"p99 {_verdict(res['mrac_ipc_p99_within_target'])}"
        ),
        (
            f"MRAC + iPC share of a {share['period_us']:g} µs period: "
            f"p50 {share['p50']:.2f} %, p99 {share['p99']:.2f} %"
        ),
        f"iPC samples: f=0 {b['f=0']:.1%}, 0<f<1 {b['0<f<1']:.1%}, f=1 {b['f=1']:.1%}",
    ]
    return "\n".join(lines)


def format_rtf(res: dict[str, Any]) -> str:
    head = (
        f"{'variant':<16}{'sim [s]':>8}{'wall best [ms]':>16}{'wall med [ms]':>15}"
        f"{'RTF best':>10}{'RTF med':>9}"
    )
    lines = [f"Offline simulator, Fig. 8: {res['repeats']} run(s) per variant", head, "-" * len(head)]
    for v in res["variants"]:
        lines.append(
            f"{v['variant']:<16}{v['duration_s']:>8g}{1e3 * v['wall_best_s']:>16.1f}"
            f"{1e3 * v['wall_median_s']:>15.1f}{v['rtf_best']:>9.0f}x{v['rtf_median']:>8.0f}x"
        )
    lines.append(
        f"{'median':<16}{'':>8}{'':>16}{'':>15}{res['median_of_rtf_best']:>9.0f}x{res['median_of_rtf_median']:>8.0f}x"
    )
    lines.append(
        f"RTF target >= {res['rtf_target']:g}x (median of medians): {_verdict(res['median_within_target'])}"
    )
    return "\n".join(lines)


def environment(quick: bool) -> dict[str, Any]:
    """What the numbers were measured on."""
    clock = time.get_clock_info("perf_counter")
    return {
        "timestamp": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "quick": quick,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "perf_counter_resolution_s": clock.resolution,
        "gc_enabled": gc.isenabled(),
    }


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--json",
        type=Path,
        default=DEFAULT_JSON,
        help=f"where to write the results (default: {DEFAULT_JSON.relative_to(ROOT)})",
    )
    ap.add_argument("--quick", action="store_true", help="smoke run: fewer steps, one short run per variant")
    return ap.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> None:
    args = parse_args(argv)
    cfg = QUICK if args.quick else FULL
    results = {
        "environment": environment(args.quick),
        "per_step": bench_steps(cfg),
        "simulator_fig8": bench_rtf(cfg),
    }
    print(format_steps(results["per_step"]))
    print()
    print(format_rtf(results["simulator_fig8"]))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
