"""A fourth "paper" for the registry test: a point mass on a line under a PD LeafSystem.

It is what adding a paper takes: a section schema, a builder, simulate, report and one
``Paper`` (``PAPER``), registered here through ``DRAKE_FLIGHT_PAPERS=toy_paper``. The
closed loop m x_dd = -k_p (x - x_r) - k_d x_dot converges to the reference.
"""

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from drake_flight.core.errors import ConfigError
from drake_flight.core.folders import write_file
from drake_flight.core.registry import Paper
from drake_flight.core.scenario import RunConfig
from drake_flight.core.simulation import run_simulator
from drake_flight.core.wiring import add_logs_and_visualization


@dataclass
class PointMassScenario:
    mass_kg: float = 1.0
    k_p: float = 4.0  # N/m
    k_d: float = 4.0  # N s/m
    reference_m: float = 1.0


def resolve(section, prefix):
    """Checks the section; the toy paper loads nothing (None)."""
    for name in ("mass_kg", "k_p", "k_d"):
        if not getattr(section, name) > 0:
            raise ConfigError(f"{prefix}.{name}", "a positive number", getattr(section, name))


class PD(LeafSystem):
    """Input ``state`` (x, x_dot), output ``force`` (N): -k_p (x - x_r) - k_d x_dot."""

    def __init__(self, k_p, k_d, x_r):
        super().__init__()
        self._state = self.DeclareVectorInputPort("state", 2)
        self.DeclareVectorOutputPort(
            "force",
            1,
            lambda c, out: out.SetFromVector(
                [-k_p * (self._state.Eval(c)[0] - x_r) - k_d * self._state.Eval(c)[1]]
            ),
        )


def build(scenario, *, meshcat=None):
    s = scenario.section
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(scenario.run.plant, builder)
    body = plant.AddRigidBody("mass", SpatialInertia.SolidSphereWithMass(s.mass_kg, 0.05))
    joint = plant.AddJoint(PrismaticJoint("x", plant.world_frame(), body.body_frame(), [1.0, 0, 0]))
    plant.AddJointActuator("x_actuator", joint)
    plant.Finalize()
    pd = builder.AddNamedSystem("pd", PD(s.k_p, s.k_d, s.reference_m))
    builder.Connect(plant.get_state_output_port(), pd.get_input_port())
    builder.Connect(pd.get_output_port(), plant.get_actuation_input_port())
    loggers = add_logs_and_visualization(
        builder, {"state": plant.get_state_output_port()}, scenario.run, meshcat=meshcat
    )
    return SimpleNamespace(diagram=builder.Build(), loggers=loggers, meshcat=meshcat)


def simulate(*, scenario, duration_s=None, meshcat=None, progress=False, realtime_rate=0.0):
    built = build(scenario, meshcat=meshcat)
    result = run_simulator(
        diagram=built.diagram,
        loggers=built.loggers,
        set_initial_conditions=lambda c: None,
        duration_s=duration_s or scenario.run.duration_s,
        meshcat=meshcat,
        frame_period_s=scenario.run.visualization.publish_period,
        realtime_rate=realtime_rate,
    )
    result.built = built
    return result


def report(result, scenario, out_dir, figures=True):
    x = result.logs["state"][:, 0]
    if figures:
        write_file(Path(out_dir, "toy.txt"), f"final position {x[-1]:.6f} m\n")
    return {"final_error_m": float(abs(x[-1] - scenario.section.reference_m))}


PAPER = Paper(
    key="point_mass",
    title="A point mass under PD (registry test)",
    schema=PointMassScenario,
    resolve=resolve,
    build=build,
    simulate=simulate,
    report=report,
    default_run=lambda: RunConfig(duration_s=8.0),
    random_sources=lambda scenario: False,
)
