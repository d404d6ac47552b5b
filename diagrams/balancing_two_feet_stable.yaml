# Nava et al. 2016: balancing on both feet, rigid setup (both soles welded to the world
# with SAP weld constraints), torque-minimising contact wrenches from the QP (16)-(19),
# CoM sinusoid 5 cm along y at 0.3 Hz, q_j^d = q_j(0); the stable law.
# What to expect: the per-period peak of |q_j - q_j^d| is the joints' forced swing under
# the CoM sinusoid, flat under both laws; the classical law's zero dynamics grows beside
# it, at whole periods (the manual's balancing page, "What the runs show"); the kick
# scenarios show the contrast directly.
description: "Balancer on two feet (rigid, QP (16)-(19)), stable law: CoM sinusoid 5 cm along y at 0.3 Hz, 30 s"
run:
  duration_s: 30.0
balancing:
  variant: stable
  feet: [left, right]
  setup: rigid
  initial_joint_positions_rad: {l_knee: 0.2, l_hip_pitch: -0.1, l_ankle_pitch: -0.1, r_knee: 0.2, r_hip_pitch: -0.1, r_ankle_pitch: -0.1, l_shoulder_roll: 0.3, r_shoulder_roll: -0.3, l_elbow: -0.5, r_elbow: -0.5}
