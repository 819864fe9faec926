"""`sea reproduce`: run the paper's experiments offline, compare with the paper, write JSON, PNGs
and report.md.

Fig. 7 goes through the recording path as well: the run is written as a
recording of the live suite (``fig7.mcap``), read back and analysed by
:mod:`.recording` exactly as ``sea analyze`` does, its figure is drawn from the
recording, and the report states that both paths give the same numbers.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from ..paths import scenario_dir
from . import experiments as ex
from . import plots

__all__ = ["reproduce", "format_report", "format_markdown"]


def _strip(d: Any) -> Any:
    """Drop the raw results (keys starting with '_') for JSON output."""
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if not k.startswith("_")}
    return d


def reproduce(out: Path, scenarios: Path | None = None, log: TextIO = sys.stderr) -> dict[str, Any]:
    """Run Figs. 5, 7, 8, 10 and Table II; write ``report.json`` and PNGs to ``out``."""
    sc = scenarios or scenario_dir()
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    def progress(name: str) -> None:
        print(f"  [{time.perf_counter() - t0:6.1f} s] {name}", file=log, flush=True)

    report: dict[str, Any] = {}
    report["fig7"] = ex.run_fig7(sc / "fig7_mrac_adaptation.yaml", progress)
    progress("fig7 via recording: simulate -> MCAP -> analyze")
    recorded = _fig7_from_recording(report["fig7"], out / "fig7.mcap")
    report["fig8"] = ex.run_fig8(sc / "fig8_dob_vs_mrac.yaml", progress)
    report["fig8"]["dob_critical_ratio"] = ex.dob_critical_ratio(
        sc / "fig8_dob_vs_mrac.yaml", start=2.0, progress=progress
    )
    report["table2"] = ex.run_table2(sc / "table2_ipc_settings.yaml", progress)
    report["fig5"] = ex.run_fig5(sc / "fig5_rotary_knee.yaml", progress)
    report["fig10"] = ex.run_fig10(sc / "fig10_multisine.yaml", progress)

    figures = [
        plots.plot_fig7(recorded, out / "fig7_mrac.png"),  # type: ignore[arg-type]
        plots.plot_fig8(report["fig8"]["_results"], out / "fig8_dob_vs_mrac.png"),
        plots.plot_fig9(report["table2"]["_results"], out / "fig9_force_displacement.png"),
        plots.plot_energy(report["table2"]["_results"], out / "table2_energy.png", "E_P(t), Table II trials"),
        plots.plot_fig5(report["fig5"]["_results"], out / "fig5_ipc.png"),
        plots.plot_fig10(report["fig10"]["_results"], out / "fig10_bode.png"),
    ]
    clean = _strip(report)
    clean["figures"] = [str(p) for p in figures]
    clean["wall_time_s"] = time.perf_counter() - t0
    (out / "report.json").write_text(json.dumps(clean, indent=2))
    (out / "report.md").write_text(format_markdown(clean))
    return clean


def _fig7_from_recording(fig7: dict[str, Any], path: Path) -> Any:
    """Write the Fig. 7 run as a recording, analyse it like ``sea analyze``; note the agreement in
    ``fig7``."""
    from sea_control.recording.simulated import write_sim_recording

    from .runs import analyze_runs, load_run

    write_sim_recording(fig7["_results"]["fig7"], path)
    run = load_run(path)
    mf = analyze_runs([run])["runs"][run.name]["model_following"]
    direct = fig7["windowed_error"]
    fig7["from_recording"] = {
        "file": str(path),
        "windowed_error": mf["windowed_error"],
        "j_hat_over_true": mf["j_hat_over_true"],
        "max_abs_difference": max(abs(a - b) for a, b in zip(mf["windowed_error"], direct)),
        "same_as_direct": len(direct) == len(mf["windowed_error"])
        and all(math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0) for a, b in zip(mf["windowed_error"], direct)),
    }
    return run


def format_report(r: dict[str, Any]) -> str:
    """The paper's metrics beside the paper's numbers, as a plain-text table."""
    lines = []
    f7 = r["fig7"]
    lines.append("Fig. 7  MRAC from wrong initial estimates (fixed load, 30 s)")
    lines.append(
        f"  2-s L2 error, first -> last window: {f7['windowed_error'][0]:.2e} -> "
        f"{f7['windowed_error'][-1]:.2e}"
        f"  (ratio {f7['error_ratio_last_first']:.2f}; paper: decreases)"
    )
    lines.append(f"  M_A estimate / true: {f7['j_hat_over_true']:.2f}  (paper: settles near 2)")
    lines.append("")
    lines.append("Fig. 8  DOB vs MRAC, K_hat/K = 1 .. 2.5 (2-s L2 error, first -> last window)")
    for name, t in sorted(r["fig8"]["trials"].items()):
        flag = "UNSTABLE" if t["unstable"] else "stable"
        lines.append(f"  {name:10s} {t['first']:.2e} -> {t['last']:.2e}  {flag}")
    crit = r["fig8"]["dob_critical_ratio"]
    text = (
        f"{crit['critical']:.2f} (growth rate > 0 from {crit['first_unstable']:.2f}, scan step 0.05)"
        if crit
        else "never up to 5"
    )
    lines.append(f"  DOB loses stability at K_hat/K = {text}  (paper: 2.5 on its hardware)")
    lines.append("")
    t2 = r["table2"]
    lines.append("Table II  iPC settings (ours | paper)")
    head = "  {:16s}" + " {:>19s}" * 6
    lines.append(head.format("trial", *[c[:19] for c in t2["columns"]]))
    for name, row in t2["rows"].items():
        paper = row["paper"] or [float("nan")] * 6
        cells = [f"{o:8.4g} | {p:<8.4g}" for o, p in zip(row["ours"], paper)]
        lines.append(("  {:16s}" + " {:>19s}" * 6).format(name, *cells))
    lines.append("")
    f5 = r["fig5"]
    lines.append(f"Fig. 5  rotary knee rendering 2K, E_L = {f5['e_lower']} J, E_U = {f5['e_upper']} J")
    for name, t in f5["trials"].items():
        lines.append(f"  {name:8s} min E_P = {t['energy_min']:+.3f} J, final {t['energy_end']:+.3f} J")
    lines.append("")
    lines.append("Fig. 10  |Z(s)s|/K from a multisine (0.1-8 Hz)")
    for name, t in r["fig10"]["trials"].items():
        mags = "  ".join(f"{k}: {v:.2f}" for k, v in t["magnitude_over_k"].items())
        lines.append(f"  {name:14s} {mags}   min E_P {t['energy_min']:+.4f} J")
    lines.append("")
    lines.append(
        f"wall time {r['wall_time_s']:.1f} s; figures: {', '.join(Path(p).name for p in r['figures'])}"
    )
    return "\n".join(lines)


def _cell(v: Any) -> str:
    if v is None:
        return "n/a"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def format_markdown(r: dict[str, Any]) -> str:
    """report.md: each metric beside the paper's, one table per experiment."""
    f7 = r["fig7"]
    w = f7["windowed_error"]
    md = [
        "# Reproduction of the paper's experiments (offline simulator)",
        "",
        "Generated by `sea reproduce`; numbers from `report.json` in the same folder.",
        "",
        "## Fig. 7: MRAC from wrong initial estimates",
        "",
        "| metric | ours | paper |",
        "|---|---|---|",
        f"| 2-s L2 error, first window | {w[0]:.3e} | decreasing |",
        f"| 2-s L2 error, last window | {w[-1]:.3e} | decreasing |",
        f"| last / first | {f7['error_ratio_last_first']:.3g} | < 1 |",
        f"| M_A estimate / true | {f7['j_hat_over_true']:.3g} | {f7['paper']['j_hat_over_true']} |",
    ]
    rec = f7.get("from_recording")
    if rec:
        verdict = "identical" if rec["same_as_direct"] else f"differ by up to {rec['max_abs_difference']:.2e}"
        md += [
            "",
            f"Through the recording path (`{Path(rec['file']).name}`, read back as `sea analyze` does): "
            f"the windowed errors are {verdict}; M_A estimate / true {rec['j_hat_over_true']:.3g}.",
        ]
    f8 = r["fig8"]
    md += [
        "",
        "## Fig. 8: DOB vs MRAC under a wrong spring estimate",
        "",
        "| trial | first window | last window | stable |",
        "|---|---|---|---|",
    ]
    for name, t in sorted(f8["trials"].items()):
        md.append(f"| {name} | {t['first']:.3e} | {t['last']:.3e} | {'no' if t['unstable'] else 'yes'} |")
    crit = f8["dob_critical_ratio"]
    md += [
        "",
        f"DOB loses stability at K_hat/K = {_cell(crit['critical'] if crit else None)} "
        "(growth-rate zero crossing, scan step 0.05; "
        f"paper: {f8['paper']['dob_unstable_at']} on its hardware).",
    ]
    t2 = r["table2"]
    md += [
        "",
        "## Table II: iPC settings (ours / paper)",
        "",
        "| trial | " + " | ".join(t2["columns"]) + " |",
        "|---" * (len(t2["columns"]) + 1) + "|",
    ]
    for name, row in t2["rows"].items():
        paper = row["paper"] or [None] * len(row["ours"])
        md.append(
            f"| {name} | " + " | ".join(f"{_cell(o)} / {_cell(p)}" for o, p in zip(row["ours"], paper)) + " |"
        )
    f5 = r["fig5"]
    md += [
        "",
        f"## Fig. 5: rotary knee rendering 2K (E_L = {f5['e_lower']} J, E_U = {f5['e_upper']} J)",
        "",
        "| trial | min E_P [J] | final E_P [J] | paper |",
        "|---|---|---|---|",
    ]
    for name, t in f5["trials"].items():
        md.append(
            f"| {name} | {t['energy_min']:+.4f} | {t['energy_end']:+.4f} | "
            f"{f5['paper']['ipc'] if not name.startswith('no_') else 'not passive without the iPC'} |"
        )
    f10 = r["fig10"]
    probes = list(next(iter(f10["trials"].values()))["magnitude_over_k"]) if f10["trials"] else []
    md += [
        "",
        "## Fig. 10: rendered stiffness |Z(s)s|/K from a multisine",
        "",
        "| trial | " + " | ".join(probes) + " | min E_P [J] |",
        "|---" * (len(probes) + 2) + "|",
    ]
    for name, t in f10["trials"].items():
        md.append(
            f"| {name} | "
            + " | ".join(f"{v:.2f}" for v in t["magnitude_over_k"].values())
            + f" | {t['energy_min']:+.4f} |"
        )
    md += [
        "",
        f"Paper: {f10['paper']['ipc']}; without the iPC at 1.5K: {f10['paper']['no_ipc_1.5k']}.",
        "",
        f"Figures: {', '.join(Path(p).name for p in r['figures'])}. Wall time {r['wall_time_s']:.1f} s.",
        "",
    ]
    return "\n".join(md)
