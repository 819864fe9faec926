"""What the launch-style harnesses share: isolated ROS domains, polling, child processes, a spun test node.

``test/nodes/sea_node_harness.py`` (the node suite) and
``test/recording/recording_harness.py`` (recorder, replay, analysis) build on
these; ``pythonpath = test`` in setup.cfg makes the module importable.

Isolation, so that one test's leftovers cannot break the next (``test/conftest.py``
wires it): every test gets a ROS domain of its own (:class:`DomainLease`: a lock file
shared by every test run on the machine, and no UDP port of the domain bound by
anyone, so another ROS job on the machine is never joined), and every process a test
starts is killed with its whole tree when the test ends (:func:`reap_descendants`; the
test process is a child subreaper, so even a grandchild whose parent died is found).
"""

from __future__ import annotations

import ctypes
import fcntl
import itertools
import os
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable

import psutil

import rclpy
from rclpy.context import Context
from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor

__all__ = [
    "REPO",
    "ros_environment",
    "wait_for",
    "Proc",
    "SpunNode",
    "DomainLease",
    "domain_ports",
    "become_subreaper",
    "reap_descendants",
    "kill_tree",
]

REPO = Path(__file__).resolve().parents[1]

# ROS 2 domain ids that map to valid, non-ephemeral ports on Linux (REP 2005 / the ROS 2 "domain id"
# concept page: 0..101; 0 is everyone's default, so it is left out).
DOMAINS = range(1, 102)
_LOCK_DIR = Path(tempfile.gettempdir()) / "sea_control_ros_domains"
_PR_SET_CHILD_SUBREAPER = 36


def domain_ports(domain: int) -> range:
    """UDP ports of an RTPS domain (RTPS 2.x port mapping: PB 7400, DG 250; all its participants)."""
    base = 7400 + 250 * domain
    return range(base, base + 250)


def _bound_udp_ports() -> set[int]:
    ports: set[int] = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local = line.split()[1]
            ports.add(int(local.rsplit(":", 1)[1], 16))
    return ports


class DomainLease:
    """A ROS domain id that no one else on this machine uses while the lease is held.

    Held through an exclusive ``flock`` on a per-domain file (released by the kernel even if the
    test process is killed) and taken only if no UDP port of the domain is bound, so a domain of
    another ROS job, or one whose processes have not gone yet, is skipped.
    """

    _start = itertools.count(os.getpid() * 7)

    def __init__(self) -> None:
        _LOCK_DIR.mkdir(exist_ok=True)
        first = next(self._start)
        for i in range(len(DOMAINS)):
            domain = DOMAINS[(first + i) % len(DOMAINS)]
            fd = os.open(_LOCK_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            if _bound_udp_ports().isdisjoint(domain_ports(domain)):
                self.domain_id, self._fd = domain, fd
                self.env = ros_environment(domain)
                return
            os.close(fd)
        raise RuntimeError(
            f"no free ROS domain in {DOMAINS.start}..{DOMAINS.stop - 1}: "
            "every one is locked or has bound ports"
        )

    def release(self) -> None:
        os.close(self._fd)


def become_subreaper() -> None:
    """Make this process the reaper of its orphaned descendants (Linux), so none escapes to pid 1."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_CHILD_SUBREAPER)")


def kill_tree(processes: list[psutil.Process], grace: float = 5.0) -> list[str]:
    """SIGTERM ``processes`` (a node zeroes its torque on it), SIGKILL what is left after ``grace``.

    Returns a description of each process that was still running (zombies are only reaped).
    """
    running = []
    for p in processes:
        try:
            if p.status() != psutil.STATUS_ZOMBIE:
                running.append(f"{p.pid} {' '.join(p.cmdline())[:160]}")
                p.send_signal(signal.SIGTERM)
        except psutil.Error:
            pass
    _, alive = psutil.wait_procs(processes, timeout=grace)
    for p in alive:
        try:
            p.kill()
        except psutil.Error:
            pass
    psutil.wait_procs(alive, timeout=5.0)
    return running


def reap_descendants(grace: float = 5.0) -> list[str]:
    """Kill every descendant of this process (see :func:`kill_tree`); return those that were running."""
    return kill_tree(psutil.Process().children(recursive=True), grace)


def ros_environment(domain_id: int) -> dict[str, str]:
    """The environment every process of a test session runs in: localhost only, own domain."""
    return {
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(REPO / "config" / "fastdds_localhost.xml"),
        "RCUTILS_LOGGING_BUFFERED_STREAM": "0",
    }


def wait_for(predicate: Callable[[], Any], timeout: float, what: str, period: float = 0.01) -> Any:
    """Poll ``predicate`` until it returns a truthy value; fail naming ``what`` after ``timeout``."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(period)


class Proc:
    """A child process in its own session (process group), its output appended to a log file."""

    def __init__(
        self, cmd: list[str], log: Path, env: dict[str, str], preexec: Callable[[], None] | None = None
    ) -> None:
        self.log_path = log
        self._log = open(log, "ab")
        self.popen = subprocess.Popen(
            cmd,
            env={**os.environ, **env},
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=preexec,
        )

    def output(self) -> str:
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.popen.poll() is None

    def wait(self, timeout: float = 20.0) -> int:
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(
                f"{self.popen.args} still running after {timeout:g} s:\n{self.output()}"
            ) from None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
        """Signal the process, wait for it (SIGKILL to its group after ``timeout``), return its exit code.

        Whatever it started and left behind (same session, or its descendants) is killed too.
        """
        try:
            stragglers = psutil.Process(self.popen.pid).children(recursive=True)
        except psutil.Error:
            stragglers = []
        if self.alive():
            self.popen.send_signal(sig)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait(5.0)
        session = [p for p in psutil.process_iter() if _session(p.pid) == self.popen.pid]
        kill_tree(list({p.pid: p for p in stragglers + session}.values()))
        self._log.close()
        return self.popen.returncode


class SpunNode:
    """A node in the test process with its own context, spun in a background thread."""

    def __init__(self, name: str, domain_id: int, namespace: str | None = None) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f"{name}_spin", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except InvalidHandle:
                # A test thread destroyed a subscription or client while the executor built its wait
                # set from it. Harmless (the next spin leaves it out), but uncaught it ended this
                # thread, and every later test on the shared probe then saw no messages at all.
                continue

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _session(pid: int) -> int | None:
    try:
        return os.getsid(pid)
    except OSError:
        return None
