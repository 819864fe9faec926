"""PNG figures a reader recognises from the paper (Figs. 5, 7, 8, 9, 10), each titled with its run length."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.simulator import SimResult  # noqa: E402
from .metrics import frequency_response, model_following_error, windowed_l2  # noqa: E402

__all__ = [
    "plot_fig5",
    "plot_fig7",
    "plot_fig8",
    "plot_fig9",
    "plot_fig10",
    "plot_energy",
    "plot_windowed_error",
]


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_fig7(r: SimResult, path: Path) -> Path:
    """(a) x_A vs x_A,m and their same-sample error; (b) J, B, K estimates over true; (c) friction
    estimates."""
    t = r["t"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    ax[0].plot(t, 1e3 * r["ctrl.theta_am"], label="x_A,m (model)")
    ax[0].plot(t, 1e3 * r["theta_a"], label="x_A", alpha=0.8)
    ax[0].set_ylabel("position [mm]")
    ax[0].legend(loc="upper right")
    ax[1].plot(t, 1e3 * (r["theta_a"] - r["ctrl.theta_am"]))
    ax[1].set_ylabel("error [mm]")
    p = r.scenario.plant
    for key, true, label in (
        ("j_hat", p.inertia, "M_A"),
        ("b_hat", p.damping, "B_A"),
        ("k_hat", p.stiffness, "K"),
    ):
        ax[2].plot(t, r[f"ctrl.{key}"] / true, label=f"{label} estimate / true")
    ax[2].set_ylabel("estimate / true")
    ax[2].legend(loc="upper right")
    for key, field, label in (("mu1_hat", "mu_pos", "mu_1"), ("mu2_hat", "mu_neg", "mu_2")):
        (line,) = ax[3].plot(t, r[f"ctrl.{key}"], label=f"{label} estimate")
        true = float(getattr(p, field, float("nan")))  # a live recording may not know it
        if np.isfinite(true):
            ax[3].axhline(true, color=line.get_color(), ls="--", lw=0.8, label=f"{label} true")
    ax[3].set_ylabel("Coulomb friction [N]")
    ax[3].set_xlabel("time [s]")
    ax[3].legend(loc="upper right", fontsize=7)
    ax[0].set_title("Fig. 7: MRAC from wrong initial estimates")
    return _save(fig, path)


def plot_fig8(runs: dict[str, SimResult], path: Path) -> Path:
    """Windowed L2 model-following error per trial, DOB and MRAC."""
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for name, r in sorted(runs.items()):
        t0, w = windowed_l2(r["t"], model_following_error(r["theta_a"], r["ctrl.theta_am"]), 2.0)
        a = ax[0] if name.startswith("dob") else ax[1]
        a.semilogy(t0 + 1.0, w, "o-", label=name.split("_")[1].replace("k", "K_hat/K="))
    for a, title in zip(ax, ("DOB", "MRAC")):
        a.set_title(f"Fig. 8: {title}")
        a.set_xlabel("time [s]")
        a.legend()
    ax[0].set_ylabel("2-s L2 norm of x_A - x_A,m [m s^0.5]")
    return _save(fig, path)


#: Fig. 9's panels: which Table II trials each compares with the baseline (paper, Fig. 9 caption).
FIG9_PANELS = (
    ("(a) force control schemes", ("baseline", "dob", "mrac")),
    ("(b) upper bound E_U of the interpolation region", ("baseline", "e_u_0.1", "e_u_0.01")),
    (
        "(c) passive impedance Z_d* (dashed: with damping B_d*)",
        ("baseline", "z_star_0.5k", "z_star_0.1k_b50", "z_star_0.5k_b50", "z_star_1k_b50"),
    ),
)


def _binned(x: np.ndarray, y: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Means of ``x`` and ``y`` over the samples of each bin of ``x`` (empty bins left out)."""
    idx = np.digitize(x, edges)
    keep = [i for i in range(1, len(edges)) if np.any(idx == i)]
    return np.array([x[idx == i].mean() for i in keep]), np.array([y[idx == i].mean() for i in keep])


def plot_fig9(runs: dict[str, SimResult], path: Path, bins: int = 20) -> Path:
    """Mean load force vs load displacement, the paper's three panels, baseline in each, K and 2K lines."""
    k = next(iter(runs.values())).scenario.plant.stiffness
    xmin = min(float(r["theta_l"].min()) for r in runs.values())
    edges = np.linspace(xmin, 0.0, bins + 1)
    x = np.array([xmin, 0.0])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharey=True)
    for ax, (title, names) in zip(axes, FIG9_PANELS):
        for name in names:
            if name not in runs:
                continue
            xs, fs = _binned(runs[name]["theta_l"], runs[name]["tau_l"], edges)
            style = "s-" if name == "baseline" else ("--" if name.endswith("b50") else ".-")
            ax.plot(1e3 * xs, fs, style, label=name, color="tab:blue" if name == "baseline" else None)
        ax.plot(1e3 * x, -k * x, "--", color="gray", label="K")
        ax.plot(1e3 * x, -2 * k * x, "--", color="black", label="2K")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("load displacement x_L [mm]")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("mean load force F_L [N]")
    r = next(iter(runs.values()))
    fig.suptitle(
        f"Fig. 9: load force vs displacement, Table II trials ({r.scenario.duration:g} s each, simulated)"
    )
    return _save(fig, path)


