"""Every shipped params file builds valid core objects for all three nodes (no ROS needed)."""

from __future__ import annotations

import pytest
import yaml

from sea_control.core.controllers import CONTROLLER_CONFIGS, make_controller
from sea_control.core.impedance import ImpedanceConfig
from sea_control.core.loads import make_load
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.nodes.impedance import REFERENCE_SIGNALS
from sea_node_harness import CONFIG

FILES = sorted(p.name for p in CONFIG.glob("sea_*.yaml"))


def section(doc: dict, node: str) -> dict:
    return doc[f"/**/{node}"]["ros__parameters"]


def test_all_setups_are_shipped() -> None:
    assert {
        "sea_linear_mrac_ipc.yaml",
        "sea_linear_dob.yaml",
        "sea_linear_pi.yaml",
        "sea_table2_baseline.yaml",
        "sea_rotary_knee.yaml",
    } <= set(FILES)


@pytest.mark.parametrize("name", FILES)
def test_params_file_builds_core_objects(name: str) -> None:
    doc = yaml.safe_load((CONFIG / name).read_text())
    driver = section(doc, "sea_driver")
    assert driver["backend"] in ("twin", "plant")  # both are the simulated twin (with or without the bus)
    SeaPlant(
        PlantParams(**driver["plant"]),
        make_load(driver.get("load")),
        1.0 / driver["rate_hz"],
        driver["substeps"],
    )
    controller = section(doc, "sea_torque_controller")
    assert controller["controller"] in CONTROLLER_CONFIGS
    for kind in CONTROLLER_CONFIGS:
        make_controller(kind, controller.get(kind, {}))
    impedance = dict(section(doc, "sea_impedance"))
    reference = impedance.pop("reference")
    impedance.pop("realtime")  # node-level, not part of the impedance law
    assert reference["type"] in REFERENCE_SIGNALS
    ImpedanceConfig.from_params({**impedance, "reference": reference})
