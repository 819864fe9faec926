"""Foxglove and PlotJuggler layouts for the suite's topics, live or from a recording.

Both tools open our MCAP recordings and the live topics (Foxglove through
``foxglove_bridge`` on a full ROS 2 install, PlotJuggler through its ROS 2
streamer); see docs/recording.md. The layouts are generated from the code's own
field order (``sea_msgs_py.internals``, the controllers' ``telemetry()``), so
they cannot drift from what the nodes publish: ``config/layouts/`` holds the
generated files and a test compares them with :func:`foxglove_layout` and
:func:`plotjuggler_layout`.

Panels: torque tracking (τL,d, τL, the applied τA, the command), the MRAC
estimates B̂, K̂, Ĵ, E_P with the iPC's E_L and E_U, the iPC blend f, and the
loop timing (``sample_interval`` of ``controller_state``; Foxglove also shows
the diagnostics).

Foxglove addresses a JointState field by index (``.position[3]``);
PlotJuggler names JointState series ``<topic>/<name>/<field>``.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import sea_msgs_py as contract
from sea_control.core.controllers import make_controller
from sea_control.core.impedance import ImpedanceConfig, ImpedanceController

__all__ = ["Series", "PANELS", "foxglove_layout", "plotjuggler_layout", "series_paths", "write_layouts"]


@dataclass(frozen=True)
class Series:
    """One plotted signal: ``field`` (position/velocity/effort) of the JointState entry ``name`` on
    ``topic``."""

    label: str
    topic: str
    name: str
    field: str = "position"


def _topic(name: str, namespace: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


_CS, _PS, _JS = contract.CONTROLLER_STATE, contract.PASSIVITY_STATE, contract.JOINT_STATES
_ACTUATOR, _LOAD = contract.STATE_JOINTS

#: Panel title and its series, for the default MRAC + iPC suite.
PANELS: tuple[tuple[str, tuple[Series, ...]], ...] = (
    (
        "Torque tracking [N or N m]",
        (
            Series("tau_L,d", _CS, "setpoint"),
            Series("tau_L measured", _CS, "spring_torque"),
            Series("tau_A applied", _JS, _ACTUATOR, "effort"),
            Series("tau_A command", _CS, "command"),
        ),
    ),
    ("MRAC B_hat", (Series("B_hat", _CS, "b_hat"),)),
    ("MRAC K_hat", (Series("K_hat", _CS, "k_hat"),)),
    ("MRAC J_hat", (Series("J_hat", _CS, "j_hat"),)),
    (
        "E_P and the iPC region [J]",
        (Series("E_P", _PS, "energy"), Series("E_L", _PS, "e_lower"), Series("E_U", _PS, "e_upper")),
    ),
    ("iPC blend f", (Series("f", _PS, "f"),)),
    ("Loop timing: sample interval [s]", (Series("sample interval", _CS, "sample_interval"),)),
)


@functools.cache
def _names(topic: str) -> tuple[str, ...]:
    """JointState names on ``topic`` in the order the nodes publish them (MRAC controller, impedance).

    Built once per topic: it takes a controller's telemetry, and every series asks.
    """
    if topic == _CS:
        return (*contract.CONTROLLER_STATE_LEADING, *make_controller("mrac", {}, 1e-3).telemetry())
    if topic == _PS:
        return tuple(ImpedanceController(ImpedanceConfig()).telemetry())
    return tuple(contract.STATE_JOINTS)


def series_paths(series: Series, namespace: str = contract.NAMESPACE) -> tuple[str, str]:
    """(Foxglove message path, PlotJuggler series name) of ``series``."""
    topic = _topic(series.topic, namespace)
    index = _names(series.topic).index(series.name)
    return f"{topic}.{series.field}[{index}]", f"{topic}/{series.name}/{series.field}"


def foxglove_layout(namespace: str = contract.NAMESPACE) -> dict:
    """A Foxglove layout (File > Import layout): one Plot panel per :data:`PANELS` entry and the
    diagnostics."""
    config: dict[str, dict] = {}
    plots = []
    for i, (title, series) in enumerate(PANELS):
        pid = f"Plot!sea{i}"
        plots.append(pid)
        config[pid] = {
            "title": title,
            "paths": [
                {
                    "value": series_paths(s, namespace)[0],
                    "enabled": True,
                    "timestampMethod": "headerStamp",
                    "label": s.label,
                }
                for s in series
            ],
            "showLegend": True,
            "showXAxisLabels": True,
            "showYAxisLabels": True,
            "isSynced": True,
            "xAxisVal": "timestamp",
        }
    config["DiagnosticSummary!sea"] = {
        "topicToRender": contract.DIAGNOSTICS,
        "minLevel": 0,
        "pinnedIds": [],
        "hardwareIdFilter": "",
        "sortByLevel": True,
    }

    def stack(ids: list[str], direction: str) -> str | dict:
        if len(ids) == 1:
            return ids[0]
        half = len(ids) // 2
        return {
            "first": stack(ids[:half], direction),
            "second": stack(ids[half:], direction),
            "direction": direction,
            "splitPercentage": 100.0 * half / len(ids),
        }

    left, right = plots[:4], [*plots[4:], "DiagnosticSummary!sea"]
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "linkedGlobalVariables": [],
        "playbackConfig": {"speed": 1.0},
        "layout": {
            "first": stack(left, "column"),
            "second": stack(right, "column"),
            "direction": "row",
            "splitPercentage": 50.0,
        },
    }


_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e")


def plotjuggler_layout(namespace: str = contract.NAMESPACE) -> str:
    """A PlotJuggler layout (Layout > Load), one plot per :data:`PANELS` entry in one tab."""
    areas = []
    for title, series in PANELS:
        curves = "".join(
            f"\n       <curve name={quoteattr(series_paths(s, namespace)[1])} "
            f'color="{_COLORS[j % len(_COLORS)]}"/>'
            for j, s in enumerate(series)
        )
        areas.append(f"""    <DockArea name={quoteattr(title)}>
     <plot style="Lines" mode="TimeSeries" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>{curves}
     </plot>
    </DockArea>""")
    sizes = ";".join([f"{1 / len(areas):.6f}"] * len(areas))
    topics = sorted({_topic(s.topic, namespace) for _, ss in PANELS for s in ss})
    selected_topics = "".join(f"<topic name={quoteattr(t)}/>" for t in topics)
    return f"""<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="sea_control" containers="1">
   <Container>
   <DockSplitter orientation="-" sizes="{sizes}" count="{len(areas)}">
{chr(10).join(areas)}
   </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
  <plugin ID="ROS2 Topic Subscriber">
   <use_header_stamp value="true"/>
   <selected_topics>{selected_topics}</selected_topics>
  </plugin>
 </Plugins>
</root>
"""


def write_layouts(directory: str) -> list[str]:
    """Write ``sea_control.foxglove.json`` and ``sea_control.plotjuggler.xml`` into ``directory``."""
    from pathlib import Path

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    fox, pj = out / "sea_control.foxglove.json", out / "sea_control.plotjuggler.xml"
    fox.write_text(json.dumps(foxglove_layout(), indent=2) + "\n")
    pj.write_text(plotjuggler_layout())
    return [str(fox), str(pj)]
