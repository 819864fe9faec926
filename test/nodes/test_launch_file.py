"""The launch file's rules (``sea_control.nodes.suite_files``) and its declared arguments.

``launch`` and ``launch_ros`` are not on PyPI, so the launch description is not
run here: its argument table is read from the file's source and its resolution
rules are tested as the functions it calls. On a full install,
``ros2 launch sea_control sea_suite.launch.py --show-args`` lists the same table.
"""

from __future__ import annotations

import ast

import pytest

from sea_control.nodes.suite_files import (
    INTERFACE_ENV,
    LOCALHOST_PROFILE,
    MULTIHOST_PROFILE,
    PROFILE_ENV,
    ROLES,
    OverrideOnly,
    discovery_range,
    fastdds_profile,
    flag,
    params_file,
    roles,
    suite_params_files,
)
from sea_node_harness import CONFIG, REPO

LAUNCH = REPO / "launch" / "sea_suite.launch.py"


def _arguments() -> dict[str, tuple[str, str]]:
    tree = ast.parse(LAUNCH.read_text())
    [table] = [
        n.value
        for n in tree.body
        if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "ARGUMENTS"
    ]
    return ast.literal_eval(table)


def test_launch_arguments_are_declared_documented_and_safe_by_default() -> None:
    args = _arguments()
    assert {
        "config",
        "namespace",
        "autostart",
        "fastdds_profile",
        "roles",
        "backend",
        "record",
        "log_level",
    } <= set(args)
    assert roles(args["roles"][0]) == ("driver", "controller", "impedance"), (
        "by default one host runs the whole loop"
    )
    assert args["autostart"][0] == "false", "the motor is enabled only by a deliberate activate"
    assert args["fastdds_profile"][0] == "", "the user's own Fast DDS profile is respected by default"
    doc = ast.get_docstring(ast.parse(LAUNCH.read_text()))
    assert all(f"``{name}``" in doc for name in args), "every argument is documented in the launch file"
    params_file(args["config"][0], CONFIG)  # the default resolves


def test_bare_config_names_resolve_to_shipped_files_and_unknown_ones_fail_naming_them(tmp_path) -> None:
    assert params_file("sea_rotary_knee.yaml", CONFIG) == (CONFIG / "sea_rotary_knee.yaml").resolve()
    assert params_file("linear/dob.yaml", CONFIG) == (CONFIG / "linear" / "dob.yaml").resolve()
    own = tmp_path / "mine.yaml"
    own.write_text("{}")
    assert params_file(str(own), CONFIG) == own.resolve()
    with pytest.raises(FileNotFoundError, match=r"linear/pi\.yaml.*sea_linear_mrac_ipc\.yaml"):
        params_file("sea_linear_dbo.yaml", CONFIG)


def test_an_override_given_as_the_suite_config_is_refused_naming_the_fix() -> None:
    """Alone, an override would leave the driver on its defaults (plant, limits, CAN): refused."""
    files = suite_params_files("sea_linear_mrac_ipc.yaml", ["linear/pi.yaml"], CONFIG)
    assert files == [
        (CONFIG / "sea_linear_mrac_ipc.yaml").resolve(),
        (CONFIG / "linear" / "pi.yaml").resolve(),
    ]
    for override in ("linear/pi.yaml", "drives/cia402_cst.yaml"):
        with pytest.raises(OverrideOnly, match=f"sea_linear_mrac_ipc.yaml {override}"):
            suite_params_files(override, [], CONFIG)
    # A host without the driver may start from any file (a node's own `ros2 param dump`).
    assert suite_params_files("linear/pi.yaml", [], CONFIG, driver=False) == [
        (CONFIG / "linear" / "pi.yaml").resolve()
    ]


def test_the_users_fastdds_profile_is_kept_unless_another_is_asked_for(tmp_path) -> None:
    shipped = str((CONFIG / LOCALHOST_PROFILE).resolve())
    mine = tmp_path / "site.xml"
    mine.write_text("<profiles/>")
    assert fastdds_profile("", {PROFILE_ENV: str(mine)}, CONFIG) is None  # left as the user set it
    assert fastdds_profile("", {}, CONFIG) == shipped
    assert fastdds_profile("localhost", {PROFILE_ENV: str(mine)}, CONFIG) == shipped
    assert fastdds_profile(str(mine), {}, CONFIG) == str(mine.resolve())
    with pytest.raises(FileNotFoundError, match="no Fast DDS profile"):
        fastdds_profile("missing.xml", {}, CONFIG)


def test_flags_accept_true_false_and_refuse_anything_else() -> None:
    assert flag("True", "record") and not flag("false", "record") and flag("1", "x") and not flag("0", "x")
    with pytest.raises(ValueError, match="autostart:='yes' must be true or false"):
        flag("yes", "autostart")


def test_the_multihost_profile_needs_this_hosts_address_and_the_subnet_discovery_range() -> None:
    assert fastdds_profile("multihost", {INTERFACE_ENV: "192.168.10.2"}, CONFIG) == str(
        (CONFIG / MULTIHOST_PROFILE).resolve()
    )
    with pytest.raises(ValueError, match=INTERFACE_ENV):
        fastdds_profile("multihost", {}, CONFIG)
    assert discovery_range("multihost") == "SUBNET"
    assert discovery_range("localhost") is None and discovery_range("") is None
    text = (CONFIG / MULTIHOST_PROFILE).read_text()
    assert "${" + INTERFACE_ENV + "}" in text and "<useBuiltinTransports>false" in text


def test_roles_are_read_in_a_fixed_order_and_a_typo_is_named() -> None:
    assert roles("recorder, impedance") == ("impedance", "recorder")
    assert roles(",".join(reversed(ROLES))) == ROLES
    with pytest.raises(ValueError, match="unknown 'controler'.*roles: driver, controller"):
        roles("driver,controler")
    with pytest.raises(ValueError, match="none named"):
        roles(" , ")


def test_override_files_resolve_by_their_shipped_names() -> None:
    """``overrides:=drives/cia402_cst.yaml`` (launch) and ``run_suite.sh CONFIG drives/cia402_cst.yaml``."""
    assert "overrides" in _arguments()
    assert params_file("drives/cia402_cst.yaml", CONFIG) == (CONFIG / "drives" / "cia402_cst.yaml").resolve()
