"""Start the sea_control suite on a full ROS 2 install: ``ros2 launch sea_control sea_suite.launch.py``.

Arguments (``ros2 launch sea_control sea_suite.launch.py --show-args``):

- ``config``: a whole suite's params file, a path or the name of a shipped one
  (``sea_rotary_knee.yaml``); default ``sea_linear_mrac_ipc.yaml``. A name that matches nothing, or
  an override given here, stops the launch naming the shipped files or the fix.
- ``overrides``: further params files, comma-separated paths or shipped names, applied after
  ``config`` in order (a later file overrides), e.g. ``linear/dob.yaml`` for the DOB on the linear
  test bed, ``drives/cia402_cst.yaml`` for a CiA 402 drive.
- ``namespace``: default ``/sea``.
- ``autostart``: ``false`` (default) configures the driver — the loop runs, states are published,
  the motor gets zero torque — but leaves it *inactive*; torque is enabled only by a deliberate
  ``ros2 lifecycle set /sea/sea_driver activate``. ``true`` activates it once configured and, with
  the controller on this host, once the driver has vetted the controller's publisher (the loop is
  closed from the first tick).
- ``fastdds_profile``: ``''`` (default) keeps your ``FASTRTPS_DEFAULT_PROFILES_FILE``, using the
  shipped localhost-only profile only if it is unset; ``localhost`` forces the shipped one;
  ``multihost`` the shipped multi-host one (set ``SEA_DDS_INTERFACE`` to this host's address on the
  control network; sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``); or a path.
- ``roles``: the nodes to start on this host, of ``driver,controller,impedance,recorder``
  (default ``driver,controller,impedance``; ``record:=true`` adds the recorder). Two hosts:
  ``roles:=driver,controller`` on the real-time PC, ``roles:=impedance,recorder`` on the other
  (``docs/deployment.md``). The driver is configured (and autostarted) where it runs.
- ``backend``: override the driver's ``backend`` (``twin``, ``plant``, ``can``); ``''`` keeps the file's.
- ``record``: ``true`` also starts ``sea_recorder`` (``record_path``, default ``sea_<time>.mcap`` in
  the working directory).
- ``log_level``: the nodes' log level (default ``info``).

Set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` in the shell, as
``scripts/run_suite.sh`` does. The resolution rules live in ``sea_control.nodes.suite_files``.
"""

import os
import time
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    OpaqueFunction,
    RegisterEventHandler,
    SetEnvironmentVariable,
)
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

from sea_control.nodes.suite_files import (
    PROFILE_ENV,
    RANGE_ENV,
    discovery_range,
    fastdds_profile,
    flag,
    suite_params_files,
    roles,
)

ARGUMENTS = {
    "config": ("sea_linear_mrac_ipc.yaml", "params file: a path or the name of a shipped one"),
    "overrides": ("", "further params files after config, comma-separated (e.g. drives/cia402_cst.yaml)"),
    "namespace": ("/sea", "namespace of the suite"),
    "autostart": ("false", "activate the driver (motor torque on) once configured"),
    "fastdds_profile": (
        "",
        "'' keeps $FASTRTPS_DEFAULT_PROFILES_FILE (shipped localhost one if unset), 'localhost', "
        "'multihost' (needs $SEA_DDS_INTERFACE), or a path",
    ),
    "roles": (
        "driver,controller,impedance",
        "nodes to start on this host: driver, controller, impedance, recorder",
    ),
    "backend": ("", "override the driver's backend: twin, plant or can ('' keeps the params file's)"),
    "record": ("false", "also record the suite with sea_recorder"),
    "record_path": ("", "recording file (default sea_<date>_<time>.mcap)"),
    "log_level": ("info", "log level of the nodes"),
}


def _suite(context, *_):
    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    config_dir = Path(get_package_share_directory("sea_control")) / "config"
    here = set(roles(arg["roles"]))
    overrides = [name.strip() for name in arg["overrides"].split(",") if name.strip()]
    config = arg["config"].strip()
    files = [str(f) for f in suite_params_files(config, overrides, config_dir, driver="driver" in here)]
    profile = fastdds_profile(arg["fastdds_profile"], os.environ, config_dir)
    dds_range = discovery_range(arg["fastdds_profile"])
    if flag(arg["record"], "record"):
        here.add("recorder")
    ros_args = ["--log-level", arg["log_level"]]
    namespace = arg["namespace"]
    driver_params = [*files] + ([{"backend": arg["backend"]}] if arg["backend"] else [])
    driver = LifecycleNode(
        package="sea_control",
        executable="sea_driver",
        name="sea_driver",
        namespace=namespace,
        parameters=driver_params,
        ros_arguments=ros_args,
        output="screen",
    )

    def transition(transition_id):
        return EmitEvent(
            event=ChangeState(lifecycle_node_matcher=matches_action(driver), transition_id=transition_id)
        )

    actions = [SetEnvironmentVariable(PROFILE_ENV, profile)] if profile else []
    if dds_range:
        actions.append(SetEnvironmentVariable(RANGE_ENV, dds_range))
    if "recorder" in here:
        path = arg["record_path"] or time.strftime("sea_%Y%m%d_%H%M%S.mcap")
        actions.append(
            Node(
                package="sea_control",
                executable="sea_recorder",
                name="sea_recorder",
                parameters=[{"output": path, "namespace": namespace}],
                ros_arguments=ros_args,
                output="screen",
            )
        )
    if "driver" in here:
        autostart = flag(arg["autostart"], "autostart")
        if autostart and "controller" in here:
            # As run_suite.sh: configure once the driver has vetted the controller's publisher, then
            # activate at once, so the loop is closed from the first tick.
            actions += [
                driver,
                Node(
                    package="sea_control",
                    executable="sea_lifecycle",
                    output="screen",
                    arguments=[
                        "--node",
                        f"{namespace.rstrip('/')}/sea_driver",
                        "--await-commander",
                        "20",
                        "configure",
                        "activate",
                    ],
                ),
            ]
        else:
            if autostart:
                actions.append(
                    RegisterEventHandler(
                        OnStateTransition(
                            target_lifecycle_node=driver,
                            start_state="configuring",
                            goal_state="inactive",
                            entities=[transition(Transition.TRANSITION_ACTIVATE)],
                        )
                    )
                )
            actions += [driver, transition(Transition.TRANSITION_CONFIGURE)]
    for role, executable in (("controller", "sea_torque_controller"), ("impedance", "sea_impedance")):
        if role in here:
            actions.append(
                Node(
                    package="sea_control",
                    executable=executable,
                    name=executable,
                    namespace=namespace,
                    parameters=files,
                    ros_arguments=ros_args,
                    output="screen",
                )
            )
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(name, default_value=default, description=text)
                for name, (default, text) in ARGUMENTS.items()
            ),
            OpaqueFunction(function=_suite),
        ]
    )
