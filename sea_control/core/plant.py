"""The SEA plant of Eq. (1)/(5) with its load, integrated finer than the control period.

The linear part (inertia, damping, spring, and a human load if present) is
discretised exactly over one substep with a zero-order hold on the inputs
(matrix exponential, computed once); Coulomb friction, torque saturation and the
load's motion are re-evaluated at every substep. This is exact for μ = 0 and
keeps one 1 kHz tick to a few µs of pure Python, so the offline simulator runs
far faster than real time.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .config import require, require_finite
from .params import check_ranges, param
from .friction import friction_basis
from .loads import FixedLoad, HumanLoad, Load, MotionLoad, ServoLoad
from .types import SeaState

__all__ = ["PlantParams", "SeaPlant"]


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of one SEA (Table I for the paper's linear test bed).

    Attributes
    ----------
    inertia
        Actuator inertia J_A [kg·m²] or mass M_A [kg].
    damping
        Actuator viscous damping B_A [N·m·s/rad] or [N·s/m].
    stiffness
        Spring constant K [N·m/rad] or [N/m].
    mu_pos, mu_neg
        Coulomb friction magnitudes μ1 (θ̇A > 0) and μ2 (θ̇A < 0), Eq. (5).
    friction_velocity
        Velocity scale ε of the smooth sign tanh(θ̇A/ε).
    torque_limit
        Actuator saturation |τA| ≤ limit (amplifier/motor limit).
    resolution_a, resolution_l
        Encoder quanta of the actuator and load positions (0: ideal).
    resolution_deflection
        Quantum of a spring-deflection encoder (0: none). When set, θL is measured
        as θA − deflection, as the CAN twin's ``encoder_measures: deflection`` does,
        and ``resolution_l`` is not used.
    resolution_velocity
        Quantum of the velocity readings (0: ideal); the MIT drive sends 0.49 mm/s.
    noise_a, noise_l, noise_velocity
        Standard deviations of additive Gaussian measurement noise.
    seed
        Seed of the noise generator, so runs are reproducible.
    """

    inertia: float = param(0.5, "Actuator inertia J_A [kg m^2] or mass M_A [kg]", 1e-9, 1e6)
    damping: float = param(10.0, "Actuator viscous damping B_A [N m s/rad or N s/m]", 0.0, 1e6)
    stiffness: float = param(1075.0, "Spring constant K [N m/rad or N/m]", 1e-9, 1e9)
    mu_pos: float = param(0.0, "Coulomb friction mu_1 for positive actuator velocity", 0.0, 1e6)
    mu_neg: float = param(0.0, "Coulomb friction mu_2 for negative actuator velocity", 0.0, 1e6)
    friction_velocity: float = param(
        1e-3, "Velocity scale of the smooth friction sign tanh(v/eps)", 1e-9, 1e3
    )
    torque_limit: float = param(100.0, "Actuator (amplifier) torque saturation", 1e-9, 1e9)
    resolution_a: float = param(0.0, "Actuator encoder quantum (0: ideal)", 0.0, 1.0)
    resolution_l: float = param(0.0, "Load encoder quantum (0: ideal)", 0.0, 1.0)
    resolution_deflection: float = param(
        0.0,
        "Spring-deflection encoder quantum; theta_L = theta_A - deflection (0: no deflection encoder)",
        0.0,
        1.0,
    )
    resolution_velocity: float = param(0.0, "Velocity reading quantum (0: ideal)", 0.0, 1e3)
    noise_a: float = param(0.0, "Actuator position noise standard deviation", 0.0, 1.0)
    noise_l: float = param(0.0, "Load position noise standard deviation", 0.0, 1.0)
    noise_velocity: float = param(0.0, "Velocity noise standard deviation", 0.0, 1e3)
    seed: int = param(0, "Seed of the measurement-noise generator", 0, 2**31 - 1)

    def __post_init__(self) -> None:
        check_ranges(self)
        require_finite(self.inertia, "inertia", positive=True)
        require_finite(self.damping, "damping", nonneg=True)
        require_finite(self.stiffness, "stiffness", positive=True)
        require_finite(self.mu_pos, "mu_pos", nonneg=True)
        require_finite(self.mu_neg, "mu_neg", nonneg=True)
        require_finite(self.friction_velocity, "friction_velocity", positive=True)
        require(self.torque_limit > 0, "torque_limit", "must be > 0")
        for name in (
            "resolution_a",
            "resolution_l",
            "resolution_deflection",
            "resolution_velocity",
            "noise_a",
            "noise_l",
            "noise_velocity",
        ):
            require_finite(getattr(self, name), name, nonneg=True)


