# A rotary, knee-like SEA (in the spirit of the LOPES knee joint of Fig. 5): a
# passive human shank model pushed by a 0.5 Hz input torque, cascaded PI torque
# control and impedance control Z_d s = 2K with the iPC (Z_d* s = K/4, E_L 0.1 J,
# E_U 1.5 J). PI is the default; the mrac block is retuned for this wire (q_velocity,
# normalize_torque: docs/mrac_robustness.md, "The rotary knee on the AK10-9 wire").
# Units: rad, rad/s, N m.
/**/sea_driver:
  ros__parameters:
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
      torque: 50.0
      deflection: 0.35
      velocity: 8.0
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
      # Rotary knee, direct drive (transmission 1): an AK10-9 (MIT range +-65 N m covers
      # limits.torque 50 N m; +-50 rad/s covers limits.velocity 8 rad/s, which the
      # AK80-64's +-8 rad/s would not). Wire quanta: 32 mN m, 24 mrad/s, 0.38 mrad.
      mit_model: AK10-9
      transmission: 1.0
      encoder_measures: deflection
      encoder:
        # 17-bit single-turn deflection encoder, zero at half a turn (+-pi without a wrap).
        node_id: 2
        counts_per_revolution: 131072.0
        counts_per_metre: 0.0
        offset_counts: 65536
        measuring_range: 131072
    plant:
      inertia: 0.1
      damping: 1.0
      stiffness: 200.0
      torque_limit: 60.0
    load:
      type: human
      mass: 0.3
      damping: 2.0
      stiffness: 5.0
      force:
        type: sine
        amplitude: 5.0
        frequency: 0.5

/**/sea_torque_controller:
  ros__parameters:
    realtime:
      priority: 46  # SCHED_FIFO of the executor thread, above the DDS reception threads (see sea_driver's)
      cpu: -1
    controller: pi
    state_timeout: 0.02
    setpoint_timeout: 0.1
    setpoint_limit: 40.0
    setpoint_rate_limit: 500.0  # N/s (N m/s): any step inside setpoint_limit stays off limits.torque (docs/controller_safety.md)
    mrac:
      spring_stiffness: 200.0
      omega_n: 62.83185307179586
      zeta: 1.0
      j_hat0: 0.1
      b_hat0: 1.0
      k_hat0: 200.0
      k_min: 20.0
      k_max: 2000.0
      j_min: 0.01
      j_max: 1.0
      # Q = 1e6 diag(1, 1/omega_n^2), not Table I's 1e6 I: with 1e6 I, s = B^T P e is almost all velocity
      # error, and this wire's 24 mrad/s velocity code is half the knee's rms velocity (the 0.38 mrad
      # position code 1/35 of its rms position); that gradient burst the estimates, on the plant too.
      q_velocity: 253.3  # = q_position / omega_n^2: e2 / omega_n weighs like e1
      # Robust adaptation (docs/mrac_robustness.md); dead zone from the AK10-9's wire quanta
      # (0.38 mrad, 24 mrad/s: rms = quantum / sqrt(12)).
      robust: sigma
      command_delay: 2
      sensor_position_rms: 1.1e-4
      sensor_velocity_rms: 6.9e-3
      torque_resolution: 0.032  # one AK10-9 MIT torque code (130 N m / 4095): 1 % of the sensors' share of s here
      normalize_torque: 10.0  # normalised adaptation as on the linear bed: +-40 N m steps no longer burst the estimates
    dob:
      j_hat: 0.1
      b_hat: 1.0
      k_hat: 200.0
    pi:
      kp_torque: 0.5
      ki_torque: 2.0
      kp_velocity: 15.0
      ki_velocity: 200.0

/**/sea_impedance:
  ros__parameters:
    realtime:
      priority: 40  # SCHED_FIFO of the executor thread (see sea_driver's realtime block)
      cpu: -1
    stiffness: 400.0
    damping: 0.0
    stiffness_star: 50.0
    damping_star: 0.0
    e_lower: 0.1
    e_upper: 1.5
    e_initial: 0.0
    ipc_enabled: true
    reference:
      type: constant
      level: 0.0
