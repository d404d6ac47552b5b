"""Michieletto, Cenedese, Zaccarian, Franchi 2020: zero-moment-direction control of
multirotors with generically tilted propellers.

- ``vehicle``: rotor geometry -> F, M (eqs. 9-11), Assumption 1, zero-moment directions.
- ``sdf``: the vehicle's SDF, generated from its YAML (or a URDF/SDF plus a rotor YAML).
- ``controller``: ``ZeroMomentLaw`` and the ``ZeroMomentController`` LeafSystem.
- ``rotor_drive``: ESC quantisation, motor, rotor noise.
- ``config``: the ``multirotor:`` scenario section; ``diagram``: builder and simulate;
  ``report``: metrics, Figs. 4-5; ``stability``: the hover linearisation (Theorem 1).
"""

from drake_flight.core.registry import Paper
from drake_flight.multirotor import config, diagram, report, rotor_drive

PAPER = Paper(
    key="multirotor",
    title="Michieletto et al. 2020 -- zero-moment-direction control of tilted multirotors",
    schema=config.MultirotorScenario, validate=config.validate_multirotor,
    build=diagram.build_multirotor_diagram, simulate=diagram.simulate_multirotor,
    report=report.report, default_run=config.default_run, write_run=report.write_run,
    live_panels=report.LIVE_PANELS, tracking=report.tracking,
    random_sources=config.draws_random_numbers, fault_kinds=rotor_drive.ROTOR_FAULTS,
    fault_targets=config.fault_targets)
