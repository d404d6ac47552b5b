"""Pucci, Traversaro, Nori 2017: momentum control of an underactuated flying humanoid.

- ``model``: J_h, A(q), Lambda, M, b, f of the jet-powered humanoid (the Drake calls);
  the hover posture.
- ``law``: the controller (14), (18)-(23) and the torque loop (24)-(25) in numpy;
  ``kernels``: the same compiled (the model's algebra, the tick, the torque loop).
- ``systems``: ``ThrustRateIntegrator``, ``MomentumFlightController`` (QP (23), OSQP),
  ``ModelQuantities`` (the model evaluation both share), ``JointVelocityTorqueLoop``,
  ``JetFaults``; ``references``: the CoM reference (26)-(28) and R_d.
- ``config``: the ``flying_humanoid:`` scenario section and its resolution; ``diagram``:
  the builder and simulate; ``report``: metrics and Figs. 2-5; ``interactive``: Meshcat
  controls.
"""

from drake_flight.core.registry import Paper
from drake_flight.flying_humanoid import config, contract, diagram, report, systems
from drake_flight.humanoid.faults import PUSH

PAPER = Paper(
    key="flying_humanoid",
    title="Pucci et al. 2017 -- momentum control of a jet-powered flying humanoid",
    schema=config.FlyingHumanoidScenario,
    resolve=config.resolve_flying_humanoid,
    build=diagram.build_flying_humanoid_diagram,
    simulate=diagram.simulate_flying_humanoid,
    report=report.report,
    default_run=config.default_run,
    check_run=config.check_run,
    random_sources=config.draws_random_numbers,
    live_panels=report.LIVE_PANELS,
    signal_columns=report.signal_columns,
    tracking=report.tracking,
    key_results=("final_com_error_m", "max_com_error_after_5s_m"),
    fault_kinds={**systems.JET_FAULTS, "push": PUSH},
    fault_targets=config.fault_targets,
    path_fields=("robot", "robot_model_file"),
    contract=lambda scenario: contract.contract(scenario.resolve()),
)