def _quantise(x: float, q: float) -> float:
    return round(x / q) * q if q > 0.0 else x


class SeaPlant:
    """Simulated SEA: ``step(tau_a, dt)`` advances time, ``measure()`` samples the encoders.

    Parameters
    ----------
    params
        Physical parameters.
    load
        The environment at the spring output.
    dt
        Control period the plant is stepped with [s].
    substeps
        Integration substeps per control period.
    """

    def __init__(
        self, params: PlantParams, load: Load | None = None, dt: float = 1e-3, substeps: int = 4
    ) -> None:
        require(substeps >= 1, "substeps", "must be >= 1")
        require(dt > 0, "dt", "must be > 0")
        self.params = params
        self.load: Load = load if load is not None else FixedLoad()
        self.dt = dt
        self.substeps = substeps
        self._h = dt / substeps
        self._rng = random.Random(params.seed)
        self._coupled = isinstance(self.load, (HumanLoad, ServoLoad))
        self._ad, self._bd = self._discretise(self._h)
        # Without friction and with a fixed output the linear ZOH step is exact over a
        # whole tick, so substeps would only repeat it.
        self._one_step = not (params.mu_pos or params.mu_neg) and isinstance(self.load, FixedLoad)
        if self._one_step:
            self._ad, self._bd = self._discretise(dt)
        self._motion = self.load.motion() if isinstance(self.load, (FixedLoad, MotionLoad)) else None
        self._force = self.load.force() if isinstance(self.load, (HumanLoad, ServoLoad)) else None
        self._table: tuple[float, float, list[float], list[float]] | None = None
        self.reset()

    def _discretise(self, h: float) -> tuple[tuple[tuple[float, ...], ...], tuple[tuple[float, ...], ...]]:
        """Exact ZOH discretisation of the linear dynamics over a step of ``h`` seconds."""
        p = self.params
        j, b, k = p.inertia, p.damping, p.stiffness
        if self._coupled:
            ld = self.load
            m = ld.mass  # type: ignore[union-attr]
            kl, bl = ld.stiffness, ld.damping  # type: ignore[union-attr]
            a = np.array(
                [[0, 1, 0, 0], [-k / j, -b / j, k / j, 0], [0, 0, 0, 1], [k / m, 0, -(k + kl) / m, -bl / m]]
            )
            bu = np.array(
                [[0, 0], [1 / j, 0], [0, 0], [0, 1 / m]]
            )  # inputs: net actuator torque, human force
        else:
            a = np.array([[0, 1], [-k / j, -b / j]])
            bu = np.array([[0, 0], [1 / j, k / j]])  # inputs: net actuator torque, θL
        n, m_in = bu.shape
        big = np.zeros((n + m_in, n + m_in))
        big[:n, :n], big[:n, n:] = a, bu
        e = expm(big * h)
        ad, bd = e[:n, :n], e[:n, n:]
        return tuple(map(tuple, ad.tolist())), tuple(map(tuple, bd.tolist()))

    def reset(
        self,
        theta_a: float = 0.0,
        omega_a: float = 0.0,
        theta_l: float | None = None,
        omega_l: float = 0.0,
        t: float = 0.0,
    ) -> None:
        """Set the state; a kinematic load takes θL from its motion at ``t``."""
        self.t = t
        self._t0, self._ticks = t, 0
        if self._motion is not None:
            theta_l, omega_l = self._motion.value(t), self._motion.rate(t)
        self.x = [theta_a, omega_a, theta_l or 0.0, omega_l]
        self.tau_applied = 0.0

    def tabulate_load(self, duration: float) -> None:
        """Precompute the load's motion (or drive force) on the half-substep grid of a run.

        The offline simulator calls this once so that a multisine of 80 components
        costs a list lookup per substep instead of 80 cosines.
        """
        half = 0.5 * self._h
        times = self.t + np.arange(int(round(duration / half)) + 4) * half
        if self._one_step:
            return  # a fixed output needs no table
        if self._motion is not None:
            self._table = (
                self.t,
                half,
                self._motion.values(times).tolist(),
                self._motion.rates(times).tolist(),
            )
        else:
            self._table = (self.t, half, self._force.values(times).tolist(), [])  # type: ignore[union-attr]

    def _load_at(self, t: float) -> tuple[float, float]:
        """θL and θ̇L of a kinematic load at time t (tabulated when possible)."""
        if self._table is not None:
            t0, half, pos, vel = self._table
            idx = int(round((t - t0) / half))
            if 0 <= idx < len(pos) and abs(t0 + idx * half - t) < 0.25 * half:
                return pos[idx], vel[idx]
        return self._motion.value(t), self._motion.rate(t)  # type: ignore[union-attr]

    def _force_at(self, t: float) -> float:
        """External force on a coupled load at time t (tabulated when possible)."""
        if self._table is not None:
            t0, half, force, _ = self._table
            idx = int(round((t - t0) / half))
            if 0 <= idx < len(force) and abs(t0 + idx * half - t) < 0.25 * half:
                return force[idx]
        return self._force.value(t)  # type: ignore[union-attr]

    def step(self, tau_a: float) -> None:
        """Advance one control period with τA held (ZOH), saturated at the torque limit."""
        p = self.params
        lim = p.torque_limit
        tau = lim if tau_a > lim else (-lim if tau_a < -lim else tau_a)
        if tau != tau:  # NaN never reaches the plant
            tau = 0.0
        self.tau_applied = tau
        ad, bd = self._ad, self._bd
        h = self.dt if self._one_step else self._h
        mu1, mu2, eps = p.mu_pos, p.mu_neg, p.friction_velocity
        x = self.x
        t = self.t
        for i in range(1 if self._one_step else self.substeps):
            if mu1 or mu2:
                f1, f2 = friction_basis(x[1], eps)
                net = tau - mu1 * f1 - mu2 * f2  # Eq. (5)
            else:
                net = tau
            if self._coupled:
                fh = self._force_at(t + (i + 0.5) * h)
                x = [
                    ad[r][0] * x[0]
                    + ad[r][1] * x[1]
                    + ad[r][2] * x[2]
                    + ad[r][3] * x[3]
                    + bd[r][0] * net
                    + bd[r][1] * fh
                    for r in range(4)
                ]
            else:
                thl = x[2] if self._one_step else self._load_at(t + (i + 0.5) * h)[0]
                x0 = ad[0][0] * x[0] + ad[0][1] * x[1] + bd[0][0] * net + bd[0][1] * thl
                x1 = ad[1][0] * x[0] + ad[1][1] * x[1] + bd[1][0] * net + bd[1][1] * thl
                x = [x0, x1, x[2], x[3]]
        self._ticks += 1
        self.t = self._t0 + self._ticks * self.dt
        if not self._coupled and not self._one_step:
            x[2], x[3] = self._load_at(self.t)
        self.x = x

    def measure(self) -> SeaState:
        """Sample the encoders: quantised, optionally noisy positions and velocities."""
        p = self.params
        th_a, om_a, th_l, om_l = self.x
        if p.noise_a:
            th_a += self._rng.gauss(0.0, p.noise_a)
        if p.noise_l:
            th_l += self._rng.gauss(0.0, p.noise_l)
        if p.noise_velocity:
            om_a += self._rng.gauss(0.0, p.noise_velocity)
            om_l += self._rng.gauss(0.0, p.noise_velocity)
        if p.resolution_deflection:  # a deflection encoder: θL = θA − deflection, each quantised
            deflection = _quantise(th_a - th_l, p.resolution_deflection)
            th_a = _quantise(th_a, p.resolution_a)
            th_l = th_a - deflection
        else:
            th_a = _quantise(th_a, p.resolution_a)
            th_l = _quantise(th_l, p.resolution_l)
        if p.resolution_velocity:
            om_a = _quantise(om_a, p.resolution_velocity)
            om_l = _quantise(om_l, p.resolution_velocity)
        return SeaState(self.t, th_a, om_a, th_l, om_l, self.tau_applied, p.stiffness * (th_a - th_l))
