# Nava et al. 2016 as the authors' public balancing controller ran it on two feet
# (robotology-legacy/WBI-Toolbox-controllers, controllers/torqueBalancing: the gains of
# app/robots/icubGazeboSim/gains.m, the law of src/balancingController.m, the period of
# initTorqueBalancing.m), on the ground (their Gazebo setup), the paper's CoM sinusoid.
# Their controller computed M from the URDF (no drives); the robot has its drives.
description: "Balancer on two feet on the ground, the authors' configuration (gains.m, 10 ms): CoM sinusoid 5 cm along y at 0.3 Hz, 30 s"
run:
  duration_s: 30.0
  plant: {time_step: 0.001}  # 1 ms, the step of the authors' simulator setup (Config.tStepSim)
balancing:
  variant: stable              # their angular integral is (22): the momentum of q~ at q_j^d
  feet: [left, right]
  setup: contact
  controller_period_s: 0.01    # CONFIG.Ts = 0.01 s (initTorqueBalancing.m)
  drive_inertia: plant         # the robot's drives, not in the controller's model
  pseudo_inverse: moore_penrose
  pseudo_inverse_damping: 0.01 # pinvDamped(Jc M^-1 S, reg.pinvDamp = 0.01)
  joint_torque_limit_N_m: 34.0 # sat.torque = 34 (every joint)
  gains:
    k_i: [50.0, 50.0, 50.0, 10.0, 10.0, 10.0]  # PCOM = 50 (1/s^2); PAngularMomentum = 10
    k_p: [0.0, 0.0, 0.0, 6.324555320336759, 6.324555320336759, 6.324555320336759]  # DCOM = 0; DAngularMomentum = 2 sqrt(10), to double precision
    stable_posture: authors    # (diag(impedances) pinv(N M_j) + reg.impedances) N M_j
    # impedances: torso [10 10 20], arms [10 10 10 8], legs [30 30 30 60 10 10] (N m/rad)
    posture_kp: [10, 10, 20, 10, 10, 10, 8, 10, 10, 10, 8, 30, 30, 30, 60, 10, 10, 30, 30, 30, 60, 10, 10]
    posture_kd: [0.0]          # dampings = 0 * sqrt(impedances), reg.dampings = 0
  contact:
    friction_coefficient: 1.0  # forceFrictionCoefficient (their cone: a 12-sided polygon, numberOfPoints = 4; ours the inscribed pyramid)
    torsional_friction_m: 0.013333  # torsionalFrictionCoefficient = 2/150
    center_of_pressure_box_m: [0.07, 0.03]  # gain.footSize: x in +-0.07, y in +-0.03 m
    min_normal_force_N: 10.0   # fZmin
    regularisation: 1.0e-5     # reg.HessianQP
    qp_fallback: unconstrained # QpBalancing.m: a failed qpOASES solve gives -inv(H) g
  initial_joint_positions_rad: {l_knee: 0.2, l_hip_pitch: -0.1, l_ankle_pitch: -0.1, r_knee: 0.2, r_hip_pitch: -0.1, r_ankle_pitch: -0.1, l_shoulder_roll: 0.3, r_shoulder_roll: -0.3, l_elbow: -0.5, r_elbow: -0.5}
