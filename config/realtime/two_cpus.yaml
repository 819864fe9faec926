# Override for any shipped config on a 2-CPU machine: pin each node's real-time thread. Give it
# after the config:
#
#   scripts/run_suite.sh sea_linear_mrac_ipc.yaml realtime/two_cpus.yaml
#   ros2 run sea_control sea_driver --ros-args --params-file A.yaml --params-file realtime/two_cpus.yaml
#
# The controller's executor alone on CPU 0; the driver's loop and the impedance executor on CPU 1
# (the impedance node answers a state after the loop has published it and gone to sleep). Measured
# on a 2-core VM against the unpinned default, alternated: 1-7 points less CPU for the controller
# and the impedance in every quiet pair; answered ticks fewer in 4 of 4 runs on 2026-12-22 but
# more in 5 of 6 pairs on 2026-12-25, after the priority order changed (docs/performance.md,
# "Thread placement"). Not the default: it would be wrong on a larger machine. On one, pin to
# cores you isolated instead.
/**/sea_driver:
  ros__parameters:
    realtime:
      cpu: 1  # the 1 kHz loop thread

/**/sea_torque_controller:
  ros__parameters:
    realtime:
      cpu: 0  # the executor thread that answers each state

/**/sea_impedance:
  ros__parameters:
    realtime:
      cpu: 1  # the executor thread, beside the driver's loop
