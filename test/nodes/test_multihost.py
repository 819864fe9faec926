"""The suite split over two hosts on DDS, with network faults injected and survived.

Two hosts are Linux network namespaces on one switch (:mod:`netns_hosts`): ``rt``, the
real-time PC, runs ``run_suite.sh --roles driver,controller,recorder`` (the 1 kHz
state→command loop stays on it), ``ws`` runs ``--roles impedance,recorder``, both with
``--dds multihost`` (UDP on the host's own address, shared memory within a host). So the
impedance loop (``joint_states`` out, ``torque_setpoint`` back) crosses the network, and
each host's recorder is the witness of what its side saw. Faults: random loss with
iptables, a partition with the host's switch port down, a restart of the remote host's
nodes. Every judgement is read from the two recordings afterwards.
"""

from __future__ import annotations

import math
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pytest

import sea_msgs_py as contract
from netns_hosts import Host, Network, iptables_unavailable, unavailable
from ros_support import Proc
from sea_control.recording import read_messages
from sea_node_harness import REPO, wait_for

_WHY = unavailable()
pytestmark = pytest.mark.skipif(_WHY is not None, reason=_WHY or "")

SCRIPT = REPO / "scripts" / "run_suite.sh"
CONFIG = "sea_linear_mrac_ipc.yaml"
RATE_LIMIT = 500.0  # the config's setpoint_rate_limit [N/s]
SETPOINT_TIMEOUT = 0.1  # the config's setpoint_timeout [s]
E_LOWER = 0.001  # the config's e_lower [J]
NS = contract.NAMESPACE


@dataclass
class Side:
    """What one host's recorder saw: messages by topic as (log time ns, decoded message)."""

    path: Path
    topics: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)

    @classmethod
    def read(cls, path: Path) -> "Side":
        side = cls(path)
        for m in read_messages(path):
            side.topics.setdefault(m.topic, []).append((m.log_time, m.message))
        return side

    def statuses(self, name: str) -> list[tuple[int, int, str, dict[str, str]]]:
        """``(stamp ns, level, message, values)`` of every report of the status ``name``, in stamp order.

        The stamp is the reporting node's clock when it took its counters (the recorder's log time
        can lag it on a busy host).
        """
        out = []
        for _, msg in self.topics.get(contract.DIAGNOSTICS, []):
            for st in msg.status:
                if st.name == name:
                    level = st.level if isinstance(st.level, int) else int.from_bytes(st.level, "little")
                    out.append((_stamp_ns(msg), level, st.message, {kv.key: kv.value for kv in st.values}))
        return sorted(out, key=lambda r: r[0])

    def times(self, topic: str) -> np.ndarray:
        return np.array([t for t, _ in self.topics.get(topic, [])], dtype=np.int64)


class SplitSuite:
    """The suite on hosts ``rt`` and ``ws``, each started with ``run_suite.sh`` in its namespace."""

    ROLES = {"rt": "driver,controller,recorder", "ws": "impedance,recorder"}

    def __init__(self, net: Network, tmp_path: Path, ros_env: dict[str, str]) -> None:
        self.net, self.dir, self.env = net, tmp_path, ros_env
        self.procs: dict[str, Proc] = {}
        self.starts: dict[str, int] = {}

    def start(self, name: str) -> Proc:
        host: Host = self.net[name]
        n = self.starts[name] = self.starts.get(name, 0) + 1
        env = {
            **self.env,
            "SEA_AUTOSTART": "1",
            "SEA_DDS_INTERFACE": host.address,
            "SEA_RECORD_PATH": str(self.dir / f"{name}{n}.mcap"),
        }
        proc = Proc(
            host.command(["bash", str(SCRIPT), "--roles", self.ROLES[name], "--dds", "multihost", CONFIG]),
            self.dir / f"{name}{n}.log",
            env,
        )
        self.procs[name] = proc
        return proc

    def wait_active(self) -> None:
        """Until the driver on rt is active, the impedance on ws gets its states and the controller on rt
        answers them: both loops are closed.

        The second condition is the cross-host one (discovery and the ROS graph's node names, which
        the impedance's source check needs): a fault injected before it would test start-up instead.
        """
        rt, ws = self.procs["rt"], self.procs["ws"]
        try:
            wait_for(
                lambda: "activate ok" in rt.output(),
                60.0,
                "the driver on host rt to be activated",
                period=0.2,
            )
            wait_for(
                lambda: "publishing torque_setpoint" in ws.output(),
                60.0,
                "the impedance on host ws to get joint_states from rt",
                period=0.2,
            )
            wait_for(
                lambda: "publishing motor_command" in rt.output(),
                60.0,
                "the controller on host rt to answer the driver's joint_states",
                period=0.2,
            )
        except AssertionError as err:
            raise AssertionError(f"{err}\n{rt.output()}\n{ws.output()}") from None

    def stop(self, name: str) -> str:
        proc = self.procs.pop(name)
        proc.popen.send_signal(signal.SIGTERM)
        proc.wait(60.0)
        return proc.output()

    def close(self) -> None:
        for name in list(self.procs):
            self.stop(name)

    def recording(self, name: str, n: int = 1) -> Side:
        return Side.read(self.dir / f"{name}{n}.mcap")


