"""drake_flight: control papers for flying and balancing robots as Drake systems.

One package per paper on a shared core (imports point one way: paper -> humanoid -> core):

- ``core``: errors, maths, state conversions, the scenario schema, the paper registry,
  the simulation runner, run, sweep, logs, metrics, linearisation.
- ``humanoid``: robot YAML, plant set-up, centroidal quantities (both humanoid papers).
- ``multirotor``: Michieletto et al. 2020, zero-moment-direction control.
- ``flying_humanoid``: Pucci et al. 2017, momentum control of a jet-powered humanoid.
- ``balancing``: Nava et al. 2016, momentum-based balancing with stable zero dynamics.
- ``cli``: the ``drake-flight`` command line.
"""

__version__ = "0.1.0"
