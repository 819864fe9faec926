"""The second-order reference model of Eq. (6), discretised exactly (ZOH).

Both the MRAC (as its reference model) and the DOB (as its feedforward filter,
Table I "Model Q(s)") aim at this closed loop.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

__all__ = ["ReferenceModel"]


class ReferenceModel:
    """Ẋm = Am Xm + Bm θA,d with Am = [[0, 1], [−ωn², −2ζωn]], Bm = [0, ωn²]ᵀ  (Eq. 6)."""

    def __init__(self, omega_n: float, zeta: float, dt: float) -> None:
        self.omega_n, self.zeta, self.dt = omega_n, zeta, dt
        self.am = np.array([[0.0, 1.0], [-(omega_n**2), -2.0 * zeta * omega_n]])
        self.bm = np.array([0.0, omega_n**2])
        big = np.zeros((3, 3))
        big[:2, :2], big[:2, 2] = self.am, self.bm
        e = expm(big * dt)
        (self._a11, self._a12), (self._a21, self._a22) = e[:2, :2].tolist()
        self._b1, self._b2 = e[:2, 2].tolist()
        self.position = 0.0
        self.velocity = 0.0

    @property
    def discrete(self) -> tuple[np.ndarray, np.ndarray]:
        """(Ad, Bd) of the ZOH discretisation: X[k+1] = Ad X[k] + Bd θA,d[k]."""
        return np.array([[self._a11, self._a12], [self._a21, self._a22]]), np.array([self._b1, self._b2])

    def set_state(self, position: float, velocity: float) -> None:
        self.position, self.velocity = position, velocity

    def acceleration(self, command: float) -> float:
        """θ̈A,m at the current state for input θA,d."""
        return self.omega_n**2 * (command - self.position) - 2.0 * self.zeta * self.omega_n * self.velocity

    def advance(self, command: float) -> None:
        """Advance one period with θA,d held."""
        p, v = self.position, self.velocity
        self.position = self._a11 * p + self._a12 * v + self._b1 * command
        self.velocity = self._a21 * p + self._a22 * v + self._b2 * command
