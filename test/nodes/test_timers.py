"""Phased timers: each housekeeping timer at its own phase of the shared grid, apart from the others."""

from __future__ import annotations

import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

from sea_control.nodes.timers import GRID_S, PHASES, phased_timer, since_phase
from sea_node_harness import wait_for


def test_the_phases_are_on_the_grid_and_apart() -> None:
    phases = sorted(p for timers in PHASES.values() for p in timers.values())
    assert all(0.0 <= p < GRID_S for p in phases)
    gaps = [b - a for a, b in zip(phases, phases[1:])] + [GRID_S - phases[-1] + phases[0]]
    assert min(gaps) >= 0.0019, "timers of every node 2 ms apart, the grid wrapping round"


@pytest.mark.parametrize(
    ("now", "phase", "since"),
    [(100.0005, 0.000, 0.0005), (100.003, 0.008, 0.015), (100.009, 0.008, 0.001), (100.0195, 0.018, 0.0015)],
)
def test_the_time_since_the_phase_wraps_on_the_grid(now: float, phase: float, since: float) -> None:
    assert since_phase(now, phase) == pytest.approx(since, abs=1e-9)


@pytest.mark.parametrize("executor_type", [EventsExecutor, SingleThreadedExecutor])
def test_timers_created_together_come_due_at_their_phases(ros_domain, executor_type: type) -> None:
    """Plain rclpy timers created together come due together; phased ones 10 ms apart here."""
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain.domain_id)
    node = rclpy.create_node("phased", context=context)
    calls: list[str] = []
    period = 2 * GRID_S
    late = phased_timer(node, period, lambda: calls.append("late"), 0.015)
    early = phased_timer(node, period, lambda: calls.append("early"), 0.005)
    plain = [node.create_timer(period, lambda: calls.append("plain")) for _ in range(2)]
    executor = executor_type(context=context)  # after the timers, as in the nodes
    executor.add_node(node)
    time.sleep(3 * GRID_S)  # the nodes spin well after creating their timers: every starter is overdue
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(0.05)

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        wait_for(lambda: {"early", "late"} <= set(calls), 10.0, "both phased timers running")
        due = [t.time_until_next_call() for t in (early, late, *plain)]
        assert None not in due
        # On the grid: each phased timer started at the first instant of its phase after spinning.
        apart = [((b - a) * 1e-9) % GRID_S for a, b in (due[:2], due[2:])]
        # A starter polls every 0.5 ms and starts its timer within 1 ms of the phase (or 20 ms later).
        assert apart[0] == pytest.approx(0.010, abs=0.0025), apart
        assert min(apart[1], GRID_S - apart[1]) < 0.0025, apart
    finally:
        stop.set()
        spinner.join(5.0)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
