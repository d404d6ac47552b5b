# Robot description for the public iCubGazeboV2_5 URDF (robotology/icub-models, CC BY-SA
# 4.0), not shipped here: point model_file at your copy (e.g. --set ...robot_model_file=).
# It is the model the paper's Gazebo runs used (Figs. 3 and 5): the iCub 2.5's links
# with every joint's viscous damping 1.0 N m s/rad and 18 small links' inertias raised to
# 0.01 kg m^2 for Gazebo's fixed-step integration; its soles are 0.16 x 0.072 m boxes.
# The 23 joints of Nava et al. 2016 (torso 3, arms 4, legs 6), in the authors' order
# (WBI-Toolbox-controllers, torqueBalancing gains.m: WBT_wbiList); neck, wrists and the
# other joints are locked.
model_file: iCubGazeboV2_5.urdf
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
# Effort limits: the URDF's for the legs; its torso and arm values are placeholders,
# replaced by 34 N m, the authors' torque saturation (gains.m: sat.torque).
effort_limits_N_m: {torso_pitch: 34, torso_roll: 34, torso_yaw: 34,
                    l_shoulder_pitch: 34, l_shoulder_roll: 34, l_shoulder_yaw: 34, l_elbow: 34,
                    r_shoulder_pitch: 34, r_shoulder_roll: 34, r_shoulder_yaw: 34, r_elbow: 34}
# No drives: Gazebo simulated the links alone (no rotor inertia); the URDF's joint
# damping is the model file's own (Drake reads <dynamics damping>).
# postural gains of the Nava balancer (ours, as the shipped icub_balancer's)
balancing_posture_kp: [10.0]
balancing_posture_kd: [6.3]
