"""Fixtures of the launch-style node tests: each test has its own ROS domain and probe.

``ros_domain``/``ros_env`` (``test/conftest.py``) give every test a domain no one
else on the machine uses; the probe and every node process of the test run in it,
with localhost discovery and the shipped Fast DDS profile.
"""

from __future__ import annotations

from typing import Iterator

import pytest

from ros_support import DomainLease
from sea_node_harness import Probe, Suite


@pytest.fixture
def probe(ros_domain: DomainLease) -> Iterator[Probe]:
    """The test-side node, on this test's domain (its background spin thread stops after the test)."""
    p = Probe(ros_domain.domain_id)
    yield p
    p.close()


@pytest.fixture
def make_suite(probe, ros_env, tmp_path):
    """Factory: ``make_suite(config, roles=..., overrides=...)``; every suite is stopped after the test."""
    suites: list[Suite] = []

    def make(config: str = "sea_linear_mrac_ipc.yaml", **kwargs) -> Suite:
        suite = Suite(probe, ros_env, config, log_dir=tmp_path, **kwargs)
        suites.append(suite)
        return suite

    yield make
    for s in suites:
        s.stop()
