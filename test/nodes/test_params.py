"""Parameters the nodes do not declare are refused at start-up, naming the key and the closest declared
ones."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from sea_node_harness import CONFIG


@pytest.mark.parametrize(
    "module, typo, meant",
    [
        ("driver", "limits.torqe", "limits.torque"),
        ("torque_controller", "mrac.gama", "mrac.gamma"),
        ("impedance", "stifness", "stiffness"),
        ("recorder", "outptu", "output"),
        ("replay", "inptu", "input"),
    ],
)
def test_a_typo_in_the_parameters_is_a_start_up_error_with_a_suggestion(ros_env, module, typo, meant) -> None:
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            f"sea_control.nodes.{module}",
            "--ros-args",
            "-r",
            "__ns:=/sea",
            "--params-file",
            str(CONFIG / "sea_linear_mrac_ipc.yaml"),
            "-p",
            f"{typo}:=5.0",
            "-p",
            "bogus:=1",
        ],
        env={**os.environ, **ros_env},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2, run.stdout + run.stderr
    line = run.stderr.strip().splitlines()[-1]
    assert (
        ("invalid configuration" in line or "error" in line)
        and f"{typo!r} (did you mean {meant!r}" in line
        and "'bogus'" in line
    ), line


@pytest.mark.parametrize("config", sorted(p.name for p in CONFIG.glob("sea_*.yaml")))
def test_every_shipped_params_file_is_accepted_by_every_node(ros_domain, config) -> None:
    """No shipped file carries a key its node does not declare (the check above would refuse it)."""
    import rclpy

    from sea_control.nodes.driver import SeaDriver
    from sea_control.nodes.impedance import SeaImpedance
    from sea_control.nodes.params import check_overrides
    from sea_control.nodes.torque_controller import SeaTorqueController

    for cls in (SeaDriver, SeaTorqueController, SeaImpedance):
        rclpy.init(
            args=["x", "--ros-args", "-r", "__ns:=/sea", "--params-file", str(CONFIG / config)],
            domain_id=ros_domain.domain_id,
        )
        try:
            node = cls()
            try:
                check_overrides(node)
            finally:
                node.destroy_node()
        finally:
            rclpy.shutdown()
