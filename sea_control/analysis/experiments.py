"""The paper's experiments as functions: run a scenario file, return the paper's metrics.

Each ``run_*`` returns a JSON-ready dict with our numbers beside the paper's and
the raw results for plotting. Used by ``sea reproduce`` and by the tests of the
paper's claims, so both judge the same numbers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np

from ..core.scenario import Scenario, load_scenarios
from ..core.simulator import SimResult, simulate
from .metrics import bound_fraction, growth_rate, model_following_error, table2_row, windowed_l2

__all__ = [
    "model_error_windows",
    "estimate_bounds",
    "adaptation_summary",
    "is_unstable",
    "run_fig7",
    "run_fig8",
    "dob_growth_rate",
    "dob_critical_ratio",
    "run_table2",
    "run_fig5",
    "run_fig10",
]

Progress = Callable[[str], None]


def _run_all(
    path: Path, progress: Progress | None, mrac: dict[str, Any] | None = None
) -> dict[str, SimResult]:
    """Run every variant of ``path``; ``mrac`` overrides the MRAC variants' controller keys."""
    from dataclasses import replace

    out = {}
    for name, sc in load_scenarios(path).items():
        if progress:
            progress(name)
        if mrac and sc.controller_name == "mrac":
            sc = replace(sc, controller_params={**sc.controller_params, **mrac})
        out[name.split("/")[-1]] = simulate(sc)
    return out


class Signals(Protocol):
    """Named, equally sampled signals: a :class:`SimResult` or a recorded run."""

    def __getitem__(self, key: str) -> np.ndarray: ...


def model_error_windows(r: Signals, window: float = 2.0) -> np.ndarray:
    """2-s windowed L2 norm of x_A[k] − x_A,m[k], same sample (Figs. 7 and 8)."""
    return windowed_l2(r["t"], model_following_error(r["theta_a"], r["ctrl.theta_am"]), window)[1]


ESTIMATES = ("j_hat", "b_hat", "k_hat", "mu1_hat", "mu2_hat")


