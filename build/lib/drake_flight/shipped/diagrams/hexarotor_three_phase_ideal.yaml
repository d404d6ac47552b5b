# Michieletto et al. 2020, Sec. 7 / Fig. 4 without any non-ideality (exact feedback,
# ideal actuators). Same phases and reference positions as hexarotor_three_phase.
description: "Tilted hexarotor, the same three phases with ideal feedback and actuators (no noise, delay, sampling, ESC, motor)"
run:
  duration_s: 30.0
  random_seed: 0
multirotor:
  vehicle: tilted_hexarotor
  phases:
    - start_s: 0.0
      reference_position_m: [0.0, 0.0, 1.0]
      zero_moment_direction: [0.0, 0.0, 1.0]
    - start_s: 10.0
      reference_position_m: [1.0, 1.0, 1.0]
      zero_moment_direction: [0.0, 0.17364817766693033, 0.984807753012208]
    - start_s: 20.0
      reference_position_m: [1.0, 1.0, 1.0]
      zero_moment_direction: [0.0, 0.17364817766693033, 0.984807753012208]
      reference_rpy_rad: [0.17453292519943295, 0.0, 0.7853981633974483]
      k_q: 1.0
  nonidealities:
    measurement_noise: {enabled: false}
    feedback_delay: {enabled: false}
    feedback_sampling: {enabled: false}
    esc_quantization: {enabled: false}
    motor: {enabled: false}
    rotor_noise: {enabled: false}
