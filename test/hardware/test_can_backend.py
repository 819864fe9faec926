"""CanBackend against the twin on a virtual bus: it tracks the plant, and its lifecycle leaves nothing on."""

from __future__ import annotations

import math
import subprocess
import sys
import threading
import time
import uuid

import can
import pytest

from sea_control.core.errors import ConfigError
from sea_control.core.loads import MotionLoad
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.hardware.backend import Lifecycle
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.cia406 import Cia406Config
from sea_control.hardware.errors import BackendError, BusOpenError, DeviceTimeout
from sea_control.hardware.mit_protocol import FIELD_BITS, MitCommand, decode_command, encode_command
from sea_control.hardware.plant_backend import PlantBackend
from sea_control.hardware.twin import SeaTwin, TwinFaults

from twin_rig import PARAMS, RigFactory, run, wait_until

ROTARY_ENCODER = Cia406Config(
    node_id=2, counts_per_revolution=131072.0, offset_counts=65536, measuring_range=131072, velocity_lsb=1e-3
)
LINEAR_ENCODER = Cia406Config(node_id=2, counts_per_metre=1e6, signed=True)
SINGLE_TURN = Cia406Config(node_id=2, counts_per_revolution=131072.0, measuring_range=131072)
LEAD = 0.02 / (2 * math.pi)  # a 20 mm ball screw: metres per motor radian


def on_mit_grid(tau: float, cfg: CanBackendConfig) -> float:
    """The actuator torque the drive really applies for ``tau`` (MIT fixed point, 12 bits)."""
    encoded = encode_command(MitCommand(0.0, 0.0, 0.0, 0.0, tau * cfg.transmission), cfg.limits)
    return decode_command(encoded.data, cfg.limits).torque / cfg.transmission


CASES = {
    # A rotary SEA, deflection encoder with speed, the load moved by a sine.
    "rotary-deflection": dict(
        params=PARAMS,
        load=MotionLoad({"type": "sine", "amplitude": 0.3, "frequency": 1.5}),
        config=dict(encoder=ROTARY_ENCODER, encoder_measures="deflection"),
        amplitude=6.0,
    ),
    # A single-turn load encoder with its zero at the load's rest position: the load swings
    # through zero and the count rolls over 0 <-> 131071 (unwrapped by the backend).
    "rotary-load-position-single-turn": dict(
        params=PARAMS,
        load=MotionLoad({"type": "sine", "amplitude": 0.3, "frequency": 1.5}),
        config=dict(encoder=SINGLE_TURN, encoder_measures="load_position"),
        amplitude=6.0,
    ),
    # A linear SEA on a ball screw: the load travels 4.5 cm, past the MIT ±12.5 rad wrap (±4 cm here),
    # slowly enough for the AK80-9's ±50 rad/s (±16 cm/s).
    "linear-load-position": dict(
        params=PlantParams(inertia=2.0, damping=300.0, stiffness=20000.0, torque_limit=18.0 / LEAD),
        load=MotionLoad({"type": "sine", "amplitude": 0.05, "frequency": 0.3}),
        config=dict(
            encoder=LINEAR_ENCODER,
            encoder_measures="load_position",
            transmission=LEAD,
            encoder_max_step=0.001,
        ),
        amplitude=10.0,
    ),
}


def both_backends(rig, spec: dict, n: int, hz: float) -> tuple[list[float], list, list, dict]:
    """A sine of MIT-grid torques at ``hz`` through the CAN path and, one tick later, through PlantBackend.

    Returns the torques, both sample lists and the CAN backend's health. The CAN sample of
    tick k is taken at the SYNC, before tick k's torque acts, so it pairs with PlantBackend's
    sample k after the torque of tick k-1; enable() latched the fixed-point zero first.
    """
    cfg = rig.config
    taus = [
        on_mit_grid(spec["amplitude"] * math.sin(2 * math.pi * hz * k * cfg.period), cfg) for k in range(n)
    ]
    sim = PlantBackend(SeaPlant(spec["params"], spec["load"], cfg.period))
    with rig.backend as can_path, sim:
        can_path.enable()
        sim.enable()
        got = run(can_path, taus)
        want = run(sim, [on_mit_grid(0.0, cfg)] + taus[:-1])
        health = can_path.health()
    return taus, got, want, health


