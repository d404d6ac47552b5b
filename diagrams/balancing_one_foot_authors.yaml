# Nava et al. 2016 as the authors' public balancing controller ran it on one foot
# (robotology-legacy/WBI-Toolbox-controllers, controllers/torqueBalancing: the one-foot
# gains of app/robots/icubGazeboSim/gains.m, the law of src/balancingController.m and
# its QP (src/QpBalancing.m), the period of initTorqueBalancing.m, the left-foot posture
# of app/robots/icubGazeboSim/initStateMachine.m), on the left foot (rigid: the paper's
# one-foot setup), the paper's CoM sinusoid. Their controller computed M from the URDF
# (no drives); the robot has its drives.
description: "Balancer on one foot (rigid), the authors' configuration (gains.m, 10 ms, their QP and posture): CoM sinusoid 5 cm along y at 0.3 Hz, 30 s"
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
  one_foot_wrench: qp          # HessianMatrixQP1Foot = A'A + reg.HessianQP 1, under the sole's limits
  gains:
    k_i: [50.0, 100.0, 50.0, 1.0, 1.0, 1.0]  # PCOM = [50 100 50]; PAngularMomentum = 1
    k_p: [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]      # DCOM = 0; DAngularMomentum = 1
    stable_posture: authors
    # impedances x scalingImp 1.5: torso [20 20 30], arms [15 15 15 8], left (stance) leg
    # [30 30 30 120 10 10], right leg [30 30 30 60 10 10]
    posture_kp: [30, 30, 45, 22.5, 22.5, 22.5, 12, 22.5, 22.5, 22.5, 12, 45, 45, 45, 180, 15, 15, 45, 45, 45, 90, 15, 15]
    posture_kd: [0.0]          # dampings = 0 * sqrt(impedances), reg.dampings = 0
  contact:
    friction_coefficient: 1.0  # forceFrictionCoefficient (their cone: a 12-sided polygon, numberOfPoints = 4; ours the inscribed pyramid)
    torsional_friction_m: 0.013333  # torsionalFrictionCoefficient = 2/150
    center_of_pressure_box_m: [0.07, 0.03]  # gain.footSize: x in +-0.07, y in +-0.03 m
    min_normal_force_N: 10.0   # fZmin
    regularisation: 1.0e-5     # reg.HessianQP
    qp_fallback: unconstrained # QpBalancing.m: a failed qpOASES solve gives -inv(H) g
  # initStateMachine.m, state 3 (LEFT FOOT BALANCING): the CoM over the left sole (1.3 mm
  # from it here), the right sole 5 mm up; in this model's signs (the joints whose axis is
  # opposite to the iCub's negated: a test checks them against the iCub URDFs)
  initial_joint_positions_rad: {torso_pitch: 0.0864, torso_roll: -0.0258, torso_yaw: -0.0152, l_shoulder_pitch: 0.1253, l_shoulder_roll: 0.8135, l_shoulder_yaw: -0.3051, l_elbow: -0.7928, r_shoulder_pitch: 0.0563, r_shoulder_roll: -0.6789, r_shoulder_yaw: 0.334, r_elbow: -0.6214, l_hip_pitch: 0.0015, l_hip_roll: -0.1109, l_hip_yaw: -0.0001, l_knee: -0.0003, l_ankle_pitch: 0.016, l_ankle_roll: 0.163, r_hip_pitch: -0.0005, r_hip_roll: -0.0793, r_hip_yaw: 0.0014, r_knee: 0.0051, r_ankle_pitch: 0.0073, r_ankle_roll: 0.1151}
