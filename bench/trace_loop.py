"""Trace what the driver's loop and the controller's executor wait for, with perf, during a bench run.

Usage::

    .venv/bin/python bench/trace_loop.py [--seconds 60] [--json out/trace_loop.json] [-- bench args]

Runs ``bench/bench_suite.py`` (arguments after ``--`` are passed on; default config on the CAN twin)
for ``--seconds`` + 2 s and, over ``--seconds`` of its measured window (from cyclictest's start),
records with ``perf record -k CLOCK_MONOTONIC`` (Debian ``linux-perf``; root, or
``perf_event_paranoid`` low enough, and tracefs) the scheduler's switches and wake-ups on every CPU
and the ``futex``, ``clock_nanosleep`` and ``sendto`` system calls of the driver's and the
controller's threads. From the trace it prints:

- each participant's announcements: the ``sendto`` bursts of its Fast DDS event thread
  (``dds.ev.*``), their count, ``sendto`` calls per burst and span;
- the waits of the driver's loop thread and of the controller's executor thread that their own
  event thread ended (it released a lock they were blocked on: the participant's send mutex, which
  every writer of the participant takes to send, docs/performance.md "The middleware's
  announcements, traced"): count, total, p50, max, and those over 300 us;
- the loop's overruns (ticks that ended past the next deadline) by cause: a wait over 300 us that
  the event thread ended, a start over 300 us late, or neither.

The loop's ticks are the intervals from its return from ``clock_nanosleep`` to its next call; the
deadline grid is the ticks' most common start phase (the loop starts ~20 us after each deadline).
The trace costs CPU itself, so the suite's own figures of a traced run are not comparable with an
untraced one; the benchmark's output is kept in the JSON's ``bench_log``.
"""

from __future__ import annotations

import argparse
import bisect
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sea_control.nodes.loop_timing import LATE_NS as LONG_NS  # a wait or late start this long is attributed

REPO = Path(__file__).resolve().parent.parent
PERIOD_NS = 1_000_000
BURST_GAP_NS = 20_000_000
"""``sendto`` calls of one event thread closer than this are one burst (announcements are 1 s apart)."""
_LINE = re.compile(r"\s*(\d+)\s+\[(\d+)\]\s+(\d+)\.(\d+):\s+(\S+):\s*(.*)")


@dataclass
class Thread:
    pid: int
    tid: int
    comm: str
    fifo_priority: int  # 0: not SCHED_FIFO


@dataclass
class Watched:
    """A thread whose blocked intervals are followed: (start, end, waker tid) each."""

    label: str
    tid: int
    event_thread: int
    waits: list[tuple[int, int, int]] = field(default_factory=list)
    blocked_since: int | None = None
    last_waker: int = -1


def threads_of(pid: int) -> list[Thread]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        tid = int(task.name)
        try:
            comm = (task / "comm").read_text().strip()
            policy = os.sched_getscheduler(tid)
            prio = os.sched_getparam(tid).sched_priority if policy == os.SCHED_FIFO else 0
        except OSError:
            continue
        out.append(Thread(pid, tid, comm, prio))
    return out


