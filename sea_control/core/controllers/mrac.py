"""Model reference adaptive torque control of an SEA, Sec. II-A, Eqs. (5)-(17).

Units. The paper adapts all five parameters φ = (L1, L2, M, μ̂1, μ̂2) with one
scalar γ (Eq. 17). In SI units the regressor entries differ by orders of
magnitude (positions ~1e-2 m, friction bases ~1), so one γ adapts the friction
terms ~1e4 times faster than the stiffness and inertia terms. We therefore use a
diagonal adaptation gain Γ = γ·diag(g_L1, g_L2, g_M, g_μ1, g_μ2); the Lyapunov
function of Eq. (13) becomes V = ½γ eᵀPe + ½ φ̃ᵀ diag(g)⁻¹ φ̃ and the proof is
unchanged. The defaults make Table I's γ = 1e4, Q = 1e6·I usable on the
paper's linear test bed.

Boundedness. Unmodelled dynamics (Eq. 20) can make estimates drift (Sec. II-B).
Two projections keep them bounded. φ is first clipped to the box in φ-space that
contains every physically plausible (Ĵ, B̂, K̂, μ̂): for a diagonal Γ this is the
Γ⁻¹-weighted projection, which keeps V̇ ≤ 0 (Ioannou & Sun, *Robust Adaptive
Control*, 1996, Sec. 8.5.5). The recovered physical estimates are then clipped
to their own ranges (``j_min``..``mu_max``), which bounds K̂ = M − L1 and B̂ as
well; inside those ranges the second step does nothing.

Robust adaptation (``robust``). Projection bounds φ but not the *drift* and
*bursting* of Eq. (17) on the live loop: 1-3 ticks of command delay, encoder
quantisation and noise are unmodelled dynamics and disturbances (Eq. 20) that
Eq. (17) integrates. ``robust: none`` is Eq. (17) exactly. ``sigma`` and
``e_mod`` change three things, each a textbook remedy, and can add a fourth:

1. Delay-aligned adaptation. With a command delay of d ticks the sample X[k]
   answers the command computed d+1 ticks earlier from w[k−d−1]; the model
   state it should be compared with is Xm[k−d]. The gradient uses
   e[k] = X[k] − Xm[k−d] and w[k−d−1], so that the known lag of the loop is
   not mistaken for a parameter error, and so that the velocity noise n[k] of
   the regressor does not multiply the same n[k] in e[k] (with w[k] and e[k]
   of one sample, Eq. (17) integrates the bias −γ g_L2 B̂ P22 E[n²] into L2,
   which walks B̂ down). The noise that reaches e[k] through the loop remains;
   the dead zone stops it.
2. Dead zone on s = B̂ᵀPe (Ioannou & Sun 1996, Sec. 8.5.4; Peterson &
   Narendra 1982): the gradient uses s − s0·sign(s) for |s| > s0 and 0 below,
   s0 = ``dead_zone_sigmas`` × the rms of s that the sensor noise
   (``sensor_position_rms``, ``sensor_velocity_rms``) and the actuator's torque
   resolution (``torque_resolution``, :func:`torque_code_s_rms`) cause. Errors that
   the sensors cannot resolve, or that one torque code explains, do not adapt:
   the quantisation error of a 12-bit MIT command is a disturbance correlated with
   the regressor through the loop, and drove B̂ from 10 to 5.7 N·s/m on the CAN path
   with the fixed load while an exact torque left it at 9.8-9.9 (docs/mrac_robustness.md).
3. Leakage towards the initial estimates φ0. ``sigma``: σ-modification
   (Ioannou & Kokotovic 1983; Ioannou & Sun 1996, Sec. 8.5.2) with a fixed
   rate ``leakage`` [1/s]; ``e_mod``: e-modification (Narendra & Annaswamy
   1987), rate ``leakage_e``·|s| (s after the dead zone), which vanishes as the
   error does.
4. Normalisation (``normalize_torque`` τn > 0; Ioannou & Sun 1996, Sec. 8.5.3,
   normalised adaptive laws): the gradient is divided by m² = 1 + wᵀGw / w_nᵀGw_n,
   G the relative gains, w_n the regressor of a static τL,d = τn. The step of
   Eq. (17) grows with |w|², so without it a 40 N setpoint adapts 16× faster than
   a 10 N one, and with the loop's delay the estimates burst (command at the clamp,
   docs/mrac_robustness.md); with it the speed levels off above τn.

Bounded-error argument (Ioannou & Sun 1996, Thm. 8.5.2 / 8.5.4). With
ė = Am e + b wᵀφ̃ + Δ, b = [0, 1/J]ᵀ, B̂ = c b, c = J/Ĵ0 and the Lyapunov
function V = ½ eᵀPe + (1/2c) φ̃ᵀΓ⁻¹φ̃, the update φ̇ = −Γ w dz(s) − λ(φ − φ0)
(λ = σ, or ν|s|) gives, outside the dead zone,
V̇ ≤ −½ eᵀQe + |eᵀPΔ| − (λ/2c) φ̃ᵀΓ⁻¹φ̃ + (λ/2c) ‖φ* − φ0‖²_Γ⁻¹,
so V̇ < 0 whenever ‖e‖ or ‖φ̃‖ is large compared with the disturbance bound
‖Δ‖ and the distance ‖φ* − φ0‖: e and φ̃ are uniformly ultimately bounded,
and no bounded Δ can make φ̃ grow without bound (no drift). Inside the dead
zone only the leakage acts, which pulls φ towards φ0 and keeps V bounded.
The price is a bias of φ towards φ0 proportional to λ, small when λ is small
compared with the adaptation rate (docs/mrac_robustness.md).

Irregular live sampling (every law): a state gap or take-over (``continue_from``)
keeps φ̂ like a hold; after either, Eq. (17) is frozen while the command decays
from the held torque; catch-up steps for missed ticks (``step(..., adapt=False)``)
advance the reference model only, so each measurement is adapted on once. The robust
laws also freeze Eq. (17) for the settling time of the error dynamics after a catch-up
(5 time constants of the slowest pole of Am, 80 ticks at 10 Hz, ζ = 1): over the missed
ticks the plant got the driver's repeated command, not w·φ, or (plant backend, lockstep
twin after a loop overrun) no time at all while the model advanced, and the error this
leaves decays with Am, not within the d+1 samples the history needs. Adapting on it is
adapting on a known, unmodelled disturbance; freezing is the remedy of the dead zone
(Ioannou & Sun 1996, Sec. 8.5.4). Without it, driver-loop overruns walked B̂ to its bound
−50 N s/m on the live loop and in ``bench/bench_tick_loss.py`` (docs/mrac_robustness.md).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov, solve_discrete_lyapunov

from ..config import require
from ..errors import ConfigError
from ..friction import friction_basis
from ..params import check_ranges, param
from ..reference_model import ReferenceModel
from ..types import SeaState
from .base import BUMPLESS_TIME_CONSTANT, TorqueController

__all__ = ["MracConfig", "Mrac", "ROBUST_MODES", "torque_code_s_rms"]

TWO_PI = 2.0 * math.pi

#: Adaptation laws: Eq. (17) alone, or with σ- or e-modification (both with the
#: delay alignment and the dead zone, see the module docstring).
ROBUST_MODES = ("none", "sigma", "e_mod")


@dataclass(frozen=True)
class MracConfig:
    """Gains and initial estimates of the MRAC (defaults: Table I)."""

    spring_stiffness: float = param(
        1075.0, "Calibrated spring constant K used to turn tau_L,d into theta_A,d", 1e-6, 1e9
    )
    omega_n: float = param(
        TWO_PI * 10.0, "Reference model natural frequency [rad/s] (Table I: 10 Hz)", 1e-3, 1e5
    )
    zeta: float = param(1.0, "Reference model damping ratio (Table I: 1)", 1e-3, 100.0)
    j_hat0: float = param(0.5, "Initial inertia/mass estimate J_A", 1e-9, 1e6)
    b_hat0: float = param(10.0, "Initial viscous damping estimate B_A", 0.0, 1e6)
    k_hat0: float = param(1075.0, "Initial spring constant estimate K (K_hat = M - L1, Eq. 8)", 1e-9, 1e9)
    mu1_hat0: float = param(0.0, "Initial Coulomb friction estimate mu_1 (positive velocity)", 0.0, 1e6)
    mu2_hat0: float = param(0.0, "Initial Coulomb friction estimate mu_2 (negative velocity)", 0.0, 1e6)
    q_position: float = param(
        1e6, "Lyapunov weight Q[0,0] on actuator position error (Table I: 1e6)", 1e-12, 1e15
    )
    q_velocity: float = param(
        1e6, "Lyapunov weight Q[1,1] on actuator velocity error (Table I: 1e6)", 1e-12, 1e15
    )
    gamma: float = param(1e4, "Adaptation rate gamma of Eq. (17) (Table I: 1e4)", 0.0, 1e12)
    gain_l1: float = param(
        0.3, "Relative adaptation weight of L1 (stiffness term; docs/mrac_robustness.md)", 0.0, 1e9
    )
    gain_l2: float = param(1e-2, "Relative adaptation weight of L2 (damping term)", 0.0, 1e9)
    gain_m: float = param(
        0.3, "Relative adaptation weight of M (inertia term; docs/mrac_robustness.md)", 0.0, 1e9
    )
    gain_mu: float = param(1e-5, "Relative adaptation weight of mu_1, mu_2 (friction terms)", 0.0, 1e9)
    friction_velocity: float = param(
        1e-3, "Velocity scale of the smooth sign tanh(v/eps) in f1, f2", 1e-9, 1e3
    )
    j_min: float = param(0.05, "Projection: smallest inertia estimate", 1e-12, 1e9)
    j_max: float = param(5.0, "Projection: largest inertia estimate", 1e-12, 1e9)
    b_min: float = param(
        -50.0, "Projection: smallest damping estimate (a model-following parameter, may be < 0)", -1e9, 1e9
    )
    b_max: float = param(200.0, "Projection: largest damping estimate", -1e9, 1e9)
    k_min: float = param(100.0, "Projection: smallest stiffness estimate", 0.0, 1e12)
    k_max: float = param(10000.0, "Projection: largest stiffness estimate", 1e-12, 1e12)
    mu_max: float = param(50.0, "Projection: largest Coulomb friction estimate", 0.0, 1e9)
    robust: str = param(
        "sigma",
        (
            "Adaptation law: none (Eq. 17 exactly), sigma (sigma-modification) or e_mod (e-modification); "
            "both robust laws add delay alignment and a dead zone"
        ),
    )
    command_delay: int = param(
        2,
        (
            "Robust laws: ticks from computing a command to applying it "
            "(live loop: 1 by design, 2 with a late answer)"
        ),
        0,
        10,
    )
    leakage: float = param(0.02, "sigma: leakage rate towards the initial estimates [1/s]", 0.0, 1e3)
    leakage_e: float = param(
        0.02, "e_mod: leakage rate per unit |s| towards the initial estimates [1/s]", 0.0, 1e3
    )
    normalize_torque: float = param(
        0.0,
        (
            "Robust laws: normalised adaptation, 1/m^2 with m^2 = 1 + |w|^2 / |w_n|^2, "
            "w_n the regressor of a static tau_L,d of this size [N or N m] (0: off)"
        ),
        0.0,
        1e9,
    )
    dead_zone_sigmas: float = param(
        3.0,
        "Robust laws: dead zone on s = B_hat^T P e, in rms of the s that sensor noise alone causes",
        0.0,
        1e3,
    )
    sensor_position_rms: float = param(
        2.2e-6, "Robust laws: rms position measurement error (CAN twin: 7.6 um quantum / sqrt(12))", 0.0, 1.0
    )
    sensor_velocity_rms: float = param(
        1.4e-4,
        "Robust laws: rms velocity measurement error (CAN twin: 0.49 mm/s quantum / sqrt(12))",
        0.0,
        1e3,
    )
    torque_resolution: float = param(
        0.0,
        "Robust laws: one torque code of the actuator's command [N or N m at the actuator] "
        "(AK80-9 12-bit MIT on 0.02 m/rad: 0.44 N); sizes the dead zone with the sensors (0: exact torque)",
        0.0,
        1e6,
    )

    def __post_init__(self) -> None:
        check_ranges(self)
        require(
            self.robust in ROBUST_MODES,
            "robust",
            f"must be one of {', '.join(ROBUST_MODES)}, got {self.robust!r}",
        )
        require(self.j_min < self.j_max, "j_min", "must be < j_max")
        require(self.k_min < self.k_max, "k_min", "must be < k_max")
        require(self.j_min <= self.j_hat0 <= self.j_max, "j_hat0", "must lie within [j_min, j_max]")
        require(self.k_min <= self.k_hat0 <= self.k_max, "k_hat0", "must lie within [k_min, k_max]")
        require(self.b_min < self.b_max, "b_min", "must be < b_max")
        require(self.b_min <= self.b_hat0 <= self.b_max, "b_hat0", "must lie within [b_min, b_max]")
        require(max(self.mu1_hat0, self.mu2_hat0) <= self.mu_max, "mu1_hat0", "must be <= mu_max")
        self.lyapunov_p()

    def lyapunov_p(self) -> np.ndarray:
        """P solving Am^T P + P Am = −Q (Lyapunov equation / Kalman-Yakubovich lemma, Eqs. 15-16)."""
        q = np.diag([self.q_position, self.q_velocity])
        am = ReferenceModel(self.omega_n, self.zeta, 1e-3).am
        p = solve_continuous_lyapunov(am.T, -q)
        if not np.all(np.isfinite(p)) or not np.all(np.linalg.eigvalsh(0.5 * (p + p.T)) > 0):
            raise ConfigError("q_position", "Q must be positive definite so that P is")
        return np.asarray(p, dtype=float)


def torque_code_s_rms(config: MracConfig, dt: float) -> float:
    """rms of s = B̂ᵀPe that a torque code of ``config.torque_resolution`` causes in the error.

    The driver's error feedback (``CanBackendConfig.torque_error_feedback``) sends the
    error e_q[k] = r[k−1] − r[k], r the carried residual, uniform over one code q
    (variance q²/12): first-order noise shaping. In the matched closed loop e_q enters
    the error dynamics as the reference input θA,d would, scaled by 1/M0 with
    M0 = Ĵ0 ωn² (Eq. 8). The stationary covariance of the state [e, r[k−1]] follows
    from the discrete Lyapunov equation.

    Returns 0 for an exact torque (``torque_resolution`` 0).
    """
    q = config.torque_resolution
    if q <= 0.0:
        return 0.0
    ad, bd = ReferenceModel(config.omega_n, config.zeta, dt).discrete
    bd = bd / (config.j_hat0 * config.omega_n**2)
    a = np.zeros((3, 3))
    a[:2, :2], a[:2, 2] = ad, bd  # e[k+1] = Ad e + Bd (r[k−1] − r[k]) / M0; r[k−1] carried as the third state
    b = np.array([-bd[0], -bd[1], 1.0])
    cov = solve_discrete_lyapunov(a, np.outer(b, b) * q * q / 12.0)
    p = config.lyapunov_p()
    c = np.array([p[1, 0], p[1, 1], 0.0]) / config.j_hat0
    return float(math.sqrt(max(c @ cov @ c, 0.0)))


class Mrac(TorqueController[MracConfig]):
    """MRAC for SEAs: control law Eq. (7)-(8), regressor Eq. (12), adaptation Eq. (17).

    State: reference model Xm (Eq. 6) and the parameter vector
    φ = (L1, L2, M, μ̂1, μ̂2). The input vector B = [0, 1/J]ᵀ is unknown; a
    scaled B̂ = cB with c = J/Ĵ0 is used, which changes adaptation rates only
    (Sec. II-A, after Eq. 12).
    """

    name = "mrac"
    config_type = MracConfig
    model: ReferenceModel  # set by _configure (kept across reconfigurations)

    def _configure(self, config: MracConfig) -> None:
        old = getattr(self, "config", None)
        old_estimates = self.estimates() if old is not None and hasattr(self, "phi") else None
        self.config = config
        p = config.lyapunov_p()
        b_hat = 1.0 / config.j_hat0
        # Only B^T P e enters Eq. (17): s = b̂ (P[1,0] e1 + P[1,1] e2).
        self._pe1, self._pe2 = (
            float(b_hat * p[1, 0]),
            float(b_hat * p[1, 1]),
        )  # Python floats: numpy scalars are slow
        g = config.gamma
        self._gains = (
            g * config.gain_l1,
            g * config.gain_l2,
            g * config.gain_m,
            g * config.gain_mu,
            g * config.gain_mu,
        )
        self._dt_gains = tuple(self.dt * gi for gi in self._gains)
        self._robust = config.robust != "none"
        # Dead zone s0: dead_zone_sigmas × rms of s = B̂ᵀPe caused by the sensor errors and the torque code.
        sensors = math.hypot(self._pe1 * config.sensor_position_rms, self._pe2 * config.sensor_velocity_rms)
        self._s0 = config.dead_zone_sigmas * math.hypot(sensors, torque_code_s_rms(config, self.dt))
        self._dt_sigma = self.dt * config.leakage if config.robust == "sigma" else 0.0
        self._dt_nu = self.dt * config.leakage_e if config.robust == "e_mod" else 0.0
        # Normalisation m² = 1 + wᵀGw / w_nᵀGw_n, G = diag of the relative gains, w_n = the regressor
        # of a static τL,d = normalize_torque: (θL − θA, θA,d − θL) = (−τ/K, τ/K), the rest 0.
        self._g_rel = (config.gain_l1, config.gain_l2, config.gain_m, config.gain_mu, config.gain_mu)
        w_n = config.normalize_torque / config.spring_stiffness
        n_ref = (config.gain_l1 + config.gain_m) * w_n * w_n
        self._inv_n_ref = 1.0 / n_ref if config.normalize_torque > 0 and n_ref > 0 else 0.0
        wn2, zw2 = config.omega_n**2, 2.0 * config.zeta * config.omega_n
        self._wn2, self._zw2 = wn2, zw2
        self._lo = (
            config.j_min * wn2 - config.k_max,
            zw2 * config.j_min - config.b_max,
            config.j_min * wn2,
            0.0,
            0.0,
        )
        self._hi = (
            config.j_max * wn2 - config.k_min,
            zw2 * config.j_max - config.b_min,
            config.j_max * wn2,
            config.mu_max,
            config.mu_max,
        )
        if not hasattr(self, "_history") or self._history.maxlen != config.command_delay + 2:
            self._history: deque[tuple[tuple[float, ...], float, float]] = deque(
                maxlen=config.command_delay + 2
            )  # (w[j], Xm[j]), newest last
        if old is not None and hasattr(self, "model"):
            pos, vel = self.model.position, self.model.velocity
            self.model = ReferenceModel(config.omega_n, config.zeta, self.dt)
            self.model.set_state(pos, vel)
            # Keep the adapted physical estimates; φ is re-expressed for the new ωn, ζ (Eq. 8).
            if old_estimates is not None:
                self.phi = self._bound_physical(self._clip(self._phi_from(*old_estimates)))
            if old.omega_n != config.omega_n or old.zeta != config.zeta:
                self._history.clear()  # stored φ-space regressors/model states belong to the old model
        else:
            self.model = ReferenceModel(config.omega_n, config.zeta, self.dt)
        # Robust laws: samples frozen after a catch-up, 5 time constants of the slowest pole of Am.
        slowest = float(min(-np.linalg.eigvals(self.model.am).real))
        self._catch_up_freeze = int(math.ceil(5.0 / (slowest * self.dt))) if self._robust else 0
        c = config
        self._phi0 = self._bound_physical(
            self._clip(self._phi_from(c.j_hat0, c.b_hat0, c.k_hat0, c.mu1_hat0, c.mu2_hat0))
        )

    def _phi_from(self, j: float, b: float, k: float, mu1: float, mu2: float) -> list[float]:
        """φ = (L1, L2, M, μ̂1, μ̂2) from physical estimates, Eq. (8)."""
        m = j * self._wn2
        return [m - k, self._zw2 * j - b, m, mu1, mu2]

    def _clip(self, phi: list[float]) -> list[float]:
        return [min(max(v, lo), hi) for v, lo, hi in zip(phi, self._lo, self._hi)]

    def _bound_physical(self, phi: list[float]) -> list[float]:
        """Clip the physical estimates recovered from φ (Eq. 8) to their ranges and map back."""
        c = self.config
        j = phi[2] / self._wn2
        b = self._zw2 * j - phi[1]
        k = phi[2] - phi[0]
        if c.k_min <= k <= c.k_max and c.b_min <= b <= c.b_max:
            return phi  # the common case: nothing to do (Ĵ and μ̂ are bounded by the φ box)
        return self._phi_from(j, min(max(b, c.b_min), c.b_max), min(max(k, c.k_min), c.k_max), phi[3], phi[4])

    def _reset(self) -> None:
        self.phi = list(self._phi0)
        self._history.clear()
        self.model.set_state(0.0, 0.0)
        self.error = (0.0, 0.0)
        self.theta_ad = 0.0
        self.model_sample = (0.0, 0.0)
        self._frozen_steps = 0

    def _align(self, state: SeaState) -> None:
        # Take-over or a state gap: like a hold (the commands before it were not this law's),
        # so the adapted φ̂ is kept and Eq. (17) frozen as in _hold_align. A fresh controller
        # still starts from φ0; a non-finite φ̂ (nothing should produce one) falls back to φ0.
        if not all(math.isfinite(p) for p in self.phi):
            self.phi = list(self._phi0)
        self._hold_align(state)

    def _hold_align(self, state: SeaState) -> None:
        # The reference model restarts at the measured state and φ̂ is kept. Eq. (17) is
        # frozen until the bumpless offset has decayed (5 time constants: < 1 % left) and for
        # the step before it: meanwhile the applied command is w·φ (Eq. 7) plus that offset
        # from the held torque, so the error answers the offset, not φ̂. Adapting on it moved
        # B̂ by tens of N s/m in single events on the live CAN twin (after watchdog trips).
        self.model.set_state(state.theta_a, state.omega_a)
        self.error = (0.0, 0.0)
        self._frozen_steps = 2 + int(round(5.0 * BUMPLESS_TIME_CONSTANT / self.dt))
        self._history.clear()  # the stored regressors produced commands that were not applied

    def _catch_up(self, state: SeaState, tau_ld: float) -> float:
        return self._compute(state, tau_ld, adapt=False)

    def _compute(self, state: SeaState, tau_ld: float, adapt: bool = True) -> float:
        th_a, om_a, th_l = state.theta_a, state.omega_a, state.theta_l
        th_ad = tau_ld / self.config.spring_stiffness + th_l  # θA,d = K⁻¹ τL,d + θL (Sec. II-A)
        e1 = th_a - self.model.position  # e = X − Xm (Eq. 10)
        e2 = om_a - self.model.velocity
        f1, f2 = friction_basis(om_a, self.config.friction_velocity)
        w = (th_l - th_a, -om_a, th_ad - th_l, f1, f2)  # regressor row of Eq. (12), Ψ = B w
        phi = self.phi
        # Eq. (7) with K̂ = M − L1: τA = −L1 θA − L2 θ̇A + M θA,d + μ̂1 f1 + μ̂2 f2 − K̂ θL = w·φ
        tau = w[0] * phi[0] + w[1] * phi[1] + w[2] * phi[2] + w[3] * phi[3] + w[4] * phi[4]
        s = self._pe1 * e1 + self._pe2 * e2  # B̂ᵀ P e
        if not adapt:
            # Catch-up step (base.step): the measurement is a repeat, and no command of this
            # tick reaches the plant. Eq. (17) is not run, and the delay-aligned history
            # restarts: the errors that answer these ticks answer a command held by the driver,
            # not w·φ of the stored regressors. Robust laws: frozen until the error they leave
            # has settled (module docstring).
            self._history.clear()
            self._frozen_steps = max(self._frozen_steps, self._catch_up_freeze)
        elif self._frozen_steps:  # held (see _hold_align)
            self._frozen_steps -= 1
        elif self._robust:
            self._adapt_robust(w, th_a, om_a)
        else:
            # Eq. (17), φ̇ = −Γ Ψᵀ P e, Euler-integrated and projected onto the box [lo, hi].
            self.phi = self._bound_physical(
                [
                    min(max(p - dg * wi * s, lo), hi)
                    for p, dg, wi, lo, hi in zip(phi, self._dt_gains, w, self._lo, self._hi)
                ]
            )
        self.error = (e1, e2)
        self.theta_ad = th_ad
        self.model_sample = (self.model.position, self.model.velocity)  # Xm[k], for telemetry
        self.model.advance(th_ad)  # Eq. (6)
        return tau

    def _adapt_robust(self, w: tuple[float, ...], th_a: float, om_a: float) -> None:
        """Eq. (17) delay-aligned, with dead zone and σ/e-modification (module docstring)."""
        hist = self._history
        hist.append((w, self.model.position, self.model.velocity))
        if len(hist) < (hist.maxlen or 0):
            return  # not enough history since reset/hold: the regressor of this sample is unknown
        w_old = hist[0][0]  # w[k−d−1]: its command is the one the plant answered last
        _, pm, vm = hist[1]  # Xm[k−d]
        s = self._pe1 * (th_a - pm) + self._pe2 * (om_a - vm)  # B̂ᵀ P e, delay-aligned
        s0 = self._s0
        dz = s - s0 if s > s0 else (s + s0 if s < -s0 else 0.0)  # continuous dead zone
        lam = self._dt_sigma + self._dt_nu * abs(dz)  # σ-mod: σ dt; e-mod: ν |s| dt
        if self._inv_n_ref:  # normalised gradient: the step no longer grows with |w|² at large signals
            dz /= 1.0 + self._inv_n_ref * sum(g * wi * wi for g, wi in zip(self._g_rel, w_old))
        self.phi = self._bound_physical(
            [
                min(max(p - dg * wi * dz - lam * (p - p0), lo), hi)
                for p, p0, dg, wi, lo, hi in zip(
                    self.phi, self._phi0, self._dt_gains, w_old, self._lo, self._hi
                )
            ]
        )

    def estimates(self) -> tuple[float, float, float, float, float]:
        """Physical estimates (Ĵ, B̂, K̂, μ̂1, μ̂2) recovered from φ via Eq. (8)."""
        l1, l2, m, mu1, mu2 = self.phi
        j = m / self._wn2
        return j, self._zw2 * j - l2, m - l1, mu1, mu2

    def telemetry(self) -> dict[str, float]:
        j, b, k, mu1, mu2 = self.estimates()
        return {
            "theta_ad": self.theta_ad,
            "theta_am": self.model_sample[0],  # Xm of the same sample as the state: e = X − Xm (Eq. 10)
            "omega_am": self.model_sample[1],
            "error_position": self.error[0],
            "error_velocity": self.error[1],
            "j_hat": j,
            "b_hat": b,
            "k_hat": k,
            "mu1_hat": mu1,
            "mu2_hat": mu2,
            "command": self.last_command,
        }
