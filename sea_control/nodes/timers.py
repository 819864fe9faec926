"""The nodes' housekeeping timers, each started at its own phase of a shared 20-ms grid.

rclpy starts a timer at its creation, so the timers of a node, whose periods (20 ms, 0.1 s, 0.5 s)
divide one another, came due together: every 0.5 s the controller ran its diagnostics (~0.7 ms
live) right after its source check (~0.4 ms), and a state arriving meanwhile waited for both
(docs/performance.md, "Where the missing answers go"). Each timer here starts at an instant
``t ≡ phase (mod GRID_S)`` of the system clock, so a timer whose period is a multiple of the grid
keeps that phase, apart from the node's other timers and from the other nodes' (:data:`PHASES`).

The controller and the impedance node answer each state on their executor thread, so a timer
callback running when a state arrives delays its answer: :class:`AfterStates` runs theirs right
after a state was handled instead, when the next one is most of a period away. The driver times
its own in the loop's idle time (:meth:`~sea_control.nodes.loop_timing.DeadlineLoop.in_slack`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from rclpy.node import Node
from rclpy.timer import Timer

__all__ = ["GRID_S", "PHASES", "AfterStates", "phased_timer", "since_phase"]

GRID_S = 0.02
"""The grid [s]: the shortest housekeeping period (the 20-ms source checks)."""

PHASES = {
    "driver": {"backend_check": 0.000, "commanders": 0.002, "announcer": 0.004, "diagnostics": 0.006},
    "controller": {"sources": 0.008, "announcer": 0.010, "diagnostics": 0.012},
    "impedance": {"sources": 0.014, "announcer": 0.016, "diagnostics": 0.018},
}
"""Role -> timer -> phase [s] on the grid: 2 ms apart, more than any one of these callbacks takes."""

_POLL_S = 0.0005
_START_WINDOW_S = 0.001
"""The starter polls every 0.5 ms and starts its timer in the first 1 ms after the phase."""


def phased_timer(node: Node, period: float, callback: Callable[[], object], phase: float) -> Timer:
    """A timer of ``node`` calling ``callback`` every ``period`` s from an instant at ``phase`` of the grid.

    rcl starts a timer created with ``autostart=False`` on its first ``reset()``, and a one-shot
    starter would come due with the others if the executor starts spinning later than the grid
    period after the node's creation (the nodes' executors do): so a starter polls until the phase
    comes round, then starts the timer and stops.
    """
    timer = node.create_timer(period, callback, autostart=False)

    def start() -> None:
        if since_phase(time.time(), phase) < _START_WINDOW_S:
            starter.cancel()
            timer.reset()

    starter = node.create_timer(_POLL_S, start)
    return timer


def since_phase(now: float, phase: float) -> float:
    """Seconds since the grid's last instant at ``phase`` before ``now`` (system clock [s]), below GRID_S."""
    return (now - phase) % GRID_S


class AfterStates:
    """Housekeeping timers whose callbacks run right after the node has handled a state.

    A timer made by :meth:`timer` marks its callback due; the state callback wrapped by
    :meth:`after` runs one due callback after each state (one, so that two never stack into the
    next state's arrival). With no state for ``idle_s`` (no driver yet, or a dead one), the timer
    runs its callback itself, so the diagnostics and the source checks never stop.
    """

    def __init__(self, idle_s: float = 0.05) -> None:
        self._idle_s = idle_s
        self._due: list[Callable[[], object]] = []
        self._last_state = -math.inf

    @property
    def pending(self) -> int:
        """Callbacks due, waiting for the next state."""
        return len(self._due)

    def timer(self, node: Node, period: float, callback: Callable[[], object], phase: float) -> Timer:
        """A :func:`phased_timer` that defers ``callback`` to the next state while states arrive."""

        def come_due() -> None:
            if time.monotonic() - self._last_state > self._idle_s:
                callback()
            elif callback not in self._due:
                self._due.append(callback)

        return phased_timer(node, period, come_due, phase)

    def after(self, handle: Callable[[bytes], None]) -> Callable[[bytes], None]:
        """``handle`` (a raw state callback), then the oldest due housekeeping callback."""

        def handled(data: bytes) -> None:
            try:
                handle(data)
            finally:
                self._last_state = time.monotonic()
                if self._due:
                    self._due.pop(0)()

        return handled