def node_pid(module: str, timeout: float) -> int:
    """The pid of the running ``python -m sea_control.nodes.<module>``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = subprocess.run(
            ["pgrep", "-f", f"sea_control.nodes.{module}( |$)"], capture_output=True, text=True
        ).stdout.split()
        if found:
            return int(found[0])
        time.sleep(0.5)
    raise SystemExit(f"no sea_control.nodes.{module} process within {timeout:.0f} s")


def window_start(warmup: float) -> None:
    """Return once bench_suite.py's measured window has begun: it starts cyclictest then (else after
    ``warmup`` s, when rt-tests is absent and its own sleep loop stands in)."""
    if shutil.which("cyclictest") is None:
        time.sleep(warmup)
        return
    end = time.monotonic() + 120
    while time.monotonic() < end:
        if subprocess.run(["pgrep", "-f", "^cyclictest -m"], capture_output=True).returncode == 0:
            time.sleep(0.5)
            return
        time.sleep(0.2)
    raise SystemExit("bench_suite.py did not start its window (cyclictest) within 120 s")


def perf_events(script: subprocess.Popen[str]) -> Iterator[tuple[int, int, str, str]]:
    """(tid, time [ns], event, fields) of each line of ``perf script -F tid,cpu,time,event,trace --ns``."""
    assert script.stdout is not None
    for line in script.stdout:
        m = _LINE.match(line)
        if m:
            tid, _, sec, ns, event, rest = m.groups()
            yield int(tid), int(sec) * 1_000_000_000 + int(ns.ljust(9, "0")[:9]), event, rest


def summary_us(values: list[int]) -> dict[str, float]:
    v = sorted(values)
    if not v:
        return {"n": 0}
    return {
        "n": len(v),
        "total": sum(v) / 1e3,
        "p50": v[len(v) // 2] / 1e3,
        "max": v[-1] / 1e3,
        "over_300us": sum(x > LONG_NS for x in v),
    }


def bursts(times: list[int]) -> list[tuple[int, int, int]]:
    """(first, last, calls) of each run of calls closer than :data:`BURST_GAP_NS`."""
    out: list[list[int]] = []
    for t in times:
        if out and t - out[-1][1] < BURST_GAP_NS:
            out[-1][1], out[-1][2] = t, out[-1][2] + 1
        else:
            out.append([t, t, 1])
    return [(a, b, n) for a, b, n in out]


def analyse(
    script: subprocess.Popen[str], threads: dict[int, Thread], watched: list[Watched]
) -> dict[str, Any]:
    """One pass over the trace: event-thread bursts, the watched threads' waits, the loop's ticks."""
    by_tid = {w.tid: w for w in watched}
    loop = watched[0].tid
    sends: dict[int, list[int]] = collections.defaultdict(list)
    ticks: list[tuple[int, int, int]] = []  # (start, end, the wake-up that ended the sleep before it)
    tick_start: int | None = None
    loop_woken = 0
    pid_re, switch_re = (
        re.compile(r" pid=(\d+) "),
        re.compile(r"prev_pid=(\d+) .*prev_state=(\S+) ==> .*next_pid=(\d+) "),
    )
    for tid, t, event, rest in perf_events(script):
        if event == "sched:sched_waking":
            m = pid_re.search(rest)
            if m and int(m.group(1)) in by_tid:
                by_tid[int(m.group(1))].last_waker = tid
                if int(m.group(1)) == loop:
                    loop_woken = t
        elif event == "sched:sched_switch":
            m = switch_re.search(rest)
            if not m:
                continue
            prev, state, nxt = int(m.group(1)), m.group(2), int(m.group(3))
            if prev in by_tid and not state.startswith("R"):
                by_tid[prev].blocked_since = t
            w = by_tid.get(nxt)
            if w is not None and w.blocked_since is not None:
                w.waits.append((w.blocked_since, t, w.last_waker))
                w.blocked_since = None
        elif event == "syscalls:sys_enter_sendto":
            sends[tid].append(t)
        elif tid == loop and event == "syscalls:sys_exit_clock_nanosleep":
            tick_start = t
        elif tid == loop and event == "syscalls:sys_enter_clock_nanosleep" and tick_start is not None:
            ticks.append((tick_start, t, loop_woken))
            tick_start = None
    if not ticks:
        raise SystemExit("no loop ticks in the trace: was the driver's loop thread found?")
    result: dict[str, Any] = {"trace_s": (ticks[-1][1] - ticks[0][0]) / 1e9, "announcements": {}, "waits": {}}
    for ev in sorted({w.event_thread for w in watched}):
        b = bursts(sends.get(ev, []))
        calls = collections.Counter(n for _, _, n in b)
        result["announcements"][f"{threads[ev].comm} of pid {threads[ev].pid}"] = {
            "bursts": len(b),
            "sendto_per_burst": dict(calls.most_common(3)),
            "span_us": summary_us([last - first for first, last, n in b if n > 1]),
        }
    for w in watched:
        result["waits"][w.label] = summary_us(
            [end - start for start, end, by in w.waits if by == w.event_thread]
        )
    result["overruns"] = classify_overruns(ticks, watched[0], threads)
    return result


def waker_label(tid: int, threads: dict[int, Thread], driver: int) -> str:
    """What ended a wait of the loop: a thread of the driver (releasing the GIL, mostly), a timer (an
    idle CPU's interrupt: a timed wait, like the GIL's switch interval, ran out), or another thread."""
    if tid == 0:
        return "a wait a timer ended (on an idle CPU)"
    who = threads.get(tid)
    if who is not None and who.pid == driver:
        return f"a wait another driver thread ended ({who.comm})"
    return f"a wait thread {tid} ended ({who.comm if who else 'another process'})"


def classify_overruns(
    ticks: list[tuple[int, int, int]], loop: Watched, threads: dict[int, Thread]
) -> dict[str, dict[str, float]]:
    """The loop's ticks that ended past the next deadline, by what held them up most: count, and the
    periods they overran in all (each whole or part period past the next deadline is a tick started
    late or skipped). A late start is split by where the time went: to the wake-up (the timer fired,
    or was delivered, late: the host) or from the wake-up to running (another thread on the CPU, or
    the virtual CPU descheduled). A stall longer than a period before the tick's start is seen as
    less than a period: the deadline is read off the start."""
    phases = collections.Counter((start % PERIOD_NS) // 10_000 for start, _, _ in ticks)
    mode = phases.most_common(1)[0][0] * 10_000
    near = [s % PERIOD_NS for s, _, _ in ticks if mode - 30_000 <= s % PERIOD_NS <= mode + 10_000]
    phase = min(near) - 15_000
    waits = sorted(loop.waits)
    starts = [w[0] for w in waits]
    causes: dict[str, dict[str, float]] = collections.defaultdict(lambda: {"ticks": 0, "periods": 0.0})
    for start, end, woken in ticks:
        deadline = phase + ((start - phase) // PERIOD_NS) * PERIOD_NS
        if end <= deadline + PERIOD_NS:
            continue
        held: collections.Counter[int] = collections.Counter()
        for w_start, w_end, by in waits[bisect.bisect_left(starts, start) :]:
            if w_start > end:
                break
            held[by] += w_end - w_start
        top = held.most_common(1)
        woke_late = woken > start - PERIOD_NS and woken - deadline > LONG_NS  # the wake-up of this sleep
        if top and top[0][1] > LONG_NS and top[0][0] == loop.event_thread:
            cause = "a wait its participant's event thread ended"
        elif top and top[0][1] > LONG_NS:
            cause = waker_label(top[0][0], threads, threads[loop.tid].pid)
        elif start - deadline > LONG_NS:
            cause = "started late: woken late" if woke_late else "started late: ran late after its wake-up"
        else:
            cause = "ran long"
        causes[cause]["ticks"] += 1
        causes[cause]["periods"] += -(-(end - deadline - PERIOD_NS) // PERIOD_NS)
    total = {
        "ticks": sum(c["ticks"] for c in causes.values()),
        "periods": sum(c["periods"] for c in causes.values()),
    }
    return {**causes, "total": total}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="traced part of the measured window [s]")
    ap.add_argument(
        "--warmup",
        type=float,
        default=20.0,
        help="without cyclictest, from the benchmark's start to the trace [s] (else: cyclictest's start)",
    )
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("bench_args", nargs="*", help="after --: passed to bench_suite.py")
    args = ap.parse_args()
    if shutil.which("perf") is None:
        print("perf not found: install linux-perf (Debian) to trace", file=sys.stderr)
        return 2
    out_dir = Path(tempfile.mkdtemp(prefix="sea_trace_"))
    bench_log = out_dir / "bench_suite.txt"
    duration = args.seconds + 2
    with bench_log.open("w") as log:
        bench = subprocess.Popen(
            [sys.executable, str(REPO / "bench" / "bench_suite.py"), "--duration", f"{duration:g}"]
            + ["--json", str(out_dir / "bench_suite.json"), *args.bench_args],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    try:
        window_start(args.warmup)
        driver, controller = node_pid("driver", 30), node_pid("torque_controller", 30)
        threads = {t.tid: t for pid in (driver, controller) for t in threads_of(pid)}
        loop = max((t for t in threads.values() if t.pid == driver), key=lambda t: t.fifo_priority)
        if loop.fifo_priority == 0:
            print(
                "the driver runs no SCHED_FIFO thread: its loop thread cannot be told apart", file=sys.stderr
            )
            return 2
        events = {
            pid: next(t.tid for t in threads.values() if t.pid == pid and t.comm.startswith("dds.ev"))
            for pid in (driver, controller)
        }
        watched = [
            Watched("driver loop", loop.tid, events[driver]),
            Watched("controller executor", controller, events[controller]),
        ]
        tids = " || ".join(f"common_pid == {t}" for t in threads)
        syscalls = [
            "sys_enter_clock_nanosleep",
            "sys_exit_clock_nanosleep",
            "sys_enter_futex",
            "sys_exit_futex",
        ]
        filtered = [
            a for s in (*syscalls, "sys_enter_sendto") for a in ("-e", f"syscalls:{s}", "--filter", tids)
        ]
        data = out_dir / "perf.data"
        record = subprocess.run(
            ["perf", "record", "-k", "CLOCK_MONOTONIC", "-a", "-o", str(data), "-e", "sched:sched_switch"]
            + ["-e", "sched:sched_waking", *filtered, "--", "sleep", f"{args.seconds:g}"],
            capture_output=True,
            text=True,
        )
        if record.returncode != 0:
            print(f"perf record failed (root and tracefs needed):\n{record.stderr[-2000:]}", file=sys.stderr)
            return 2
    finally:
        bench.wait()
    script = subprocess.Popen(
        ["perf", "script", "-i", str(data), "-F", "tid,cpu,time,event,trace", "--ns"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    result = analyse(script, threads, watched)
    script.wait()
    data.unlink()
    result["bench_log"] = str(bench_log)
    print(f"traced {result['trace_s']:.1f} s of bench_suite.py (its output: {bench_log})")
    for name, a in result["announcements"].items():
        span = a["span_us"]
        print(
            f"{name}: {a['bursts']} send bursts, sendto calls per burst {a['sendto_per_burst']}, "
            f"span p50 {span.get('p50', 0):.0f} us, max {span.get('max', 0):.0f} us"
        )
    for label, s in result["waits"].items():
        print(
            f"{label}: {s['n']} waits ended by its event thread, total {s.get('total', 0):.0f} us, "
            f"p50 {s.get('p50', 0):.0f} us, max {s.get('max', 0):.0f} us, "
            f"over 300 us: {s.get('over_300us', 0)}"
        )
    print("driver loop overruns by cause (ticks, periods overrun):")
    for cause, c in result["overruns"].items():
        print(f"  {cause}: {c['ticks']:.0f}, {c['periods']:.0f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
        print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
