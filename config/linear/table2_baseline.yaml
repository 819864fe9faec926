# Table II baseline (Sec. IV-C): cascaded PI torque control + iPC, E_U 0.05 J, Z_d s = 2K,
# Z_d* s = 0.1K, the load moved by an offset cosine 4.25 mm about -4.25 mm at 0.5 Hz: the test bed
# and impedance of sea_linear_mrac_ipc.yaml with the PI in place of the MRAC. Units: m, N.
#
# An override, not a whole suite: apply it after the test bed's file (see linear/pi.yaml):
#   scripts/run_suite.sh sea_linear_mrac_ipc.yaml linear/table2_baseline.yaml
/**/sea_torque_controller:
  ros__parameters:
    controller: pi
    pi:
      kp_torque: 0.06
      ki_torque: 0.4
      kp_velocity: 150.0
      ki_velocity: 2000.0