def estimate_bounds(params: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """The projection box of an MRAC config mapping, per physical estimate.

    μ̂ ≥ 0 is not counted: it is the physical sign of Coulomb friction, and μ̂ = 0
    is the true value on a friction-free plant, not a sign of drift.
    """
    from ..core.config import from_mapping
    from ..core.controllers import MracConfig

    c = from_mapping(MracConfig, params)
    return {
        "j_hat": (c.j_min, c.j_max),
        "b_hat": (c.b_min, c.b_max),
        "k_hat": (c.k_min, c.k_max),
        "mu1_hat": (-np.inf, c.mu_max),
        "mu2_hat": (-np.inf, c.mu_max),
    }


def adaptation_summary(r: SimResult, window: float = 2.0) -> dict[str, Any]:
    """An MRAC run's drift report: windowed model-following errors, each estimate's
    final/min/max and the fraction of samples with any estimate on a projection bound."""
    w = model_error_windows(r, window)
    est = {k: r[f"ctrl.{k}"] for k in ESTIMATES}
    out: dict[str, Any] = {
        "model_error_windows": w.tolist(),
        "model_error_window_s": window,
        "model_error_last_over_first": float(w[-1] / w[0]) if w.size and w[0] > 0 else float("nan"),
        "estimates": {
            k: {"final": float(v[-1]), "min": float(v.min()), "max": float(v.max())} for k, v in est.items()
        },
        "bound_fraction": bound_fraction(est, estimate_bounds(dict(r.scenario.controller_params))),
    }
    return out


def is_unstable(r: SimResult) -> bool:
    """A run is unstable when its command reaches the actuator's torque limit or stops being finite.

    The plant saturates there, so a diverging loop shows up as a saturated oscillation.
    """
    u = r["command"]
    return bool(not np.all(np.isfinite(u)) or np.max(np.abs(u)) >= r.scenario.plant.torque_limit)


def run_fig7(
    path: Path, progress: Progress | None = None, mrac: dict[str, Any] | None = None
) -> dict[str, Any]:
    """MRAC from wrong initial estimates: windowed error over time and final estimates."""
    r = next(iter(_run_all(path, progress, mrac).values()))
    w = model_error_windows(r)
    true_j = r.scenario.plant.inertia
    return {
        "windowed_error": w.tolist(),
        "error_ratio_last_first": float(w[-1] / w[0]),
        "final_estimates": {
            k: float(r[f"ctrl.{k}"][-1]) for k in ("j_hat", "b_hat", "k_hat", "mu1_hat", "mu2_hat")
        },
        "j_hat_over_true": float(r["ctrl.j_hat"][-1] / true_j),
        "paper": {"error": "decreases over 30 s", "j_hat_over_true": 2.0},
        "_results": {"fig7": r},
    }


def run_fig8(
    path: Path, progress: Progress | None = None, mrac: dict[str, Any] | None = None
) -> dict[str, Any]:
    """DOB vs MRAC for K̂/K = 1..2.5: windowed errors and stability per trial."""
    runs = _run_all(path, progress, mrac)
    trials = {}
    for name, r in runs.items():
        w = model_error_windows(r)
        trials[name] = {
            "windowed_error": w.tolist(),
            "unstable": is_unstable(r),
            "first": float(w[0]),
            "last": float(w[-1]),
        }
    return {
        "trials": trials,
        "paper": {"dob_unstable_at": 2.5, "mrac": "bounded, converges to a common behaviour"},
        "_results": runs,
    }


def dob_growth_rate(base: Scenario, ratio: float, delay: int | None = None, duration: float = 10.0) -> float:
    """Growth rate σ [1/s] of the DOB loop of ``base`` with K̂ = ratio·K: the free response
    to a 0.1 mm initial actuator offset, zero setpoint (see :func:`.metrics.growth_rate`)."""
    from dataclasses import replace

    sc = _with_controller(base, "dob", {"k_hat": float(ratio * base.plant.stiffness)})
    sc = replace(
        sc,
        setpoint=0.0,
        initial={"theta_a": 1e-4},
        duration=duration,
        command_delay=base.command_delay if delay is None else delay,
    )
    r = simulate(sc)
    return growth_rate(r["t"], r["theta_a"])


def dob_critical_ratio(
    path: Path,
    start: float = 1.0,
    step: float = 0.05,
    stop: float = 5.0,
    delay: int | None = None,
    progress: Progress | None = None,
) -> dict[str, float] | None:
    """Scan K̂/K upward in ``step`` (≤ 0.05) until the DOB's growth rate turns positive.

    Criterion: the free response's exponential growth rate σ (least-squares slope of
    the log RMS envelope over 0.5-s windows from 1 s to 10 s) crosses zero; no torque
    limit or time-to-limit enters. Returns the first ratio with σ > 0 (``first_unstable``),
    the zero crossing interpolated between it and the previous ratio (``critical``) and
    σ at both; None if σ stays ≤ 0 up to ``stop``.
    """
    if not 0 < step <= 0.05:
        raise ValueError(f"step must be in (0, 0.05], got {step}")
    base = next(iter(load_scenarios(path).values()))
    prev: tuple[float, float] | None = None
    for ratio in np.arange(start, stop + step / 2, step):
        if progress:
            progress(f"dob K_hat/K = {ratio:.2f}")
        sigma = dob_growth_rate(base, float(ratio), delay)
        if sigma > 0:
            if prev is None:
                return {
                    "critical": float(ratio),
                    "first_unstable": round(float(ratio), 6),
                    "sigma": sigma,
                    "sigma_before": float("nan"),
                }
            r0, s0 = prev
            return {
                "critical": float(r0 + (ratio - r0) * (-s0) / (sigma - s0)),
                "first_unstable": round(float(ratio), 6),
                "sigma": sigma,
                "sigma_before": s0,
            }
        prev = (float(ratio), sigma)
    return None


def _with_controller(sc: Scenario, name: str, params: dict[str, Any]) -> Scenario:
    from dataclasses import replace

    return replace(sc, name=f"{sc.name}/{name}", controller_name=name, controller_params=params)


TABLE2_COLUMNS = (
    "x_L norm. error",
    "E_P dissipated [J]",
    "f mean",
    "f std",
    "% time Zs>=1.5K",
    "F_L norm. error",
)


def run_table2(path: Path, progress: Progress | None = None) -> dict[str, Any]:
    """All nine Table II rows: x_L and F_L normalised errors, E_P, f statistics, % time Zs ≥ 1.5K."""
    runs = _run_all(path, progress)
    mean_path = np.mean([r["theta_l"] for r in runs.values()], axis=0)
    paper = next(iter(runs.values())).scenario.paper
    rows = {}
    for name, r in runs.items():
        imp = r.scenario.impedance
        assert imp is not None
        row = table2_row(
            r["theta_l"],
            r["tau_l"],
            r["imp.energy"],
            r["imp.f"],
            mean_path,
            imp.stiffness,
            r.scenario.plant.stiffness,
        )
        rows[name] = {
            "ours": row.as_list(),
            "paper": paper.get(name),
            "energy_min": float(r["imp.energy"].min()),
        }
    return {"columns": list(TABLE2_COLUMNS), "rows": rows, "_results": runs}


def run_fig5(path: Path, progress: Progress | None = None) -> dict[str, Any]:
    """Rotary knee rendering 2K: E_P with and without the iPC."""
    runs = _run_all(path, progress)
    out = {
        name: {"energy_min": float(r["imp.energy"].min()), "energy_end": float(r["imp.energy"][-1])}
        for name, r in runs.items()
    }
    imp = next(iter(runs.values())).scenario.impedance
    return {
        "trials": out,
        "e_lower": imp.e_lower if imp else None,
        "e_upper": imp.e_upper if imp else None,
        "paper": {"ipc": "E_P stays >= 0 with the iPC while rendering 2K"},
        "_results": runs,
    }


def run_fig10(path: Path, progress: Progress | None = None) -> dict[str, Any]:
    """Rendered stiffness Z(s)s/K from −x_L → F_L per trial, at a few frequencies."""
    from .metrics import frequency_response

    runs = _run_all(path, progress)
    probe = np.array([0.2, 0.5, 1.0, 2.0, 4.0, 8.0])
    trials = {}
    for name, r in runs.items():
        fs = 1.0 / r.scenario.dt
        f, h, coh = frequency_response(-r["theta_l"], r["tau_l"], fs)
        k = r.scenario.plant.stiffness
        idx = [int(np.argmin(np.abs(f - p))) for p in probe]
        trials[name] = {
            "magnitude_over_k": {f"{probe[i]:g} Hz": float(np.abs(h[j]) / k) for i, j in enumerate(idx)},
            "coherence_min": float(np.min(coh[idx])),
            "energy_min": float(r["imp.energy"].min()),
        }
    return {
        "trials": trials,
        "paper": {
            "no_ipc_1.5k": "not passive",
            "ipc": "|Z(s)s| between Z_d* s and Z_d s; -> K at high frequency",
        },
        "_results": runs,
    }
