"""Process plumbing shared by the nodes: orderly stop on SIGINT/SIGTERM.

rclpy's own signal handlers shut the context down at once, so a node could
not send its last zero-torque command; the nodes install these instead, stop
spinning, finish their own shutdown and only then shut rclpy down.

The 1 kHz nodes spin on rclpy's C++ ``EventsExecutor`` (``rclpy.experimental``,
in rclpy >= 7.1): against the pure-Python ``SingleThreadedExecutor`` it halved
the suite's CPU per node and doubled the share of ticks that apply an answer to
the previous tick (docs/performance.md, "The live suite"). ``SEA_EXECUTOR=single``
selects the Python executor (for comparison, or should the experimental one
misbehave); an rclpy without it falls back to the Python executor.
"""

from __future__ import annotations

import contextlib
import os
import faulthandler
import signal
import sys
import threading
from typing import Callable, Iterator, TypeVar

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from sea_control.core.errors import ConfigError

from .params import check_overrides

__all__ = [
    "stop_on_signals",
    "make_executor",
    "spin_until",
    "realtime",
    "normal_scheduling",
    "build_node",
    "run_node",
]

N = TypeVar("N", bound=Node)

EXECUTOR_ENV = "SEA_EXECUTOR"
"""Environment variable choosing the executor: ``events`` (default) or ``single``."""


@contextlib.contextmanager
def stop_on_signals() -> Iterator[threading.Event]:
    """Yield an event that SIGINT or SIGTERM sets; previous handlers are restored on exit."""
    stopping = threading.Event()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda *_: stopping.set())
    try:
        yield stopping
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def make_executor() -> Executor:
    """The executor named by ``$SEA_EXECUTOR`` (``events``, the default, or ``single``)."""
    choice = os.environ.get(EXECUTOR_ENV, "events")
    if choice not in ("events", "single"):
        raise ConfigError(EXECUTOR_ENV, f"{choice!r}: expected 'events' or 'single'", "the environment")
    if choice == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:  # rclpy < 7.1
            return SingleThreadedExecutor()
        return EventsExecutor()
    return SingleThreadedExecutor()


def spin_until(node: Node, executor: Executor, stopping: threading.Event, period: float = 0.05) -> None:
    """Spin ``node`` on ``executor`` until ``stopping`` is set or rclpy shuts down; shut the executor down."""
    executor.add_node(node)
    try:
        while not stopping.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=period)
    finally:
        executor.remove_node(node)
        executor.shutdown()


def realtime(node: Node, priority: int, cpu: int = -1) -> str:
    """Put the calling thread under SCHED_FIFO ``priority`` (0: leave it) and pin it to ``cpu``
    (-1: leave it).

    Where the OS refuses (no privilege, no such CPU) the node logs a warning
    and goes on with normal scheduling. Returns a short note for diagnostics.
    """
    notes = []
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            notes.append(f"SCHED_FIFO {priority}")
        except (OSError, AttributeError) as err:
            node.get_logger().warning(
                f"SCHED_FIFO {priority} refused ({err}); running with normal scheduling"
            )
            notes.append(f"SCHED_FIFO refused: {err}")
    if cpu >= 0:
        try:
            os.sched_setaffinity(0, {cpu})
            notes.append(f"pinned to CPU {cpu}")
        except (OSError, AttributeError) as err:
            node.get_logger().warning(f"CPU affinity {cpu} refused ({err}); not pinned")
            notes.append(f"affinity refused: {err}")
    return ", ".join(notes) or "not requested"


def normal_scheduling() -> int:
    """Put every SCHED_FIFO/SCHED_RR thread of this process back to normal scheduling; return how many.

    For nodes off the control path (the recorder): the Fast DDS profiles give every process's
    reception threads SCHED_FIFO 45, and a recorder's, busy with ~3,000 messages/s, then used up
    the kernel's real-time budget (``sched_rt_runtime_us``, 95 % of each second) and the whole
    suite's real-time threads were throttled for ~50 ms once a second.
    """
    demoted = 0
    for tid in os.listdir("/proc/self/task") if os.path.isdir("/proc/self/task") else ():
        try:
            if os.sched_getscheduler(int(tid)) in (os.SCHED_FIFO, os.SCHED_RR):
                os.sched_setscheduler(int(tid), os.SCHED_OTHER, os.sched_param(0))
                demoted += 1
        except OSError:  # the thread ended meanwhile
            pass
    return demoted


def build_node(
    factory: Callable[[], N],
    name: str,
    args: list[str] | None = None,
    errors: tuple[type[Exception], ...] = (),
) -> N:
    """``rclpy.init`` without rclpy's signal handlers, then the node, its parameter names checked.

    Call it inside :func:`stop_on_signals`, so a signal during the (slow) start-up ends
    the process cleanly once the node is built. An invalid configuration (bad
    parameters, ``$SEA_EXECUTOR``, or one of ``errors`` from ``factory``) prints one
    line naming it and exits with status 2.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = factory()
        check_overrides(node)
        return node
    except (ConfigError, InvalidParameterValueException, InvalidParameterTypeException) + errors as err:
        print(f"{name}: invalid configuration: {err}", file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        raise SystemExit(2) from None


def run_node(
    factory: Callable[[], N],
    name: str,
    args: list[str] | None = None,
    *,
    priority: str = "realtime.priority",
    cpu: str | None = "realtime.cpu",
    on_stop: Callable[[N], None] | None = None,
) -> None:
    """Create a node, put the executor thread under the ``priority``/``cpu`` parameters, spin until
    SIGINT/SIGTERM.

    ``on_stop(node)`` runs after spinning, before the node is destroyed (the
    driver applies zero torque there), also when an exception ends the
    spinning (which then propagates: the process exits non-zero). An invalid
    ``$SEA_EXECUTOR`` or invalid parameters at start-up print one line naming
    them and exit with status 2. SIGUSR1 dumps every thread's Python stack to stderr
    (``faulthandler``): a node that hangs, e.g. in DDS start-up, says where; so does a fatal signal.
    """
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    # A crash in C (SIGSEGV, SIGABRT from glibc's heap checks) prints every thread's Python stack
    # too: one driver aborted at shutdown under a CPU hog ("malloc_consolidate(): unaligned fastbin
    # chunk detected", CI gate m5, docs/testing.md) and said nothing about where.
    faulthandler.enable(all_threads=True)
    # Handlers first: a SIGTERM while the node is being built (it is already in the graph) stops it
    # cleanly once built, instead of killing the process with the default action.
    with stop_on_signals() as stopping:
        executors: list[Executor] = []

        def executor_then_node() -> N:  # a bad $SEA_EXECUTOR takes build_node's invalid-configuration exit
            executors.append(make_executor())
            return factory()

        node = build_node(executor_then_node, name, args)
        executor = executors[0]
        try:
            realtime(
                node,
                int(node.get_parameter(priority).value),
                int(node.get_parameter(cpu).value) if cpu else -1,
            )
            spin_until(node, executor, stopping)
        finally:  # whatever ended the spinning (a signal, or an exception out of the executor)
            try:
                if on_stop is not None:
                    on_stop(node)
            finally:
                node.destroy_node()
                rclpy.try_shutdown()
