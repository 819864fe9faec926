"""``sea_lifecycle``: drive a lifecycle node through transitions (``ros2 lifecycle set`` without the CLI).

Usage::

    sea_lifecycle [--node /sea/sea_driver] [--timeout 30] configure activate
    sea_lifecycle --node /sea/sea_driver get

Each step is resolved as ``ros2 lifecycle set`` does: the node's
``get_available_transitions`` lists what its current state allows, the step
matches a label (or an id given as a number), and that transition (id and
label) goes to ``<node>/change_state``. So ``shutdown`` works from every
state, and a step the state does not allow is refused here with the list of
available ones, never sent. Services are waited for by discovery, up to
``--timeout``; the exit status is 1 if a step is unavailable or refused, 2 if
a service never appears.
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rclpy.node import Node

__all__ = ["TRANSITIONS", "LifecycleClient", "Unavailable", "main"]

class Unavailable(Exception):
    """The requested transition is not available from the node's current state."""


TRANSITIONS: dict[str, int] = {
    "configure": Transition.TRANSITION_CONFIGURE,
    "activate": Transition.TRANSITION_ACTIVATE,
    "deactivate": Transition.TRANSITION_DEACTIVATE,
    "cleanup": Transition.TRANSITION_CLEANUP,
    "shutdown": Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
}
"""Transition ids by label from *the* state they start from (shutdown: from unconfigured only).

:meth:`LifecycleClient.change` does not use them: it asks the node."""


class LifecycleClient:
    """Request transitions of one lifecycle node from a helper node."""

    def __init__(self, node: Node, target: str) -> None:
        self.node = node
        self.target = target.rstrip("/")
        self._change = node.create_client(ChangeState, f"{self.target}/change_state")
        self._get = node.create_client(GetState, f"{self.target}/get_state")
        self._available = node.create_client(GetAvailableTransitions, f"{self.target}/get_available_transitions")

    def _call(self, client, request, timeout: float):
        if not client.wait_for_service(timeout_sec=timeout):
            raise TimeoutError(f"{client.srv_name} did not appear within {timeout:g} s")
        future = client.call_async(request)
        rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout)
        if not future.done():
            raise TimeoutError(f"{client.srv_name} did not answer within {timeout:g} s")
        return future.result()

    def get(self, timeout: float = 10.0) -> str:
        """Label of the current state, e.g. ``"active"``."""
        return self._call(self._get, GetState.Request(), timeout).current_state.label

    def available(self, timeout: float = 10.0) -> list[Transition]:
        """The transitions the node's current state allows (id and label each)."""
        answer = self._call(self._available, GetAvailableTransitions.Request(), timeout)
        return [t.transition for t in answer.available_transitions]

    def change(self, transition: str, timeout: float = 10.0) -> bool:
        """Request ``transition`` (a label, or an id as digits) if the current state allows it; True if it succeeded.

        Raises :class:`Unavailable`, listing what is available, if the state does not allow it.
        """
        choices = self.available(timeout)
        match = next((t for t in choices if t.label == transition), None) or next(
            (t for t in choices if str(t.id) == transition), None)
        if match is None:
            offered = ", ".join(f"{t.label} [{t.id}]" for t in choices) or "none"
            raise Unavailable(f"{self.target}: transition {transition!r} is not available now (available: {offered})")
        request = ChangeState.Request()
        request.transition = match
        return bool(self._call(self._change, request, timeout).success)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    argv = argv[: len(argv) - len(ros_args)]
    parser = argparse.ArgumentParser(prog="sea_lifecycle", description=__doc__.splitlines()[0])
    parser.add_argument("--node", default="/sea/sea_driver", help="fully qualified lifecycle node name")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for each service")
    parser.add_argument("steps", nargs="+", help="transitions to request in order, or 'get'")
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
    except Unavailable as err:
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
