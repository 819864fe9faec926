"""PNG figures a reader recognises from the paper (Figs. 5, 7, 8, 9, 10)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.simulator import SimResult  # noqa: E402
from .metrics import frequency_response, model_following_error, windowed_l2  # noqa: E402

__all__ = ["plot_fig7", "plot_fig8", "plot_fig9", "plot_fig10", "plot_energy", "plot_windowed_error"]


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_fig7(r: SimResult, path: Path) -> Path:
    """(a) x_A vs x_A,m and their same-sample error; (b) J, B, K estimates over true; (c) friction estimates."""
    t = r["t"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    ax[0].plot(t, 1e3 * r["ctrl.theta_am"], label="x_A,m (model)")
    ax[0].plot(t, 1e3 * r["theta_a"], label="x_A", alpha=0.8)
    ax[0].set_ylabel("position [mm]")
    ax[0].legend(loc="upper right")
    ax[1].plot(t, 1e3 * (r["theta_a"] - r["ctrl.theta_am"]))
    ax[1].set_ylabel("error [mm]")
    p = r.scenario.plant
    for key, true, label in (("j_hat", p.inertia, "M_A"), ("b_hat", p.damping, "B_A"), ("k_hat", p.stiffness, "K")):
        ax[2].plot(t, r[f"ctrl.{key}"] / true, label=f"{label} estimate / true")
    ax[2].set_ylabel("estimate / true")
    ax[2].legend(loc="upper right")
    for key, field, label in (("mu1_hat", "mu_pos", "mu_1"), ("mu2_hat", "mu_neg", "mu_2")):
        line, = ax[3].plot(t, r[f"ctrl.{key}"], label=f"{label} estimate")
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


def plot_fig9(runs: dict[str, SimResult], path: Path, bins: int = 20) -> Path:
    """Mean load force vs load displacement per Table II trial, with K and 2K lines."""
    fig, ax = plt.subplots(figsize=(7, 5))
    k = next(iter(runs.values())).scenario.plant.stiffness
    xmin = min(float(r["theta_l"].min()) for r in runs.values())
    edges = np.linspace(xmin, 0.0, bins + 1)
    for name, r in runs.items():
        idx = np.digitize(r["theta_l"], edges)
        xs, fs = [], []
        for i in range(1, bins + 1):
            sel = idx == i
            if np.any(sel):
                xs.append(r["theta_l"][sel].mean())
                fs.append(r["tau_l"][sel].mean())
        ax.plot(1e3 * np.array(xs), fs, ".-", label=name)
    x = np.array([xmin, 0.0])
    ax.plot(1e3 * x, -k * x, "--", color="gray", label="K")
    ax.plot(1e3 * x, -2 * k * x, "--", color="black", label="2K")
    ax.set_xlabel("load displacement x_L [mm]")
    ax.set_ylabel("mean load force F_L [N]")
    ax.set_title("Fig. 9: load force vs displacement (Table II trials)")
    ax.legend(fontsize=7)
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
        ax[0].semilogx(f[band], 20 * np.log10(np.abs(h[band]) / r.scenario.plant.stiffness), style, label=name)
        ax[1].semilogx(f[band], coh[band], style)
    ax[0].set_ylabel("|Z(s)s| / K [dB]")
    ax[0].set_title("Fig. 10: rendered stiffness (solid: no iPC, dotted: iPC)")
    ax[0].legend(fontsize=7)
    ax[1].set_ylabel("coherence")
    ax[1].set_xlabel("frequency [Hz]")
    return _save(fig, path)


def plot_energy(runs: dict[str, SimResult], path: Path, title: str) -> Path:
    """E_P(t) per trial with the iPC's E_L and E_U lines."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, r in runs.items():
        ax.plot(r["t"], r["imp.energy"], label=name)
    imp = next(iter(runs.values())).scenario.impedance
    if imp is not None:
        ax.axhline(imp.e_lower, color="gray", ls="--", label="E_L")
        ax.axhline(imp.e_upper, color="black", ls="--", label="E_U")
    ax.axhline(0.0, color="red", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("E_P [J]")
    ax.set_title(title)
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_windowed_error(runs: dict[str, SimResult], path: Path, window: float = 2.0) -> Path:
    """Windowed L2 model-following error of any set of runs on one axis (Fig. 8 style, names unconstrained)."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, r in sorted(runs.items()):
        t0, w = windowed_l2(r["t"], model_following_error(r["theta_a"], r["ctrl.theta_am"]), window)
        ax.semilogy(t0 + window / 2, w, "o-", label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{window:g}-s L2 norm of x_A - x_A,m")
    ax.set_title("Model-following error (Figs. 7 and 8)")
    ax.legend(fontsize=7)
    return _save(fig, path)
