"""Disturbance-observer torque control of an SEA (Kong, Bae & Tomizuka 2009; paper ref. [10]).

Structure as in docs/design.md ("The disturbance observer"): a reference
filter (the same second-order model as Eq. 6, Table I "Model Q(s)") gives
θA,m and its derivatives; the command is u = P_n⁻¹θA,m + C(s)(θA,m − θA) − d̂ with the nominal plant
P_n(s) = 1/(Ĵs² + B̂s + K̂), the PD controller C(s) = K_P + K_D s and the
disturbance estimate d̂ = Q(s)[P_n⁻¹(s)θA − u]. Q P_n⁻¹ is discretised as one
biproper filter, and the previous sample's u enters d̂ (no algebraic loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..filters import DiscreteFilter
from ..params import check_ranges, param
from ..reference_model import ReferenceModel
from ..types import SeaState
from .base import TorqueController

__all__ = ["DobConfig", "Dob"]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class DobConfig:
    """Nominal plant and gains of the DOB (defaults: Table I)."""

    j_hat: float = param(0.5, "Nominal inertia/mass J_hat of P_n(s)", 1e-9, 1e6)
    b_hat: float = param(10.0, "Nominal damping B_hat of P_n(s)", 0.0, 1e6)
    k_hat: float = param(1075.0, "Nominal spring constant K_hat of P_n(s)", 1e-9, 1e9)
    omega_n: float = param(
        TWO_PI * 10.0, "Reference filter natural frequency [rad/s] (Table I: 10 Hz)", 1e-3, 1e5
    )
    zeta: float = param(1.0, "Reference filter damping ratio (Table I: 1)", 1e-3, 100.0)
    q_omega: float = param(
        TWO_PI * 10.0, "Q(s) low-pass natural frequency [rad/s] (Table I: 10 Hz)", 1e-3, 1e5
    )
    q_zeta: float = param(1.0, "Q(s) damping ratio (Table I: 1)", 1e-3, 100.0)
    kp: float = param(100.0, "PD controller proportional gain K_P (Table I: 100)", 0.0, 1e9)
    kd: float = param(10.0, "PD controller derivative gain K_D (Table I: 10)", 0.0, 1e9)

    def __post_init__(self) -> None:
        check_ranges(self)


class Dob(TorqueController[DobConfig]):
    """DOB torque controller: feedforward P_n⁻¹θA,m, PD feedback, disturbance rejection through Q(s)."""

    name = "dob"
    config_type = DobConfig
    model: ReferenceModel  # these three are set by _configure/_reset and kept across reconfigurations
    _theta_last: float
    _u_last: float

    def _configure(self, config: DobConfig) -> None:
        self.config = config
        wq2 = config.q_omega**2
        q_den = [1.0, 2.0 * config.q_zeta * config.q_omega, wq2]
        theta_last = self._theta_last if hasattr(self, "_theta_last") else 0.0
        u_last = self._u_last if hasattr(self, "_u_last") else 0.0
        pos = self.model.position if hasattr(self, "model") else 0.0
        vel = self.model.velocity if hasattr(self, "model") else 0.0
        self._q_pinv = DiscreteFilter(
            [wq2 * config.j_hat, wq2 * config.b_hat, wq2 * config.k_hat], q_den, self.dt
        )
        self._q = DiscreteFilter([wq2], q_den, self.dt)
        self.model = ReferenceModel(config.omega_n, config.zeta, self.dt)
        self.model.set_state(pos, vel)
        self._q_pinv.reset(theta_last)
        self._q.reset(u_last)

    def _reset(self) -> None:
        self.model.set_state(0.0, 0.0)
        self._q_pinv.reset(0.0)
        self._q.reset(0.0)
        self._u_last = 0.0
        self._theta_last = 0.0
        self.d_hat = 0.0
        self.theta_ad = 0.0
        self.model_sample = (0.0, 0.0)

    def _align(self, state: SeaState) -> None:
        self._reset()
        self.model.set_state(state.theta_a, state.omega_a)
        self._theta_last = state.theta_a
        self._q_pinv.reset(state.theta_a)

    def _compute(self, state: SeaState, tau_ld: float) -> float:
        c = self.config
        th_a = state.theta_a
        th_ad = tau_ld / c.k_hat + state.theta_l  # θA,d = τL,d/K̂ + θL (docs/design.md, DOB loop step 1)
        m = self.model
        acc = m.acceleration(th_ad)
        u_ff = c.j_hat * acc + c.b_hat * m.velocity + c.k_hat * m.position  # P_n⁻¹ θA,m
        u_fb = c.kp * (m.position - th_a) + c.kd * (m.velocity - state.omega_a)  # C(s)
        d_hat = self._q_pinv(th_a) - self._q(self._u_last)  # Q[P_n⁻¹θA − u], u from the previous sample
        u = u_ff + u_fb - d_hat
        self._u_last = u
        self._theta_last = th_a
        self.d_hat = d_hat
        self.theta_ad = th_ad
        self.model_sample = (m.position, m.velocity)  # θA,m of this sample, for telemetry
        m.advance(th_ad)
        return u

    def telemetry(self) -> dict[str, float]:
        return {
            "theta_ad": self.theta_ad,
            "theta_am": self.model_sample[0],  # same sample as the state (not the advanced model)
            "omega_am": self.model_sample[1],
            "disturbance": self.d_hat,
            "command": self.last_command,
        }