@pytest.mark.parametrize("synchronous", [True, False], ids=["sync-twin", "threaded-twin"])
@pytest.mark.parametrize("case", list(CASES))
def test_round_trip_tracks_the_plant_like_the_plant_backend(
    make_rig: RigFactory, case: str, synchronous: bool
) -> None:
    """Same torques, same plant: CAN samples equal PlantBackend's within the wire quantisation.

    The CAN sample of tick k is taken at the SYNC, before tick k's torque acts,
    so it equals PlantBackend's sample k after the torque of tick k-1. The torques
    are on the MIT grid, so both plants get the same input; the first period
    runs under the grid's "zero" that enable() latched.
    """
    spec = CASES[case]
    rig = make_rig(params=spec["params"], load=spec["load"], synchronous=synchronous, **spec["config"])
    cfg = rig.config
    n = 600
    taus, got, want, health = both_backends(rig, spec, n, 3.0)

    assert health["lost.drive"] == health["lost.encoder"] == 0
    lim, enc, ratio = cfg.limits, cfg.encoder, cfg.transmission
    tol_theta_a = ratio * lim.step("position") * 1.01
    tol_omega_a = ratio * lim.step("velocity") * 1.01
    tol_enc = enc.position_lsb * 0.51
    for k, (g, w) in enumerate(zip(got, want)):
        assert g.t == pytest.approx(w.t, abs=1e-12), k
        assert g.tau_a == ([0.0] + taus)[k], "tau_a: the torque commanded for the period just ended"
        assert abs(g.theta_a - w.theta_a) <= tol_theta_a, (k, g, w)
        assert abs(g.omega_a - w.omega_a) <= tol_omega_a, (k, g, w)
        if cfg.encoder_measures == "deflection":
            assert abs((g.theta_a - g.theta_l) - (w.theta_a - w.theta_l)) <= tol_enc, (k, g, w)
            assert abs((g.omega_a - g.omega_l) - (w.omega_a - w.omega_l)) <= tol_omega_a + enc.velocity_lsb, k
            assert abs(g.tau_l - w.tau_l) <= cfg.stiffness * tol_enc, (k, g, w)
        else:
            assert abs(g.theta_l - w.theta_l) <= tol_enc, (k, g, w)
            assert abs(g.tau_l - w.tau_l) <= cfg.stiffness * (tol_enc + tol_theta_a), (k, g, w)
    assert max(abs(s.theta_a) for s in want) > (0.0 if case.startswith("rotary") else ratio * lim.p_max)
    if case.endswith("single-turn"):
        assert min(s.theta_l for s in got) < -0.1, "the load went below the encoder's zero"
    assert health["late.drive"] == health["late.encoder"] == 0
    assert sum(v for k, v in health.items() if k.startswith("malformed.")) == 0
    assert health["saturated.velocity"] == health["clamped.torque"] == 0


def test_fixed_point_grid_of_the_torque_is_12_bits() -> None:
    """The helper above is the codec's own grid: 4096 levels over ±18 N·m for an AK80-9."""
    cfg = CanBackendConfig(stiffness=1.0)
    assert FIELD_BITS["torque"] == 12
    assert on_mit_grid(0.0, cfg) == pytest.approx(-18.0 + 2047 * 36.0 / 4095)


