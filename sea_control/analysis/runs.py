"""The paper's metrics from a recording of the suite (ours, rosbag2's MCAP, or the simulator's).

A recording is one MCAP file, the files of one split recording, or a bag
directory as ``ros2 bag record`` writes it (``metadata.yaml`` and
``<name>_<n>.mcap`` files).

A recording is turned into a :class:`RecordedRun`: the ``joint_states`` samples
as arrays named like :class:`~sea_control.core.simulator.SimResult`'s signals
(``t, theta_a, omega_a, theta_l, omega_l, tau_a, tau_l``), joined by stamp with
``motor_command`` (``command``), ``controller_state`` (``ctrl.<field>``) and
``passivity_state`` (``imp.<field>``); every ``joint_states`` stamp is the key,
because every other stamped topic of the suite carries the stamp of the sample
it answers. So the metric functions of :mod:`.metrics` and
:mod:`.experiments`, and the figures of :mod:`.plots`, take a run from a
recording exactly as they take one from the simulator.

What a recording cannot say by itself (the desired stiffness K_d, the plant
parameters) comes from the ``sea_control`` metadata record the simulator writes,
or from the caller; the spring stiffness K is otherwise estimated from the
samples, since ``effort[1] = K (θA − θL)``.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

import sea_msgs_py as contract
from sea_control import cdr
from sea_control.recording import SEA_METADATA, RecordedMessage, Recording, StampGaps

from .experiments import TABLE2_COLUMNS, model_error_windows
from .metrics import normalised_error, table2_row

__all__ = ["RecordedRun", "load_run", "analyze_runs", "format_analysis", "load_runs", "plot_recorded_runs"]

_COUNTERS = (
    "ticks",
    "overruns",
    "skipped_ticks",
    "watchdog_trips",
    "stale_ticks",
    "invalid",
    "clamped",
    "late",
    "missing",
    "on_time",
    "fault",
    "estop",
    "invalid_states",
    "state_gaps",
    "rejected_changes",
)
_LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
_TRANSITION_EVENT = "lifecycle_msgs/msg/TransitionEvent"
_ROSOUT = "/rosout"
_LOG_WARN = 30
_LOG_LEVELS = {30: "WARN", 40: "ERROR", 50: "FATAL"}  # rcl_interfaces/msg/Log levels
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


@dataclass
class RecordedRun:
    """One run read from a recording, in the shape the metric and plot functions expect.

    ``signals`` are arrays over the ``joint_states`` samples (see the module
    docstring); a joined topic that missed a sample has NaN there. ``scenario``
    mimics the fields of a :class:`~sea_control.core.scenario.Scenario` the
    figures read (``name``, ``dt``, ``plant``, ``impedance``).
    """

    name: str
    paths: list[Path]
    signals: dict[str, np.ndarray]
    stamp_ns: np.ndarray
    log_ns: np.ndarray
    command_log_ns: np.ndarray
    scenario: Any
    metadata: dict[str, dict[str, str]]
    counts: dict[str, int]
    events: list[dict[str, Any]] = field(default_factory=list)
    counters: dict[str, dict[str, str]] = field(default_factory=dict)
    truncated: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.signals[key]

    def has(self, key: str) -> bool:
        """True when ``key`` was recorded for every sample (no NaN from the join)."""
        v = self.signals.get(key)
        return v is not None and v.size > 0 and bool(np.all(np.isfinite(v)))

    def subset(self, keys: Iterable[str]) -> "RecordedRun":
        """The samples where every one of ``keys`` is present (a decimated internals topic)."""
        keep = np.ones(self.stamp_ns.size, dtype=bool)
        for k in keys:
            keep &= np.isfinite(self.signals[k])
        sig = {k: v[keep] for k, v in self.signals.items()}
        return RecordedRun(
            self.name,
            self.paths,
            sig,
            self.stamp_ns[keep],
            self.log_ns[keep],
            self.command_log_ns[keep],
            self.scenario,
            self.metadata,
            self.counts,
            self.events,
            self.counters,
            self.truncated,
        )


def _estimated_stiffness(s: Mapping[str, np.ndarray]) -> float:
    d = s["theta_a"] - s["theta_l"]
    den = float(np.dot(d, d))
    return float(np.dot(d, s["tau_l"]) / den) if den > 0 else float("nan")


def _scenario(
    name: str,
    meta: Mapping[str, str],
    dt: float,
    signals: Mapping[str, np.ndarray],
    overrides: Mapping[str, float],
) -> SimpleNamespace:
    plant = json.loads(meta["plant"]) if meta.get("plant") else {}
    plant.setdefault("stiffness", _estimated_stiffness(signals))
    for key in ("inertia", "damping", "torque_limit"):
        plant.setdefault(key, float("nan"))
    impedance = json.loads(meta["impedance"]) if meta.get("impedance") else None
    if "desired_stiffness" in overrides:
        impedance = {
            **(impedance or {"e_lower": float("nan"), "e_upper": float("nan")}),
            "stiffness": overrides["desired_stiffness"],
        }
    if "spring_stiffness" in overrides:
        plant["stiffness"] = overrides["spring_stiffness"]
    paper = json.loads(meta["paper"]) if meta.get("paper") else {}
    return SimpleNamespace(
        name=name,
        dt=float(meta.get("dt", dt)),
        plant=SimpleNamespace(**plant),
        impedance=SimpleNamespace(**impedance) if impedance else None,
        paper=paper,
        source=meta.get("source", "recording"),
    )


def load_run(
    paths: str | Path | Sequence[str | Path],
    name: str | None = None,
    overrides: Mapping[str, float] | None = None,
    progress: Callable[[float], None] | None = None,
    namespace: str = contract.NAMESPACE,
) -> RecordedRun:
    """Read one recording (one file, or the files of a split recording) into a :class:`RecordedRun`.

    Parameters
    ----------
    overrides
        ``desired_stiffness`` (K_d) and ``spring_stiffness`` (K) for recordings
        without a ``sea_control`` metadata record (live runs).
    progress
        Called with the fraction of bytes read, for a progress bar.
    namespace
        Namespace of the SEA whose topics are read (``/sea``; a recording may hold several).

    Raises
    ------
    FileNotFoundError
        A path does not exist.
    ValueError
        A file is not MCAP (:class:`~sea_control.recording.NotMcap`), or the recording has no
        ``/sea/joint_states`` messages.
    """
    rec = Recording.open(paths)
    total = rec.size or 1
    joint_topic, command_topic, setpoint_topic = (
        contract.qualified(t, namespace)
        for t in (contract.JOINT_STATES, contract.MOTOR_COMMAND, contract.TORQUE_SETPOINT)
    )
    internals_topics = {
        contract.qualified(contract.CONTROLLER_STATE, namespace): "ctrl",
        contract.qualified(contract.PASSIVITY_STATE, namespace): "imp",
    }
    js_stamp: list[int] = []
    js_log: list[int] = []
    js_rows: list[tuple[float, ...]] = []
    cmd: dict[int, tuple[float, int]] = {}
    setpoints: list[tuple[int, float]] = []
    internals: dict[str, dict[int, Mapping[str, float]]] = {"ctrl": {}, "imp": {}}
    counts: dict[str, int] = {}
    events: list[dict[str, Any]] = []
    counters: dict[str, dict[str, str]] = {}
    last_state: dict[str, tuple[int, str]] = {}
    k = 0
    fast = {joint_topic, command_topic, *internals_topics}
    logger_prefix = namespace.strip("/").replace("/", ".") + "."
    lifecycle = {
        t
        for t, type_name in rec.scan_channels().items()
        if type_name == _TRANSITION_EVENT and t.startswith(namespace.rstrip("/") + "/")
    }
    rec.truncated.clear()  # scan_channels reads a file without summary once; messages() says it again
    for m in rec.messages(decode=[contract.DIAGNOSTICS, _ROSOUT, *lifecycle]):
        counts[m.topic] = counts.get(m.topic, 0) + 1
        if m.topic in fast:
            stamp, names, p, v, e = _joint_state(rec, m)
            if m.topic == joint_topic:
                js_stamp.append(stamp)
                js_log.append(m.log_time)
                js_rows.append((p[0], v[0], p[1], v[1], e[0], e[1]))
            elif m.topic == command_topic:
                cmd[stamp] = (e[0], m.log_time)
            else:
                internals[internals_topics[m.topic]][stamp] = dict(zip(names, p))
        elif m.topic == setpoint_topic:
            setpoints.append((m.log_time, _float64(rec, m)))
        elif m.topic == contract.DIAGNOSTICS:
            _diagnostics(m.message, m.log_time, events, counters, last_state)
        elif m.topic in lifecycle:
            node = m.topic.rsplit("/", 1)[0]
            events.append(
                {
                    "log_time_ns": m.log_time,
                    "status": f"{node} lifecycle",
                    "level": "INFO",
                    "message": f"{m.message.start_state.label} -> {m.message.goal_state.label}",
                }
            )
        elif m.topic == _ROSOUT and m.message.level >= _LOG_WARN and m.message.name.startswith(logger_prefix):
            events.append(
                {
                    "log_time_ns": m.log_time,
                    "status": m.message.name,
                    "level": _LOG_LEVELS.get(m.message.level, str(m.message.level)),
                    "message": m.message.msg,
                }
            )
        if progress is not None:
            k += 1
            if k % 20000 == 0:
                progress(min(0.99, rec.bytes_read / total))
    events.sort(key=lambda e: e["log_time_ns"])
    if not js_stamp:
        raise ValueError(
            f"{', '.join(map(str, rec.paths))}: no {joint_topic} messages; is this a recording of the suite?"
        )
    stamps = np.array(js_stamp, dtype=np.int64)
    order = np.argsort(stamps, kind="stable")
    stamps = stamps[order]
    rows = np.array(js_rows, dtype=float)[order]
    t = (stamps - stamps[0]) * 1e-9
    signals: dict[str, np.ndarray] = {"t": t}
    for i, key in enumerate(("theta_a", "omega_a", "theta_l", "omega_l", "tau_a", "tau_l")):
        signals[key] = rows[:, i]
    nan = float("nan")
    signals["command"] = np.array([cmd.get(int(s), (nan, 0))[0] for s in stamps])
    command_log = np.array([cmd.get(int(s), (nan, -1))[1] for s in stamps], dtype=np.int64)
    log = np.array(js_log, dtype=np.int64)[order]
    for prefix, table in internals.items():
        fields = list(next(iter(table.values())).keys()) if table else []
        for f in fields:
            signals[f"{prefix}.{f}"] = np.array([table.get(int(s), {}).get(f, nan) for s in stamps])
    if "ctrl.setpoint" in signals:
        signals["tau_ld"] = signals["ctrl.setpoint"]
    elif setpoints:
        # The setpoint answering a sample is the last one logged before the next sample.
        sp_log = np.array([a for a, _ in setpoints], dtype=np.int64)
        sp_val = np.array([b for _, b in setpoints])
        nxt = np.append(log[1:], np.iinfo(np.int64).max)
        idx = np.searchsorted(sp_log, nxt, side="left") - 1
        signals["tau_ld"] = np.where(idx >= 0, sp_val[np.clip(idx, 0, None)], nan)
    meta = rec.metadata.get(SEA_METADATA, {})
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1e-3
    label = name or meta.get("scenario") or rec.paths[0].stem
    scenario = _scenario(label, meta, dt, signals, overrides or {})
    if progress is not None:
        progress(1.0)
    return RecordedRun(
        label,
        list(rec.paths),
        signals,
        stamps,
        log,
        command_log,
        scenario,
        dict(rec.metadata),
        counts,
        events,
        counters,
        list(rec.truncated),
    )


def _joint_state(
    rec: Recording, m: RecordedMessage
) -> tuple[int, Sequence[str], Sequence[float], Sequence[float], Sequence[float]]:
    """A JointState's (stamp, name, position, velocity, effort): fast path, generic decoder as fallback."""
    try:
        return cdr.joint_state(m.data)
    except cdr.UnsupportedEncoding:
        msg = rec.decode(m)
        return _stamp(msg), msg.name, msg.position, msg.velocity, msg.effort


