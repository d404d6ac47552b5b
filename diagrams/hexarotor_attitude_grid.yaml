# Michieletto et al. 2020, Fig. 5: phase 2 of the three-phase experiment (d* tilted
# pi/18 about x_W, reference 1 m along x and y) started at the phase-1 reference
# (0, 0, 1) m with f(0) = m g, q_d(0) the phase-1 hover attitude (level: as phase 2 of the
# experiment starts) and the nine initial attitudes (phi0, theta0) in {-pi/3, 0, pi/3}^2,
# psi0 = 0, so that q_Delta starts large. All non-idealities on.
description: "Tilted hexarotor, Fig. 5: phase 2 from nine initial attitudes (roll, pitch in {-60, 0, 60} deg), 15 s each"
run:
  duration_s: 15.0
  random_seed: 0
  # From +-60 deg with q_d level the vehicle first swings up to 4.6 m from the reference
  # (the (+60, -60) run) before it converges (< 1 cm by 15 s): the default 3 m limit
  # would stop six of the nine runs.
  limits: {max_tracking_error_m: 6.0}
multirotor:
  vehicle: tilted_hexarotor
  ground: false
  initial_position_m: [0.0, 0.0, 1.0]
  initial_desired_rpy_rad: [0.0, 0.0, 0.0]
  controller:
    initial_force_fraction: 1.0
  phases:
    - start_s: 0.0
      reference_position_m: [1.0, 1.0, 1.0]
      zero_moment_direction: [0.0, 0.17364817766693033, 0.984807753012208]
  initial_attitude_grid_rpy_rad:
    - [-1.0471975511965976, -1.0471975511965976, 0.0]
    - [-1.0471975511965976, 0.0, 0.0]
    - [-1.0471975511965976, 1.0471975511965976, 0.0]
    - [0.0, -1.0471975511965976, 0.0]
    - [0.0, 0.0, 0.0]
    - [0.0, 1.0471975511965976, 0.0]
    - [1.0471975511965976, -1.0471975511965976, 0.0]
    - [1.0471975511965976, 0.0, 0.0]
    - [1.0471975511965976, 1.0471975511965976, 0.0]
