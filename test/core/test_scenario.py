"""Scenario files: shipped ones load; mistakes name the field and the file; `sea sim` reports them cleanly."""

import subprocess
import sys

import numpy as np
import pytest

from sea_control.core.errors import ConfigError
from sea_control.core.scenario import load_scenarios
from sea_control.core.signals import make_signal
from sea_control.paths import config_dir, scenario_dir

GOOD = """
duration: 4.0
plant: {inertia: 0.5, damping: 10.0, stiffness: 1075.0}
controller: {type: mrac}
setpoint: {type: sine, amplitude: 5.0, frequency: 1.0}
"""


def test_shipped_scenarios_load():
    names = {p.name for p in scenario_dir().glob("*.yaml")}
    assert {
        "fig7_mrac_adaptation.yaml",
        "fig8_dob_vs_mrac.yaml",
        "table2_ipc_settings.yaml",
        "fig5_rotary_knee.yaml",
        "fig10_multisine.yaml",
        "robustness_mrac.yaml",
    } <= names
    total = sum(len(load_scenarios(p)) for p in scenario_dir().glob("*.yaml"))
    assert total == 1 + 8 + 9 + 2 + 8 + 28
    delays = {sc.command_delay for sc in load_scenarios(scenario_dir() / "robustness_mrac.yaml").values()}
    assert delays == {0, 1, 2, 3}
    assert len(load_scenarios(scenario_dir() / "table2_ipc_settings.yaml")) == 9


