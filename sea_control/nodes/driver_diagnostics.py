"""What the driver reports on ``/diagnostics``: its counters, and the four statuses built from them.

:class:`DriverStats` is what the loop counts; :func:`driver_statuses` turns a :class:`DriverReport`
(a snapshot the node gathers at each report) into the ``loop``, ``commands``, ``safety`` and
``backend`` statuses, with the level and message that say what a user must act on. No node is
needed to build them, so each level's condition is tested on its own (docs/nodes.md lists the keys).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticStatus

from sea_control.hardware.backend import Health
from sea_control.hardware.errors import BackendError
from sea_control.hardware.supervisor import SafetySupervisor

from .diagnostics import Status, prefixed, status
from .loop_timing import LoopTiming
from .stats import Histogram

__all__ = ["DriverReport", "DriverStats", "driver_statuses"]


@dataclass
class DriverStats:
    """Counters and histograms of the loop's ticks, reset at each activation."""

    ticks: int = 0
    active_ticks: int = 0
    on_time: int = 0
    late: int = 0
    missing: int = 0
    invalid: int = 0
    stale_ticks: int = 0
    unmatched: int = 0
    unvetted: int = 0
    out_of_order: int = 0
    watchdog_trips: int = 0
    clamped: int = 0
    started_ns: int = 0
    last_tick_ns: int = 0
    command_latency: Histogram = field(default_factory=lambda: Histogram(bin_ns=2_000))
    """Command arrival (DDS reception stamp) minus the stamp of the state it answers [ns]."""
    apply_latency: Histogram = field(default_factory=lambda: Histogram(bin_ns=2_000))
    """Monotonic age of the state an applied command answers [ns]."""
    exchange: Histogram = field(default_factory=lambda: Histogram(bin_ns=1_000))
    """``backend.exchange``: the CAN frames out and in (the twin included) [ns]."""
    state_publish: Histogram = field(default_factory=lambda: Histogram(bin_ns=1_000))
    """The state's conversion and publish [ns]."""

    @property
    def mean_rate_hz(self) -> float:
        """Ticks per second since the activation (0 before two ticks)."""
        elapsed = (
            (self.last_tick_ns - self.started_ns) / 1e9 if self.started_ns and self.last_tick_ns else 0.0
        )
        return (self.ticks - 1) / elapsed if elapsed > 0 and self.ticks > 1 else 0.0


@dataclass(frozen=True)
class DriverReport:
    """A snapshot of the driver for one ``/diagnostics`` report."""

    hardware_id: str
    node: str
    lifecycle: str
    """``active``, ``inactive`` or ``unconfigured``."""
    stats: DriverStats
    timing: LoopTiming
    safety: SafetySupervisor
    health: Health
    backend_kind: str
    backend_fault: BackendError | None = None
    drive_timeout_s: float = 0.0
    """The drive's own CAN timeout or heartbeat consumer time (0: not set)."""
    budget_warn_percent: float = 100.0
    watchdog_timeout_ns: int = 0
    realtime: str = ""
    transition_event_subscribers: int = 0
    last_invalid: str = ""
    command_source: str = ""
    command_topic: str = ""
    commanders: tuple[str, ...] = ()
    commander_problem: str | None = None
    duplicates: int = 0
    """Publishers named ``command_source`` beyond the first."""
    graph_announcements: int = 0


def driver_statuses(r: DriverReport) -> Iterator[Status]:
    """The driver's ``loop``, ``commands``, ``safety`` and ``backend`` statuses, in that order, each
    built when it is asked for (the driver builds one per idle window of its loop)."""
    for part in (_loop, _commands, _safety, _backend):
        yield part(r)


def _status(r: DriverReport, part: str, level: bytes, message: str, **values: object) -> Status:
    return status(f"sea_driver: {part}", level, message, r.hardware_id, **values)