def _float64(rec: Recording, m: RecordedMessage) -> float:
    try:
        return cdr.float64(m.data)
    except cdr.UnsupportedEncoding:
        return float(rec.decode(m).data)


def _diagnostics(
    msg: Any,
    log_ns: int,
    events: list[dict[str, Any]],
    counters: dict[str, dict[str, str]],
    last: dict[str, tuple[int, str]],
) -> None:
    """Record changes of a status (level, or the wording of a WARN/ERROR) and of a reported ``lifecycle``
    state as events; keep its last counters.

    Numbers in a message do not make a new event ("14 overruns" -> "15 overruns"),
    so a growing counter is one event, not one per report.
    """
    for st in msg.status:
        level = st.level if isinstance(st.level, int) else int.from_bytes(st.level, "little")
        values = {kv.key: kv.value for kv in st.values}
        counters[st.name] = {k: v for k, v in values.items() if k in _COUNTERS}
        state = values.get("lifecycle")
        if state is not None:  # the driver reports its lifecycle state in every status: changes are events
            key = f"{st.name}#lifecycle"
            before = last.get(key)
            if before is None or before[1] != state:
                events.append(
                    {
                        "log_time_ns": log_ns,
                        "status": st.name,
                        "level": "INFO",
                        "message": f"lifecycle {before[1]} -> {state}" if before else f"lifecycle {state}",
                    }
                )
            last[key] = (0, state)
        wording = _NUMBER.sub("#", st.message)
        previous = last.get(st.name)
        last[st.name] = (level, wording)
        if (
            (previous is None and level == 0)
            or previous == (level, wording)
            or (previous and previous[0] == level == 0)
        ):
            continue
        events.append(
            {
                "log_time_ns": log_ns,
                "status": st.name,
                "level": _LEVELS.get(level, str(level)),
                "message": st.message,
            }
        )


