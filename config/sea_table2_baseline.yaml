# Table II baseline (Sec. IV-C): cascaded PI torque control + iPC, E_U 0.05 J,
# Z_d s = 2K, Z_d* s = 0.1K, load moved by an offset cosine 4.25 mm about -4.25 mm at 0.5 Hz.
/**/sea_driver:
  ros__parameters:
    backend: twin
    rate_hz: 1000.0
    substeps: 4
    watchdog_timeout: 0.02
    spin_wait_us: 0  # under SCHED_FIFO the sleep alone wakes ~50 us late; a 100 us spin cost 8 % of a core
    realtime:
      # SCHED_FIFO: the 1 kHz loop thread at 50, the executor thread that takes motor_command
      # at 45, the controller's executor at 42 (first to answer a state), the impedance
      # executor at 40, Fast DDS's shared-memory reception threads at 45
      # (config/fastdds_localhost.xml). With rclpy's EventsExecutor this took the suite to
      # 98-99.6 % of ticks applying an answer to the previous tick on this 2-core machine
      # (docs/performance.md, "The live suite").
      # Refused (no CAP_SYS_NICE / rtprio limit) -> warning, runs on with normal scheduling.
      priority: 50
      executor_priority: 45
      cpu: -1
    limits:
      torque: 60.0
      deflection: 0.05
      velocity: 0.9  # below the +-1 m/s an AK80-9 reply reports at 0.02 m/rad (configure refuses more)
    can:
      # backend twin: the twin on a virtual bus of this process; backend can: this bus.
      # The drive's own CAN timeout (5 ticks above watchdog_timeout): if the driver dies or
      # freezes, the drive zeroes its torque by itself. Set it in the drive (docs/safety.md);
      # the MIT protocol cannot read it back, so this line states it (the sim twin runs it).
      drive_can_timeout_s: 0.025
      interface: socketcan
      channel: can0
      bitrate: 1000000
      motor_id: 1
      # Linear test bed: an AK80-9 on a ball screw, 0.02 m per motor rad (lead 0.126 m).
      # Force range +-900 N, velocity range +-1 m/s; wire quanta: force 0.44 N (12-bit
      # torque over +-18 N m, /0.02), velocity 0.49 mm/s, position 7.6 um.
      mit_model: AK80-9
      transmission: 0.02
      encoder_measures: deflection
      encoder:
        # A linear spring-deflection encoder, 1 um per count, signed (6010h):
        # 1.075 mN of spring force per count at K = 1075 N/m.
        node_id: 2
        counts_per_revolution: 0.0
        counts_per_metre: 1000000.0
        offset_counts: 0
        signed: true
        measuring_range: 0
    plant:
      inertia: 0.5
      damping: 10.0
      stiffness: 1075.0
      torque_limit: 100.0
    load:
      type: motion
      motion:
        type: offset_cosine
        amplitude: 0.00425
        frequency: 0.5
        offset: -0.00425

/**/sea_torque_controller:
  ros__parameters:
    realtime:
      priority: 42  # SCHED_FIFO of the executor thread, above sea_impedance (see sea_driver's realtime block)
      cpu: -1
    controller: pi
    state_timeout: 0.02
    setpoint_timeout: 0.1
    setpoint_limit: 40.0
    setpoint_rate_limit: 500.0  # N/s (N m/s): any step inside setpoint_limit stays off limits.torque (docs/controller_safety.md)
    pi:
      kp_torque: 0.06
      ki_torque: 0.4
      kp_velocity: 150.0
      ki_velocity: 2000.0

/**/sea_impedance:
  ros__parameters:
    realtime:
      priority: 40  # SCHED_FIFO of the executor thread (see sea_driver's realtime block)
      cpu: -1
    stiffness: 2150.0
    damping: 0.0
    stiffness_star: 107.5
    damping_star: 0.0
    e_lower: 0.001
    e_upper: 0.05
    e_initial: 0.0
    ipc_enabled: true
    reference:
      type: constant
      level: 0.0