@pytest.mark.parametrize(
    "text, field",
    [
        (GOOD.replace("inertia: 0.5", "inertia: -0.5"), "plant.inertia"),
        (GOOD.replace("inertia: 0.5", "inertai: 0.5"), "plant.inertai"),
        (GOOD.replace("duration: 4.0", ""), "duration"),
        (GOOD.replace("type: mrac", "type: lqr"), "controller.type"),
        (GOOD.replace("type: mrac", "type: mrac, q_position: -1.0"), "controller.q_position"),
        (GOOD + "impedance: {e_lower: 0.1, e_upper: 0.05}\n", "impedance.e_lower"),
        (GOOD + "variants: {bad: {controller: {type: dob, kp: -3}}}\n", "variants.bad.controller.kp"),
        (GOOD.replace("setpoint", "setpiont"), "setpiont"),
    ],
)
def test_bad_scenarios_name_field_and_file(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_scenarios(path)
    assert err.value.field == field
    assert err.value.source == str(path)
    assert str(path) in str(err.value)


def _sea(*args):
    return subprocess.run(
        [sys.executable, "-m", "sea_control.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_sea_sim_prints_a_summary(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text(GOOD)
    out = _sea("sim", str(path))
    assert out.returncode == 0, out.stderr
    assert "real_time_factor" in out.stdout and "model_error_last_window" in out.stdout


def test_sea_sim_json_reports_the_adaptation(tmp_path):
    import json

    path = tmp_path / "ok.yaml"
    path.write_text(GOOD.replace("type: mrac", "type: mrac, k_min: 1070.0"))
    out = _sea("sim", str(path), "--json")
    assert out.returncode == 0, out.stderr
    row = json.loads(out.stdout)[0]
    assert len(row["model_error_windows"]) == 2
    assert set(row["estimates"]) == {"j_hat", "b_hat", "k_hat", "mu1_hat", "mu2_hat"}
    assert (
        row["estimates"]["k_hat"]["min"]
        <= row["estimates"]["k_hat"]["final"]
        <= row["estimates"]["k_hat"]["max"]
    )
    assert 0.0 <= row["bound_fraction"] <= 1.0


def test_sea_sim_reports_a_bad_file_without_traceback(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(GOOD.replace("damping: 10.0", "dampnig: 10.0"))
    out = _sea("sim", str(path))
    assert out.returncode == 2
    assert "plant.dampnig" in out.stderr and str(path) in out.stderr
    assert "Traceback" not in out.stderr
    missing = _sea("sim", str(tmp_path / "nope.yaml"))
    assert missing.returncode == 2 and "no such scenario file" in missing.stderr


@pytest.mark.parametrize("delay", [0, 1, 3, 10])
def test_command_delay_applies_each_command_that_many_ticks_later(tmp_path, delay):
    from sea_control.core.simulator import simulate

    path = tmp_path / "d.yaml"
    path.write_text(GOOD.replace("duration: 4.0", f"duration: 0.05\ncommand_delay: {delay}"))
    r = simulate(next(iter(load_scenarios(path).values())))
    # tau_a of sample k is the torque applied over the tick before it: the command of tick k-1-delay.
    assert np.array_equal(r["tau_a"][1 + delay :], r["command"][: len(r["command"]) - 1 - delay])
    assert np.all(r["tau_a"][: 1 + delay] == 0.0)


@pytest.mark.parametrize("bad", ["11", "-1", "1.5", "true"])
def test_command_delay_out_of_range_is_refused(tmp_path, bad):
    path = tmp_path / "d.yaml"
    path.write_text(GOOD + f"command_delay: {bad}\n")
    with pytest.raises(ConfigError) as err:
        load_scenarios(path)
    assert err.value.field == "command_delay" and "0..10" in err.value.reason


def test_a_params_files_mrac_block_is_a_scenarios_controller_block():
    """The shipped live config's mrac block and the robustness scenario's controller block are the same
    keys."""
    import yaml

    from sea_control.core.config import from_mapping
    from sea_control.core.controllers import MracConfig

    live = yaml.safe_load((scenario_dir().parent / "sea_linear_mrac_ipc.yaml").read_text())
    block = live["/**/sea_torque_controller"]["ros__parameters"]["mrac"]
    sc = load_scenarios(scenario_dir() / "robustness_mrac.yaml")["robustness_mrac/fixed_ideal_d0"]
    assert dict(sc.controller_params) == block
    assert from_mapping(MracConfig, block).robust == "sigma"


def test_sea_sim_runs_a_live_params_file_as_it_is():
    """config/sea_linear_mrac_ipc.yaml: backend sim -> the CAN path against the twin (the driver's one
    tick), its can and mrac blocks, the driver's torque clamp, the iPC."""
    import json

    from sea_control.core.config import from_mapping
    from sea_control.core.controllers import MracConfig

    path = scenario_dir().parent / "sea_linear_mrac_ipc.yaml"
    sc = load_scenarios(path, duration=1.0)["sea_linear_mrac_ipc"]
    assert sc.backend == "twin" and sc.command_delay == 1 and sc.duration == 1.0
    assert sc.can["mit_model"] == "AK80-9" and sc.can["transmission"] == 0.02
    assert sc.controller_name == "mrac" and from_mapping(MracConfig, sc.controller_params).robust == "sigma"
    assert sc.plant.torque_limit == 60.0  # the driver's limits.torque, below the plant's 100
    assert sc.impedance is not None and sc.impedance.ipc_enabled and sc.impedance.stiffness == 2150.0
    out = _sea("sim", str(path), "--duration", "2", "--json")
    assert out.returncode == 0, out.stderr
    row = json.loads(out.stdout)[0]
    assert row["duration_s"] == 2.0 and row["bound_fraction"] == 0.0 and "energy_min" in row


def test_a_live_params_file_with_an_override_simulates_the_layered_setup() -> None:
    """``sea sim config/sea_linear_mrac_ipc.yaml --override config/linear/pi.yaml``: the PI on a fixed
    load tracking a sine, the test bed's plant; the base's motion-load and constant-reference keys drop."""
    from sea_control.core.loads import FixedLoad
    from sea_control.core.signals import Sine

    base = config_dir() / "sea_linear_mrac_ipc.yaml"
    (sc,) = load_scenarios(base, duration=1.0, overrides=[config_dir() / "linear" / "pi.yaml"]).values()
    (plain,) = load_scenarios(base, duration=1.0).values()
    assert sc.controller_name == "pi" and isinstance(sc.load, FixedLoad)
    assert sc.impedance is not None and isinstance(make_signal(sc.impedance.reference), Sine)
    assert sc.plant == plain.plant
    with pytest.raises(ConfigError, match="overrides apply to a live params file"):
        load_scenarios(
            scenario_dir() / "fig8_dob_vs_mrac.yaml", overrides=[config_dir() / "linear" / "pi.yaml"]
        )