@pytest.fixture
def suite(tmp_path: Path, ros_env: dict[str, str]) -> Iterator[SplitSuite]:
    with Network("rt", "ws") as net:
        split = SplitSuite(net, tmp_path, ros_env)
        try:
            yield split
        finally:
            split.close()


def _run(
    suite: SplitSuite, fault: Callable[[], tuple[int, int]], settle: float = 4.0, after: float = 4.0
) -> tuple[int, int]:
    """Start both hosts, let control settle, run ``fault()``, let it recover, stop both.

    ``fault`` returns the wall-clock ns at which it was in effect and at which it was lifted, which
    this returns.
    """
    suite.start("ws")
    suite.start("rt")
    suite.wait_active()
    time.sleep(settle)
    began, ended = fault()
    time.sleep(after)
    suite.stop("rt")  # the driver first: zero torque
    suite.stop("ws")
    return began, ended


def _stamp_ns(msg: Any) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _setpoint_path(side: Side) -> tuple[np.ndarray, np.ndarray]:
    """(stamp ns, τL,d the controller used) per controller_state sample, in stamp order.

    Stamps are the driver's sample times (wall clock, the clock the test and the recorders read);
    log times would bunch samples the recorder took in one batch.
    """
    rows = side.topics[f"{NS}/{contract.CONTROLLER_STATE}"]
    index = list(rows[0][1].name).index("setpoint")
    t = np.array([_stamp_ns(m) for _, m in rows])
    order = np.argsort(t, kind="stable")
    return t[order], np.array([m.position[index] for _, m in rows])[order]


def _commands(side: Side) -> tuple[np.ndarray, np.ndarray]:
    """(stamp ns, τA) per motor_command, in stamp order."""
    rows = side.topics[f"{NS}/{contract.MOTOR_COMMAND}"]
    t = np.array([_stamp_ns(m) for _, m in rows])
    order = np.argsort(t, kind="stable")
    return t[order], np.array([m.effort[0] for _, m in rows])[order]


def _answered(side: Side, between: tuple[int, int]) -> float:
    """Fraction of the driver's active ticks in ``between`` that applied a fresh command.

    Read from the driver's own counters (on time or late, against repeated or stale), so neither the
    recorder's losses nor a driver running below its rate on a starved host count as unanswered.
    """
    status = "sea_driver: commands"
    ticks = _counter(side, status, "active_ticks", between)
    fresh = _counter(side, status, "on_time", between) + _counter(side, status, "late", between)
    return fresh / ticks if ticks > 0 else 0.0


def _loop_went_on(side: Side, began: int, between: tuple[int, int]) -> None:
    """The local loop kept answering through the fault: not far below the 3 s before it.

    Had the loop crossed the network, a partition would have left no fresh command at all. The
    shared 2-core VM has noisy spells whatever the network does: on a host losing ~40 % of its CPU
    to the hypervisor (CI stop 18; a SCHED_FIFO 99 spinner stealing 2-6 ms bursts reproduces it)
    the driver ran at 75 % of its rate and 70-86 % of its ticks got a fresh command, second by
    second. So the bound is relative to the fault-free reference, and coarse: 60 % of it.
    """
    before = _answered(side, (began - 3_000_000_000, began))
    during = _answered(side, between)
    assert during >= 0.6 * before and during >= 0.3, (
        f"{during:.1%} of the driver's ticks got a fresh command through the fault against "
        f"{before:.1%} before it; the driver's safety said {_said(side, 'sea_driver: safety', between)}"
    )


