"""``sea_lifecycle``: drive a lifecycle node through transitions (``ros2 lifecycle set`` without the CLI).

Usage::

    sea_lifecycle [--node /sea/sea_driver] [--timeout 30] configure activate
    sea_lifecycle --node /sea/sea_driver get

A label is resolved through the node's ``get_available_transitions``, as ``ros2 lifecycle set`` does.
A service answer can be lost (Fast DDS, ros2/rmw_fastrtps#467): each call is tried with a short
timeout and ``get_state`` asked again, but ``change_state`` is sent once and a missing answer is
recovered by reading the state.

Reference: docs/nodes.md, "Driver"; docs/safety.md, "Lifecycle requests".
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rclpy.node import Node
from rclpy.task import Future

import sea_msgs_py as contract

__all__ = ["GOAL_STATES", "LifecycleClient", "main"]

GOAL_STATES: dict[str, str] = {
    "configure": "inactive",
    "activate": "active",
    "deactivate": "inactive",
    "cleanup": "unconfigured",
    "shutdown": "finalized",
}
"""Primary state each transition label ends in when it succeeds."""

#: Seconds a transition_event subscriber must have been seen before the first transition, for a
#: target that does not report its own count (await_subscriber).
MATCH_SETTLE = 2.5
ATTEMPT_TIMEOUT = 2.0
"""Seconds to wait for one answer before asking again (a lost answer costs this much)."""


class LifecycleClient:
    """Request transitions of one lifecycle node from a helper node.

    ``wait(future, timeout)`` waits for a future; the default spins ``node``
    (for a node that no executor spins, as in ``sea_lifecycle``); a node spun
    elsewhere passes a wait that only polls.
    """

    def __init__(self, node: Node, target: str, wait: Callable[[Future, float], None] | None = None) -> None:
        self.node = node
        self.target = target.rstrip("/")
        self._spins = wait is None  # this client spins ``node`` itself
        self._wait = wait or (
            lambda future, timeout: rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
        )
        self._change = node.create_client(ChangeState, f"{self.target}/change_state")
        self._get = node.create_client(GetState, f"{self.target}/get_state")
        self._available = node.create_client(
            GetAvailableTransitions, f"{self.target}/get_available_transitions"
        )

    def _ready(self, client: Any, deadline: float) -> None:
        if not client.wait_for_service(timeout_sec=max(0.0, deadline - time.monotonic())):
            raise TimeoutError(f"{client.srv_name} did not appear")

    def _call_once(self, client: Any, request: Any, timeout: float) -> Any | None:
        future = client.call_async(request)
        self._wait(future, timeout)
        if future.done():
            return future.result()
        client.remove_pending_request(future)
        return None

    def _call(self, client: Any, request: Any, timeout: float) -> Any:
        """An idempotent call, asked again after each lost answer until ``timeout``."""
        deadline = time.monotonic() + timeout
        self._ready(client, deadline)
        while True:
            response = self._call_once(
                client, request, min(ATTEMPT_TIMEOUT, max(0.0, deadline - time.monotonic()))
            )
            if response is not None:
                return response
            if time.monotonic() >= deadline:
                raise TimeoutError(f"{client.srv_name} did not answer within {timeout:g} s")

    def await_subscriber(self, timeout: float) -> bool:
        """Wait until the target's own writer of ``transition_event`` has a subscriber; False after
        ``timeout``.

        ``transition_event`` is volatile: an event published before the target's writer
        matched a reader is lost to it. Seeing the subscriber in this process's graph is
        not enough (each participant discovers the reader on its own; a loaded target
        matched it more than 1 s later). So the target's diagnostics are read: the driver
        reports ``transition_event_subscribers`` as its own graph sees them (in
        ``sea_driver: loop``, with its ``node`` name). A target that reports nothing of
        the kind gets :data:`MATCH_SETTLE` seconds after this graph shows a subscriber.
        """
        topic = f"{self.target}/transition_event"
        seen: dict[str, int] = {}
        first_seen: list[float] = []

        def on_reports(reports: list[dict[str, str]]) -> None:
            for values in reports:
                if values.get("node") == self.target and "transition_event_subscribers" in values:
                    seen["count"] = int(values["transition_event_subscribers"])

        def done() -> bool:
            if seen.get("count", 0) > 0:
                return True
            if self.node.count_subscribers(topic) > 0:
                first_seen[:] = first_seen or [time.monotonic()]
                return (
                    "count" not in seen and time.monotonic() - first_seen[0] > MATCH_SETTLE
                )  # no report: settle
            return False

        return self._watch_diagnostics(on_reports, done, timeout)

    def await_commander(self, timeout: float) -> bool:
        """Wait until the target driver vets its ``command_source`` as a publisher of its commands;
        False after ``timeout``.

        Read from the driver's diagnostics (``commanders`` in ``sea_driver: commands``, beside the
        loop report naming the node). Activating before then runs the motor in zero-torque mode with
        no controller while an autostarted suite's load and passivity observer already move on.
        """
        seen: dict[str, bool] = {}

        def on_reports(reports: list[dict[str, str]]) -> None:
            if not any(r.get("node") == self.target for r in reports):
                return  # another driver's report
            for r in reports:
                if "commanders" in r and "command_source" in r:
                    seen["matched"] = r["command_source"] in r["commanders"].split(", ")

        return self._watch_diagnostics(on_reports, lambda: seen.get("matched", False), timeout)

    def _watch_diagnostics(
        self, on_reports: Callable[[list[dict[str, str]]], None], done: Callable[[], bool], timeout: float
    ) -> bool:
        """Feed each /diagnostics array (its statuses' key-values) to ``on_reports`` until ``done()``;
        False after ``timeout``."""
        deadline = time.monotonic() + timeout

        def on_diagnostics(msg: DiagnosticArray) -> None:
            on_reports([{kv.key: kv.value for kv in status.values} for status in msg.status])

        sub = self.node.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS, on_diagnostics, contract.DIAGNOSTICS_QOS
        )
        try:
            while time.monotonic() < deadline:
                if self._spins:
                    rclpy.spin_once(self.node, timeout_sec=0.05)
                else:
                    time.sleep(0.05)
                if done():
                    return True
            return False
        finally:
            self.node.destroy_subscription(sub)

    def get(self, timeout: float = 10.0) -> str:
        """Label of the current state, e.g. ``"active"``."""
        return self._call(self._get, GetState.Request(), timeout).current_state.label

    def available(self, timeout: float = 10.0) -> dict[str, int]:
        """Transitions available from the current state: label -> id (as ``ros2 lifecycle list``)."""
        response = self._call(self._available, GetAvailableTransitions.Request(), timeout)
        return {t.transition.label: t.transition.id for t in response.available_transitions}

    def change(self, transition: str, timeout: float = 10.0) -> bool:
        """Request ``transition`` by label; True if the node reached the transition's goal state.

        Raises ``ValueError`` if the label is not available from the node's current state.
        """
        deadline = time.monotonic() + timeout
        available = self.available(timeout)
        if transition not in available:
            raise ValueError(
                f"transition {transition!r} is not available from state {self.get(timeout)!r} of "
                f"{self.target} (available: {', '.join(sorted(available)) or 'none'})"
            )
        request = ChangeState.Request()
        request.transition.id = available[transition]
        request.transition.label = transition
        self._ready(self._change, deadline)
        future = self._change.call_async(request)
        while True:  # sent once: a request is not lost once the service is ready, only its answer can be
            self._wait(future, min(ATTEMPT_TIMEOUT, max(0.0, deadline - time.monotonic())))
            if future.done():
                return bool(future.result().success)
            state = self.get(max(ATTEMPT_TIMEOUT, deadline - time.monotonic()))
            if state == GOAL_STATES.get(transition):  # it arrived and succeeded, its answer did not
                self._change.remove_pending_request(future)
                return True
            if time.monotonic() >= deadline:
                self._change.remove_pending_request(future)
                raise TimeoutError(
                    f"{self._change.srv_name} did not answer within {timeout:g} s (state: {state})"
                )


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args") :] if "--ros-args" in argv else []
    argv = argv[: len(argv) - len(ros_args)]
    parser = argparse.ArgumentParser(prog="sea_lifecycle", description=__doc__.splitlines()[0])
    parser.add_argument("--node", default="/sea/sea_driver", help="fully qualified lifecycle node name")
    parser.add_argument(
        "--timeout", type=float, default=30.0, help="seconds to wait for each service and step"
    )
    parser.add_argument(
        "--await-subscriber",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="before the first transition, wait up to SECONDS for a subscriber of the node's "
        "transition_event (a recorder), so the recording shows every transition",
    )
    parser.add_argument(
        "--await-commander",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="with 'activate' among the steps, wait up to SECONDS before the first of them until the "
        "driver has vetted its command_source (the controller) as a publisher of its commands, "
        "so that activate follows configure at once and the loop is closed from the first tick",
    )
    parser.add_argument(
        "steps", nargs="+", help="transitions to request in order (labels, as ros2 lifecycle set), or 'get'"
    )
    opts = parser.parse_args(argv)
    rclpy.init(args=["sea_lifecycle", *ros_args])
    node = rclpy.create_node("sea_lifecycle_client")
    client = LifecycleClient(node, opts.node)
    status = 0
    try:
        if opts.await_subscriber > 0 and not client.await_subscriber(opts.await_subscriber):
            print(
                f"sea_lifecycle: no subscriber of {opts.node}/transition_event after "
                f"{opts.await_subscriber:g} s; going on (the recording may miss these transitions)",
                file=sys.stderr,
            )
        if (
            "activate" in opts.steps
            and opts.await_commander > 0
            and not client.await_commander(opts.await_commander)
        ):
            print(
                f"sea_lifecycle: {opts.node} saw no publisher of its command_source after "
                f"{opts.await_commander:g} s; activating anyway (zero torque until commands arrive)",
                file=sys.stderr,
            )
        for step in opts.steps:
            if step == "get":
                print(client.get(opts.timeout))
                continue
            ok = client.change(step, opts.timeout)
            print(f"{opts.node}: {step} {'ok' if ok else 'REFUSED'}")
            if not ok:
                status = 1
                break
    except ValueError as err:
        print(f"sea_lifecycle: {err}", file=sys.stderr)
        status = 1
    except TimeoutError as err:
        print(f"sea_lifecycle: {err}", file=sys.stderr)
        status = 2
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
