"""The nodes' housekeeping timers, each started at its own phase of a shared 20-ms grid.

rclpy starts a timer at its creation, so the timers of a node, whose periods (20 ms, 0.1 s, 0.5 s)
divide one another, came due together: every 0.5 s the controller ran its diagnostics (~0.7 ms
live) right after its source check (~0.4 ms), and a state arriving meanwhile waited for both
(docs/performance.md, "Where the missing answers go"). Each timer here starts at an instant
``t ≡ phase (mod GRID_S)`` of the system clock, so a timer whose period is a multiple of the grid
keeps that phase, apart from the node's other timers and from the other nodes' (:data:`PHASES`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.node import Node
from rclpy.timer import Timer

__all__ = ["GRID_S", "PHASES", "phased_timer", "delay_to_phase"]

GRID_S = 0.02
"""The grid [s]: the shortest housekeeping period (the 20-ms source checks)."""

PHASES = {
    "driver": {"backend_check": 0.000, "commanders": 0.002, "announcer": 0.004, "diagnostics": 0.006},
    "controller": {"sources": 0.008, "announcer": 0.010, "diagnostics": 0.012},
    "impedance": {"sources": 0.014, "announcer": 0.016, "diagnostics": 0.018},
}
"""Role -> timer -> phase [s] on the grid: 2 ms apart, more than any one of these callbacks takes."""


def phased_timer(node: Node, period: float, callback: Callable[[], object], phase: float) -> Timer:
    """A timer of ``node`` calling ``callback`` every ``period`` s from the next instant at ``phase`` of
    the grid (rcl starts a timer with ``autostart=False`` on its first ``reset()``).
    """
    timer = node.create_timer(period, callback, autostart=False)
    delay = delay_to_phase(time.time(), phase)

    def start() -> None:
        starter.cancel()
        timer.reset()

    starter = node.create_timer(delay, start)
    return timer


def delay_to_phase(now: float, phase: float) -> float:
    """Seconds from ``now`` (system clock [s]) to the grid's next instant at ``phase``, below GRID_S."""
    return (phase - now) % GRID_S