def _counter(side: Side, status: str, key: str, between: tuple[int, int]) -> float:
    """How much a counter of ``status`` grew over ``between``, interpolated between its 2 Hz reports.

    The two hosts report at different instants; interpolating each at the window's ends keeps
    their counts comparable to a few samples instead of half a second's worth.
    """
    reports = [(t, int(v[key])) for t, _, _, v in side.statuses(status) if key in v]
    t = np.array([r[0] for r in reports], dtype=float)
    assert t.size and t[0] <= between[0] and t[-1] >= between[1], (
        f"{status} reports of {key} do not span the window"
    )
    ends = np.interp(np.array(between, dtype=float), t, np.array([r[1] for r in reports], dtype=float))
    return float(ends[1] - ends[0])


def _setpoints_lost(near: Side, far: Side, between: tuple[int, int]) -> float:
    """Fraction of the setpoints the impedance on ws published in ``between`` that rt's controller
    did not receive (both hosts' own counters)."""
    published = _counter(far, "sea_impedance", "setpoints", between)
    if published <= 0:
        return 0.0  # nothing published: nothing lost (the caller checks the fault window has some)
    return 1.0 - _counter(near, "sea_torque_controller", "setpoints", between) / published


def _said(side: Side, status: str, between: tuple[int, int]) -> list[str]:
    """The distinct messages of ``status`` reported in ``between``, in order (for a failure's text)."""
    seen: list[str] = []
    for t, _, message, _ in side.statuses(status):
        if between[0] <= t <= between[1] and message not in seen:
            seen.append(message)
    return seen


def _no_step(side: Side, around: tuple[int, int]) -> None:
    """Through the fault and the recovery, τL,d moved no faster than its rate limit and the command had
    no jump."""
    t, tau_ld = _setpoint_path(side)
    window = (t > around[0] - 1_000_000_000) & (t < around[1] + 3_000_000_000)
    dt = np.diff(t[window]) * 1e-9
    steps = np.abs(np.diff(tau_ld[window]))
    # Decimated internals: allow the rate limit over the time between samples, plus rounding.
    assert np.all(steps <= RATE_LIMIT * np.maximum(dt, 1e-3) * 1.5 + 1e-6), (
        f"τL,d stepped by {steps.max():.2f} N"
    )
    tc, command = _commands(side)
    # Steps between commands of consecutive ticks only: after a stall of the machine that tripped
    # the driver's watchdog, the controller continues from the torque applied (zero), by design.
    consecutive = np.diff(tc) < 1_500_000
    steps_c = np.abs(np.diff(command))
    normal = steps_c[consecutive & (tc[1:] < around[0])]
    during = steps_c[consecutive & (tc[1:] > around[0]) & (tc[1:] < around[1] + 3_000_000_000)]
    assert during.max() <= max(3.0 * np.percentile(normal, 99.9), 2.0), (
        f"command jumped by {during.max():.2f} N "
        f"(normal running: p99.9 {np.percentile(normal, 99.9):.2f} N per tick)"
    )


def _follows_the_impedance_again(side: Side, resumed: int) -> None:
    """From 0.5 s after setpoints resumed, τL,d is the newest setpoint again and no report says stale."""
    t, tau_ld = _setpoint_path(side)
    rows = side.topics[f"{NS}/{contract.TORQUE_SETPOINT}"]
    sp_t = np.array([r[0] for r in rows])
    sp = np.array([r[1].data for r in rows])
    later = t > resumed + 500_000_000
    assert later.sum() > 50, "too few controller samples after the setpoints resumed"
    newest = sp[np.clip(np.searchsorted(sp_t, t[later]) - 1, 0, None)]
    # The controller uses the setpoint that arrived before its sample, or the one before that.
    assert np.median(np.abs(tau_ld[later] - newest)) < 0.05 + 0.02 * np.abs(sp).max(), (
        "τL,d does not follow the setpoints"
    )
    reports = [
        (ts, message)
        for ts, _, message, _ in side.statuses("sea_torque_controller")
        if ts > resumed + 1_000_000_000
    ]
    assert reports and not any("setpoint stale" in m for _, m in reports), (
        f"still stale after resuming: {reports[-1:]}"
    )


def _first_after(times: np.ndarray, t: int) -> int:
    later = times[times > t]
    return int(later[0]) if later.size else -1


_NO_LOSS = iptables_unavailable("random packet loss")


