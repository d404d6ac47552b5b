# iRonCub-Mk1 (real jets: arms 100 N, chest 220 N, thrust along -z) hovering, climbing
# 0.5 m/s for 3 s, then translating 0.5 m/s along x. The URDF is not shipped: run with
#   --set flying_humanoid.robot_model_file=/path/to/iRonCub-Mk1.urdf
description: "iRonCub-Mk1 (needs --set flying_humanoid.robot_model_file=...): climb 0.5 m/s for 3 s, then 0.5 m/s along x, 8 s"
run:
  duration_s: 8.0
flying_humanoid:
  robot: ironcub_mk1
  initial_posture: hover  # nearest posture where the jets balance the weight
  controller:
    gains: {posture: [1.0]}
  reference:
    kind: velocity_steps
    velocities_m_s: [[0.0, 0.0, 0.5], [0.5, 0.0, 0.0]]
    switch_times_s: [3.0]
