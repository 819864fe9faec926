# Override for any shipped config on a 2-CPU machine: pin each node's real-time thread. Give it
# after the config:
#
#   scripts/run_suite.sh sea_linear_mrac_ipc.yaml realtime/two_cpus.yaml
#   ros2 run sea_control sea_driver --ros-args --params-file A.yaml --params-file realtime/two_cpus.yaml
#
# The controller's executor alone on CPU 0; the driver's loop and the impedance executor on CPU 1
# (the impedance node answers a state after the loop has published it and gone to sleep). Measured
# on a 2-core VM against the unpinned default, alternated: 2-10 points less CPU per node and
# state->command in the same range, but fewer ticks answered (-0.40 to -0.76 pp against -0.26 to
# -0.43 pp below cyclictest), hence not the default (docs/performance.md, "Thread placement").
# On a larger machine, pin to cores you isolated instead.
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
