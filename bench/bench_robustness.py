"""Benchmark of the MRAC's robustness on the live loop: the 28 variants of
``config/scenarios/robustness_mrac.yaml`` (command delay 0-3 ticks x fixed /
moving load with iPC x ideal / CAN-twin quantised / noisy sensors, and 1-2 ticks through
the driver's CAN path against the twin), 600 s each.

Run from the repository root, in the background on a shared machine::

    nice -n 10 .venv/bin/python bench/bench_robustness.py                 # 600 s per variant
    nice -n 10 .venv/bin/python bench/bench_robustness.py --duration 120  # shorter
    .venv/bin/python bench/bench_robustness.py --robust none               # the paper's Eq. (17)

A benchmark, not a test: it prints one row per variant and whether it meets
each target of docs/mrac_robustness.md, and writes JSON (default
``bench/results/robustness.json``). Targets per variant:

- ``bound``: no estimate ever on a projection bound (fraction of samples 0);
- ``drift``: last 2-s window of the model-following error x_A[k] - x_A,m[k]
  at most 2x the first. With the iPC the desired force itself grows over the
  first ~20 s while the iPC settles (the error grows ~3x with exact, frozen
  estimates), so those variants are judged on the error normalised by the
  window's desired actuator motion ||tau_L,d / K||; both ratios are reported;
- ``cmd``: |command| <= 50 % of the plant's torque limit;
- ``E_P``: with the iPC, E_P >= -E_L throughout.

Variants run one after another in one process (``--workers`` > 1 uses a
process pool; keep 1 on a shared machine).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from sea_control.analysis.experiments import adaptation_summary
from sea_control.analysis.metrics import windowed_l2
from sea_control.core.scenario import Scenario, load_scenarios
from sea_control.hardware.lockstep import simulate_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "config" / "scenarios" / "robustness_mrac.yaml"
DEFAULT_JSON = ROOT / "bench" / "results" / "robustness.json"


def run_variant(sc: Scenario) -> dict[str, Any]:
    """One variant: the targets' numbers."""
    r = simulate_scenario(sc)  # backend twin variants run the CAN path against the twin
    s = adaptation_summary(r)
    w = np.asarray(s["model_error_windows"])
    _, ref = windowed_l2(r["t"], r["tau_ld"] / sc.plant.stiffness, 2.0)
    wn = w / np.maximum(ref, 1e-12)
    limit = sc.plant.torque_limit
    row: dict[str, Any] = {
        "variant": sc.name.split("/")[-1],
        "duration_s": sc.duration,
        "wall_s": round(r.wall_time, 1),
        "error_first": float(w[0]),
        "error_last": float(w[-1]),
        "error_max": float(w.max()),
        "ratio": float(w[-1] / w[0]),
        "ratio_normalised": float(wn[-1] / wn[0]),
        "max_command": float(np.max(np.abs(r["command"]))),
        "command_limit": 0.5 * limit,
        "bound_fraction": s["bound_fraction"],
        "estimates": s["estimates"],
    }
    ipc = sc.impedance is not None and sc.impedance.ipc_enabled
    row["energy_min"] = float(r["imp.energy"].min()) if ipc else None
    row["e_lower"] = sc.impedance.e_lower if ipc and sc.impedance else None
    judged = row["ratio_normalised"] if ipc else row["ratio"]
    row["ok"] = {
        "bound": row["bound_fraction"] == 0.0,
        "drift": bool(judged <= 2.0),
        "cmd": row["max_command"] <= 0.5 * limit,
        "E_P": (row["energy_min"] >= -row["e_lower"]) if ipc else True,
    }
    return row


def format_table(rows: list[dict[str, Any]]) -> str:
    """A markdown table for docs/mrac_robustness.md."""
    head = (
        "| variant | ratio last/first (raw, norm.) | max error window [m s^0.5] | max cmd [N] | "
        "on bound | B_hat min..max | K_hat min..max | J_hat min..max | E_P min [J] | targets |"
    )
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        e = r["estimates"]
        ok = r["ok"]
        verdict = "all met" if all(ok.values()) else "missed: " + ", ".join(k for k, v in ok.items() if not v)
        ep = f"{r['energy_min']:.4f}" if r["energy_min"] is not None else "-"
        lines.append(
            f"| {r['variant']} | {r['ratio']:.2f}, {r['ratio_normalised']:.2f} | {r['error_max']:.2e} | "
            f"{r['max_command']:.1f} | "
            f"{100 * r['bound_fraction']:.1f} % | {e['b_hat']['min']:.1f}..{e['b_hat']['max']:.1f} | "
            f"{e['k_hat']['min']:.0f}..{e['k_hat']['max']:.0f} | "
            f"{e['j_hat']['min']:.3f}..{e['j_hat']['max']:.3f} | {ep} | {verdict} |"
        )
    return "\n".join(lines)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--duration", type=float, default=None, help="seconds per variant (default: the file's 600 s)"
    )
    ap.add_argument(
        "--robust", choices=("none", "sigma", "e_mod"), help="override the controller's adaptation law"
    )
    ap.add_argument("--only", help="run only variants whose name contains this")
    ap.add_argument(
        "--matched-delay",
        action="store_true",
        help="set the controller's command_delay to each variant's delay",
    )
    ap.add_argument("--workers", type=int, default=1, help="processes (default 1: the machine is shared)")
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the results")
    return ap.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> None:
    args = parse_args(argv)
    scenarios = list(load_scenarios(SCENARIO).values())
    if args.only:
        scenarios = [s for s in scenarios if args.only in s.name]
    if args.duration is not None:
        scenarios = [dataclasses.replace(s, duration=args.duration) for s in scenarios]
    if args.robust is not None:
        scenarios = [
            dataclasses.replace(s, controller_params={**s.controller_params, "robust": args.robust})
            for s in scenarios
        ]
    if args.matched_delay:
        scenarios = [
            dataclasses.replace(
                s, controller_params={**s.controller_params, "command_delay": s.command_delay}
            )
            for s in scenarios
        ]
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            rows = list(pool.map(run_variant, scenarios))
    else:
        for sc in scenarios:
            rows.append(run_variant(sc))
            r = rows[-1]
            print(
                f"{r['variant']:<20} ratio {r['ratio']:7.2f} norm {r['ratio_normalised']:6.2f} "
                f"cmd {r['max_command']:7.1f} "
                f"bound {r['bound_fraction']:.3f} {'ok' if all(r['ok'].values()) else r['ok']}",
                flush=True,
            )
    env = {
        "timestamp": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "wall_s": round(time.perf_counter() - t0, 1),
        "robust": args.robust or "as in the file",
        "controller_command_delay": "matched to each variant" if args.matched_delay else "as in the file",
    }
    print()
    print(format_table(rows))
    print(
        f"\n{sum(all(r['ok'].values()) for r in rows)}/{len(rows)} variants meet every target; "
        f"wall {env['wall_s']} s on {env['host']}"
    )
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"environment": env, "rows": rows}, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
