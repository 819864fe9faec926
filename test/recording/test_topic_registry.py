"""The contract's topic registry (``sea_msgs_py.TOPICS``) is what the simulator's recordings carry."""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys

from rclpy.qos import ReliabilityPolicy

import sea_msgs_py as contract
from sea_control.core.scenario import load_scenarios
from sea_control.core.simulator import simulate
from sea_control.paths import scenario_dir
from sea_control.recording.reader import Recording
from sea_control.recording.rosbag2 import parse_qos_yaml
from sea_control.recording.simulated import write_sim_recording


def test_every_topic_is_listed_once_with_a_type_that_exists() -> None:
    names = [t.name for t in contract.TOPICS]
    assert len(names) == len(set(names)), names
    for t in contract.TOPICS:
        package, _, name = t.type_name.split("/")
        assert hasattr(importlib.import_module(f"{package}.msg"), name), t.type_name
    assert contract.topic(contract.JOINT_STATES).qos is contract.STATE_QOS
    assert contract.topic(contract.DIAGNOSTICS).reliable


def test_a_simulator_recording_offers_each_topic_as_the_registry_says(tmp_path) -> None:
    sc = next(iter(load_scenarios(scenario_dir() / "fig7_mrac_adaptation.yaml").values()))
    path = tmp_path / "run.mcap"
    write_sim_recording(simulate(dataclasses.replace(sc, duration=0.2)), path)
    rec = Recording.open(path)
    channels = rec.scan_channels()
    expected = {t.qualified(): t for t in contract.TOPICS}
    assert set(channels) <= set(expected)
    assert contract.qualified(contract.JOINT_STATES) in channels
    for name, type_name in channels.items():
        t = expected[name]
        assert type_name == t.type_name
        (offered,) = parse_qos_yaml(rec.channel_metadata[name]["offered_qos_profiles"])
        want = "reliable" if t.qos.reliability == ReliabilityPolicy.RELIABLE else "best_effort"
        assert (offered["reliability"], offered["depth"]) == (want, t.qos.depth), name


def test_the_recording_package_imports_no_rclpy() -> None:
    """What its docstring promises: writer, reader, repair and codecs run without ROS 2's Python client."""
    code = "import sys, sea_control.recording; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
