# Fault injection (not in the paper): the tilted hexarotor hovering at (0, 0, 1) m loses
# rotor 2 at t = 5 s and its controller is told. The paper's hexarotor has a unique
# zero-moment allocation: without rotor 2 Assumption 1 fails, and the run stops there
# with that cause (status failed) instead of flying on with an allocation it cannot have.
description: "Tilted hexarotor, 10 s: hover, rotor 2 lost at 5 s -- Assumption 1 fails for the other five and the run reports it"
run:
  duration_s: 10.0
multirotor:
  vehicle: tilted_hexarotor
  ground: false
  initial_position_m: [0.0, 0.0, 1.0]
  controller:
    initial_force_fraction: 1.0
  phases:
    - start_s: 0.0
      reference_position_m: [0.0, 0.0, 1.0]
      zero_moment_direction: [0.0, 0.0, 1.0]
faults:
  - {time_s: 5.0, kind: rotor_off, target: 2, controller_knows: true}