@pytest.mark.skipif(_NO_LOSS is not None, reason=_NO_LOSS or "")
@pytest.mark.parametrize("probability", [0.01, 0.2])
def test_packet_loss_between_the_hosts_is_counted_and_control_goes_on(
    suite: SplitSuite, probability: float
) -> None:
    ws, rt = suite.net["ws"], suite.net["rt"]
    dropped = {}

    def lossy() -> tuple[int, int]:
        ws.drop(rt, probability)
        began = time.time_ns()
        time.sleep(8.0)
        dropped["packets"] = ws.dropped()
        ws.drop(rt, 0.0)
        return began, time.time_ns()

    window = _run(suite, lossy)
    near, far = suite.recording("rt"), suite.recording("ws")
    assert dropped["packets"] > 0
    published = _counter(far, "sea_impedance", "setpoints", window)
    assert published > 0, (
        f"the impedance on ws published no setpoints in the window: {_said(far, 'sea_impedance', window)}"
    )
    fraction = _setpoints_lost(near, far, window)
    reference = (window[0] - 2_000_000_000, window[0])  # settle is 4 s; a starved host reports late
    host = max(0.0, _setpoints_lost(near, far, reference))
    # Each setpoint is one datagram: the loss seen is the probability, within a binomial 5 sigma and
    # one point of counter misalignment (each host's counters are interpolated between 2 Hz reports),
    # plus what the host itself drops (a keep-last-1 reader overwritten on a busy host): up to 6
    # points, or three times what it dropped in the 2 s before the fault (its drops come in spells:
    # 1-6 % a second before and a 2 s spell of 60 % during, under a simulated 40 % steal).
    sigma = math.sqrt(probability * (1 - probability) / published)
    assert probability - 5 * sigma - 0.01 <= fraction <= probability + 5 * sigma + 0.06 + 3 * host, (
        f"{fraction:.4f} of {published} setpoints lost at p={probability} "
        f"({host:.4f} lost in the 2 s before the fault)"
    )
    misses = _counter(near, "sea_torque_controller", "setpoint_misses", window)
    assert misses >= 0.5 * fraction * published, (
        "the controller counts the samples that came without a setpoint"
    )
    # Control went on: the loop is local to rt, so the driver kept getting commands.
    _loop_went_on(near, window[0], window)
    # A stale setpoint needs setpoint_timeout (0.1 s, ~100 setpoints) lost in a row: random loss at
    # 20 % cannot do that (0.2^100). Under a CPU hog one host stall of just over 0.1 s was seen
    # (1 stale sample, run v2): at most 50 stale samples, i.e. one outage shorter than 0.15 s.
    stale = _counter(near, "sea_torque_controller", "stale_setpoint_samples", window)
    assert stale < 50, f"{stale:.0f} samples with a stale setpoint under {probability:.0%} loss"
    # The passivity observer on ws (it sees the states that arrive) keeps E_P above -E_L, over the whole
    # run: autostart configures and activates the driver once it has vetted the controller, so the loop is
    # closed from the first tick. (Before, the first second ran without a controller while the load moved;
    # E_P dipped to -2.4 mJ in 4 of 6 runs whatever the loss: docs/controller_safety.md.)
    energy = [
        m.position[list(m.name).index("energy")] for _, m in far.topics[f"{NS}/{contract.PASSIVITY_STATE}"]
    ]
    # A watchdog trip (a starved host: no fresh command for 20 ms) hands the port to the passive
    # mechanism at zero motor torque, which can return what the SEA stored then, ~0.4 mJ at the ~1 N
    # Z_d* asks for (docs/controller_safety.md, "Passivity under degraded timing"): only then is E_P
    # allowed below -E_L, by that much (-1.21 mJ seen under a simulated 40 % steal, 11-15 trips a second).
    trips = max(int(v["watchdog_trips"]) for *_, v in near.statuses("sea_driver: commands"))
    bound = E_LOWER + (0.5e-3 if trips else 0.0)
    assert min(energy) >= -bound, f"E_P fell to {min(energy) * 1e3:.2f} mJ ({trips} watchdog trips)"
    # The remote recorder counts the joint_states it lost, and says so.
    recorder = far.statuses("sea_recorder")
    lost_states = max(int(v.get(f"{NS}/{contract.JOINT_STATES}.lost", 0)) for *_, v in recorder)
    assert lost_states > 0.5 * probability * 8000, f"the ws recorder counted {lost_states} lost joint_states"
    assert any(level == 1 and "missing" in message for _, level, message, _ in recorder), (
        "the recorder said nothing"
    )


