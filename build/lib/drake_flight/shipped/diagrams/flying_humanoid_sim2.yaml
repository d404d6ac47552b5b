# Pucci et al. 2017, Sec. IV-C (Fig. 5): helix (27)-(28), I as (21) with R_d = R_B(0)
# rotated 60 deg about the vertical, controller model over-estimated by 10 % (M, C v + G,
# J_h; the simulated robot is exact).
description: "Flying humanoid, Sec. IV-C: helix of radius 2 m climbing 1 m/s, orientation control (I of (21)), 10 % model error"
run:
  duration_s: 20.0
flying_humanoid:
  robot: icub_flyer
  initial_joint_positions_rad: {l_shoulder_roll: 0.4363323129985824, r_shoulder_roll: -0.4363323129985824}
  controller:
    integral_form: "21"
    model_error_factor: 1.1
  reference:
    kind: helix
    radius_m: 2.0
    ramp_s: 10.0
    angular_rate_rad_s: 0.9424777960769379
    climb_m_s: 1.0
  orientation_yaw_offset_deg: 60.0