def _stats_us(values_ns: np.ndarray) -> dict[str, float]:
    if values_ns.size == 0:
        return {}
    us = values_ns.astype(float) / 1e3
    return {
        "mean": float(np.mean(us)),
        "std": float(np.std(us)),
        "p50": float(np.percentile(us, 50)),
        "p99": float(np.percentile(us, 99)),
        "max": float(np.max(us)),
    }


def _timing(run: RecordedRun) -> dict[str, Any]:
    period = np.diff(run.stamp_ns)
    nominal = int(round(float(np.median(period)))) if period.size else 0
    gaps = StampGaps(max(nominal, 1))
    for s in run.stamp_ns.tolist():
        gaps.add(s)
    answered = run.command_log_ns >= 0
    out: dict[str, Any] = {
        "samples": int(run.stamp_ns.size),
        "nominal_period_us": nominal / 1e3,
        "rate_hz": float(1e9 / np.mean(period)) if period.size else float("nan"),
        "period_us": _stats_us(period),
        "joint_states": gaps.summary(),
        "commands_answering_a_sample": int(np.sum(answered)),
        "commands_answered_fraction": float(np.mean(answered)) if answered.size else float("nan"),
        "sample_to_record_latency_us": _stats_us(run.log_ns - run.stamp_ns),
        "sample_to_command_latency_us": _stats_us(run.command_log_ns[answered] - run.stamp_ns[answered]),
    }
    return out