@pytest.mark.parametrize("seconds", [0.5, 5.0])
def test_a_partition_zeroes_the_interaction_torque_in_time_and_control_resumes_without_a_step(
    suite: SplitSuite, seconds: float
) -> None:
    ws = suite.net["ws"]

    def partition() -> tuple[int, int]:
        ws.link(False)
        began = time.time_ns()
        time.sleep(seconds)
        ws.link(True)
        return began, time.time_ns()

    began, ended = _run(suite, partition, after=6.0)
    near, far = suite.recording("rt"), suite.recording("ws")
    # rt: the setpoint times out after setpoint_timeout and τL,d ramps to 0 at the rate limit.
    t, tau_ld = _setpoint_path(near)
    before = np.abs(tau_ld[(t > began - 500_000_000) & (t < began)]).max()
    zero_by = began + int((SETPOINT_TIMEOUT + before / RATE_LIMIT + 0.05) * 1e9)
    cut = (t > zero_by) & (t < ended)
    assert np.all(tau_ld[cut] == 0.0), f"τL,d not 0 from {(zero_by - began) * 1e-9:.2f} s into the partition"
    warned = [
        ts
        for ts, level, message, _ in near.statuses("sea_torque_controller")
        if began < ts < ended + 500_000_000 and "setpoint stale" in message
    ]
    assert warned, "the controller's diagnostics said nothing of the stale setpoint"
    # The loop is local: neither the partition nor the rediscovery after it reaches it.
    _loop_went_on(near, began, (began, ended))
    _loop_went_on(near, began, (ended, ended + 2_000_000_000))
    # ws: the impedance node reports that no states came (ERROR while it lasts, WARN for the gap after).
    assert any(
        began < ts < ended + 1_500_000_000 and level >= 1 and "joint_states" in message
        for ts, level, message, _ in far.statuses("sea_impedance")
    ), "ws did not report the missing states"
    # Resumes by itself: setpoints reach the controller again, τL,d follows them, without a step.
    setpoints = near.times(f"{NS}/{contract.TORQUE_SETPOINT}")
    resumed = _first_after(setpoints, ended)
    assert resumed > 0, "no setpoint reached rt after the link came back"
    # A partition longer than the 3 s lease drops the remote participants: they are rediscovered.
    assert (resumed - ended) * 1e-9 < 5.0, (
        f"setpoints resumed {(resumed - ended) * 1e-9:.2f} s after the link came back"
    )
    _follows_the_impedance_again(near, resumed)
    _no_step(near, (began, ended))
    # OK again, or only the host's own timing WARN (a starved host delays samples whatever the
    # network does: under a simulated 40 % steal the impedance said "degraded timing" in most reports).
    ok_again = [
        ts
        for ts, level, message, _ in far.statuses("sea_impedance")
        if ts > resumed and (level == 0 or (level == 1 and "joint_states" not in message))
    ]
    assert ok_again, (
        f"the impedance node still reported missing states after the link came back: "
        f"{_said(far, 'sea_impedance', (resumed, resumed + 10_000_000_000))}"
    )


def test_a_restart_of_the_remote_hosts_nodes_is_rediscovered_without_restarting_the_driver(
    suite: SplitSuite,
) -> None:
    def restart() -> tuple[int, int]:
        began = time.time_ns()
        suite.stop("ws")
        time.sleep(1.0)
        suite.start("ws")
        wait_for(
            lambda: "impedance ready" in suite.procs["ws"].output(),
            60.0,
            "the impedance node on ws to start again",
            period=0.1,
        )
        return began, time.time_ns()

    began, ended = _run(suite, restart, after=8.0)
    near = suite.recording("rt")
    setpoints = near.times(f"{NS}/{contract.TORQUE_SETPOINT}")
    assert _first_after(setpoints, ended) > 0, (
        "the restarted impedance node's setpoints did not reach the controller"
    )
    _follows_the_impedance_again(near, _first_after(setpoints, ended))
    transitions = near.topics.get(f"{NS}/{contract.DRIVER_NODE}/transition_event", [])
    assert transitions and all(t < began for t, _ in transitions), (
        "the driver changed lifecycle state: it was restarted"
    )
    assert transitions[-1][1].goal_state.label == "active"
    _loop_went_on(near, began, (began, ended))
    _no_step(near, (began, ended))
    second = suite.recording("ws", 2)
    assert second.topics.get(f"{NS}/{contract.JOINT_STATES}"), (
        "the restarted recorder on ws records the driver's states"
    )
