# MRAC robustness on the live loop (issue 9): command delay 0-3 ticks x {fixed load with a
# 10 N, 0.5 Hz force sine; load moved by the Sec. IV-C offset cosine with Z_d s = 2K and the iPC}
# x {ideal sensors; CAN-twin quantisation (7.6 um actuator position, 1 um spring deflection,
# 0.49 mm/s velocity, as config/sea_linear_mrac_ipc.yaml's AK80-9 and deflection encoder);
# Gaussian noise 1 um on both positions and 1 mm/s on velocities}. 600 s each.
# The controller block is the shipped mrac block of config/sea_linear_mrac_ipc.yaml (robust
# sigma law); the noise variants set the dead zone's sensor rms to the noise they add, as a
# user must for their sensors (docs/mrac_robustness.md). bench/bench_robustness.py runs it.
name: robustness_mrac
description: MRAC robust adaptation under command delay, quantisation and noise
duration: 600.0
dt: 0.001
substeps: 4
command_delay: 1
plant: {inertia: 0.5, damping: 10.0, stiffness: 1075.0, torque_limit: 100.0}
load: {type: fixed}
setpoint: {type: sine, amplitude: 10.0, frequency: 0.5}
controller:
  type: mrac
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
  robust: sigma
  command_delay: 2
  leakage: 0.02
  dead_zone_sigmas: 3.0
  normalize_torque: 10.0
  sensor_position_rms: 2.2e-6
  sensor_velocity_rms: 1.4e-4
  torque_resolution: 0.44  # one AK80-9 MIT torque code on 0.02 m/rad, as the shipped config
paper:
  targets: "no estimate on a projection bound; last 2-s window error <= 2x the first; |command| <= 50 % of the torque limit; with iPC E_P >= -E_L"
variants:
  fixed_ideal_d0: {command_delay: 0, plant: {}}
  fixed_ideal_d1: {command_delay: 1, plant: {}}
  fixed_ideal_d2: {command_delay: 2, plant: {}}
  fixed_ideal_d3: {command_delay: 3, plant: {}}
  fixed_can_d0: {command_delay: 0, plant: {resolution_a: 7.6e-6, resolution_deflection: 1.0e-6, resolution_velocity: 4.9e-4}}
  fixed_can_d1: {command_delay: 1, plant: {resolution_a: 7.6e-6, resolution_deflection: 1.0e-6, resolution_velocity: 4.9e-4}}
  fixed_can_d2: {command_delay: 2, plant: {resolution_a: 7.6e-6, resolution_deflection: 1.0e-6, resolution_velocity: 4.9e-4}}
  fixed_can_d3: {command_delay: 3, plant: {resolution_a: 7.6e-6, resolution_deflection: 1.0e-6, resolution_velocity: 4.9e-4}}
  fixed_noise_d0: {command_delay: 0, plant: {noise_a: 1.0e-6, noise_l: 1.0e-6, noise_velocity: 1.0e-3, seed: 1}, controller: {sensor_position_rms: 1.0e-6, sensor_velocity_rms: 1.0e-3}}
  fixed_noise_d1: {command_delay: 1, plant: {noise_a: 1.0e-6, noise_l: 1.0e-6, noise_velocity: 1.0e-3, seed: 1}, controller: {sensor_position_rms: 1.0e-6, sensor_velocity_rms: 1.0e-3}}
  fixed_noise_d2: {command_delay: 2, plant: {noise_a: 1.0e-6, noise_l: 1.0e-6, noise_velocity: 1.0e-3, seed: 1}, controller: {sensor_position_rms: 1.0e-6, sensor_velocity_rms: 1.0e-3}}
  fixed_noise_d3: {command_delay: 3, plant: {noise_a: 1.0e-6, noise_l: 1.0e-6, noise_velocity: 1.0e-3, seed: 1}, controller: {sensor_position_rms: 1.0e-6, sensor_velocity_rms: 1.0e-3}}
  moving_ideal_d0: {command_delay: 0, plant: {}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_ideal_d1: {command_delay: 1, plant: {}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_ideal_d2: {command_delay: 2, plant: {}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_ideal_d3: {command_delay: 3, plant: {}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_can_d0: {command_delay: 0, plant: {resolution_a: 7.6e-6, resolution_deflection: 1.0e-6, resolution_velocity: 4.9e-4}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_can_d1: {command_delay: 1, plant: {resolution_a: 7.6e-6, resolution_deflection: 1.0e-6, resolution_velocity: 4.9e-4}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_can_d2: {command_delay: 2, plant: {resolution_a: 7.6e-6, resolution_deflection: 1.0e-6, resolution_velocity: 4.9e-4}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_can_d3: {command_delay: 3, plant: {resolution_a: 7.6e-6, resolution_deflection: 1.0e-6, resolution_velocity: 4.9e-4}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_noise_d0: {command_delay: 0, plant: {noise_a: 1.0e-6, noise_l: 1.0e-6, noise_velocity: 1.0e-3, seed: 1}, controller: {sensor_position_rms: 1.0e-6, sensor_velocity_rms: 1.0e-3}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_noise_d1: {command_delay: 1, plant: {noise_a: 1.0e-6, noise_l: 1.0e-6, noise_velocity: 1.0e-3, seed: 1}, controller: {sensor_position_rms: 1.0e-6, sensor_velocity_rms: 1.0e-3}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_noise_d2: {command_delay: 2, plant: {noise_a: 1.0e-6, noise_l: 1.0e-6, noise_velocity: 1.0e-3, seed: 1}, controller: {sensor_position_rms: 1.0e-6, sensor_velocity_rms: 1.0e-3}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_noise_d3: {command_delay: 3, plant: {noise_a: 1.0e-6, noise_l: 1.0e-6, noise_velocity: 1.0e-3, seed: 1}, controller: {sensor_position_rms: 1.0e-6, sensor_velocity_rms: 1.0e-3}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  # The driver's own CAN path against the twin (AK80-9 on the 0.02 m/rad ball screw, 1 um
  # deflection encoder, as config/sea_linear_mrac_ipc.yaml): the MIT wire's codes, the encoder's
  # counts, the deflection-derived load velocity. 1 tick is the driver's; 2 adds a late answer.
  fixed_twin_d1: {command_delay: 1, backend: twin, can: {mit_model: AK80-9, transmission: 0.02, encoder_measures: deflection, encoder: {node_id: 2, counts_per_metre: 1000000.0, signed: true}}}
  fixed_twin_d2: {command_delay: 2, backend: twin, can: {mit_model: AK80-9, transmission: 0.02, encoder_measures: deflection, encoder: {node_id: 2, counts_per_metre: 1000000.0, signed: true}}}
  moving_twin_d1: {command_delay: 1, backend: twin, can: {mit_model: AK80-9, transmission: 0.02, encoder_measures: deflection, encoder: {node_id: 2, counts_per_metre: 1000000.0, signed: true}}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
  moving_twin_d2: {command_delay: 2, backend: twin, can: {mit_model: AK80-9, transmission: 0.02, encoder_measures: deflection, encoder: {node_id: 2, counts_per_metre: 1000000.0, signed: true}}, load: {type: motion, motion: {type: offset_cosine, amplitude: 0.00425, frequency: 0.5, offset: -0.00425}}, impedance: {stiffness: 2150.0, stiffness_star: 107.5, e_lower: 0.001, e_upper: 0.05, ipc_enabled: true}}
