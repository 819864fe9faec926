"""The ``sea`` command: offline simulation and reproduction of the paper.

``sea sim SCENARIO.yaml [--out run.mcap]`` runs a scenario (all its variants)
or a live params file's plant, load, controller and impedance as they are (with
``--override`` files layered on it, e.g. ``config/linear/pi.yaml``),
prints a summary and optionally writes each run as a recording of the live
suite; ``sea analyze RUN.mcap ...`` reports the paper's metrics from any
recording of the suite; ``sea reproduce`` runs the paper's experiments and
writes a report; ``sea twin PARAMS.yaml`` serves the simulated drive and
encoder to a driver in another process (socketcand on loopback). Config
errors print one line naming the field and the file, without a traceback, and
exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .core.errors import SeaError
from .recording.progress import ProgressBar

__all__ = ["main"]


def _summary(name: str, r, full: bool = False) -> dict:  # type: ignore[no-untyped-def]
    """One run's summary; ``full`` (``--json``) adds the MRAC's windowed errors and estimate ranges."""
    err = r["tau_l"] - r["tau_ld"]
    out = {
        "scenario": name,
        "duration_s": r.scenario.duration,
        "wall_s": round(r.wall_time, 3),
        "real_time_factor": round(r.real_time_factor, 1),
        "torque_rms_error": float(np.sqrt(np.mean(err**2))),
        "max_abs_command": float(np.max(np.abs(r["command"]))),
    }
    if "ctrl.theta_am" in r.signals:
        from .analysis.experiments import model_error_windows

        w = model_error_windows(r)
        if w.size:
            out["model_error_first_window"] = float(w[0])
            out["model_error_last_window"] = float(w[-1])
    if r.scenario.controller_name == "mrac":
        from .analysis.experiments import adaptation_summary

        out.update(
            adaptation_summary(r) if full else {"bound_fraction": adaptation_summary(r)["bound_fraction"]}
        )
    if "imp.energy" in r.signals:
        out["energy_min"] = float(r["imp.energy"].min())
        out["energy_final"] = float(r["imp.energy"][-1])
        out["f_mean"] = float(r["imp.f"].mean())
    return out


def _cmd_layouts(args: argparse.Namespace) -> int:
    from .analysis.layouts import write_layouts

    for path in write_layouts(args.out):
        print(path)
    return 0


def _cmd_sim(args: argparse.Namespace) -> int:
    from .core.scenario import load_scenarios
    from .hardware.lockstep import simulate_scenario

    if args.internals_decimation < 1:
        raise SeaError(f"--internals-decimation must be >= 1, got {args.internals_decimation}")
    if args.duration is not None and not args.duration > 0:
        raise SeaError(f"--duration must be > 0 s, got {args.duration}")
    scenarios = load_scenarios(args.scenario, duration=args.duration, overrides=args.override)
    if args.variant:
        scenarios = {k: v for k, v in scenarios.items() if k.split("/")[-1] == args.variant}
        if not scenarios:
            raise SeaError(f"no variant {args.variant!r} in {args.scenario}")
    rows = []
    for name, sc in scenarios.items():
        bar = ProgressBar(f"simulate {name}") if sc.duration >= 60.0 else None
        result = simulate_scenario(sc, progress=bar)
        if bar is not None:
            bar.done()
        row = _summary(name, result, full=args.json)
        if args.out:
            row["recording"] = ", ".join(
                str(p) for p in _write_recording(name, result, Path(args.out), len(scenarios), args)
            )
        rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for row in rows:
            print(row.pop("scenario"))
            for k, v in row.items():
                print(f"  {k:26s} {v:.6g}" if isinstance(v, float) else f"  {k:26s} {v}")
    return 0


def _write_recording(name: str, result, out: Path, n_variants: int, args: argparse.Namespace) -> list[Path]:  # type: ignore[no-untyped-def]
    """Write one run; with several variants, ``run.mcap`` becomes ``run_<variant>.mcap`` per variant."""
    from .recording import RecordingError
    from .recording.simulated import write_sim_recording

    path = (
        out if n_variants == 1 else out.with_name(f"{out.stem}_{name.split('/')[-1]}{out.suffix or '.mcap'}")
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    bar = ProgressBar(f"record {path.name}") if result.scenario.duration >= 60.0 else None
    try:
        paths = write_sim_recording(
            result, path, internals_decimation=args.internals_decimation, progress=bar
        )
    except RecordingError as err:
        raise SeaError(str(err)) from None
    if bar is not None:
        bar.done()
    return paths


def _cmd_analyze(args: argparse.Namespace) -> int:
    from .analysis.runs import analyze_runs, format_analysis, load_runs

    overrides = {
        k: v
        for k, v in (
            ("desired_stiffness", args.desired_stiffness),
            ("spring_stiffness", args.spring_stiffness),
        )
        if v is not None
    }
    try:
        runs = load_runs(args.recordings, overrides, lambda name: ProgressBar(f"read {name}"), args.namespace)
    except (FileNotFoundError, ValueError) as err:
        raise SeaError(str(err)) from None
    report = analyze_runs(runs)
    if args.plots:
        from .analysis.runs import plot_recorded_runs

        report["figures"] = [str(p) for p in plot_recorded_runs(runs, Path(args.plots), bode=args.bode)]
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(format_analysis(report), end="")
    if args.plots:
        print(f"figures: {', '.join(report['figures']) or 'none (nothing to plot)'}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .analysis.reproduce import format_report, reproduce

    report = reproduce(Path(args.out), Path(args.scenarios) if args.scenarios else None)
    print(format_report(report))
    print(
        f"\nwrote {Path(args.out) / 'report.json'}, {Path(args.out) / 'report.md'} "
        f"and {len(report['figures'])} figures"
    )
    return 0


def _cmd_twin(args: argparse.Namespace) -> int:
    """Serve the params files' twin over socketcand until SIGINT/SIGTERM; one JSON line per report."""
    import logging
    import os
    import signal
    import threading

    import yaml

    from .core.config import from_mapping
    from .core.errors import ConfigError
    from .core.loads import layered_load_spec, make_load
    from .core.plant import PlantParams, SeaPlant
    from .core.scenario import params_file_nodes
    from .hardware.lockstep import twin_config
    from .hardware.twin import TwinFaults
    from .hardware.twin_server import TwinServer

    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s %(name)s: %(message)s")
    nodes = params_file_nodes(*((yaml.safe_load(Path(p).read_text()) or {}) for p in args.params))
    drv = nodes.get("sea_driver")
    if drv is None:
        raise ConfigError("/**/sea_driver", f"no driver section in {', '.join(args.params)}")
    rate = float(drv.get("rate_hz", 1000.0))
    params = from_mapping(PlantParams, drv.get("plant"), prefix="plant")
    plant = SeaPlant(
        params, make_load(layered_load_spec(drv.get("load"))), 1.0 / rate, int(drv.get("substeps", 4))
    )
    config = twin_config(drv.get("can") or {}, params.stiffness, rate, channel=f"sea_twin_{os.getpid()}")
    faults = from_mapping(
        TwinFaults,
        {k: v for k, v in (drv.get("twin") or {}).items() if k != "reply_timeout_s"},
        prefix="twin",
    )
    stop = threading.Event()
    with TwinServer(plant, config, faults, args.bus, args.host, args.port) as served:
        signal.signal(signal.SIGINT, lambda *_: stop.set())
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        signal.signal(signal.SIGUSR1, lambda *_: print(json.dumps({"status": served.status()}), flush=True))
        print(json.dumps({"ready": served.ready()}), flush=True)
        while not stop.wait(0.2):
            pass
        print(json.dumps({"status": served.status()}), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sea", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("sim", help="run one scenario file (all variants) and print a summary")
    p.add_argument(
        "scenario", help="scenario YAML (see config/scenarios/), or a live params file (config/sea_*.yaml)"
    )
    p.add_argument(
        "--duration", type=float, help="simulated seconds (default: the scenario's; 60 for a params file)"
    )
    p.add_argument(
        "--override",
        action="append",
        default=[],
        metavar="PARAMS",
        help="a params file layered on a live params file, as --params-file (e.g. config/linear/pi.yaml)",
    )
    p.add_argument("--variant", help="run only this variant")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument(
        "--out",
        help="write the run as a recording of the live suite (MCAP); several variants: OUT_<variant>.mcap",
    )
    p.add_argument(
        "--internals-decimation",
        type=int,
        default=1,
        metavar="N",
        help="record controller_state/passivity_state every N-th sample (default 1: every sample)",
    )
    p.set_defaults(func=_cmd_sim)
    p = sub.add_parser("analyze", help="the paper's metrics, timing and events from recordings of the suite")
    p.add_argument(
        "recordings",
        nargs="+",
        help="MCAP files or bag directories (ros2 bag record): one run each "
        "(the files of a split recording form one run)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--plots", metavar="DIR", help="write PNG figures to DIR")
    p.add_argument(
        "--bode", action="store_true", help="also plot Fig. 10 (rendered stiffness Bode) for every run"
    )
    p.add_argument(
        "--desired-stiffness", type=float, help="K_d for Table II when the recording does not say (live runs)"
    )
    p.add_argument(
        "--spring-stiffness", type=float, help="K, instead of the value estimated from joint_states"
    )
    p.add_argument("--namespace", default="/sea", help="namespace of the SEA to analyse (default /sea)")
    p.set_defaults(func=_cmd_analyze)
    p = sub.add_parser("reproduce", help="run the paper's experiments and compare with the paper")
    p.add_argument("--out", default="out/reproduce", help="output folder for report.json and PNGs")
    p.add_argument("--scenarios", help="folder of scenario files (default: the shipped ones)")
    p.set_defaults(func=_cmd_reproduce)
    p = sub.add_parser("layouts", help="write the Foxglove and PlotJuggler layouts (docs/recording.md)")
    p.add_argument(
        "--out", default="config/layouts", help="directory to write them into (default: config/layouts)"
    )
    p.set_defaults(func=_cmd_layouts)
    p = sub.add_parser(
        "twin", help="serve the simulated drive and encoder to other processes over socketcand"
    )
    p.add_argument(
        "params", nargs="+", help="the driver's params files, in --params-file order (plant, load, can, twin)"
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default: loopback)")
    p.add_argument(
        "--port", type=int, default=0, help="TCP port (default 0: a free one, printed in the ready line)"
    )
    p.add_argument(
        "--bus", default="can0", help="bus name clients open, the driver's can.channel (default can0)"
    )
    p.set_defaults(func=_cmd_twin)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SeaError as err:
        print(f"sea: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
