# Nava et al. 2016 as the authors' public balancing controller ran it on one foot
# (robotology-legacy/WBI-Toolbox-controllers, controllers/torqueBalancing: the one-foot
# gains of app/robots/icubGazeboSim/gains.m, the law of src/balancingController.m, the
# period of initTorqueBalancing.m), on the left foot (rigid: the paper's one-foot setup),
# the paper's CoM sinusoid. Their controller computed M from the URDF (no drives); the
# robot has its drives.
description: "Balancer on one foot (rigid), the authors' configuration (gains.m, 10 ms): CoM sinusoid 5 cm along y at 0.3 Hz, 30 s"
run:
  duration_s: 30.0
  plant: {time_step: 0.001}  # 1 ms, the step of the authors' simulator setup (Config.tStepSim)
balancing:
  variant: stable
  feet: [left]
  setup: rigid
  controller_period_s: 0.01    # CONFIG.Ts = 0.01 s
  drive_inertia: plant
  pseudo_inverse: moore_penrose
  pseudo_inverse_damping: 0.01 # reg.pinvDamp
  joint_torque_limit_N_m: 34.0 # sat.torque
  gains:
    k_i: [50.0, 100.0, 50.0, 1.0, 1.0, 1.0]  # PCOM = [50 100 50]; PAngularMomentum = 1
    k_p: [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]      # DCOM = 0; DAngularMomentum = 1
    stable_posture: authors
    # impedances x scalingImp 1.5: torso [20 20 30], arms [15 15 15 8], left (stance) leg
    # [30 30 30 120 10 10], right leg [30 30 30 60 10 10]
    posture_kp: [30, 30, 45, 22.5, 22.5, 22.5, 12, 22.5, 22.5, 22.5, 12, 45, 45, 45, 180, 15, 15, 45, 45, 45, 90, 15, 15]
    posture_kd: [0.0]
  initial_joint_positions_rad: {l_knee: 0.2, l_hip_pitch: -0.1, l_ankle_pitch: -0.1, r_hip_pitch: -0.3, r_knee: 0.4, l_shoulder_roll: 0.3, r_shoulder_roll: -0.3, l_elbow: -0.5, r_elbow: -0.5}