def plot_fig5(runs: dict[str, SimResult], path: Path) -> Path:
    """Fig. 5's four panels from the ``ipc`` and ``no_ipc`` runs: (a) E_P with E_L, E_U; (b) load torques;
    (c) the rendered stiffness over K; (d) mean τL difference (iPC − none) per 1° bin of spring output θL."""
    on, off = runs["ipc"], runs["no_ipc"]
    imp, k = on.scenario.impedance, on.scenario.plant.stiffness
    t = on["t"]
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    a, b, c, d = ax.ravel()
    a.plot(t, on["imp.energy"], label="with iPC")
    a.plot(off["t"], off["imp.energy"], label="without iPC", alpha=0.8)
    if imp is not None:
        a.axhline(imp.e_lower, color="gray", ls="--", label=f"E_L = {imp.e_lower:g} J")
        a.axhline(imp.e_upper, color="black", ls="--", label=f"E_U = {imp.e_upper:g} J")
    a.set_ylabel("E_P [J]")
    a.set_title("(a) interaction energy", fontsize=9)
    a.legend(fontsize=7)
    b.plot(t, on["tau_l"], label="with iPC")
    b.plot(off["t"], off["tau_l"], label="without iPC", alpha=0.8)
    b.set_ylabel("load torque tau_L [N m]")
    b.set_title("(b) load torques", fontsize=9)
    b.legend(fontsize=7)
    c.plot(t, on["imp.stiffness_rendered"] / k, label="K'_d / K with iPC")
    c.plot(off["t"], off["imp.stiffness_rendered"] / k, label="K_d / K without", alpha=0.8)
    c.set_ylabel("rendered stiffness / K")
    c.set_xlabel("time [s]")
    c.set_title("(c) iPC impedance", fontsize=9)
    c.legend(fontsize=7)
    deg = np.pi / 180.0
    lo = np.floor(min(on["theta_l"].min(), off["theta_l"].min()) / deg) * deg
    hi = np.ceil(max(on["theta_l"].max(), off["theta_l"].max()) / deg) * deg
    edges = np.arange(lo, hi + 0.5 * deg, deg)
    x_on, f_on = _binned(on["theta_l"], on["tau_l"], edges)
    x_off, f_off = _binned(off["theta_l"], off["tau_l"], edges)
    centres = 0.5 * (edges[:-1] + edges[1:])
    mean_on = dict(zip(np.digitize(x_on, edges), f_on))
    mean_off = dict(zip(np.digitize(x_off, edges), f_off))
    common = sorted(set(mean_on) & set(mean_off))
    d.bar([centres[i - 1] / deg for i in common], [mean_on[i] - mean_off[i] for i in common], width=0.8)
    d.set_xlabel("spring output theta_L [deg]")
    d.set_ylabel("mean tau_L difference, iPC - none [N m]")
    d.set_title("(d) load torque difference per 1 deg of displacement", fontsize=9)
    fig.suptitle(f"Fig. 5: rotary knee rendering Z_d s = 2K ({on.scenario.duration:g} s, simulated)")
    return _save(fig, path)


def plot_fig10(runs: dict[str, SimResult], path: Path, f_band: tuple[float, float] = (0.1, 8.0)) -> Path:
    """Bode magnitude of Z(s)s/K estimated from −x_L → F_L, with coherence, over the
    multisine's excited band only (outside it P_uu ≈ 0 and the H1 estimate is noise)."""
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for name, r in runs.items():
        fs = 1.0 / r.scenario.dt
        f, h, coh = frequency_response(-r["theta_l"], r["tau_l"], fs)
        band = (f >= f_band[0] - 1e-9) & (f <= f_band[1] + 1e-9)
        style = ":" if name.startswith("ipc") else "-"
        ax[0].semilogx(
            f[band], 20 * np.log10(np.abs(h[band]) / r.scenario.plant.stiffness), style, label=name
        )
        ax[1].semilogx(f[band], coh[band], style)
    ax[0].set_ylabel("|Z(s)s| / K [dB]")
    ax[0].set_title("Fig. 10: rendered stiffness (solid: no iPC, dotted: iPC)")
    ax[0].legend(fontsize=7)
    ax[1].set_ylabel("coherence")
    ax[1].set_xlabel("frequency [Hz]")
    return _save(fig, path)


def plot_energy(runs: dict[str, SimResult], path: Path, title: str) -> Path:
    """E_P(t), one panel per trial, each with its own E_L and E_U (Table II varies E_U)."""
    n = len(runs)
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(4.2 * cols, 2.6 * rows), sharex=True, sharey=True, squeeze=False
    )
    for ax, (name, r) in zip(axes.ravel(), runs.items()):
        ax.plot(r["t"], r["imp.energy"], lw=0.9)
        imp = r.scenario.impedance
        if imp is not None:
            ax.axhline(imp.e_upper, color="black", ls="--", lw=0.8, label=f"E_U = {imp.e_upper:g} J")
            ax.axhline(imp.e_lower, color="gray", ls=":", lw=0.8, label=f"E_L = {imp.e_lower:g} J")
        ax.axhline(0.0, color="red", lw=0.6)
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=6, loc="upper left")
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("E_P [J]")
    for ax in axes[-1, :]:
        ax.set_xlabel("time [s]")
    r = next(iter(runs.values()))
    fig.suptitle(f"{title} ({r.scenario.duration:g} s each, simulated)")
    return _save(fig, path)


def plot_windowed_error(runs: dict[str, SimResult], path: Path, window: float = 2.0) -> Path:
    """Windowed L2 model-following error of any set of runs on one axis (Fig. 8 style, names
    unconstrained)."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, r in sorted(runs.items()):
        t0, w = windowed_l2(r["t"], model_following_error(r["theta_a"], r["ctrl.theta_am"]), window)
        ax.semilogy(t0 + window / 2, w, "o-", label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{window:g}-s L2 norm of x_A - x_A,m")
    ax.set_title("Model-following error (Figs. 7 and 8)")
    ax.legend(fontsize=7)
    return _save(fig, path)
