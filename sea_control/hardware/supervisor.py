"""The driver's safety logic, ROS-free: which torque a tick may apply, and what latches zero torque.

The torque clamp, the command watchdog, the deflection and speed limits, the emergency-stop latch
and the fault latch (docs/safety.md). The driver node feeds the supervisor the newest command and
each sampled state and applies the torque it decides; whatever the controller asks, the decision
is zero while a latch is set, the driver is not enabled, or the command is older than the
watchdog allows, and never beyond the clamp. :class:`StateTimes` gives a command's age: the
monotonic time since the state it answers was sampled.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from enum import Enum

from sea_control.core.types import SeaState

__all__ = ["Command", "Decision", "Outcome", "SafetySupervisor", "StateTimes"]

Command = tuple[float, int, int, int]
"""One command: ``(τA, stamp [ns], sequence number, sampled [ns])``, with the stamp of the state it answers
and the monotonic time that state was sampled."""


class Outcome(Enum):
    """What a tick's decision was based on (the driver counts each)."""

    OFF = "off"  # not enabled, or a latch is set: zero torque
    STALE = "stale"  # no command, or it answers a state older than the watchdog allows: zero torque
    ON_TIME = "on_time"  # a new command answering the previous tick's state
    LATE = "late"  # a new command answering an older state
    REPEATED = "repeated"  # no new command since the last tick: the last one again (still fresh)


@dataclass(frozen=True, slots=True)
class Decision:
    """The torque of one tick and why."""

    torque: float
    outcome: Outcome
    tripped: bool = False  # this tick tripped the watchdog (the first stale tick)
    clamped: bool = False  # the command was beyond the torque limit
    age_ns: int | None = None  # monotonic age of the state the command answers (None without a command)


class SafetySupervisor:
    """Limits, watchdog and latches of one driver.

    Parameters
    ----------
    torque_limit
        Clamp |τA| <= this [N·m or N].
    deflection_limit, velocity_limit
        A sampled spring deflection or actuator/load speed beyond these latches a fault.
    watchdog_ns
        A command answering a state sampled longer ago than this [ns] is not applied.
    speed_edge
        The drive's reportable speed range: a reading pinned at its edge latches a fault, since the
        true speed is at or beyond it (``inf``: no such edge).
    """

    def __init__(
        self,
        torque_limit: float = math.nan,
        deflection_limit: float = math.inf,
        velocity_limit: float = math.inf,
        watchdog_ns: int = 0,
        speed_edge: float = math.inf,
    ) -> None:
        self.torque_limit = torque_limit
        self.deflection_limit = deflection_limit
        self.velocity_limit = velocity_limit
        self.watchdog_ns = watchdog_ns
        self.speed_edge = speed_edge
        self.estop = False
        self.fault: str | None = None
        self.watchdog_tripped = False
        self._applied_seq = 0

    @property
    def latched(self) -> bool:
        """An e-stop or a fault holds the torque at zero until :meth:`clear`."""
        return self.estop or self.fault is not None

    def decide(self, enabled: bool, command: Command | None, now_ns: int, previous_stamp: int) -> Decision:
        """The torque for this tick from the newest ``command`` at monotonic time ``now_ns``.

        ``previous_stamp`` is the stamp of the state the previous tick published: a new command
        answering it is on time.
        """
        if not enabled or self.latched:
            return Decision(0.0, Outcome.OFF)
        if command is None or now_ns - command[3] > self.watchdog_ns:
            tripped = not self.watchdog_tripped
            self.watchdog_tripped = True
            return Decision(
                0.0, Outcome.STALE, tripped=tripped, age_ns=None if command is None else now_ns - command[3]
            )
        self.watchdog_tripped = False
        tau, stamp, seq, sampled = command
        if seq != self._applied_seq:
            self._applied_seq = seq
            outcome = Outcome.ON_TIME if stamp == previous_stamp else Outcome.LATE
        else:
            outcome = Outcome.REPEATED
        lim = self.torque_limit
        clamped = not tau <= lim or not tau >= -lim  # NaN too (the wire decoder already refuses it)
        if clamped:
            tau = lim if tau > 0 else (-lim if tau < 0 else 0.0)
        return Decision(tau, outcome, clamped=clamped, age_ns=now_ns - sampled)

    def violation(self, state: SeaState | None, velocity_pinned: bool = False) -> str | None:
        """Why ``state`` is outside the hard limits (None if within, or no state yet)."""
        if state is None:
            return None
        deflection = state.theta_a - state.theta_l  # the sampled state, as a hardware driver sees it
        if abs(deflection) > self.deflection_limit:
            return f"spring deflection {deflection:.4g} beyond limit {self.deflection_limit:g}"
        speed = max(abs(state.omega_a), abs(state.omega_l))
        if speed > self.velocity_limit:
            return f"speed {speed:.4g} beyond limit {self.velocity_limit:g}"
        if velocity_pinned:
            return (
                f"actuator speed reading {state.omega_a:.4g} pinned at the drive's range edge "
                f"+-{self.speed_edge:g}: the true speed is at or beyond it"
            )
        return None

    def check(self, state: SeaState, velocity_pinned: bool = False) -> str | None:
        """Latch a fault if ``state`` violates a limit; return the reason if this call latched it."""
        if self.fault is not None:
            return None
        reason = self.violation(state, velocity_pinned)
        if reason:
            self.fault = reason
        return reason

    def latch_fault(self, reason: str) -> bool:
        """Latch ``reason`` unless a fault is latched already; True if this call latched it."""
        if self.fault is not None:
            return False
        self.fault = reason
        return True

    def latch_backend_fault(self, reason: str) -> None:
        """Latch a fault of the backend itself, over any latched before: the backend has stopped, and
        only the error path (configure again) leads out."""
        self.fault = reason

    def rearm(self) -> None:
        """A fresh start (configure; activate once the backend is enabled): no fault, watchdog not
        tripped. An e-stop stays latched until :meth:`clear`."""
        self.fault = None
        self.watchdog_tripped = False

    def emergency_stop(self) -> None:
        """Latch the e-stop: zero torque until :meth:`clear`."""
        self.estop = True

    def clear(self) -> str:
        """Release the e-stop and the fault (the caller checked the cause is gone); say what was latched."""
        was = "e-stop" if self.estop else "nothing latched"
        if self.fault:
            was = f"{was}; fault '{self.fault}'"
        self.estop = False
        self.fault = None
        return was


class StateTimes:
    """Monotonic sampling time of each recently published state, by its ROS stamp.

    A command carries the stamp of the state it answers; the watchdog ages it
    by the monotonic time at which that state was sampled, found by the exact
    stamp. A step of the wall clock (which the stamps come from) can then
    neither make a stale command look fresh nor a fresh one stale, and a stamp
    that matches no state published within ``window_ns`` is never applied.
    """

    def __init__(self, window_ns: int) -> None:
        self._window = window_ns
        self._by_stamp: dict[int, int] = {}
        self._order: collections.deque[tuple[int, int]] = collections.deque()

    def add(self, stamp_ns: int, mono_ns: int) -> None:
        """Record a published state; forget those sampled more than the window before it."""
        self._by_stamp[stamp_ns] = mono_ns
        self._order.append((stamp_ns, mono_ns))
        horizon = mono_ns - self._window
        while self._order[0][1] < horizon:
            old, _ = self._order.popleft()
            if self._by_stamp.get(old, horizon) < horizon:
                del self._by_stamp[old]

    def sampled_at(self, stamp_ns: int) -> int | None:
        """Monotonic sampling time of the state stamped ``stamp_ns`` (None: no such state in the window)."""
        return self._by_stamp.get(stamp_ns)
