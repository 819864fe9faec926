"""ament_python package definition: colcon build on ROS 2 Jazzy, or pip install -e . in a venv.

Exact versions are pinned once, in requirements.txt; install_requires only names
what the code imports so colcon (which never reads it) and pip agree.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "sea_control"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["sea_control", "sea_control.*", "sea_msgs_py", "sea_msgs_py.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/drives", glob("config/drives/*.yaml")),
        (f"share/{PACKAGE}/config/linear", glob("config/linear/*.yaml")),
        (f"share/{PACKAGE}/config/realtime", glob("config/realtime/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
        (f"share/{PACKAGE}/scripts", glob("scripts/*.sh")),
    ],
    package_data={PACKAGE: ["py.typed", "hardware/data/*.eds"]},
    install_requires=[
        "numpy",
        "scipy",
        "PyYAML",
        "python-can",
        "canopen",
        "mcap",
        "mcap-ros2-support",
        "matplotlib",
        "psutil",
    ],
    zip_safe=True,
    maintainer="sea_control maintainers",
    maintainer_email="maintainers@sea-control.invalid",
    description=(
        "Time-domain torque (MRAC, DOB, PI) and passive impedance (iPC) control of series elastic actuators."
    ),
    license="Apache-2.0",
    extras_require={"test": ["pytest", "hypothesis"]},
    entry_points={
        "console_scripts": [
            "sea = sea_control.cli:main",
            "sea_driver = sea_control.nodes.driver:main",
            "sea_torque_controller = sea_control.nodes.torque_controller:main",
            "sea_impedance = sea_control.nodes.impedance:main",
            "sea_lifecycle = sea_control.nodes.lifecycle_client:main",
            "sea_recorder = sea_control.nodes.recorder:main",
            "sea_replay = sea_control.nodes.replay:main",
        ],
    },
)
