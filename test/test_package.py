"""The package is a correct ament_python package: colcon builds it, and it installs what `ros2 run` needs."""

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
COLCON = shutil.which("colcon", path=str(Path(sys.executable).parent)) or shutil.which("colcon")


def test_package_xml_declares_every_runtime_dependency():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    deps = {e.text for e in root if e.tag in ("exec_depend", "depend")}
    assert {
        "rclpy",
        "sensor_msgs",
        "std_msgs",
        "diagnostic_msgs",
        "std_srvs",
        "lifecycle_msgs",
        "python3-numpy",
        "python3-scipy",
        "python3-yaml",
        "python3-can",
    } <= deps
    assert root.find("export/build_type").text == "ament_python"


@pytest.mark.skipif(COLCON is None, reason="colcon is installed by requirements-test.txt")
def test_colcon_build_installs_executables_and_share_files(tmp_path):
    ws = tmp_path / "ws"
    src = ws / "src" / "sea_control"
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".venv", ".git", "out", "build", "install", "log", "__pycache__", "*.egg-info"
        ),
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("AMENT") and not k.startswith("COLCON")}
    done = subprocess.run([COLCON, "build"], cwd=ws, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    prefix = ws / "install" / "sea_control"
    lib = prefix / "lib" / "sea_control"
    for exe in ("sea", "sea_driver", "sea_torque_controller", "sea_impedance"):
        assert (lib / exe).is_file(), f"{exe} missing from lib/sea_control (ros2 run looks there)"
    share = prefix / "share" / "sea_control"
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "sea_control").is_file()
    assert (share / "package.xml").is_file()
    assert (share / "config" / "sea_linear_mrac_ipc.yaml").is_file()
    assert (share / "config" / "scenarios" / "fig8_dob_vs_mrac.yaml").is_file()
    assert (share / "config" / "linear" / "pi.yaml").is_file()  # the overrides of the linear test bed
    assert list((share / "launch").glob("*.launch.py"))
    # The installed console script runs from the install space.
    site = next((prefix / "lib").glob("python3*/site-packages"))
    run = subprocess.run(
        [sys.executable, str(lib / "sea"), "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": str(site)},
    )
    assert run.returncode == 0 and "reproduce" in run.stdout