def _model_following(run: RecordedRun) -> dict[str, Any] | None:
    if "ctrl.theta_am" not in run.signals:
        return None
    sub = run if run.has("ctrl.theta_am") else run.subset(["ctrl.theta_am"])
    w = model_error_windows(sub)
    if w.size == 0:
        return None
    out = {
        "window_s": 2.0,
        "windowed_error": w.tolist(),
        "first": float(w[0]),
        "last": float(w[-1]),
        "ratio_last_first": float(w[-1] / w[0]) if w[0] else float("nan"),
    }
    estimates = {
        k: float(sub[f"ctrl.{k}"][-1])
        for k in ("j_hat", "b_hat", "k_hat", "mu1_hat", "mu2_hat")
        if f"ctrl.{k}" in sub.signals
    }
    if estimates:
        out["final_estimates"] = estimates
        inertia = getattr(run.scenario.plant, "inertia", float("nan"))
        if "j_hat" in estimates and math.isfinite(inertia):
            out["j_hat_over_true"] = estimates["j_hat"] / inertia
    return out


def _tracking(run: RecordedRun) -> dict[str, Any] | None:
    if "tau_ld" not in run.signals:
        return None
    keep = np.isfinite(run["tau_ld"])
    err = run["tau_l"][keep] - run["tau_ld"][keep]
    if err.size == 0:
        return None
    return {
        "torque_rms_error": float(np.sqrt(np.mean(err**2))),
        "torque_max_abs_error": float(np.max(np.abs(err))),
        "torque_normalised_error": normalised_error(run["tau_l"][keep], run["tau_ld"][keep]),
        "max_abs_command": float(np.nanmax(np.abs(run["command"])))
        if np.any(np.isfinite(run["command"]))
        else float("nan"),
    }


