"""The shipped Foxglove and PlotJuggler layouts: current, and every plotted series is in a recording."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from sea_control.analysis.layouts import PANELS, foxglove_layout, plotjuggler_layout, series_paths
from sea_control.core.scenario import load_scenarios
from sea_control.hardware.lockstep import simulate_scenario
from sea_control.paths import config_dir
from sea_control.recording.simulated import write_sim_recording

LAYOUTS = config_dir() / "layouts"


def test_shipped_layout_files_are_the_generated_ones():
    """Regenerate with ``sea layouts`` after changing a topic's fields."""
    assert json.loads((LAYOUTS / "sea_control.foxglove.json").read_text()) == foxglove_layout()
    assert (LAYOUTS / "sea_control.plotjuggler.xml").read_text() == plotjuggler_layout()


def test_the_layouts_are_well_formed():
    fox = foxglove_layout()

    def leaves(node):
        return [node] if isinstance(node, str) else [*leaves(node["first"]), *leaves(node["second"])]

    assert sorted(leaves(fox["layout"])) == sorted(fox["configById"])
    root = ET.fromstring(plotjuggler_layout())
    curves = [c.get("name") for c in root.iter("curve")]
    assert len(curves) == sum(len(series) for _, series in PANELS)
    splitter = next(root.iter("DockSplitter"))
    assert int(splitter.get("count")) == len(PANELS) == len(splitter.get("sizes").split(";"))


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """2 s of the shipped MRAC + iPC config through the twin, recorded as the suite records."""
    sc = load_scenarios(config_dir() / "sea_linear_mrac_ipc.yaml", duration=2.0)["sea_linear_mrac_ipc"]
    path = tmp_path_factory.mktemp("layouts") / "run.mcap"
    write_sim_recording(simulate_scenario(sc), path)
    last = {}
    with open(path, "rb") as f:
        for _, channel, _, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            last[channel.topic] = msg
    return last


@pytest.mark.parametrize("series", [s for _, ss in PANELS for s in ss], ids=lambda s: s.label)
def test_every_series_is_in_a_recording_of_the_shipped_config(recording, series):
    """Foxglove's index and PlotJuggler's name pick the field the layout means, in a real MCAP."""
    fox, pj = series_paths(series)
    topic, rest = fox.split(".", 1)
    field, index = rest.rstrip("]").split("[")
    msg = recording[topic]
    assert msg.name[int(index)] == series.name, (fox, list(msg.name))
    assert len(getattr(msg, field)) == len(msg.name)  # PlotJuggler creates <topic>/<name>/<field> only then
    assert pj == f"{topic}/{series.name}/{field}"
