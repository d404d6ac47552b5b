# Robot description for the public iCubGenova04 URDF (robotology/icub-models, CC BY-SA
# 4.0), not shipped here: point model_file at your copy (e.g. --set ...robot_model_file=).
# The 23 joints of Nava et al. 2016 (torso 3, arms 4, legs 6); neck, wrists and the other
# joints are locked.
model_file: iCubGenova04.urdf
base_link: root_link
feet:
  - {name: left, frame: l_sole, length_m: 0.16, width_m: 0.072}
  - {name: right, frame: r_sole, length_m: 0.16, width_m: 0.072}
joint_groups:
  - {name: torso, joints: [torso_pitch, torso_roll, torso_yaw]}
  - {name: left_arm, joints: [l_shoulder_pitch, l_shoulder_roll, l_shoulder_yaw, l_elbow]}
  - {name: right_arm, joints: [r_shoulder_pitch, r_shoulder_roll, r_shoulder_yaw, r_elbow]}
  - {name: left_leg, joints: [l_hip_pitch, l_hip_roll, l_hip_yaw, l_knee, l_ankle_pitch, l_ankle_roll]}
  - {name: right_leg, joints: [r_hip_pitch, r_hip_roll, r_hip_yaw, r_knee, r_ankle_pitch, r_ankle_roll]}
# postural gains of the Nava balancer (ours, as the shipped icub_balancer's)
balancing_posture_kp: [10.0]
balancing_posture_kd: [6.3]
