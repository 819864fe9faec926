"""Impedance control with the passivity observer and the impedance passivity controller.

Sec. III: the impedance law Eq. (22) with τ_ref per Eq. (23), the passivity
observer (PO) of Eq. (27) in discrete time, and the iPC of Eq. (30), which
blends the desired impedance Z_d toward a passively renderable Z_d* as the
observed physical energy E_P falls from E_U to E_L.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

from .config import from_mapping, require
from .controllers.base import BUMPLESS_TIME_CONSTANT
from .params import check_ranges, param
from .signals import Signal, make_signal
from .types import SeaState

__all__ = ["ImpedanceConfig", "PassivityObserver", "ipc_blend", "ImpedanceController"]


@dataclass(frozen=True)
class ImpedanceConfig:
    """Desired impedance Z_d, passive impedance Z_d* and the iPC's interpolation region."""

    stiffness: float = param(2150.0, "Desired stiffness K_d of Z_d (Eq. 22) [N/m or N m/rad]", 0.0, 1e9)
    damping: float = param(0.0, "Desired damping B_d of Z_d [N s/m or N m s/rad]", 0.0, 1e9)
    stiffness_star: float = param(
        107.5, "Passive stiffness K_d* of Z_d* (Eq. 30), rendered when E_P <= E_L", 0.0, 1e9
    )
    damping_star: float = param(0.0, "Passive damping B_d* of Z_d*", 0.0, 1e9)
    e_lower: float = param(0.001, "E_L: lower limit of the iPC interpolation region [J]", 0.0, 1e9)
    e_upper: float = param(0.05, "E_U: upper limit of the iPC interpolation region [J]", 0.0, 1e9)
    e_initial: float = param(0.0, "E_P(0): initial physical interaction energy [J]", -1e9, 1e9)
    ipc_enabled: bool = param(True, "Apply the iPC (Eq. 30); off renders Z_d regardless of E_P")
    degraded_interval: float = param(
        0.01,
        (
            "A sample interval longer than this [s] (late or missing samples) is integrated conservatively "
            "and starts degraded_hold"
        ),
        1e-6,
        10.0,
    )
    degraded_hold: float = param(
        0.5,
        (
            "After a degraded interval the iPC renders Z_d* (f = 1) for this long [s]; "
            "0: only the conservative integral"
        ),
        0.0,
        60.0,
    )
    degraded_release: float = param(
        0.2,
        (
            "After degraded_hold, f returns to Eq. (30)'s value with this time constant [s], from "
            "above (never less passive than Eq. 30); 0: at once"
        ),
        0.0,
        60.0,
    )
    # A signal spec, not a scalar parameter: a factory default keeps it out of the ROS
    # parameters declared from the scalar fields (the node declares ``reference.*`` itself).
    reference: Any = dataclasses.field(
        default_factory=float,
        metadata={
            "description": "The reference: a signal spec or a constant",
            "min": -math.inf,
            "max": math.inf,
        },
    )

    def __post_init__(self) -> None:
        check_ranges(self)
        require(
            self.e_lower < self.e_upper,
            "e_lower",
            f"E_L ({self.e_lower:g} J) must be < E_U ({self.e_upper:g} J)",
        )
        make_signal(self.reference)

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None) -> "ImpedanceConfig":
        return from_mapping(cls, params)


def ipc_blend(e_p: float, e_lower: float, e_upper: float) -> float:
    """f(E_P) of Eq. (30): 0 above E_U, 1 below E_L, linear in between."""
    if e_p >= e_upper:
        return 0.0
    if e_p <= e_lower:
        return 1.0
    return (e_upper - e_p) / (e_upper - e_lower)


class PassivityObserver:
    """E_P(t) = ∫ τ'_L (−θ̇L) dλ, Eq. (27), on sampled data.

    The integral is taken over the measured load displacement with the
    trapezoidal rule, E_P[k] = E_P[k−1] − ½(τ'_L[k] + τ'_L[k−1])(θL[k] − θL[k−1]),
    which needs no differentiated velocity and is exact for piecewise-linear
    torque-displacement paths (Hannaford & Ryu 2002 use the rectangle rule).
    """

    def __init__(self, e_initial: float = 0.0) -> None:
        self.reset(e_initial)

    def reset(self, e_initial: float = 0.0) -> None:
        self.energy = e_initial
        self._last: tuple[float, float] | None = None

    def update(self, tau_prime: float, theta_l: float, conservative: bool = False) -> float:
        """Add one sample (τ'_L, θL) and return E_P.

        ``conservative`` (samples were late or missing, so the path between the two is not
        seen): the interval is charged with the end torque that gives the lower E_P, which
        bounds the energy from below for any path along which τ'_L moves monotonically.
        """
        if self._last is not None:
            tau0, th0 = self._last
            d = theta_l - th0
            self.energy -= max(tau_prime * d, tau0 * d) if conservative else 0.5 * (tau_prime + tau0) * d
        self._last = (tau_prime, theta_l)
        return self.energy


