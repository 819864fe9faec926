# Override for any shipped config: drive the SEA with a CANopen CiA 402 drive in cyclic synchronous
# torque mode (EPOS4, Elmo, Copley ...) instead of the MIT-mode motor. Give it after the config:
#
#   scripts/run_suite.sh sea_linear_mrac_ipc.yaml drives/cia402_cst.yaml
#   ros2 run sea_control sea_driver --ros-args --params-file A.yaml --params-file drives/cia402_cst.yaml
#
# (ROS 2 applies params files in order; a later one overrides.) At configure the driver sets the
# drive by SDO with its EDS (mode 10, PDO mapping, heartbeat consumer) and checks the scalings
# below against 608Fh and 6076h: state your drive's, or configure refuses (docs/hardware.md).
/**/sea_driver:
  ros__parameters:
    can:
      drive: cia402
      cia402:
        node_id: 3
        master_node_id: 127
        counts_per_revolution: 65536  # 608Fh: increments per motor revolution
        rated_torque_mnm: 1000  # 6076h: torques go on the wire in per mille of it
        velocity_unit_rad_s: 0.00010471975511965977  # 606Ch in 0.001 rpm (EPOS4: 60A9h = milli-rpm)
        heartbeat_period_ms: 10
        heartbeat_consumer_ms: 25  # 1016h: no heartbeat for this long and the drive faults by itself
        drive_heartbeat_ms: 100
        eds: ""  # the twin drive's EDS shipped with the package; on hardware, your drive's
