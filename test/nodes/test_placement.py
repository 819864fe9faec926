"""The 2-CPU placement override (``config/realtime/two_cpus.yaml``) pins each node's real-time thread
and the loop still closes (docs/performance.md, "Thread placement")."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from sea_node_harness import LINEAR, wait_for

PLACEMENT = (LINEAR, "realtime/two_cpus.yaml")
PINNED = {"driver": "1", "controller": "0", "impedance": "1"}


def _pinned_threads(pid: int, cpus: str) -> list[str]:
    """Names of the process's threads allowed to run only on ``cpus`` (``Cpus_allowed_list``)."""
    names = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        fields = dict(
            line.split(":\t", 1) for line in (task / "status").read_text().splitlines() if ":\t" in line
        )
        if fields.get("Cpus_allowed_list", "").strip() == cpus:
            names.append(fields.get("Name", "?").strip())
    return names


@pytest.mark.skipif(
    not {0, 1} <= os.sched_getaffinity(0), reason="needs CPUs 0 and 1 (the override's placement)"
)
def test_the_two_cpu_override_pins_each_nodes_real_time_thread_and_the_loop_closes(make_suite, probe) -> None:
    suite = make_suite(PLACEMENT)
    for role, cpus in PINNED.items():
        pid = suite.processes[role].popen.pid
        pinned = _pinned_threads(pid, cpus)
        # The real-time thread, and the threads it starts afterwards (they inherit its affinity).
        assert pinned, f"{role}: no thread pinned to CPU {cpus}"
    loop = probe.diag("sea_driver: loop", after=time.monotonic())
    assert "pinned to CPU 1" in loop["realtime"], loop["realtime"]

    def answered() -> dict[str, str] | None:
        commands = probe.diag("sea_driver: commands", after=time.monotonic())
        return commands if int(commands["on_time"]) > 100 else None

    wait_for(answered, 20.0, "commands answered on time by the pinned controller")
