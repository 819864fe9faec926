"""Every shipped setup builds valid core objects for all three nodes (no ROS needed).

A setup is a whole suite's params file, or one with overrides applied after it, as ROS 2 layers
``--params-file`` arguments (``core.scenario.params_file_nodes``).
"""

from __future__ import annotations

import pytest
import yaml

from sea_control.core.controllers import CONTROLLER_CONFIGS, make_controller
from sea_control.core.impedance import ImpedanceConfig
from sea_control.core.loads import layered_load_spec, make_load
from sea_control.core.plant import PlantParams, SeaPlant
from sea_control.core.scenario import params_file_nodes
from sea_control.core.signals import layered_signal_spec
from sea_control.nodes.impedance import REFERENCE_SIGNALS
from sea_node_harness import CONFIG, LINEAR

SUITES = sorted(p.name for p in CONFIG.glob("sea_*.yaml"))
"""Whole suites: each sets everything the nodes need."""
OVERRIDES = sorted(f"linear/{p.name}" for p in (CONFIG / "linear").glob("*.yaml"))
"""Setups of the linear test bed, each applied after it."""
PLACEMENT = "realtime/two_cpus.yaml"
"""Thread placement for a 2-CPU machine, for any suite."""
SETUPS = (
    [(name,) for name in SUITES]
    + [(LINEAR, name) for name in OVERRIDES]
    + [(name, PLACEMENT) for name in SUITES]
)


def test_all_setups_are_shipped() -> None:
    assert {"sea_linear_mrac_ipc.yaml", "sea_rotary_knee.yaml"} <= set(SUITES)
    assert {"linear/pi.yaml", "linear/dob.yaml", "linear/table2_baseline.yaml"} <= set(OVERRIDES)


def test_an_override_holds_only_what_differs_from_the_test_bed() -> None:
    """The test bed's driver block is written once: no linear override repeats its plant, CAN or limits."""
    for name in OVERRIDES:
        driver = params_file_nodes(yaml.safe_load((CONFIG / name).read_text())).get("sea_driver", {})
        assert set(driver) <= {"load"}, f"{name} repeats the test bed's driver block: {sorted(driver)}"


def test_the_placement_override_sets_only_cpus() -> None:
    """It pins one thread per node and changes nothing else: one CPU for the controller, the other
    for the driver's loop and the impedance executor."""
    nodes = params_file_nodes(yaml.safe_load((CONFIG / PLACEMENT).read_text()))
    assert {name: set(block) for name, block in nodes.items()} == {
        name: {"realtime"} for name in ("sea_driver", "sea_torque_controller", "sea_impedance")
    }
    cpus = {name: block["realtime"] for name, block in nodes.items()}
    assert cpus == {
        "sea_driver": {"cpu": 1},
        "sea_torque_controller": {"cpu": 0},
        "sea_impedance": {"cpu": 1},
    }


@pytest.mark.parametrize("files", SETUPS, ids=lambda f: "+".join(f))
def test_params_file_builds_core_objects(files: tuple[str, ...]) -> None:
    nodes = params_file_nodes(*(yaml.safe_load((CONFIG / f).read_text()) for f in files))
    driver = nodes["sea_driver"]
    assert driver["backend"] in ("twin", "plant")  # both are the simulated twin (with or without the bus)
    SeaPlant(
        PlantParams(**driver["plant"]),
        make_load(layered_load_spec(driver.get("load"))),
        1.0 / driver["rate_hz"],
        driver["substeps"],
    )
    controller = nodes["sea_torque_controller"]
    assert controller["controller"] in CONTROLLER_CONFIGS
    for kind in CONTROLLER_CONFIGS:
        make_controller(kind, controller.get(kind, {}))
    impedance = dict(nodes["sea_impedance"])
    reference = impedance.pop("reference")
    impedance.pop("realtime")  # node-level, not part of the impedance law
    reference = layered_signal_spec(reference)  # as the node reads reference.* for its type
    assert reference["type"] in REFERENCE_SIGNALS
    ImpedanceConfig.from_params({**impedance, "reference": reference})
