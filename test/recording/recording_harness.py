"""Harness of the recording tests: node processes and an in-test probe node on the test's own ROS domain.

Every process runs with localhost-only discovery, the shipped Fast DDS profile
and the domain of its test (``ros_domain`` in ``test/conftest.py``); waits are
by discovery or by a condition, never fixed sleeps. The pieces are the shared
ones of ``test/ros_support.py``.
"""

from __future__ import annotations

from pathlib import Path

from ros_support import Proc, SpunNode, wait_for

__all__ = ["HERE", "Probe", "Proc", "wait_for"]

HERE = Path(__file__).resolve().parent


class Probe(SpunNode):
    """The recording tests' node in the test process (own context, background spin)."""

    def __init__(self, domain_id: int) -> None:
        super().__init__("recording_test_probe", domain_id)
