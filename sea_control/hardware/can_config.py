"""Validated configuration of the CAN backend (and of the twin, which must match it).

One frozen dataclass holds every choice the CAN path makes: the python-can bus,
the devices' identifiers and scalings, the per-tick timeout, the fault
thresholds and the bus-off policy. It is validated when built, so a bad value
fails at configure time with the field's name, never in the 1 kHz loop.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

from sea_control.core.config import from_mapping, require, require_finite
from sea_control.core.errors import ConfigError
from sea_control.core.params import check_ranges, param, unset_value

from .cia402 import Cia402Config, emcy_cob_id, rpdo1_cob_id, tpdo1_cob_id, tpdo2_cob_id
from .cia406 import Cia406Config, heartbeat_cob_id, tpdo_cob_id
from .frames import MAX_STANDARD_ID
from .mit_protocol import MitLimits

__all__ = [
    "SYNC_COB_ID",
    "DRIVES",
    "ENCODER_MEASURES",
    "BUS_OFF_POLICIES",
    "CanBackendConfig",
    "default_encoder",
]

SYNC_COB_ID = 0x080
"""CANopen SYNC (CiA 301 default COB-ID): the tick's sampling instant."""

DRIVES = ("mit", "cia402")
"""Drive protocols: MIT mode (the ``mit_*`` fields) or CANopen CiA 402 in CST mode (``cia402``)."""

ENCODER_MEASURES = ("deflection", "load_position")
"""What the CiA 406 encoder reads: the spring deflection θA − θL, or θL itself."""

BUS_OFF_POLICIES = ("fault", "restart")
"""What a bus-off does: fault at once, or restart the controller up to ``max_restarts`` times."""


_OWN_FIELDS = ("interface", "channel", "bitrate")


def _option_value(text: str) -> bool | int | float | str:
    """A bus option's value: true/false, an integer, a decimal, or the text itself."""
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def default_encoder() -> Cia406Config:
    """A 17-bit single-turn deflection encoder with its zero at half a turn, so ±π reads without a wrap."""
    return Cia406Config(
        node_id=2, counts_per_revolution=131072.0, offset_counts=65536, measuring_range=131072
    )


