"""Metric functions of Sec. IV, on plain arrays so any source of signals can use them."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal as sps

__all__ = [
    "windowed_l2",
    "growth_rate",
    "model_following_error",
    "bound_fraction",
    "normalised_error",
    "rendered_stiffness",
    "Table2Row",
    "table2_row",
    "frequency_response",
]


def windowed_l2(t: np.ndarray, error: np.ndarray, window: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """L2 norm sqrt(∫ e² dt) over consecutive windows (Fig. 7/8 "norm position error").

    Returns the window start times and the norms; a trailing partial window is dropped.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(error, dtype=float)
    if t.size < 2:
        return np.empty(0), np.empty(0)
    dt = float(np.median(np.diff(t)))
    n = int(round(window / dt))
    m = e.size // n
    if m == 0:
        return np.empty(0), np.empty(0)
    blocks = e[: m * n].reshape(m, n)
    return t[: m * n : n], np.sqrt(np.sum(blocks**2, axis=1) * dt)


def growth_rate(t: np.ndarray, x: np.ndarray, window: float = 0.5, start: float = 1.0) -> float:
    """Exponential growth rate σ [1/s] of a free response: the least-squares slope of
    ln(windowed RMS of x) over the windows from ``start`` on.

    σ > 0: the response grows (the loop is unstable); σ < 0: it decays at that rate.
    Meant for a linear loop's response to an initial perturbation with no input, where
    the RMS envelope is e^{σt} times a bounded factor.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    dt = float(np.median(np.diff(t)))
    n = int(round(window / dt))
    keep = t >= start
    x, t = x[keep], t[keep]
    m = x.size // n
    if m < 3:
        raise ValueError(f"need at least 3 windows of {window} s after {start} s, got {m}")
    rms = np.sqrt(np.mean(x[: m * n].reshape(m, n) ** 2, axis=1))
    centres = t[: m * n].reshape(m, n).mean(axis=1)
    if np.any(rms <= 0) or not np.all(np.isfinite(rms)):
        return float("inf") if not np.all(np.isfinite(rms)) else float("-inf")
    return float(np.polyfit(centres, np.log(rms), 1)[0])


def model_following_error(theta_a: np.ndarray, theta_am: np.ndarray) -> np.ndarray:
    """θA[k] − θA,m[k], both of the same sample k (Eq. 10).

    ``theta_am`` must be the reference-model state *at* the sample (the
    controllers' ``theta_am`` telemetry is), not the model advanced past it:
    θA[k] − θA,m[k+1] puts a floor of one tick of model motion under the error
    (~3e-5 m·√s per 2-s window for a 10 N, 0.5 Hz sine) that hides how well a
    controller follows the model.
    """
    return np.asarray(theta_a, dtype=float) - np.asarray(theta_am, dtype=float)


def bound_fraction(estimates: dict[str, np.ndarray], bounds: dict[str, tuple[float, float]]) -> float:
    """Fraction of samples at which any estimate sits on its projection bound (within 1e-9 relative).

    An infinite bound (a constraint not to count) is never hit.
    """
    on = None
    for key, (lo, hi) in bounds.items():
        x = np.asarray(estimates[key], dtype=float)
        tol = 1e-9 * max([1.0] + [abs(b) for b in (lo, hi) if np.isfinite(b)])
        hit = (x <= lo + tol) | (x >= hi - tol)
        on = hit if on is None else on | hit
    return float(np.mean(on)) if on is not None and on.size else 0.0


def normalised_error(actual: np.ndarray, reference: np.ndarray) -> float:
    """‖actual − reference‖ / ‖reference‖ (Table II's normalised errors)."""
    ref = np.asarray(reference, dtype=float)
    den = float(np.linalg.norm(ref))
    return float(np.linalg.norm(np.asarray(actual, dtype=float) - ref) / den) if den > 0 else float("nan")


def rendered_stiffness(force: np.ndarray, position: np.ndarray, min_position: float) -> np.ndarray:
    """Zs = −F_L / x_L, discarding samples with |x_L| < min_position (Sec. IV-C)."""
    x = np.asarray(position, dtype=float)
    keep = np.abs(x) >= min_position
    return -np.asarray(force, dtype=float)[keep] / x[keep]


@dataclass(frozen=True)
class Table2Row:
    """One row of Table II."""

    x_l_error: float
    e_p_dissipated: float
    f_mean: float
    f_std: float
    percent_zs_above: float
    f_l_error: float

    def as_list(self) -> list[float]:
        return list(asdict(self).values())


def table2_row(
    x_l: np.ndarray,
    f_l: np.ndarray,
    energy: np.ndarray,
    f: np.ndarray,
    x_l_mean_path: np.ndarray,
    desired_stiffness: float,
    spring_stiffness: float,
    threshold: float = 1.5,
    min_position: float = 2e-4,
) -> Table2Row:
    """The Table II columns for one trial.

    Parameters
    ----------
    x_l, f_l
        Load position and load force F_L = K(x_A − x_L).
    energy, f
        E_P(t) and f(E_P(t)) from the passivity observer and the iPC.
    x_l_mean_path
        Mean load path over all trials, x̄_L.
    desired_stiffness
        K_d (F_L,d = −K_d x_L).
    spring_stiffness
        K, for the "% time Zs ≥ threshold·K" column.
    """
    zs = rendered_stiffness(f_l, x_l, min_position)
    kept = np.abs(np.asarray(x_l)) >= min_position
    frac = float(np.sum(zs >= threshold * spring_stiffness)) / max(1, int(np.sum(kept)))
    return Table2Row(
        x_l_error=normalised_error(x_l, x_l_mean_path),
        e_p_dissipated=float(energy[-1]),
        f_mean=float(np.mean(f)),
        f_std=float(np.std(f)),
        percent_zs_above=100.0 * frac,
        f_l_error=normalised_error(f_l, -desired_stiffness * np.asarray(x_l)),
    )


def frequency_response(
    u: np.ndarray, y: np.ndarray, fs: float, nperseg: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """H1 estimate H = P_uy / P_uu and coherence, like MATLAB's tfestimate (Sec. IV-D).

    Returns frequencies [Hz], the complex response and the magnitude-squared coherence.
    """
    u = np.asarray(u, dtype=float) - np.mean(u)
    y = np.asarray(y, dtype=float) - np.mean(y)
    nperseg = nperseg or min(len(u), int(10 * fs))
    f, p_uu = sps.welch(u, fs=fs, nperseg=nperseg)
    _, p_uy = sps.csd(u, y, fs=fs, nperseg=nperseg)
    _, coh = sps.coherence(u, y, fs=fs, nperseg=nperseg)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = p_uy / p_uu
    return f, h, coh
