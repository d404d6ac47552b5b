"""Nava, Romano, Nori, Pucci 2016: momentum-based balancing with stable zero dynamics.

- ``model``: M, h = C nu + G, Lemma 1, the sole Jacobians and J_dot nu in the paper's
  coordinates (the Drake calls).
- ``law``: the classical law (15) and Lemma 2, one foot (13)-(15) and two feet QP
  (16)-(19), in numpy; ``kernels``: the same compiled; ``systems``: the
  ``MomentumBalancer``; ``references``: the CoM sinusoid.
- ``config``: the ``balancing:`` scenario section and its resolution; ``support``: the
  rigid and ground-contact stances; ``diagram``: the builder and simulate;
  ``stability``: the linearisation (30) and the forced response; ``report``: metrics and
  figures; ``robustness``: the largest push; ``interactive``: Meshcat controls.
"""

from drake_flight.balancing import config, contract, diagram, report
from drake_flight.core.registry import Paper
from drake_flight.humanoid.faults import PUSH

PAPER = Paper(
    key="balancing",
    title="Nava et al. 2016 -- momentum-based balancing with stable zero dynamics",
    schema=config.BalancingScenario,
    resolve=config.resolve_balancing,
    build=diagram.build_balancing_diagram,
    simulate=diagram.simulate_balancing,
    report=report.report,
    analyses=report.analyses,
    default_run=config.default_run,
    check_run=config.check_run,
    random_sources=config.draws_random_numbers,
    live_panels=report.LIVE_PANELS,
    signal_columns=report.signal_columns,
    tracking=report.tracking,
    key_results=("joint_error_norm_max_rad", "com_error_rms_m"),
    fault_kinds={"push": PUSH},
    path_fields=("robot", "robot_model_file"),
    contract=lambda scenario: contract.contract(scenario.resolve(), len(scenario.section.feet)),
)
