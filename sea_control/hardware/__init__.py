"""ROS-free CAN hardware path: codecs, the device backends, and the twin that answers the same frames.

Codecs (pure functions on bytes plus python-can helpers):
:mod:`~sea_control.hardware.mit_protocol` speaks to MIT-mode motors (mini-cheetah,
CubeMars AK), :mod:`~sea_control.hardware.cia402` to CANopen CiA 402 drives in cyclic
synchronous torque, :mod:`~sea_control.hardware.cia406` reads CANopen CiA 406 encoders,
:mod:`~sea_control.hardware.frames` builds and checks :class:`can.Message` objects,
:mod:`~sea_control.hardware.budget` counts the bits a tick puts on the bus and
:mod:`~sea_control.hardware.bus_health` reads error frames and controller states.

Backends (what the driver's 1 kHz loop calls, see :mod:`~sea_control.hardware.backend`):
:class:`PlantBackend` steps the core plant directly; :class:`CanBackend` talks to a
drive and an encoder over python-can through device adapters (:class:`Drive`: MIT mode or
CiA 402; :class:`Encoder`: CiA 406), configured by :class:`CanBackendConfig`.
:class:`SeaTwin` puts the simulated drive and encoder on a (virtual) bus, with
fault injection by :class:`TwinFaults`. :mod:`~sea_control.hardware.errors` holds
the exceptions of both the codecs and the backends.
"""

from .backend import Backend, Health, Lifecycle
from .can_backend import CanBackend
from .can_config import CanBackendConfig
from .drive import Drive
from .encoder import Encoder
from .plant_backend import PlantBackend
from .twin import SeaTwin, TwinFaults

__all__ = [
    "Backend",
    "Health",
    "Lifecycle",
    "PlantBackend",
    "CanBackend",
    "CanBackendConfig",
    "Drive",
    "Encoder",
    "SeaTwin",
    "TwinFaults",
]
