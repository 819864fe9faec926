# Cascaded torque-velocity PI control on a fixed load, tracking a 10 N, 0.5 Hz force sine, on the
# linear test bed of sea_linear_mrac_ipc.yaml. Units: m, N.
#
# An override, not a whole suite: apply it after the test bed's file, which holds the driver,
# the plant, the limits and the realtime placement once for every linear setup:
#   scripts/run_suite.sh sea_linear_mrac_ipc.yaml linear/pi.yaml
#   ros2 launch sea_control sea_suite.launch.py overrides:=linear/pi.yaml
# ROS 2 layers params files parameter by parameter (docs/nodes.md, "Configs").
/**/sea_driver:
  ros__parameters:
    load:
      type: fixed  # the test bed's load.motion keys are left aside for a fixed load (core.loads)

/**/sea_torque_controller:
  ros__parameters:
    controller: pi
    pi:
      kp_torque: 0.06
      ki_torque: 0.4
      kp_velocity: 150.0
      ki_velocity: 2000.0

/**/sea_impedance:
  ros__parameters:
    # Fixed load: tau_L,d = K_d * theta_L,d(t), a 10 N, 0.5 Hz sine (Sec. IV-B); no iPC.
    stiffness: 1075.0
    ipc_enabled: false
    reference:
      type: sine
      amplitude: 0.009302325581395349
      frequency: 0.5
