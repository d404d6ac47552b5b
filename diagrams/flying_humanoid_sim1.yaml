# Pucci et al. 2017, Sec. IV-B (Figs. 2-4): vertical take-off at 1 m/s for 10 s, then
# 1 m/s along x; I as (18), h_d^omega = 0; arms open 25 deg at the shoulders, legs
# straight; exact controller model. The shipped 25-joint icub_flyer.
description: "Flying humanoid, Sec. IV-B: climb at 1 m/s for 10 s then fly at 1 m/s along x (I of (18)), 20 s"
run:
  duration_s: 20.0
flying_humanoid:
  robot: icub_flyer
  initial_joint_positions_rad: {l_shoulder_roll: 0.4363323129985824, r_shoulder_roll: -0.4363323129985824}
  controller:
    period_s: 0.01
    integral_form: "18"
  reference:
    kind: velocity_steps
    velocities_m_s: [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
    switch_times_s: [10.0]
