"""The paper's figures: every panel has its trials, and the figures are written."""

from __future__ import annotations

import dataclasses

import matplotlib.image as mpimg

from sea_control.analysis import plots
from sea_control.core.scenario import load_scenarios
from sea_control.core.simulator import simulate
from sea_control.paths import scenario_dir


def test_every_fig9_panel_names_trials_of_the_table2_file():
    """A renamed trial would silently drop out of its panel."""
    trials = {k.split("/")[-1] for k in load_scenarios(scenario_dir() / "table2_ipc_settings.yaml")}
    for _, names in plots.FIG9_PANELS:
        assert set(names) <= trials, set(names) - trials
    assert set().union(*(names for _, names in plots.FIG9_PANELS)) == trials  # and every trial is shown


def _short(path: str, seconds: float) -> dict:
    return {
        k.split("/")[-1]: simulate(dataclasses.replace(sc, duration=seconds))
        for k, sc in load_scenarios(scenario_dir() / path).items()
    }


def test_fig5_fig9_and_the_energy_panels_are_drawn(tmp_path):
    fig5 = plots.plot_fig5(_short("fig5_rotary_knee.yaml", 2.0), tmp_path / "fig5.png")
    table2 = _short("table2_ipc_settings.yaml", 1.0)
    fig9 = plots.plot_fig9(table2, tmp_path / "fig9.png")
    energy = plots.plot_energy(table2, tmp_path / "energy.png", "E_P")
    for png, min_width in ((fig5, 1200), (fig9, 1500), (energy, 1300)):
        height, width = mpimg.imread(png).shape[:2]
        assert width >= min_width and height > 400, (png, width, height)  # the multi-panel layouts
