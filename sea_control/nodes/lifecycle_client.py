"""``sea_lifecycle``: drive a lifecycle node through transitions (``ros2 lifecycle set`` without the CLI).

Usage::

    sea_lifecycle [--node /sea/sea_driver] [--timeout 30] configure activate
    sea_lifecycle --node /sea/sea_driver get

As ``ros2 lifecycle set`` does, a label is resolved through the node's
``get_available_transitions`` service, so ``shutdown`` works from every
primary state and a transition that is not available from the current state
is refused here, naming the ones that are, without being sent.

A service answer can be lost: Fast DDS drops a response when the server has
not yet matched the client's fresh response reader within 100 ms
(ros2/rmw_fastrtps#467), which on a loaded machine happens to the first call
of a new client. Each call is therefore attempted with a short per-attempt
timeout; a lost ``change_state`` answer is recovered by reading the state
(the transition is not sent twice once the node has moved), so the exit
status is exact. Non-zero if a service never appears (2) or a transition is
refused (1).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Callable

import rclpy
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rclpy.node import Node
from rclpy.task import Future

__all__ = ["GOAL_STATES", "LifecycleClient", "main"]

GOAL_STATES: dict[str, str] = {
    "configure": "inactive",
    "activate": "active",
    "deactivate": "inactive",
    "cleanup": "unconfigured",
    "shutdown": "finalized",
}
"""Primary state each transition label ends in when it succeeds."""

_TRANSITION_STATES = {"configuring", "activating", "deactivating", "cleaningup", "shuttingdown", "errorprocessing"}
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
        self._wait = wait or (lambda future, timeout: rclpy.spin_until_future_complete(node, future, timeout_sec=timeout))
        self._change = node.create_client(ChangeState, f"{self.target}/change_state")
        self._get = node.create_client(GetState, f"{self.target}/get_state")
        self._available = node.create_client(GetAvailableTransitions, f"{self.target}/get_available_transitions")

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
            response = self._call_once(client, request, min(ATTEMPT_TIMEOUT, max(0.0, deadline - time.monotonic())))
            if response is not None:
                return response
            if time.monotonic() >= deadline:
                raise TimeoutError(f"{client.srv_name} did not answer within {timeout:g} s")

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
            raise ValueError(f"transition {transition!r} is not available from state {self.get(timeout)!r} of "
                             f"{self.target} (available: {', '.join(sorted(available)) or 'none'})")
        request = ChangeState.Request()
        request.transition.id = available[transition]
        request.transition.label = transition
        self._ready(self._change, deadline)
        start = self.get(timeout)
        while True:
            response = self._call_once(self._change, request, min(ATTEMPT_TIMEOUT, max(0.0, deadline - time.monotonic())))
            if response is not None:
                return bool(response.success)
            state = self.get(max(ATTEMPT_TIMEOUT, deadline - time.monotonic()))
            while state in _TRANSITION_STATES and time.monotonic() < deadline:  # it is working on it
                time.sleep(0.05)
                state = self.get(max(ATTEMPT_TIMEOUT, deadline - time.monotonic()))
            if state != start:  # the request arrived, its answer did not
                return state == GOAL_STATES.get(transition, state)
            if time.monotonic() >= deadline:
                raise TimeoutError(f"{self._change.srv_name} did not answer within {timeout:g} s")


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    argv = argv[: len(argv) - len(ros_args)]
    parser = argparse.ArgumentParser(prog="sea_lifecycle", description=__doc__.splitlines()[0])
    parser.add_argument("--node", default="/sea/sea_driver", help="fully qualified lifecycle node name")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for each service and step")
    parser.add_argument("steps", nargs="+", help="transitions to request in order (labels, as ros2 lifecycle set), or 'get'")
    opts = parser.parse_args(argv)
    rclpy.init(args=["sea_lifecycle", *ros_args])
    node = rclpy.create_node("sea_lifecycle_client")
    client = LifecycleClient(node, opts.node)
    status = 0
    try:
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