@pytest.mark.parametrize("synchronous", [True, False], ids=["sync-twin", "threaded-twin"])
def test_lifecycle_enables_only_in_between_and_leaves_the_drive_off(
    make_rig: RigFactory, synchronous: bool
) -> None:
    rig = make_rig(synchronous=synchronous)
    backend, twin = rig.backend, rig.twin
    assert backend.lifecycle is Lifecycle.CLOSED
    with pytest.raises(BackendError, match="open"):
        backend.exchange(0.0)
    backend.open()
    assert backend.lifecycle is Lifecycle.OPEN and not twin.motor_mode
    assert backend.exchange(5.0).tau_a == 0.0
    backend.exchange(5.0)
    assert twin.command.torque == pytest.approx(on_mit_grid(0.0, rig.config)), "zero torque unless enabled"
    backend.enable()
    assert twin.motor_mode and twin.motor_torque == pytest.approx(on_mit_grid(0.0, rig.config))
    backend.exchange(5.0)
    assert twin.motor_torque == pytest.approx(on_mit_grid(5.0, rig.config))
    assert backend.exchange(5.0).tau_a == 5.0, "as commanded (the drive applies the grid value below it)"
    backend.disable()
    assert not twin.motor_mode and twin.motor_torque == 0.0
    assert twin.command.torque == pytest.approx(on_mit_grid(0.0, rig.config))
    backend.enable()
    backend.exchange(3.0)
    backend.close()
    assert twin.settle()
    assert not twin.motor_mode and twin.motor_torque == 0.0, "close() from enabled leaves the drive off"
    assert backend.lifecycle is Lifecycle.CLOSED
    backend.close()  # idempotent
    backend.open()  # and open again
    assert backend.health()["ticks"] == 0


def test_emergency_stop_exits_motor_mode_without_waiting(make_rig: RigFactory) -> None:
    rig = make_rig()
    with rig.backend as backend:
        backend.enable()
        run(backend, [4.0] * 3)
        backend.emergency_stop()
        assert backend.lifecycle is Lifecycle.OPEN
        assert rig.twin.settle()
        assert not rig.twin.motor_mode and rig.twin.motor_torque == 0.0
        run(backend, [4.0] * 3)
        assert rig.twin.motor_torque == 0.0
        health = backend.health()
    assert health["emergency_stops"] == 1
    assert health["late.drive"] == 0, "the e-stop's replies are acknowledgements, not late replies"


def test_the_twin_accounts_the_cpu_time_it_spends_answering(make_rig: RigFactory) -> None:
    rig = make_rig()  # synchronous: the twin answers in this (the sender's) thread
    assert rig.twin.cpu_seconds == 0.0
    with rig.backend as backend:
        backend.enable()
        start = time.thread_time()
        run(backend, [1.0] * 200)
        spent = time.thread_time() - start
    assert 0.0 < rig.twin.cpu_seconds < spent, "the twin's share is part of the sender's CPU time"


def test_torque_beyond_the_mit_range_is_clamped_and_counted(make_rig: RigFactory) -> None:
    rig = make_rig()
    with rig.backend as backend:
        backend.enable()
        backend.exchange(100.0)
        assert rig.twin.motor_torque == pytest.approx(18.0)
        assert backend.exchange(-100.0).tau_a == 18.0, "reported as clamped"
        assert rig.twin.motor_torque == pytest.approx(-18.0)
        assert backend.exchange(0.0).tau_a == -18.0
        assert backend.exchange(0.0).tau_a == 0.0, "a commanded zero reads exactly zero"
        assert backend.health()["clamped.torque"] == 2


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_torque_becomes_zero(make_rig: RigFactory, bad: float) -> None:
    rig = make_rig()
    with rig.backend as backend:
        backend.enable()
        backend.exchange(3.0)
        backend.exchange(bad)
        assert rig.twin.motor_torque == pytest.approx(on_mit_grid(0.0, rig.config))
        assert backend.health()["rejected.non_finite"] == 1


def test_open_names_the_device_that_does_not_answer(make_rig: RigFactory) -> None:
    rig = make_rig(start=False, open_timeout_s=0.05)
    with pytest.raises(DeviceTimeout, match=r"drive \(MIT motor id 1\).*motor_id 1 is its CAN id") as err:
        rig.backend.open()
    assert err.value.device == "drive (MIT motor id 1)"
    assert rig.backend.lifecycle is Lifecycle.CLOSED

    quiet = make_rig(TwinFaults(silent_encoder=True), open_timeout_s=0.05)
    with pytest.raises(DeviceTimeout, match=r"encoder \(CANopen node 2\).*TPDO1 maps 6004h"):
        quiet.backend.open()
    assert quiet.backend.lifecycle is Lifecycle.CLOSED
    quiet.twin.set_faults(TwinFaults())
    quiet.backend.open()  # the recovery: the device answers, open() succeeds
    assert quiet.backend.lifecycle is Lifecycle.OPEN


