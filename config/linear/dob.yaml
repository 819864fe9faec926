# The DOB torque controller (Table I: K_P 100, K_D 10, Q(s) 10 Hz) on a fixed load, tracking a
# 10 N, 0.5 Hz force sine (Sec. IV-B), on the linear test bed of sea_linear_mrac_ipc.yaml. Units: m, N.
#
# An override, not a whole suite: apply it after the test bed's file (see linear/pi.yaml):
#   scripts/run_suite.sh sea_linear_mrac_ipc.yaml linear/dob.yaml
#   ros2 launch sea_control sea_suite.launch.py overrides:=linear/dob.yaml
/**/sea_driver:
  ros__parameters:
    load:
      type: fixed

/**/sea_torque_controller:
  ros__parameters:
    controller: dob
    dob:
      j_hat: 0.5
      b_hat: 10.0
      k_hat: 1075.0
      omega_n: 62.83185307179586
      zeta: 1.0
      q_omega: 62.83185307179586
      q_zeta: 1.0
      kp: 100.0
      kd: 10.0

/**/sea_impedance:
  ros__parameters:
    # Fixed load: tau_L,d = K_d * theta_L,d(t), a 10 N, 0.5 Hz sine (Sec. IV-B); no iPC.
    stiffness: 1075.0
    ipc_enabled: false
    reference:
      type: sine
      amplitude: 0.009302325581395349
      frequency: 0.5
