"""Driver ticks between two state stamps, when the stamps jitter but the ticks do not.

The driver ticks on absolute deadlines and stamps each state at its wake-up: late by ~20 us
typically and by up to ~0.9 ms when its loop thread waited (for the GIL, behind its own
executor's work), never early. Rounding the difference of two stamps to periods counts a late
tick (1.6 ms, then 0.4 ms) as a lost one, and the controller then stepped a catch-up step for a
tick that had not been lost and the MRAC froze its adaptation for 80 samples: ~90 times a minute
in one live run (docs/performance.md, "Where the missing answers go").
"""

from __future__ import annotations

__all__ = ["TickCounter"]


class TickCounter:
    """Counts driver ticks from one state to the next by tracking the newest state's lateness.

    The lateness L of a sample is its stamp minus its tick's deadline, estimated as the previous
    sample's L plus the stamps' difference minus the ticks counted. A new sample is at least one
    tick on, and ``n = max(1, floor((L + elapsed) / dt + 0.1))`` keeps L in [0, 0.9 dt): a late tick
    raises L for one sample, a lost one adds a period. L decays by 1/64 per sample, so after a
    driver overrun (its deadline grid restarts at the overrun) the estimate follows the new grid
    within ~100 samples.

    Parameters
    ----------
    dt_ns
        The driver's tick period [ns].
    """

    #: Share of a period the grid estimate may be off (a sample less late than the estimate).
    TOLERANCE = 0.1
    #: Right shift of the lateness decay per sample (1/64).
    DECAY_SHIFT = 6

    def __init__(self, dt_ns: int) -> None:
        if dt_ns <= 0:
            raise ValueError(f"dt_ns must be > 0, got {dt_ns}")
        self.dt_ns = dt_ns
        self._tolerance_ns = int(dt_ns * self.TOLERANCE)
        self.lateness_ns = 0

    def reset(self) -> None:
        """Forget the lateness (after a gap the next sample starts a new count)."""
        self.lateness_ns = 0

    def ticks(self, elapsed_ns: int) -> int:
        """Driver ticks from the previous sample to this one (>= 1), ``elapsed_ns`` apart in stamps."""
        dt = self.dt_ns
        ahead = self.lateness_ns + max(elapsed_ns, 0)
        n = max(1, (ahead + self._tolerance_ns) // dt)
        late = max(0, ahead - n * dt)
        self.lateness_ns = late - (late >> self.DECAY_SHIFT)
        return n