def test_open_reports_a_bus_that_cannot_be_opened() -> None:
    cfg = CanBackendConfig(stiffness=1.0, interface="no_such_interface")
    with pytest.raises(BusOpenError, match="check the interface name"):
        CanBackend(cfg).open()


def test_enable_times_out_on_a_silent_drive_and_stays_open(make_rig: RigFactory) -> None:
    rig = make_rig(open_timeout_s=0.05)
    with rig.backend as backend:
        rig.twin.set_faults(TwinFaults(silent_drive=True))
        with pytest.raises(DeviceTimeout, match="enter motor mode") as err:
            backend.enable()
        assert "motor_id 1" in err.value.hint and "(1000000 bit/s)" in err.value.hint
        assert backend.lifecycle is Lifecycle.OPEN
        assert rig.twin.settle()
        assert not rig.twin.motor_mode, "the failed enable() sent exit motor mode after the enter"


def test_encoder_nmt_start_makes_it_operational(make_rig: RigFactory) -> None:
    rig = make_rig()
    assert rig.twin.nmt_state.name == "PRE_OPERATIONAL"
    with rig.backend:
        assert rig.twin.nmt_state.name == "OPERATIONAL"


def test_reset_answers_with_a_boot_up_heartbeat_the_backend_reports(make_rig: RigFactory) -> None:
    rig = make_rig(reply_timeout_s=0.02)  # the reset encoder is pre-operational: its TPDO will not come
    with rig.backend as backend, can.Bus(interface="virtual", channel=rig.config.channel) as other:
        other.send(can.Message(arbitration_id=0, data=bytes((0x81, 2)), is_extended_id=False))
        assert rig.twin.settle()
        backend.exchange(0.0)
        assert backend.health()["encoder.nmt_state"] == "boot_up"
        assert rig.twin.nmt_state.name == "PRE_OPERATIONAL"


def test_set_zero_frame_zeroes_the_reported_position(make_rig: RigFactory) -> None:
    rig = make_rig()
    twin = rig.twin
    with rig.backend as backend, can.Bus(interface="virtual", channel=rig.config.channel) as other:
        backend.enable()
        run(backend, [2.0] * 50)
        before = twin.plant.x[0]
        assert before > 0.001
        other.send(can.Message(arbitration_id=1, data=b"\xff" * 7 + b"\xfe", is_extended_id=False))
        assert twin.settle()
        assert twin.zero_offset == pytest.approx(before) and abs(twin.motor_position) < 1e-12
        sample = backend.exchange(2.0)
        assert sample.theta_a == pytest.approx(
            twin.plant.x[0] - before, abs=rig.config.limits.step("position")
        )
        assert backend.health()["late.drive"] >= 1, "the set-zero reply nobody waited for"


def test_config_is_validated_with_the_field_name() -> None:
    with pytest.raises(ConfigError, match="mit_reply_id: 0x182 is already the encoder TPDO id"):
        CanBackendConfig(stiffness=1.0, mit_reply_id=0x182)
    with pytest.raises(ConfigError, match="mit_reply_id: 0x001 is already the motor_id id"):
        CanBackendConfig(stiffness=1.0, mit_reply_id=1)
    with pytest.raises(ConfigError, match="encoder_measures"):
        CanBackendConfig(stiffness=1.0, encoder_measures="angle")
    with pytest.raises(ConfigError, match=r"can\.encoder\.node_id"):
        CanBackendConfig.from_mapping(
            {"stiffness": 1.0, "encoder": {"node_id": 0, "counts_per_revolution": 4096}}
        )
    cfg = CanBackendConfig.from_mapping(
        {
            "stiffness": 400,
            "channel": uuid.uuid4().hex,
            "encoder": {"node_id": 5, "counts_per_metre": 1e5, "signed": True},
        }
    )
    assert cfg.tpdo_id == 0x185 and cfg.stiffness == 400.0