def _table2(runs: Sequence[RecordedRun]) -> dict[str, Any] | None:
    """Table II rows for the runs with passivity_state; x̄_L is the mean load path over those runs."""
    subs = [
        r.subset(["imp.energy", "imp.f"]) for r in runs if "imp.energy" in r.signals and "imp.f" in r.signals
    ]
    if not subs:
        return None
    n = min(s.stamp_ns.size for s in subs)
    mean_path = np.mean([s["theta_l"][:n] for s in subs], axis=0)
    rows = {}
    for s in subs:
        imp = s.scenario.impedance
        k_d = getattr(imp, "stiffness", float("nan")) if imp is not None else float("nan")
        row = table2_row(
            s["theta_l"][:n],
            s["tau_l"][:n],
            s["imp.energy"][:n],
            s["imp.f"][:n],
            mean_path,
            k_d,
            s.scenario.plant.stiffness,
        )
        paper = s.scenario.paper.get(s.name.split("/")[-1]) if isinstance(s.scenario.paper, dict) else None
        rows[s.name] = {"ours": row.as_list(), "paper": paper, "energy_min": float(np.min(s["imp.energy"]))}
    note = "x_L error is relative to the mean load path of these runs" + (
        " (one run: 0 by construction)" if len(subs) == 1 else ""
    )
    return {"columns": list(TABLE2_COLUMNS), "rows": rows, "note": note}


