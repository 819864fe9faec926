"""Cascaded torque-velocity PI control, the SEA baseline (Pratt et al., Wyeth; Vallery et al.).

An outer PI on the load-torque error gives a desired actuator velocity; an inner
PI on the velocity error gives the actuator torque. Integrators are clamped
(anti-windup) so a saturated or blocked actuator cannot wind them up.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import check_ranges, param
from ..types import SeaState
from .base import TorqueController

__all__ = ["PiConfig", "CascadedPi"]


@dataclass(frozen=True)
class PiConfig:
    """Gains of the cascaded PI (defaults tuned for the paper's linear test bed, Table I)."""

    kp_torque: float = param(0.06, "Torque loop proportional gain [(m/s)/N or (rad/s)/(N m)]", 0.0, 1e6)
    ki_torque: float = param(0.4, "Torque loop integral gain [per s]", 0.0, 1e6)
    kp_velocity: float = param(150.0, "Velocity loop proportional gain [N s/m or N m s/rad]", 0.0, 1e9)
    ki_velocity: float = param(2000.0, "Velocity loop integral gain [N/m or N m/rad]", 0.0, 1e9)
    velocity_integral_limit: float = param(
        100.0, "Anti-windup bound on the velocity loop integral term [N or N m]", 0.0, 1e9
    )
    torque_integral_limit: float = param(
        1.0, "Anti-windup bound on the torque loop integral term [m/s or rad/s]", 0.0, 1e6
    )

    def __post_init__(self) -> None:
        check_ranges(self)


class CascadedPi(TorqueController[PiConfig]):
    """ω_d = PI_τ(τL,d − τL);  τA = PI_ω(ω_d − θ̇A)."""

    name = "pi"
    config_type = PiConfig

    def _configure(self, config: PiConfig) -> None:
        self.config = config

    def _reset(self) -> None:
        self.i_torque = 0.0
        self.i_velocity = 0.0
        self.omega_d = 0.0

    def _compute(self, state: SeaState, tau_ld: float) -> float:
        c, dt = self.config, self.dt
        e_t = tau_ld - state.tau_l
        lim_t = c.torque_integral_limit
        self.i_torque = min(max(self.i_torque + c.ki_torque * e_t * dt, -lim_t), lim_t)
        self.omega_d = c.kp_torque * e_t + self.i_torque
        e_v = self.omega_d - state.omega_a
        lim_v = c.velocity_integral_limit
        self.i_velocity = min(max(self.i_velocity + c.ki_velocity * e_v * dt, -lim_v), lim_v)
        return c.kp_velocity * e_v + self.i_velocity

    def telemetry(self) -> dict[str, float]:
        return {
            "omega_d": self.omega_d,
            "integral_torque": self.i_torque,
            "integral_velocity": self.i_velocity,
            "command": self.last_command,
        }
