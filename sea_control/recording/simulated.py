"""Offline simulator runs written as recordings of the live suite (``sea sim ... --out run.mcap``).

One :class:`~sea_control.core.simulator.SimResult` becomes the topics, types
and layouts the live nodes publish in namespace ``/sea`` (the joint names of
:mod:`sea_msgs_py`, the field order of its conversions), encoded with the exact
CDR encoders of :mod:`.cdr`: zero padding and no stray bytes, so two runs of one
scenario give byte-identical files and strict readers (rosbags) accept every
message. No ROS graph is involved (rclpy only for the contract's QoS types):

=============================  =====================  ==================================
topic                          per tick               content
=============================  =====================  ==================================
``/sea/joint_states``          1                      the sample, stamped with its time
``/sea/torque_setpoint``       1                      τL,d used at that sample
``/sea/motor_command``         1                      τA, stamp of the answered sample
``/sea/controller_state``      1 / decimation         ``setpoint``, ``spring_torque``,
                                                      ``applied_torque``, ``sample_interval``,
                                                      telemetry
``/sea/passivity_state``       1 / decimation         impedance telemetry (if any)
``/diagnostics``               every 0.5 s            ``sea_sim: loop`` (tick count)
=============================  =====================  ==================================

Stamps are ``start_ns + t``; log times follow the live order within a tick
(state, then setpoint, then command). A ``sea_control`` metadata record keeps
what the analysis cannot infer from the messages: the scenario name, ``dt``,
the plant and impedance parameters.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Callable

import sea_msgs_py as contract
from sea_control.core.simulator import SimResult
from sea_control import cdr

from . import rosbag2
from .writer import SEA_METADATA, RecordingWriter

__all__ = ["sim_metadata", "write_sim_recording"]


def sim_metadata(result: SimResult, internals_decimation: int) -> dict[str, str]:
    """The ``sea_control`` metadata record of a simulator recording."""
    sc = result.scenario
    return {
        "source": "simulator",
        "scenario": sc.name,
        "dt": repr(sc.dt),
        "controller": sc.controller_name,
        "internals_decimation": str(internals_decimation),
        "plant": json.dumps(dataclasses.asdict(sc.plant)),
        "impedance": json.dumps(
            {k: v for k, v in dataclasses.asdict(sc.impedance).items() if isinstance(v, (int, float, bool))}
        )
        if sc.impedance
        else "",
        "paper": json.dumps(sc.paper, default=str),
    }


def write_sim_recording(
    result: SimResult,
    path: str | Path,
    *,
    start_ns: int = 1_700_000_000_000_000_000,
    internals_decimation: int = 1,
    compression: str = "zstd",
    progress: Callable[[float], None] | None = None,
) -> list[Path]:
    """Write ``result`` as a recording of the live suite; returns the file(s) written."""
    s = result.signals
    n = len(s["t"])
    ctrl_keys = [k for k in s if k.startswith("ctrl.")]
    imp_keys = [k for k in s if k.startswith("imp.")]
    js_topic = contract.qualified(contract.JOINT_STATES)
    sp_topic = contract.qualified(contract.TORQUE_SETPOINT)
    cmd_topic = contract.qualified(contract.MOTOR_COMMAND)
    cs_topic = contract.qualified(contract.CONTROLLER_STATE)
    ps_topic = contract.qualified(contract.PASSIVITY_STATE)
    meta = {SEA_METADATA: sim_metadata(result, internals_decimation)}
    writer = RecordingWriter(path, compression=compression, metadata=meta)
    try:
        for t in contract.TOPICS:  # as the live publishers offer them
            if t.qualified() == ps_topic and not imp_keys:
                continue
            writer.add_topic(t.qualified(), t.type_name, [rosbag2.default_qos(t.reliable, t.qos.depth)])
        cols = [s[k].tolist() for k in ("t", "theta_a", "omega_a", "theta_l", "omega_l", "tau_a", "tau_l")]
        tau_ld, command = s["tau_ld"].tolist(), s["command"].tolist()
        ctrl = {k[5:]: s[k].tolist() for k in ctrl_keys}
        imp = {k[4:]: s[k].tolist() for k in imp_keys}
        state_names, command_names = list(contract.STATE_JOINTS), list(contract.COMMAND_JOINTS)
        # controller_state as the live torque controller lays it out: setpoint, the answered sample's
        # spring and applied torque, then the controller's telemetry (sea_msgs_py.internals)
        ctrl_names, imp_names = [*contract.CONTROLLER_STATE_LEADING, *ctrl], list(imp)
        interval = [result.scenario.dt] * n  # lockstep: every sample one period after the previous
        ctrl_cols, imp_cols = [tau_ld, cols[6], cols[5], interval, *ctrl.values()], list(imp.values())
        js_encode, f64_encode = cdr.encode_joint_state, cdr.encode_float64
        diag_every = max(1, int(round(0.5 / result.scenario.dt)))
        report = max(1, n // 200)
        for k in range(n):
            stamp_ns = start_ns + int(round(cols[0][k] * 1e9))
            # joint_states layout of sea_msgs_py.state_to_msg: [θA, θL], [θ̇A, θ̇L], [τA, τL]
            writer.write(
                js_topic,
                js_encode(
                    stamp_ns,
                    state_names,
                    (cols[1][k], cols[3][k]),
                    (cols[2][k], cols[4][k]),
                    (cols[5][k], cols[6][k]),
                ),
                stamp_ns,
                stamp_ns,
            )
            writer.write(sp_topic, f64_encode(tau_ld[k]), stamp_ns + 10_000, stamp_ns + 10_000)
            writer.write(
                cmd_topic,
                js_encode(stamp_ns, command_names, effort=(command[k],)),
                stamp_ns + 20_000,
                stamp_ns + 20_000,
            )
            if k % internals_decimation == 0:
                if imp:
                    writer.write(
                        ps_topic,
                        js_encode(stamp_ns, imp_names, [c[k] for c in imp_cols]),
                        stamp_ns + 15_000,
                        stamp_ns + 15_000,
                    )
                writer.write(
                    cs_topic,
                    js_encode(stamp_ns, ctrl_names, [c[k] for c in ctrl_cols]),
                    stamp_ns + 25_000,
                    stamp_ns + 25_000,
                )
            if k % diag_every == diag_every - 1:
                writer.write(
                    contract.DIAGNOSTICS, _diagnostics(stamp_ns, k + 1), stamp_ns + 30_000, stamp_ns + 30_000
                )
            if progress is not None and k % report == 0:
                progress(k / n)
    finally:
        paths = writer.close()
    return paths


def _diagnostics(stamp_ns: int, ticks: int) -> bytes:
    """The simulator's ``sea_sim: loop`` status (level OK), stamped with the sample's time."""
    status = (0, "sea_sim: loop", "offline lockstep simulation", "offline", [("ticks", str(ticks))])
    return cdr.encode_diagnostic_array(stamp_ns, [status])