def analyze_runs(runs: Sequence[RecordedRun]) -> dict[str, Any]:
    """The report of :func:`format_analysis` as a JSON-ready dict: one entry per run, plus Table II."""
    out: dict[str, Any] = {"runs": {}}
    for r in runs:
        entry: dict[str, Any] = {
            "files": [str(p) for p in r.paths],
            "source": r.scenario.source,
            "duration_s": float(r["t"][-1]) if r["t"].size else 0.0,
            "messages": r.counts,
            "spring_stiffness": float(r.scenario.plant.stiffness),
            "timing": _timing(r),
            "events": r.events,
            "diagnostics_counters": r.counters,
        }
        if r.truncated:
            entry["truncated"] = r.truncated
        for key, value in (("model_following", _model_following(r)), ("tracking", _tracking(r))):
            if value is not None:
                entry[key] = value
        if "imp.energy" in r.signals:
            sub = r.subset(["imp.energy"])
            entry["passivity"] = {
                "energy_min": float(np.min(sub["imp.energy"])),
                "energy_final": float(sub["imp.energy"][-1]),
            }
        out["runs"][r.name] = entry
    table2 = _table2(runs)
    if table2 is not None:
        out["table2"] = table2
    return out


def load_runs(
    paths: Sequence[str | Path],
    overrides: Mapping[str, float] | None = None,
    progress_factory: Callable[[str], Callable[[float], None]] | None = None,
    namespace: str = contract.NAMESPACE,
) -> list[RecordedRun]:
    """One run per recording file or bag directory; the files of one split recording form one run."""
    from sea_control.recording import split_path

    groups: list[tuple[list[Path], str | None]] = []
    remaining = [Path(p) for p in paths]
    while remaining:
        first = remaining.pop(0)
        if first.is_dir():  # a bag: its files are one run, named after the directory
            groups.append(([first], first.name))
            continue
        group = [first]
        i = 1
        while split_path(first, i) in remaining:
            remaining.remove(split_path(first, i))
            group.append(split_path(first, i))
            i += 1
        groups.append((group, None))
    runs: list[RecordedRun] = []
    for g, bag_name in groups:
        bar = progress_factory(g[0].name) if progress_factory else None
        run = load_run(g, bag_name, overrides=overrides, progress=bar, namespace=namespace)
        taken = {r.name for r in runs}
        if run.name in taken:  # e.g. two recordings of one scenario: keep both in the report
            run.name = next(
                f"{run.name}#{i}" for i in range(2, len(runs) + 3) if f"{run.name}#{i}" not in taken
            )
        runs.append(run)
        if bar is not None and hasattr(bar, "done"):
            bar.done()  # type: ignore[attr-defined]
    return runs


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def format_analysis(report: Mapping[str, Any]) -> str:
    """The analysis as plain text, one block per run, then Table II."""
    lines: list[str] = []
    for name, r in report["runs"].items():
        lines.append(f"{name}  ({r['source']}, {r['duration_s']:.2f} s; {', '.join(r['files'])})")
        if r.get("truncated"):
            lines.append(f"  TRUNCATED (read up to the last complete chunk): {'; '.join(r['truncated'])}")
        lines.append("  messages: " + ", ".join(f"{t} {n}" for t, n in r["messages"].items()))
        mf = r.get("model_following")
        if mf:
            lines.append(
                f"  model following, 2-s L2 of x_A - x_A,m: first {mf['first']:.3e}, last {mf['last']:.3e} "
                f"(ratio {mf['ratio_last_first']:.3g}, {len(mf['windowed_error'])} windows)"
            )
            if "j_hat_over_true" in mf:
                lines.append(f"  M_A estimate / true: {mf['j_hat_over_true']:.3f}")
        tr = r.get("tracking")
        if tr:
            lines.append(
                f"  torque tracking: rms {tr['torque_rms_error']:.4g}, max {tr['torque_max_abs_error']:.4g}, "
                f"normalised {tr['torque_normalised_error']:.4g}; max |command| {tr['max_abs_command']:.4g}"
            )
        ps = r.get("passivity")
        if ps:
            lines.append(f"  E_P: min {ps['energy_min']:+.4g} J, final {ps['energy_final']:+.4g} J")
        tm = r["timing"]
        js = tm["joint_states"]
        lines.append(
            f"  timing: {tm['samples']} samples at {tm['rate_hz']:.2f} Hz; "
            f"joint_states received {js['received']} "
            f"of {js['expected']} expected ({js['lost']} lost in {js['gaps']} gaps)"
        )
        skipped = r["diagnostics_counters"].get("sea_driver: loop", {}).get("skipped_ticks")
        if skipped is not None and js["lost"]:
            lines.append(
                f"    of which never published: the driver skipped {skipped} ticks (overruns) "
                "since its activation"
            )
        for key in ("period_us", "sample_to_record_latency_us", "sample_to_command_latency_us"):
            st = tm[key]
            if st:
                lines.append(
                    f"    {key:30s} p50 {st['p50']:9.1f}  p99 {st['p99']:9.1f}  max {st['max']:9.1f}"
                )
        lines.append(
            f"    commands answering a sample: {tm['commands_answering_a_sample']} "
            f"({100 * tm['commands_answered_fraction']:.1f} %)"
        )
        if r["events"]:
            lines.append(f"  diagnostics events ({len(r['events'])}):")
            for ev in r["events"][:20]:
                lines.append(f"    {ev['level']:5s} {ev['status']}: {ev['message']}")
        for status, values in r["diagnostics_counters"].items():
            interesting = {k: v for k, v in values.items() if v not in ("0", "", "False")}
            if interesting:
                lines.append(f"  {status}: " + ", ".join(f"{k}={v}" for k, v in interesting.items()))
        lines.append("")
    t2 = report.get("table2")
    if t2:
        lines.append(f"Table II ({t2['note']})")
        lines.append("  {:24s}".format("run") + "".join(f" {c[:18]:>18s}" for c in t2["columns"]))
        for name, row in t2["rows"].items():
            lines.append("  {:24s}".format(name) + "".join(f" {_fmt(v):>18s}" for v in row["ours"]))
            if row.get("paper"):
                lines.append("  {:24s}".format("  paper") + "".join(f" {_fmt(v):>18s}" for v in row["paper"]))
    return "\n".join(lines).rstrip() + "\n"


