"""Isolation for every test: a ROS domain of its own, and no process left behind.

The test process becomes a child subreaper, so a process whose parent died (a node
started by ``run_suite.sh`` or ``ros2 run``) is reparented here instead of to pid 1;
after each test every descendant still running is stopped (SIGTERM, then SIGKILL)
and the test fails its teardown naming them, so a leftover is a visible defect of
that test and never the next test's problem.
"""

from __future__ import annotations

import os
from typing import Iterator

import pytest

from ros_support import DomainLease, become_subreaper, reap_descendants, ros_environment

become_subreaper()
# The transport and discovery settings of every test process and of the probes in this one; the
# domain id is per test (the ``ros_domain`` fixture), never the caller's ROS_DOMAIN_ID.
os.environ.update({k: v for k, v in ros_environment(0).items() if k != "ROS_DOMAIN_ID"})
os.environ.pop("ROS_DOMAIN_ID", None)


@pytest.fixture(autouse=True)
def no_leftover_processes() -> Iterator[None]:
    """After the test (and its fixtures' teardown) no process it started may be running."""
    yield
    left = reap_descendants()
    assert not left, "processes left running after the test (killed now):\n" + "\n".join(left)


@pytest.fixture
def ros_domain() -> Iterator[DomainLease]:
    """A ROS domain for this test alone."""
    lease = DomainLease()
    yield lease
    lease.release()


@pytest.fixture
def ros_env(ros_domain: DomainLease) -> dict[str, str]:
    """Environment variables for the processes of this test: localhost, the shipped profile, its own
    domain."""
    return dict(ros_domain.env)
