# Michieletto et al. 2020, Sec. 7 / Fig. 4: three phases, every non-ideality on.
# Reference positions are not given in the paper; ours: take off to 1 m above the start,
# then move 1 m along x and y at the same height.
description: "Tilted hexarotor, 30 s: take-off (d* = e3), move with d* tilted pi/18 about x_W, then q_r = RPY(pi/18, 0, pi/4) with k_q = 1; all non-idealities on"
run:
  duration_s: 30.0
  random_seed: 0
multirotor:
  vehicle: tilted_hexarotor
  initial_position_m: [0.0, 0.0, 0.0]
  initial_rpy_rad: [0.0, 0.0, 0.0]
  ground: true
  controller:
    period_s: 0.002
    initial_force_fraction: 0.5
    gains: {k_pp: 12.0, k_pd: 8.0, k_ap: 5.0, k_ad: 2.5, k_delta: 1.3}
  phases:
    - start_s: 0.0
      reference_position_m: [0.0, 0.0, 1.0]
      zero_moment_direction: [0.0, 0.0, 1.0]
    - start_s: 10.0
      reference_position_m: [1.0, 1.0, 1.0]
      # R_x(-pi/18) e3: hover rolled by pi/18 about x_W
      zero_moment_direction: [0.0, 0.17364817766693033, 0.984807753012208]
    - start_s: 20.0
      reference_position_m: [1.0, 1.0, 1.0]
      zero_moment_direction: [0.0, 0.17364817766693033, 0.984807753012208]
      reference_rpy_rad: [0.17453292519943295, 0.0, 0.7853981633974483]
      k_q: 1.0
