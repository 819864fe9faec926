# The paper's linear test bed (Table I: M_A 0.5 kg, B_A 10 N s/m, K 1075 N/m, no friction)
# with MRAC torque control (Table I gains) and impedance control Z_d = 2K with the iPC
# (Z_d* = 0.1K, E_U 0.05 J) while a second actuator moves the load by an offset cosine
# (4.25 mm about -4.25 mm, 0.5 Hz; Sec. IV-C). The default of scripts/run_suite.sh. Units: m, m/s, N.
/**/sea_driver:
  ros__parameters:
    # twin: the CAN path against the twin (a simulated AK80-9 drive and CiA 406 encoder on a
    # python-can virtual bus). plant: the core plant stepped in the driver, no bus.
    backend: twin
    rate_hz: 1000.0
    substeps: 4
    watchdog_timeout: 0.02
    spin_wait_us: 0  # under SCHED_FIFO the sleep alone wakes ~50 us late; a 100 us spin cost 8 % of a core
    realtime:
      # SCHED_FIFO: the 1 kHz loop thread at 50, the controller's executor at 46 (first to
      # answer a state; above the reception threads its publish wakes), the executor thread
      # that takes motor_command at 45, Fast DDS's shared-memory reception threads at 45
      # (config/fastdds_localhost.xml), the impedance executor at 40. With rclpy's
      # EventsExecutor this took the suite to 98-99.8 % of ticks applying an answer to the
      # previous tick on this 2-core machine (docs/performance.md, "The live suite").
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
      # the MIT protocol cannot read it back, so this line states it (the twin runs it).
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
      priority: 46  # SCHED_FIFO of the executor thread, above the DDS reception threads (see sea_driver's)
      cpu: -1
    controller: mrac
    state_timeout: 0.02
    setpoint_timeout: 0.1
    setpoint_limit: 40.0
    setpoint_rate_limit: 500.0  # N/s (N m/s): any step inside setpoint_limit stays off limits.torque (docs/controller_safety.md)
    mrac:
      spring_stiffness: 1075.0
      omega_n: 62.83185307179586
      zeta: 1.0
      j_hat0: 0.5
      b_hat0: 10.0
      k_hat0: 1075.0
      q_position: 1000000.0
      q_velocity: 1000000.0
      gamma: 10000.0
      gain_l1: 0.3
      gain_l2: 0.01
      gain_m: 0.3
      gain_mu: 0.00001
      # Robust adaptation (docs/mrac_robustness.md): sigma-modification, delay-aligned
      # gradient and a dead zone sized from the CAN twin's quanta (7.6 um, 0.49 mm/s).
      robust: sigma
      command_delay: 2  # the driver's 1 tick plus a late answer now and then (docs/mrac_robustness.md)
      leakage: 0.02
      dead_zone_sigmas: 3.0
      normalize_torque: 10.0  # normalised adaptation: a 40 N step no longer bursts the estimates (docs/mrac_robustness.md)
      sensor_position_rms: 2.2e-6
      sensor_velocity_rms: 1.4e-4
      # One MIT torque code at the actuator (AK80-9: 36 N m / 4095 on 0.02 m/rad = 0.44 N): its
      # quantisation error, through the loop, walked B_hat 10 -> 5.7 on the fixed load; it joins the
      # sensors in the dead zone (docs/mrac_robustness.md).
      torque_resolution: 0.44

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
