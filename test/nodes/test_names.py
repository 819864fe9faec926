"""Node names and namespaces: ``ros2 run`` without remapping lands the suite in ``/sea``; a remap moves it."""

from __future__ import annotations

import signal
import sys

import pytest

from ros_support import Proc
from sea_node_harness import wait_for


@pytest.mark.parametrize("module, name", [("driver", "sea_driver"), ("torque_controller", "sea_torque_controller"),
                                          ("impedance", "sea_impedance")])
@pytest.mark.parametrize("remap, namespace", [([], "/sea"), (["-r", "__ns:=/left"], "/left")], ids=["default", "remapped"])
def test_nodes_default_to_the_sea_namespace_and_follow_a_remap(probe, ros_env, tmp_path, module, name, remap, namespace) -> None:
    proc = Proc([sys.executable, "-m", f"sea_control.nodes.{module}", "--ros-args", *remap], tmp_path / "node.log", ros_env)
    try:
        wait_for(lambda: (name, namespace) in probe.node.get_node_names_and_namespaces(), 60.0, f"{namespace}/{name} in the graph")
        assert (name, "/") not in probe.node.get_node_names_and_namespaces()
    finally:
        assert proc.stop(signal.SIGTERM) == 0, proc.output()