@dataclass(frozen=True)
class CanBackendConfig:
    """Everything the CAN backend needs; see the field list for units and defaults.

    Attributes
    ----------
    stiffness
        Spring constant K [N·m/rad or N/m]; τL = K(θA − θL). Required: a wrong K
        silently rescales the measured load torque.
    interface, channel, bitrate
        python-can bus (``socketcan``/``can0``, ``pcan``/``PCAN_USBBUS1``,
        ``virtual``/any name ...); ``bitrate`` is passed to the interface and
        used for the bus budget.
    bus_options
        Further keyword arguments of the python-can bus, as python-can's own
        config files write them: comma-separated ``key=value`` (``true``/``false``,
        integers and decimals are converted), e.g.
        ``host=127.0.0.1,port=29536,tcp_tune=true`` for the ``socketcand``
        interface (``sea twin``, docs/hardware.md) or ``fd=false`` for ``pcan``.
    rate_hz
        Tick rate of the driver loop [Hz]; the budget and sample times use it.
    drive
        The drive's protocol, one of :data:`DRIVES`: ``"mit"`` (the ``motor_id`` and
        ``mit_*`` fields) or ``"cia402"`` (the ``cia402`` block; configured by SDO at
        ``open()``, see :mod:`~sea_control.hardware.cia402_drive`).
    cia402
        The CiA 402 drive: node ids, scalings checked at configure, heartbeat times.
    motor_id
        MIT drive id (command arbitration id and byte 0 of its replies), 1..127.
    mit_model
        Key of :data:`~sea_control.hardware.mit_protocol.MIT_MODEL_LIMITS`: the
        drive's fixed-point ranges, which must match its firmware.
    mit_reply_id
        Arbitration id the drive replies on (``CAN_MASTER``, 0 in the reference firmware).
    mit_reply_dlc
        Reply length the drive sends, 6 or 8 (CubeMars adds temperature and
        error code); used for the bus budget, both are decoded.
    transmission
        Actuator units per motor radian: 1 for a direct rotary SEA, lead/2π [m/rad]
        for a ball screw. θA = transmission·θmotor and τmotor = transmission·τA.
    encoder
        The CiA 406 encoder: node id, resolution, TPDO layout.
    encoder_sdo_check
        Check the encoder by SDO at ``open()`` (:mod:`~sea_control.hardware.cia406_sdo`);
        off for an encoder without an SDO server.
    encoder_measures
        ``"deflection"`` (θL = θA − reading) or ``"load_position"`` (θL = reading).
    reply_timeout_s
        How long a tick waits for its replies after sending [s]. On hardware
        keep it below the period minus the controller's time; 0.5 ms suits
        1 kHz at 1 Mbit/s. Against the twin on a ``virtual`` bus use 5-20 ms:
        the twin's thread answers in ~0.3 ms but thread scheduling delays it by
        milliseconds now and then, and a timely answer does not wait for the timeout.
    open_timeout_s
        How long ``open()``/``enable()``/``disable()`` wait for a device [s].
    max_consecutive_losses
        Ticks in a row a device may miss (or have rejected) before the backend faults.
    encoder_max_step
        Largest plausible change of the encoder reading in one tick [rad or m];
        a bigger jump is rejected (sample held) and counted.
    encoder_stuck_ticks
        Fault when the encoder repeats the same count for this many ticks while
        the actuator moves more than ``encoder_stuck_motion``; 0 (default) turns
        the check off, because with a fixed load a load-position encoder
        legitimately never moves.
    encoder_stuck_motion
        Actuator travel [rad or m] that must show in the encoder (see above).
    bus_off_policy
        ``"fault"``: raise :class:`~sea_control.hardware.errors.BusOffError` at once.
        ``"restart"``: hold the last sample at zero torque, reopen the bus and
        resume once both devices answer; give up after ``max_restarts``.
        Reopening a SocketCAN socket does not restart the controller: give the
        link ``restart-ms`` (``ip link set can0 type can bitrate 1000000
        restart-ms 100``) so the kernel restarts it; other interfaces may need
        their own reset, see their python-can documentation.
    max_restarts
        Bus-off restarts allowed per ``open()`` under the restart policy.
    restart_timeout_s
        How long one restart waits for the devices before the next attempt [s].
    state_poll_ticks
        Read python-can's ``bus.state`` every this many ticks (0: never).
    budget_warn_percent
        Bus load above which the budget is logged as a warning.
    drive_can_timeout_s
        The CAN timeout set in the drive's firmware [s]: in motor mode the drive
        zeroes its command when no frame arrived for this long (the reference
        firmware's ``CAN_TIMEOUT``). The MIT protocol can neither set nor read it
        back, so on hardware this states what the drive was set to (docs/safety.md);
        the twin runs it. 0: not set, the drive holds its last torque when the
        driver dies (the driver warns at configure).
    torque_error_feedback
        Carry each frame's torque quantisation error (12 bits, truncated as the
        reference encoder does) into the next frame: first-order error feedback,
        so the mean torque on the wire is the commanded one and the error is
        pushed to high frequencies, where the actuator's mass filters it. With
        plain truncation the biased, signal-correlated error drove the MRAC's
        B̂ from 10 to -23 N·s/m in 20 s (docs/mrac_robustness.md). A zero command
        (watchdog, e-stop, disable) always sends the code nearest zero.
    mit_reply_truncated
        The drive's firmware truncates the position and velocity it replies
        (``float_to_uint`` of the bgkatz/CubeMars reference), so each reading
        is on average half a code low: -3.8 um and -0.25 mm/s on the linear
        test bed, a constant velocity error that drove the MRAC's B̂ to its
        bound. True: read each value at the middle of its code (+½ LSB).
    """

    stiffness: float = param(
        dataclasses.MISSING, "Spring constant K, from plant.stiffness (the driver sets it)", 1e-9, 1e9
    )
    interface: str = param(
        "virtual",
        "python-can interface (socketcan, pcan, slcan, kvaser, virtual ...); "
        "backend 'can' only, 'twin' uses virtual",
    )
    channel: str = param(
        "sea_can0", "python-can channel (backend 'can'; 'twin' uses a virtual channel unique to this process)"
    )
    bitrate: int = param(1_000_000, "CAN bitrate [bit/s], also used for the bus budget")
    bus_options: str = param(
        "",
        "Further python-can bus arguments, comma-separated key=value "
        "(socketcand: host=127.0.0.1,port=29536,tcp_tune=true; docs/hardware.md); "
        "backend 'can' only",
    )
    rate_hz: float = param(1000.0, "Tick rate [Hz] of the bus budget (the driver passes its own rate_hz)")
    drive: str = param(
        "mit",
        "Drive protocol: mit (MIT mode: motor_id, mit_*) or cia402 (CANopen CiA 402 "
        "cyclic synchronous torque: cia402.*, configured by SDO at configure)",
    )
    cia402: Cia402Config = field(default_factory=Cia402Config)
    motor_id: int = param(1, "MIT drive CAN id (1..127)")
    mit_model: str = param(
        "AK80-9", "MIT motor model (fixed-point ranges): AK80-9, AK80-64, mini-cheetah, ..."
    )
    mit_reply_id: int = param(0, "Arbitration id the MIT drive replies on (CAN_MASTER)")
    mit_reply_dlc: int = param(6, "MIT reply length, 6 or 8")
    transmission: float = param(1.0, "Actuator units per motor radian (1 rotary direct; m/rad for a screw)")
    encoder: Cia406Config = field(default_factory=default_encoder)
    encoder_sdo_check: bool = param(
        True,
        "Check the CiA 406 encoder by SDO at configure: device type, TPDO "
        "mapping, synchronous transmission, measuring units per revolution",
    )
    encoder_measures: str = param("deflection", "What the CiA 406 encoder reads: deflection or load_position")
    reply_timeout_s: float = param(
        0.0005, "How long a tick waits for the replies [s] (backend 'can'; 'twin' uses twin.reply_timeout_s)"
    )
    open_timeout_s: float = param(0.1, "How long configure/activate/deactivate wait for a device [s]")
    max_consecutive_losses: int = param(5, "Ticks in a row a device may miss before the backend faults")
    encoder_max_step: float = param(0.02, "Largest plausible encoder change per tick [rad or m]")
    encoder_stuck_ticks: int = param(0, "Stuck-encoder fault after this many identical counts (0: off)")
    encoder_stuck_motion: float = param(
        0.05, "Actuator travel that must show in the encoder for the stuck check"
    )
    bus_off_policy: str = param("fault", "Bus-off reaction: fault or restart")
    max_restarts: int = param(3, "Bus-off restarts allowed per configure (policy restart)")
    restart_timeout_s: float = param(0.2, "How long one bus restart waits for the devices [s]")
    state_poll_ticks: int = param(100, "Read python-can's bus.state every this many ticks (0: never)")
    budget_warn_percent: float = param(80.0, "Bus load [%] above which the budget is a warning")
    drive_can_timeout_s: float = param(
        0.0,
        "CAN timeout set in the drive's firmware [s] (AK: 'CAN Timeout' "
        "setting, docs/safety.md); the MIT protocol cannot read it back, "
        "so this states it; the twin runs it. 0: not set (warned at "
        "configure)",
    )
    torque_error_feedback: bool = param(
        True,
        "Carry each MIT command's 12-bit quantisation error into the "
        "next frame, so the torque on the wire averages to the "
        "command (docs/hardware.md); read at configure",
    )
    mit_reply_truncated: bool = param(
        True,
        "The drive's firmware truncates its replies (bgkatz/CubeMars): "
        "read each at the middle of its code (+1/2 LSB), unbiased "
        "(docs/hardware.md); read at configure",
    )

    def __post_init__(self) -> None:
        require_finite(self.stiffness, "stiffness", positive=True)
        require(bool(self.interface), "interface", "must name a python-can interface, e.g. 'socketcan'")
        require(
            isinstance(self.bitrate, int) and self.bitrate > 0,
            "bitrate",
            f"must be a positive integer, got {self.bitrate!r}",
        )
        self.bus_kwargs  # noqa: B018 -- parsed here so a typo fails at configure, with the field's name
        require_finite(self.rate_hz, "rate_hz", positive=True)
        require(self.drive in DRIVES, "drive", f"must be one of {', '.join(DRIVES)}, got {self.drive!r}")
        require(
            isinstance(self.cia402, Cia402Config),
            "cia402",
            "must be a Cia402Config (or a mapping via from_mapping)",
        )
        require(
            _is_int(self.motor_id) and 1 <= self.motor_id <= 127,
            "motor_id",
            f"must be 1..127, got {self.motor_id!r}",
        )
        try:
            MitLimits.for_model(self.mit_model)
        except ConfigError as err:
            raise ConfigError("mit_model", err.reason) from None
        require(
            _is_int(self.mit_reply_id) and 0 <= self.mit_reply_id <= MAX_STANDARD_ID,
            "mit_reply_id",
            f"must be an 11-bit id, got {self.mit_reply_id!r}",
        )
        require(self.mit_reply_dlc in (6, 8), "mit_reply_dlc", f"must be 6 or 8, got {self.mit_reply_dlc!r}")
        require_finite(self.transmission, "transmission", positive=True)
        require(
            isinstance(self.encoder, Cia406Config),
            "encoder",
            "must be a Cia406Config (or a mapping via from_mapping)",
        )
        require(
            self.encoder_measures in ENCODER_MEASURES,
            "encoder_measures",
            f"must be one of {', '.join(ENCODER_MEASURES)}, got {self.encoder_measures!r}",
        )
        for name in (
            "reply_timeout_s",
            "open_timeout_s",
            "encoder_max_step",
            "encoder_stuck_motion",
            "restart_timeout_s",
        ):
            require_finite(getattr(self, name), name, positive=True)
        for name, lowest in (
            ("max_consecutive_losses", 1),
            ("encoder_stuck_ticks", 0),
            ("max_restarts", 0),
            ("state_poll_ticks", 0),
        ):
            value = getattr(self, name)
            require(
                _is_int(value) and value >= lowest, name, f"must be an integer >= {lowest}, got {value!r}"
            )
        require(
            self.bus_off_policy in BUS_OFF_POLICIES,
            "bus_off_policy",
            f"must be one of {', '.join(BUS_OFF_POLICIES)}, got {self.bus_off_policy!r}",
        )
        require_finite(self.budget_warn_percent, "budget_warn_percent", positive=True)
        require_finite(self.drive_can_timeout_s, "drive_can_timeout_s", nonneg=True)
        if self.drive == "cia402":
            c = self.cia402
            # A tick that waits out its reply timeout delays the next heartbeat by that much.
            require(
                self.reply_timeout_s * 1e3 + c.heartbeat_period_ms < c.heartbeat_consumer_ms,
                "cia402.heartbeat_consumer_ms",
                f"{c.heartbeat_consumer_ms} ms is not above heartbeat_period_ms + reply_timeout_s "
                f"({c.heartbeat_period_ms} + {self.reply_timeout_s * 1e3:g} ms): "
                "one lost reply would fault the drive",
            )
        self._check_ids()
        check_ranges(self)  # what the checks above leave: every field within its declared range

    @property
    def bus_kwargs(self) -> dict[str, Any]:
        """:attr:`bus_options` as keyword arguments of ``can.Bus``.

        Raises
        ------
        ConfigError
            For an item without ``=``, a key that is not a name, or one of the
            fields set on their own (interface, channel, bitrate).
        """
        out: dict[str, Any] = {}
        for item in filter(None, (part.strip() for part in self.bus_options.split(","))):
            key, eq, value = (x.strip() for x in item.partition("="))
            require(bool(eq) and key.isidentifier(), "bus_options", f"items are key=value, got {item!r}")
            require(
                key not in _OWN_FIELDS,
                "bus_options",
                f"{key!r} is a field of its own (can.{key}), not a bus option",
            )
            out[key] = _option_value(value)
        return out

    def _check_ids(self) -> None:
        """Refuse two frames of the tick on one id.

        MIT: motor ids are 1..127, SYNC is 0x080, TPDOs start at 0x181 and heartbeats at
        0x701, so only the reply id can collide. CiA 402: the drive and the encoder must be
        different nodes, and the driver's heartbeat must not be either's.
        """
        encoder = self.encoder.node_id
        if self.drive == "cia402":
            c = self.cia402
            require(c.node_id != encoder, "cia402.node_id", f"{c.node_id} is the encoder's node id too")
            require(
                c.master_node_id != encoder,
                "cia402.master_node_id",
                f"{c.master_node_id} is the encoder's node id",
            )
            drive_ids = {
                rpdo1_cob_id(c.node_id),
                tpdo1_cob_id(c.node_id),
                tpdo2_cob_id(c.node_id),
                emcy_cob_id(c.node_id),
            }
            require(
                self.tpdo_id not in drive_ids,
                "encoder.tpdo",
                f"COB-ID 0x{self.tpdo_id:03X} is one of the drive's PDOs",
            )
            return
        taken = {
            self.motor_id: "motor_id",
            SYNC_COB_ID: "SYNC",
            self.tpdo_id: "encoder TPDO",
            heartbeat_cob_id(encoder): "encoder heartbeat",
        }
        clash = taken.get(self.mit_reply_id)
        require(clash is None, "mit_reply_id", f"0x{self.mit_reply_id:03X} is already the {clash} id")

    @property
    def limits(self) -> MitLimits:
        """The MIT drive's fixed-point ranges."""
        return MitLimits.for_model(self.mit_model)

    @property
    def measurable_speed(self) -> float:
        """Largest actuator speed the drive's reply can report [rad/s or m/s]; beyond, the reading pins.

        A CiA 402 drive reports an INTEGER32 velocity: no edge this package reaches.
        """
        if self.drive == "cia402":
            return float("inf")
        lim = self.limits
        return min(-lim.v_min, lim.v_max) * self.transmission

    @property
    def tpdo_id(self) -> int:
        """COB-ID of the encoder's TPDO."""
        return tpdo_cob_id(self.encoder.node_id, self.encoder.tpdo)

    @property
    def period(self) -> float:
        """Tick period [s]."""
        return 1.0 / self.rate_hz

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], prefix: str = "can") -> CanBackendConfig:
        """Build from plain values (YAML, ROS parameters); ``encoder`` may be a nested mapping.

        Raises
        ------
        ConfigError
            Naming the offending field, e.g. ``can.encoder.node_id``.
        """
        values = dict(mapping)
        cia402 = values.pop("cia402", None)
        if isinstance(cia402, Mapping):
            values["cia402"] = from_mapping(Cia402Config, cia402, prefix=f"{prefix}.cia402")
        elif cia402 is not None:
            values["cia402"] = cia402
        encoder = values.pop("encoder", None)
        if isinstance(encoder, Mapping):
            # A ROS parameter cannot be None: a field's param(unset=...) value stands for "not set".
            unset = {
                f.name: unset_value(f) for f in dataclasses.fields(Cia406Config) if unset_value(f) is not None
            }
            encoder = {k: (None if k in unset and v == unset[k] else v) for k, v in encoder.items()}
            values["encoder"] = from_mapping(Cia406Config, encoder, prefix=f"{prefix}.encoder")
        elif encoder is not None:
            values["encoder"] = encoder
        return from_mapping(cls, values, prefix=prefix)

    def replace(self, **changes: Any) -> CanBackendConfig:
        """A validated copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes)


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)
