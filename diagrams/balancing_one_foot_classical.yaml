# Nava et al. 2016: balancing on the left foot, rigid setup (the left sole welded to the
# world), CoM reference 0.05 m sinusoid along y at 0.3 Hz, q_j^d = q_j(0); the classical law.
# What to expect: the per-period peak of |q_j - q_j^d| is the joints' forced swing under
# the CoM sinusoid, flat under both laws; the classical law's zero dynamics grows beside
# it, at whole periods (the manual's balancing page, "What the runs show"); the kick
# scenarios show the contrast directly.
description: "Balancer on one foot (rigid), classical law: CoM sinusoid 5 cm along y at 0.3 Hz, 30 s"
run:
  duration_s: 30.0
balancing:
  variant: classical
  # (15c) as printed: plain postural gains K_p^j = 10 N m/rad and K_d^j = 6.3 N m s/rad
  # (the robot YAML's), the paper's Moore-Penrose Lambda^+ (the default), on the robot
  # with its drives' reflected inertia (drive_inertia: both, the default)
  feet: [left]
  setup: rigid
  initial_joint_positions_rad: {l_knee: 0.2, l_hip_pitch: -0.1, l_ankle_pitch: -0.1, r_hip_pitch: -0.3, r_knee: 0.4, l_shoulder_roll: 0.3, r_shoulder_roll: -0.3, l_elbow: -0.5, r_elbow: -0.5}