def plot_recorded_runs(runs: Sequence[RecordedRun], out: Path, bode: bool = False) -> list[Path]:
    """The figures of :mod:`.plots` that the recorded topics allow; returns the PNGs written.

    Fig. 7 for each run with MRAC internals, the windowed error of all runs with
    a reference model, Fig. 9 and E_P(t) for runs with passivity_state, and
    Fig. 10 (Bode of Z(s)s/K) when ``bode`` is set or a run's scenario is a multisine.
    """
    from . import plots

    out.mkdir(parents=True, exist_ok=True)
    figures: list[Path] = []
    model = {_label(r): r.subset(["ctrl.theta_am"]) for r in runs if "ctrl.theta_am" in r.signals}
    for name, r in model.items():
        if "ctrl.j_hat" in r.signals and math.isfinite(getattr(r.scenario.plant, "inertia", float("nan"))):
            figures.append(plots.plot_fig7(r, out / f"fig7_{_slug(name)}.png"))  # type: ignore[arg-type]
    if model:
        figures.append(plots.plot_windowed_error(model, out / "windowed_error.png"))  # type: ignore[arg-type]
    passive = {_label(r): r.subset(["imp.energy"]) for r in runs if "imp.energy" in r.signals}
    if passive:
        figures.append(plots.plot_fig9(passive, out / "fig9_force_displacement.png"))  # type: ignore[arg-type]
        figures.append(plots.plot_energy(passive, out / "energy.png", "E_P(t) from recordings"))  # type: ignore[arg-type]
    multisine = {_label(r): r for r in runs if bode or "multisine" in r.name or "fig10" in r.name}
    if multisine:
        figures.append(plots.plot_fig10(multisine, out / "fig10_bode.png"))  # type: ignore[arg-type]
    return figures


def _label(run: RecordedRun) -> str:
    """Legend name: the variant ("fig10/ipc_ep0_0" -> "ipc_ep0_0"), as the paper's figures label trials."""
    return run.name.split("/")[-1]


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