def test_plant_backend_has_the_same_lifecycle() -> None:
    sim = PlantBackend(SeaPlant(PARAMS))
    with pytest.raises(BackendError):
        sim.exchange(1.0)
    with sim:
        assert sim.exchange(5.0).tau_a == 0.0
        sim.enable()
        assert sim.exchange(5.0).tau_a == 5.0
        sim.emergency_stop()
        assert sim.exchange(5.0).tau_a == 0.0
        assert sim.health()["ticks"] == 3
    assert sim.lifecycle is Lifecycle.CLOSED


def test_the_hardware_package_is_ros_free() -> None:
    code = "import sys, sea_control.hardware, sea_control.hardware.twin; sys.exit('rclpy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0


def test_eight_byte_cubemars_replies_are_decoded(make_rig: RigFactory) -> None:
    rig = make_rig(mit_reply_dlc=8)
    with rig.backend as backend:
        backend.enable()
        samples = run(backend, [2.0] * 20)
        health = backend.health()
    assert samples[-1].tau_l > 0.5
    assert health["budget.bits_per_tick"] == 55 + 135 + 135 + 95
    assert health["lost.drive"] == 0 and health["malformed.wrong_length"] == 0


def test_lifecycle_calls_from_another_thread_while_the_loop_ticks(make_rig: RigFactory) -> None:
    """The driver's shape: a loop thread ticks at ~1 kHz; a lifecycle thread enables, stops, reads health."""
    rig = make_rig(reply_timeout_s=0.05)
    backend = rig.backend
    backend.open()
    stop = threading.Event()
    errors: list[BaseException] = []
    ticks = 0

    def loop() -> None:
        nonlocal ticks
        deadline = time.perf_counter()
        while not stop.is_set():
            deadline += 0.001
            time.sleep(max(0.0, deadline - time.perf_counter()))
            try:
                backend.exchange(2.0)
                ticks += 1
            except BaseException as err:  # noqa: BLE001 - the test reports whatever the loop hit
                errors.append(err)
                return

    thread = threading.Thread(target=loop)
    thread.start()
    try:
        for step in (
            backend.enable,
            backend.health,
            backend.disable,
            backend.enable,
            backend.emergency_stop,
            backend.enable,
            backend.disable,
        ):
            since = ticks  # each call lands between loop ticks, at least 10 apart (not a fixed sleep)
            wait_until(lambda since=since: ticks >= since + 10 or bool(errors), 5.0, "10 loop ticks")
            step()
    finally:
        stop.set()
        thread.join(timeout=5.0)
    assert not errors and ticks > 50
    health = backend.health()
    assert health["emergency_stops"] == 1 and health["lifecycle"] == "open"
    backend.close()
    assert rig.twin.settle()
    assert not rig.twin.motor_mode and rig.twin.motor_torque == 0.0


HEALTH_KEYS = {
    "backend",
    "drive",
    "interface",
    "channel",
    "bitrate",
    "lifecycle",
    "status",
    "ticks",
    "frames_sent",
    "frames_received",
    "lost.drive",
    "lost.encoder",
    "consecutive_lost.drive",
    "consecutive_lost.encoder",
    "late.drive",
    "late.encoder",
    "latency_max_us.drive",
    "latency_max_us.encoder",
    "malformed.wrong_length",
    "malformed.unknown_id",
    "malformed.out_of_range",
    "malformed.bad_frame",
    "clamped.torque",
    "saturated.velocity",
    "saturated.torque",
    "rejected.non_finite",
    "encoder.jumps",
    "encoder.stuck_ticks",
    "encoder.nmt_state",
    "error_frames",
    "bus_state",
    "bus_off_events",
    "recovery_attempts",
    "recoveries",
    "send_errors",
    "emergency_stops",
    "faults",
    "last_fault",
    "budget.frames_per_tick",
    "budget.bits_per_tick",
    "budget.bits_per_tick_nominal",
    "budget.bus_time_us",
    "budget.load_percent",
    "load.frames_last_tick",
    "load.bits_last_tick",
    "load.percent_last_tick",
}


