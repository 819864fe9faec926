"""Phased timers: each housekeeping timer at its own phase of the shared grid, apart from the others."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from sea_control.nodes.timers import GRID_S, PHASES, AfterStates, phased_timer, since_phase
from sea_node_harness import wait_for


@contextmanager
def node_in(ros_domain, name: str) -> Iterator[Node]:  # type: ignore[no-untyped-def]
    """A node in its own context on the test's domain, destroyed with the context after the block."""
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain.domain_id)
    node = rclpy.create_node(name, context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


@contextmanager
def spinning(executor: Executor) -> Iterator[None]:
    """``executor`` spun in a thread for the block, then shut down."""
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(0.05)

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        yield
    finally:
        stop.set()
        spinner.join(5.0)
        executor.shutdown()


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
    with node_in(ros_domain, "phased") as node:
        calls: list[str] = []
        period = 2 * GRID_S
        late = phased_timer(node, period, lambda: calls.append("late"), 0.015)
        early = phased_timer(node, period, lambda: calls.append("early"), 0.005)
        plain = [node.create_timer(period, lambda: calls.append("plain")) for _ in range(2)]
        executor = executor_type(context=node.context)  # after the timers, as in the nodes
        executor.add_node(node)
        time.sleep(3 * GRID_S)  # the nodes spin well after creating their timers: every starter is overdue
        with spinning(executor):
            wait_for(lambda: {"early", "late"} <= set(calls), 10.0, "both phased timers running")
            due = [t.time_until_next_call() for t in (early, late, *plain)]
        assert None not in due
        # On the grid: each phased timer started at the first instant of its phase after spinning.
        apart = [((b - a) * 1e-9) % GRID_S for a, b in (due[:2], due[2:])]
        # A starter polls every 0.5 ms and starts its timer within 1 ms of the phase (or 20 ms later).
        assert apart[0] == pytest.approx(0.010, abs=0.0025), apart
        assert min(apart[1], GRID_S - apart[1]) < 0.0025, apart


def test_housekeeping_runs_after_states_one_at_a_time_and_on_its_timer_without_them(ros_domain) -> None:
    with node_in(ros_domain, "after_states") as node:
        calls: list[str] = []
        live = AfterStates(idle_s=3600.0)  # a state came an instant ago, for the whole test
        live.timer(node, GRID_S, lambda: calls.append("a"), 0.0)
        live.timer(node, GRID_S, lambda: calls.append("b"), 0.010)
        handled = live.after(lambda _data: calls.append("state"))
        handled(b"")
        idle = AfterStates()  # no state ever: its timer calls at once
        idle.timer(node, GRID_S, lambda: calls.append("idle"), 0.005)
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        with spinning(executor):
            wait_for(lambda: live.pending == 2 and "idle" in calls, 10.0, "both deferred, the idle one run")
            wait_for(lambda: calls.count("idle") >= 3, 10.0, "the idle timer keeps running")
            assert live.pending == 2, "a callback already due is not queued twice"
            ran = [c for c in calls if c != "idle"]
            assert ran == ["state"], "nothing deferred runs before the next state"
            handled(b"")
            handled(b"")  # FIFO: the second runs the other one, though the first may be due again
        ran = [c for c in calls if c != "idle"]
        assert ran[:2] == ["state", "state"] and ran[3] == "state"
        assert sorted((ran[2], ran[4])) == ["a", "b"], ran
