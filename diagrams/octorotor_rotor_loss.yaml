# Fault injection (not in the paper): the tilted octorotor hovering at (0, 0, 1) m with
# every non-ideality on loses rotor 1 at t = 5 s; the controller is told
# (controller_knows) and allocates over the remaining seven rotors, for which Assumption 1
# still holds. Without being told it drifts metres away (see README, robustness).
description: "Tilted octorotor, 15 s: hover, rotor 1 lost at 5 s, fault-aware allocation over the other seven"
run:
  duration_s: 15.0
multirotor:
  vehicle: tilted_octorotor
  ground: false
  initial_position_m: [0.0, 0.0, 1.0]
  controller:
    initial_force_fraction: 1.0
  phases:
    - start_s: 0.0
      reference_position_m: [0.0, 0.0, 1.0]
      zero_moment_direction: [0.0, 0.0, 1.0]
faults:
  - {time_s: 5.0, kind: rotor_off, target: 1, controller_knows: true}
