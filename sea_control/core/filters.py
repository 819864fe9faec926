"""Small discrete-time linear filters, designed in continuous time and discretised once."""

from __future__ import annotations

from typing import Sequence

__all__ = ["DiscreteFilter"]


class DiscreteFilter:
    """y = H(z) u in transposed direct form II, from a continuous H(s) = num(s)/den(s).

    Tustin (bilinear) discretisation keeps a proper or biproper H proper and
    maps stable poles to stable poles.
    """

    def __init__(self, num: Sequence[float], den: Sequence[float], dt: float) -> None:
        # Imported here: scipy.signal costs 1.2-4 s of every node's start-up on a 2-core host, and
        # only the DOB builds a filter (the driver, MRAC and PI never do).
        from scipy.signal import cont2discrete

        numd, dend, _ = cont2discrete((list(num), list(den)), dt, method="bilinear")
        b = [float(v) for v in numd.ravel()]
        a = [float(v) for v in dend]
        a0 = a[0]
        self.b = [v / a0 for v in b]
        self.a = [v / a0 for v in a]
        self.order = len(self.a) - 1
        self.z = [0.0] * self.order
        self.dc_gain = sum(self.b) / sum(self.a)

    def reset(self, u0: float = 0.0) -> None:
        """Set the state to the steady state for a constant input ``u0``."""
        y0 = self.dc_gain * u0
        n, b, a = self.order, self.b, self.a
        # Steady state of DF2T: z[i] = sum_{j>i} (b[j] u0 − a[j] y0).
        self.z = [sum(b[j] * u0 - a[j] * y0 for j in range(i + 1, n + 1)) for i in range(n)]

    def __call__(self, u: float) -> float:
        b, a, z = self.b, self.a, self.z
        y = b[0] * u + z[0]
        n = self.order
        for i in range(n - 1):
            z[i] = b[i + 1] * u - a[i + 1] * y + z[i + 1]
        z[n - 1] = b[n] * u - a[n] * y
        return y