class ImpedanceController:
    """τL,d from the load state: Eq. (22) with the iPC's Z'_d of Eq. (30).

    Z_d here is a spring-damper, τL,d = K'_d(θL,d − θL) + B'_d(θ̇L,d − θ̇L), with
    K'_d = K_d + f(E_P)(K_d* − K_d) and B'_d likewise.

    A live change of K_d, B_d, K_d* or B_d* is bumpless: the gains used move to
    the new values with the time constant the torque controllers' bumpless
    transfer uses (``BUMPLESS_TIME_CONSTANT``, 50 ms), so τL,d does not step by
    ΔK·(θL,d − θL) in one tick; the gains in use always lie between the old and
    the new ones.
    """

    def __init__(self, config: ImpedanceConfig, dt: float = 1e-3) -> None:
        self.dt = dt
        self.config = config
        self._reference: Signal = make_signal(config.reference)
        self.observer = PassivityObserver(config.e_initial)
        self._t_last: float | None = None
        self._degraded_until = -math.inf
        self._releasing = False  # f on its way from the hold's 1 back to Eq. (30)'s value
        self.degraded_intervals = 0
        self.gains = self._targets()  # (K_d, B_d, K_d*, B_d*) in use
        self.f = 0.0
        self.k_rendered = config.stiffness
        self.b_rendered = config.damping
        self.tau_ld = 0.0
        self.tau_prime = 0.0

    def _targets(self) -> tuple[float, float, float, float]:
        c = self.config
        return (c.stiffness, c.damping, c.stiffness_star, c.damping_star)

    def reset(self) -> None:
        self.observer.reset(self.config.e_initial)
        self._t_last = None
        self._degraded_until = -math.inf
        self._releasing = False
        self.gains = self._targets()
        self.f = 0.0
        self.tau_ld = 0.0

    def reconfigure(self, params: Mapping[str, Any]) -> None:
        """Validate and apply new settings at the next sample; E_P is kept."""
        merged = {**dataclasses.asdict(self.config), **dict(params)}
        new = from_mapping(ImpedanceConfig, merged)
        self._reference = make_signal(new.reference)
        self.config = new

    def step(self, state: SeaState) -> float:
        """One sample: observe E_P, blend the impedance, return τL,d."""
        c = self.config
        t = state.t
        elapsed = (
            max(0.0, t - self._t_last) if self._t_last is not None else self.dt
        )  # from the sample stamps
        self._t_last = t
        degraded = elapsed > c.degraded_interval
        if degraded:
            self.degraded_intervals += 1
            self._degraded_until = t + c.degraded_hold
        a = 1.0 - math.exp(-elapsed / BUMPLESS_TIME_CONSTANT)  # bumpless gain changes: first-order approach
        k_d, b_d, k_star, b_star = (
            target if abs(target - g) <= 1e-9 * max(abs(target), 1.0) else g + a * (target - g)
            for g, target in zip(self.gains, self._targets())
        )
        self.gains = (k_d, b_d, k_star, b_star)
        th_ld, om_ld = self._reference.value(t), self._reference.rate(t)
        # Eq. (23): τ'_L = τL − τ_ref, with τ_ref the torque the reference path asks for
        # (ideal tracking, using the impedance rendered at the previous sample).
        self.tau_prime = state.tau_l - (self.k_rendered * th_ld + self.b_rendered * om_ld)
        e_p = self.observer.update(self.tau_prime, state.theta_l, conservative=degraded)
        f = ipc_blend(e_p, c.e_lower, c.e_upper) if c.ipc_enabled else 0.0  # Eq. (30)
        if c.ipc_enabled and t < self._degraded_until:
            f, self._releasing = 1.0, True  # the loop is degraded: the passive Z_d* until it recovers
        elif c.ipc_enabled and self._releasing:
            # Leaving Z_d*: f approaches Eq. (30)'s value from above with the time constant
            # degraded_release instead of stepping to it, which stepped τL,d by
            # (K_d - K_d*)(1 - f)(θL,d - θL) in one sample (6 N live after a 10-ms host pause; the
            # MRAC's B̂ moved by up to 5 N s/m on it, docs/mrac_robustness.md "Host pauses").
            # Never less passive than Eq. (30): f stays at or above its value.
            tau = c.degraded_release
            released = self.f + (1.0 - math.exp(-elapsed / tau) if tau > 0.0 else 1.0) * (f - self.f)
            self._releasing = released - f > 1e-6
            f = max(f, released)
        else:
            self._releasing = False
        self.f = f
        self.k_rendered = k_d + self.f * (k_star - k_d)  # Eq. (30)
        self.b_rendered = b_d + self.f * (b_star - b_d)
        self.tau_ld = self.k_rendered * (th_ld - state.theta_l) + self.b_rendered * (
            om_ld - state.omega_l
        )  # Eq. (22)
        return self.tau_ld

    @property
    def energy(self) -> float:
        return self.observer.energy

    def telemetry(self) -> dict[str, float]:
        return {
            "energy": self.observer.energy,
            "f": self.f,
            "stiffness_rendered": self.k_rendered,
            "damping_rendered": self.b_rendered,
            "tau_ld": self.tau_ld,
            "tau_l_prime": self.tau_prime,
            "e_lower": self.config.e_lower,  # the iPC's interpolation region, for plotting E_P against it
            "e_upper": self.config.e_upper,
        }
