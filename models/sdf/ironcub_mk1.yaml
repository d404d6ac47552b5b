# Robot description for the public iRonCub-Mk1 URDF (ami-iit/ironcub-mk1-software,
# BSD-3-Clause), which is not shipped here: point model_file at your copy, e.g.
#   --set flying_humanoid.robot_model_file=/path/to/iRonCub-Mk1.urdf
# Jets as in upstream conf/jets.ini: thrust at the frame origin along -z, 100/100/220/220 N
# (also the Mk1 gainsAndParameters.m's maxJetsInt; the 160 N arm jets elsewhere in the
# authors' code are iRonCub-Mk1_1's).
# Neck joints are not in a group: they are locked.
model_file: iRonCub-Mk1.urdf
base_link: base_link
thrusters:
  - {frame: l_arm_jet_turbine, axis: [0.0, 0.0, -1.0], max_thrust_N: 100.0, min_thrust_N: 0.0}
  - {frame: r_arm_jet_turbine, axis: [0.0, 0.0, -1.0], max_thrust_N: 100.0, min_thrust_N: 0.0}
  - {frame: chest_l_jet_turbine, axis: [0.0, 0.0, -1.0], max_thrust_N: 220.0, min_thrust_N: 0.0}
  - {frame: chest_r_jet_turbine, axis: [0.0, 0.0, -1.0], max_thrust_N: 220.0, min_thrust_N: 0.0}
joint_groups:
  - {name: torso, joints: [torso_pitch, torso_roll, torso_yaw]}
  - {name: left_arm, joints: [l_shoulder_pitch, l_shoulder_roll, l_shoulder_yaw, l_elbow]}
  - {name: right_arm, joints: [r_shoulder_pitch, r_shoulder_roll, r_shoulder_yaw, r_elbow]}
  - {name: left_leg, joints: [l_hip_pitch, l_hip_roll, l_hip_yaw, l_knee, l_ankle_pitch, l_ankle_roll]}
  - {name: right_leg, joints: [r_hip_pitch, r_hip_roll, r_hip_yaw, r_knee, r_ankle_pitch, r_ankle_roll]}