def _loop(r: DriverReport) -> Status:
    st, timing = r.stats, r.timing
    rate = st.mean_rate_hz
    level, message = (
        (DiagnosticStatus.OK, f"{r.lifecycle}, {rate:.1f} Hz")
        if timing.overruns == 0
        else (DiagnosticStatus.WARN, f"{r.lifecycle}, {rate:.1f} Hz, {timing.overruns} overruns")
    )
    return _status(
        r,
        "loop",
        level,
        message,
        lifecycle=r.lifecycle,
        ticks=st.ticks,
        mean_rate_hz=rate,
        overruns=timing.overruns,
        skipped_ticks=timing.skipped_ticks,
        late_starts=timing.late_starts,
        **prefixed("period_error_us", timing.period_error.summary_us()),
        **prefixed("lateness_us", timing.lateness.summary_us()),
        **prefixed("exchange_us", st.exchange.summary_us()),
        **prefixed("state_publish_us", st.state_publish.summary_us()),
        on_time_fraction_100us=timing.lateness.fraction_below(100_000),
        late_wakeups_300us=timing.late_wakeups,
        late_behind_housekeeping=timing.late_behind_housekeeping,
        **prefixed("housekeeping_us", timing.housekeeping.summary_us()),
        realtime=r.realtime,
        node=r.node,
        # As the driver's graph sees them, i.e. matched by its own writer: what sea_lifecycle
        # --await-subscriber waits for, so a recorder sees the first transition (volatile topic).
        transition_event_subscribers=r.transition_event_subscribers,
    )


def _commands(r: DriverReport) -> Status:
    st = r.stats
    active = r.lifecycle == "active"
    if r.commander_problem:
        level, message = DiagnosticStatus.ERROR, f"second commander: {r.commander_problem}"
    elif r.duplicates:
        level = DiagnosticStatus.WARN
        message = (
            f"{r.duplicates} publishers named {r.command_source} on {r.command_topic}: "
            "a restarted controller (the old one times out in DDS) or an impostor"
        )
    elif active and r.safety.watchdog_tripped:
        level = DiagnosticStatus.WARN
        message = f"watchdog: no fresh command within {r.watchdog_timeout_ns / 1e6:g} ms: zero torque"
    elif st.invalid:
        level = DiagnosticStatus.WARN
        message = f"{st.invalid} invalid commands rejected (last: {r.last_invalid})"
    else:
        level, message = DiagnosticStatus.OK, "commands fresh" if active else "not active: zero torque"
    return _status(
        r,
        "commands",
        level,
        message,
        active_ticks=st.active_ticks,
        on_time=st.on_time,
        late=st.late,
        missing=st.missing,
        invalid=st.invalid,
        last_invalid_reason=r.last_invalid,
        unmatched=st.unmatched,
        unvetted=st.unvetted,
        out_of_order=st.out_of_order,
        command_source=r.command_source,
        commanders=", ".join(r.commanders),
        stale_ticks=st.stale_ticks,
        watchdog_trips=st.watchdog_trips,
        watchdog_tripped=r.safety.watchdog_tripped,
        graph_announcements=r.graph_announcements,
        answered_previous_tick_fraction=st.on_time / st.active_ticks if st.active_ticks else float("nan"),
        clamped=st.clamped,
        **prefixed("command_latency_us", st.command_latency.summary_us()),
        **prefixed("apply_latency_us", st.apply_latency.summary_us()),
    )


def _safety(r: DriverReport) -> Status:
    s = r.safety
    if s.fault:
        level, message = DiagnosticStatus.ERROR, f"FAULT: {s.fault}: zero torque"
    elif s.estop:
        level, message = DiagnosticStatus.ERROR, "emergency stop latched: zero torque"
    else:
        level, message = DiagnosticStatus.OK, "ok"
    return _status(
        r, "safety", level, message, estop=s.estop, fault=s.fault or "", torque_limit=s.torque_limit
    )


def _backend(r: DriverReport) -> Status:
    health = r.health
    backend_status = str(health.get("status", "ok"))
    load = health.get("budget.load_percent")
    if r.backend_fault is not None:
        err = r.backend_fault
        level = DiagnosticStatus.ERROR
        message = f"FAULT {type(err).__name__}: {err.message}" + (f" ({err.hint})" if err.hint else "")
    elif backend_status.startswith("fault"):
        level, message = DiagnosticStatus.ERROR, backend_status
    elif backend_status.startswith("recovering"):
        level, message = DiagnosticStatus.WARN, backend_status
    elif load is not None and float(load) > r.budget_warn_percent:
        level, message = DiagnosticStatus.WARN, f"CAN bus load {load} % per tick"
    elif not health:
        level, message = DiagnosticStatus.OK, "no backend (unconfigured)"
    elif r.backend_kind != "plant" and r.drive_timeout_s <= 0:
        level, message = (
            DiagnosticStatus.WARN,
            "drive CAN timeout not set: a dead driver leaves the torque on",
        )
    else:
        level, message = DiagnosticStatus.OK, f"{r.backend_kind}: {health.get('lifecycle', '?')}"
    return _status(
        r,
        "backend",
        level,
        message,
        kind=r.backend_kind,
        drive_can_timeout_s=r.drive_timeout_s,
        **health,
    )
