"""drake_flight: control papers for flying and balancing robots as Drake systems.

Subpackages, one concern each:

- ``math``: quaternions in the papers' (w, x, y, z) Hamilton convention, SO(3) helpers.
- ``models``: robot descriptions (multirotor rotor geometry -> F, M; SDF generation).
- ``systems``: the LeafSystems (controllers, actuator and sensor models).
- ``scenarios``: typed YAML scenario configs, diagram builders, ``simulate``/``run``.
- ``analysis``: logs, figures, metrics, linearisation.
- ``cli``: the ``drake-flight`` command line.
"""

__version__ = "0.1.0"
