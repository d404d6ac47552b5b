"""Michieletto, Cenedese, Zaccarian, Franchi 2020: zero-moment-direction control of
multirotors with generically tilted propellers.

- ``vehicle``: rotor geometry -> F, M (eqs. 9-11), Assumption 1, zero-moment directions;
  ``sdf``: the vehicle's SDF, generated from its YAML (or a URDF/SDF plus a rotor YAML).
- ``law``: the control law (22)-(38) in numpy; ``kernels``: the same compiled, one call
  per tick; ``systems``: ``ZeroMomentController`` (discrete) and
  ``ContinuousZeroMomentController``.
- ``rotor_drive``: ESC quantisation, motor, rotor noise and faults; ``references``: the
  phases' reference sources.
- ``config``: the ``multirotor:`` scenario section and its resolution; ``diagram``: the
  builder and simulate; ``grid``: the Fig. 5 grid of runs; ``report``: metrics, Figs. 4-5;
  ``stability``: the hover linearisation (Theorem 1); ``interactive``: Meshcat controls.
"""

from drake_flight.core.registry import Paper
from drake_flight.multirotor import config, contract, diagram, grid, report, rotor_drive

PAPER = Paper(
    key="multirotor",
    title="Michieletto et al. 2020 -- zero-moment-direction control of tilted multirotors",
    schema=config.MultirotorScenario,
    resolve=config.resolve_multirotor,
    build=diagram.build_multirotor_diagram,
    simulate=diagram.simulate_multirotor,
    report=report.report,
    default_run=config.default_run,
    check_run=config.check_run,
    write_run=grid.write_run,
    live_panels=report.LIVE_PANELS,
    signal_columns=report.signal_columns,
    tracking=report.tracking,
    key_results=("final_position_error_m",),
    random_sources=config.draws_random_numbers,
    fault_kinds=rotor_drive.ROTOR_FAULTS,
    fault_targets=config.fault_targets,
    path_fields=("vehicle",),
    contract=lambda scenario: contract.contract(scenario.resolve()),
)
