"""ROS-free core: the SEA plant, the paper's controllers, and the lockstep simulator.

Nothing here imports rclpy; the nodes in :mod:`sea_control.nodes` and the offline
simulator call the same objects.
"""

from .controllers import (
    CONTROLLER_CONFIGS,
    CONTROLLERS,
    CascadedPi,
    Dob,
    Mrac,
    TorqueController,
    make_controller,
)
from .errors import ConfigError, SeaError
from .impedance import ImpedanceConfig, ImpedanceController, PassivityObserver, ipc_blend
from .loads import FixedLoad, HumanLoad, MotionLoad, ServoLoad, make_load
from .plant import PlantParams, SeaPlant
from .scenario import Scenario, load_scenarios, scenario_from_mapping
from .simulator import SimResult, simulate
from .types import SeaState

__all__ = [
    "CONTROLLERS",
    "CONTROLLER_CONFIGS",
    "CascadedPi",
    "ConfigError",
    "Dob",
    "FixedLoad",
    "HumanLoad",
    "ImpedanceConfig",
    "ImpedanceController",
    "MotionLoad",
    "Mrac",
    "PassivityObserver",
    "PlantParams",
    "Scenario",
    "SeaError",
    "SeaPlant",
    "SeaState",
    "ServoLoad",
    "SimResult",
    "TorqueController",
    "ipc_blend",
    "load_scenarios",
    "make_controller",
    "make_load",
    "scenario_from_mapping",
    "simulate",
]