def test_health_has_exactly_the_documented_keys(make_rig: RigFactory) -> None:
    """The driver's diagnostics are built from these names: they are part of the API."""
    rig = make_rig()
    assert set(rig.backend.health()) == HEALTH_KEYS  # closed, before open
    with rig.backend as backend:
        backend.exchange(0.0)
        health = backend.health()
    assert set(health) == HEALTH_KEYS
    assert all(isinstance(v, (int, float, str)) for v in health.values())
    assert (health["status"], health["bus_state"], health["last_fault"]) == ("ok", "active", "")


def test_a_synchronous_twin_needs_the_virtual_interface() -> None:
    cfg = CanBackendConfig(stiffness=1.0, interface="socketcan", channel="can0")
    with pytest.raises(ConfigError, match="synchronous: needs the 'virtual' interface"):
        SeaTwin(SeaPlant(PARAMS), cfg)
    SeaTwin(
        SeaPlant(PARAMS), cfg, synchronous=False
    )  # a threaded twin could sit on any bus; never started here


@pytest.mark.parametrize("feedback", [True, False], ids=["error-feedback", "truncation"])
def test_the_torque_on_the_wire_averages_to_the_command_with_error_feedback(
    make_rig: RigFactory, feedback: bool
) -> None:
    """A torque between two 12-bit codes: with error feedback the drive's codes average to it;
    plain truncation (the reference encoder) is half a code low on average."""
    rig = make_rig(torque_error_feedback=feedback)
    cfg, code = rig.config, rig.config.limits.step("torque")
    wanted = 0.1234567  # N·m at the motor, transmission 1
    applied = []
    with rig.backend as backend:
        backend.enable()
        for _ in range(400):
            backend.exchange(wanted)
            rig.twin.settle(0.0)
            applied.append(rig.twin.command.torque)
    assert all(abs(a - wanted) <= code for a in applied)
    bias = sum(applied) / len(applied) - wanted
    if feedback:
        assert abs(bias) < 0.01 * code, bias / code
    else:
        assert -1.0 * code < bias < -0.05 * code, bias / code
    assert cfg.torque_error_feedback is feedback


def test_a_zero_command_sends_the_code_nearest_zero_whatever_the_residual(make_rig: RigFactory) -> None:
    rig = make_rig()
    code = rig.config.limits.step("torque")
    with rig.backend as backend:
        backend.enable()
        for tau in (0.37, 0.0137, 5.55):
            backend.exchange(tau)
        backend.exchange(0.0)
        rig.twin.settle(0.0)
        assert abs(rig.twin.command.torque) <= 0.5 * code + 1e-12
        assert rig.twin.command.torque == on_mit_grid(0.0, rig.config)


@pytest.mark.parametrize("midpoint", [True, False], ids=["read-at-code-middle", "reference-decode"])
def test_drive_readings_are_unbiased_when_read_at_the_middle_of_their_code(
    make_rig: RigFactory, midpoint: bool
) -> None:
    """The firmware truncates position and velocity (float_to_uint), so the reference decode reads
    half a code low on average; reading at the code's middle removes that bias."""
    spec = CASES["rotary-deflection"]
    rig = make_rig(params=spec["params"], load=spec["load"], mit_reply_truncated=midpoint, **spec["config"])
    cfg = rig.config
    n = 2000
    _, got, want, _ = both_backends(rig, spec, n, 1.7)
    lim, ratio = cfg.limits, cfg.transmission
    bias_p = sum(g.theta_a - w.theta_a for g, w in zip(got, want)) / n / (ratio * lim.step("position"))
    bias_v = sum(g.omega_a - w.omega_a for g, w in zip(got, want)) / n / (ratio * lim.step("velocity"))
    if midpoint:
        assert abs(bias_p) < 0.1 and abs(bias_v) < 0.1, (bias_p, bias_v)
    else:
        assert -0.6 < bias_p < -0.4 and -0.6 < bias_v < -0.4, (bias_p, bias_v)
