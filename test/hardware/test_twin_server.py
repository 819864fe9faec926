"""The twin served over socketcand: python-can's own socketcand client against our server, on loopback TCP."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import can
import pytest
from can.interfaces.socketcand.socketcand import (
    convert_ascii_message_to_can_message,
    convert_can_message_to_ascii_message,
)

from sea_control.core.errors import ConfigError
from sea_control.core.plant import SeaPlant
from sea_control.hardware.can_backend import CanBackend
from sea_control.hardware.can_config import CanBackendConfig
from sea_control.hardware.socketcand_server import SocketcandServer, format_frame, parse_send
from sea_control.hardware.twin_server import TwinServer
from twin_rig import PARAMS

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("data", [b"", b"\x01", bytes(range(8))])
def test_frames_round_trip_through_python_cans_own_socketcand_codec(data: bytes) -> None:
    sent = can.Message(arbitration_id=0x182, data=data, is_extended_id=False, timestamp=1797000000.25)
    got = convert_ascii_message_to_can_message(format_frame(sent).decode())
    assert (got.arbitration_id, bytes(got.data), got.dlc, got.is_extended_id) == (
        0x182,
        data,
        len(data),
        False,
    )
    assert got.timestamp == pytest.approx(sent.timestamp)
    back = parse_send(convert_can_message_to_ascii_message(sent))
    assert (back.arbitration_id, bytes(back.data), back.is_extended_id) == (0x182, data, False)


@pytest.mark.parametrize(
    "element",
    [
        "< send 123 2 11 >",
        "< send 123 9 0 0 0 0 0 0 0 0 0 >",
        "< send 800 0 >",
        "< send xyz 0 >",
        "< rawmode >",
    ],
)
def test_malformed_sends_are_refused_with_the_element(element: str) -> None:
    with pytest.raises(ValueError, match="send|length|range|invalid literal"):
        parse_send(element)


def _config(**extra) -> CanBackendConfig:
    return CanBackendConfig(
        stiffness=PARAMS.stiffness,
        channel=f"srv-{uuid.uuid4().hex}",
        reply_timeout_s=0.5,
        open_timeout_s=1.0,
        **extra,
    )


def test_the_can_backend_runs_against_the_served_twin_and_a_malformed_element_is_counted() -> None:
    config = _config(drive_can_timeout_s=0.05)
    with TwinServer(SeaPlant(PARAMS, None, config.period), config) as served:
        ready = served.ready()
        client = CanBackendConfig(
            stiffness=PARAMS.stiffness,
            interface="socketcand",
            channel=ready["bus"],
            bus_options=ready["bus_options"],
            reply_timeout_s=0.5,
            open_timeout_s=1.0,
            drive_can_timeout_s=0.05,
        )
        backend = CanBackend(client)
        backend.open()
        backend.enable()
        try:
            for _ in range(200):
                state = backend.exchange(2.0)
            assert state.tau_a == pytest.approx(2.0, abs=0.01)
            assert served.status()["motor_torque"] == pytest.approx(2.0, abs=0.01)
            health = backend.health()
            assert health["lost.drive"] == health["lost.encoder"] == 0, health
        finally:
            backend.close()
        deadline = time.monotonic() + 5.0  # close() sends the exit frame without waiting for it to be read
        while served.status()["motor_mode"] and time.monotonic() < deadline:
            time.sleep(0.01)
        assert served.status()["motor_mode"] is False and served.status()["motor_torque"] == 0.0
        assert served.server.counts["malformed"] == 0
        with can.Bus(
            interface="socketcand", channel=ready["bus"], host=ready["host"], port=ready["port"]
        ) as raw:
            raw._tcp_send("< send 001 2 11 >")  # noqa: SLF001 -- python-can has no way to send a malformed element
            raw.send(
                can.Message(arbitration_id=0x080, data=b"", is_extended_id=False)
            )  # served after the bad one
            assert raw.recv(2.0) is not None  # the encoder's TPDO answers the SYNC (it is still operational)
        assert served.server.counts["malformed"] == 1


def test_a_client_opening_another_bus_is_refused() -> None:
    with SocketcandServer(f"srv-{uuid.uuid4().hex}", "can0") as server:
        with pytest.raises(can.CanError, match="could not open bus"):
            can.Bus(interface="socketcand", channel="can1", host="127.0.0.1", port=server.address[1])


@pytest.mark.parametrize(
    ("options", "match"), [("host", "key=value"), ("channel=x", "field of its own"), ("9x=1", "key=value")]
)
def test_bus_options_are_checked_with_the_field_name(options: str, match: str) -> None:
    with pytest.raises(ConfigError, match=f"bus_options.*{match}"):
        _config(bus_options=options)


def test_bus_options_become_typed_bus_arguments() -> None:
    config = _config(bus_options=" host=127.0.0.1, port=29536,tcp_tune=true ,ratio=0.5,")
    assert config.bus_kwargs == {"host": "127.0.0.1", "port": 29536, "tcp_tune": True, "ratio": 0.5}


def test_sea_twin_serves_a_params_file_and_reports_on_sigusr1_and_sigterm(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "sea_control.cli", "twin", str(REPO / "config" / "sea_linear_mrac_ipc.yaml")],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        ready = json.loads(proc.stdout.readline())["ready"]
        assert ready["drive_can_timeout_s"] == 0.025 and ready["host"] == "127.0.0.1" and ready["port"] > 0
        proc.send_signal(signal.SIGUSR1)
        status = json.loads(proc.stdout.readline())["status"]
        assert status["motor_mode"] is False and status["twin"]["received"] == 0
        proc.send_signal(signal.SIGTERM)
        assert "status" in json.loads(proc.stdout.readline())
        assert proc.wait(10.0) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_sea_twin_without_a_driver_section_says_so(tmp_path: Path) -> None:
    params = tmp_path / "p.yaml"
    params.write_text("/**/sea_impedance:\n  ros__parameters: {}\n")
    out = subprocess.run(
        [sys.executable, "-m", "sea_control.cli", "twin", str(params)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and "no driver section" in out.stderr, out.stderr
