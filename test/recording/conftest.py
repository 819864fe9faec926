"""Fixtures of the recording tests (the harness is in :mod:`recording_harness`)."""

from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import Callable, Iterator

import pytest

from recording_harness import HERE, Probe, Proc
from ros_support import DomainLease


@pytest.fixture
def procs(tmp_path: Path, ros_env: dict[str, str]) -> Iterator[Callable[..., Proc]]:
    """Factory ``procs(name, *args)``: ``python -m name`` or a script path; all stopped after the test."""
    started: list[Proc] = []

    def start(target: str, *args: str, preexec: Callable[[], None] | None = None) -> Proc:
        cmd = (
            [sys.executable, target, *args]
            if target.endswith(".py")
            else [sys.executable, "-m", target, *args]
        )
        p = Proc(
            cmd, tmp_path / f"{Path(target).stem.rsplit('.', 1)[-1]}_{len(started)}.log", ros_env, preexec
        )
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop(signal.SIGKILL if p.alive() else signal.SIGINT)


@pytest.fixture
def probe(ros_domain: DomainLease) -> Iterator[Probe]:
    p = Probe(ros_domain.domain_id)
    yield p
    p.close()


@pytest.fixture(scope="session")
def publisher_script() -> str:
    return str(HERE / "publisher_node.py")
