"""The diagram wiring every paper's builder shares: the plant from the run block, the
signals to log, an operator's controls, the scenario's fault activity and sensor dropouts,
and at the end Drake's loggers and Meshcat visualisation.

A builder makes a ``Wiring`` for its scenario, adds its own blocks to ``wiring.builder``
(small ``add_*`` steps), names what it wants logged with ``log`` and finishes with
``build``; the simulation runner (``core.simulation``) takes the result.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import (
    Diagram,
    DiagramBuilder,
    EventStatus,
    InputPort,
    LeafSystem,
    OutputPort,
)

from drake_flight.core.faults import FaultActivity, with_dropout
from drake_flight.core.interactive import OperatorInputs
from drake_flight.core.scenario import RunConfig, Scenario


def add_logs_and_visualization(
    builder: DiagramBuilder, ports: dict, run: RunConfig, *, meshcat: Any = None
) -> dict:
    """A named ``LogVectorOutput`` per port ({name: port}) at ``run.log_period_s`` and,
    with a ``meshcat``, Drake's visualisation per ``run.visualization``
    (``ApplyVisualizationConfig``; no LCM traffic); returns {name: VectorLogSink}.

    The diagram needs the plant and scene graph named "plant" and "scene_graph" (as
    ``AddMultibodyPlant`` names them) and finalised."""
    from pydrake.systems.lcm import ApplyLcmBusConfig
    from pydrake.systems.primitives import LogVectorOutput
    from pydrake.visualization import ApplyVisualizationConfig

    loggers = {}
    for name, port in ports.items():
        loggers[name] = LogVectorOutput(port, builder, run.log_period_s)
        loggers[name].set_name(f"log_{name}")
    if meshcat is not None:
        no_lcm = ApplyLcmBusConfig({"default": None}, builder)  # a bus that sends nothing
        ApplyVisualizationConfig(run.visualization, builder, lcm_buses=no_lcm, meshcat=meshcat)
    return loggers


class MeshcatFollow(LeafSystem):
    """A follow camera for a robot that travels: at every visualisation frame (live and
    in the recording) Meshcat's scene (``/drake``, the grid and the axes) is shifted back
    by the body's displacement from ``start_m`` (its position at the start, world, m), so
    the camera framed at the start keeps the robot in view. Input ``body_poses`` (the
    plant's). Published every ``period_s``, at initialisation and on a forced publish (a
    replay rebuilt from a log)."""

    PATHS = ("/drake", "/Grid", "/Axes")

    def __init__(self, meshcat: Any, body_index: int, start_m: Any, period_s: float) -> None:
        super().__init__()
        import numpy as np

        self._meshcat, self._body = meshcat, int(body_index)
        self._start = np.array(start_m, float)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._shift)
        self.DeclareInitializationPublishEvent(self._shift)
        self.DeclareForcedPublishEvent(self._shift)

    def _shift(self, context: Any) -> EventStatus:
        p = self._poses.Eval(context)[self._body].translation()
        shift = RigidTransform(self._start - p)
        for path in self.PATHS:
            self._meshcat.SetTransform(path, shift, context.get_time())
        return EventStatus.Succeeded()


class Wiring:
    """A scenario's ``DiagramBuilder`` with its ``MultibodyPlant`` (``run.plant``: Drake's
    ``MultibodyPlantConfig``), the ports to log and the shared blocks.

    ``scenario``: a ``core.scenario.Scenario`` (its run block and faults are used);
    ``meshcat``: the Meshcat to draw into, or None."""

    def __init__(self, scenario: Scenario, *, meshcat: Any = None) -> None:
        from drake_flight.core.kernels import announce_compiling

        announce_compiling((scenario.paper,))  # a paper's first build compiles its kernels
        self.run, self.faults, self.meshcat = scenario.run, scenario.faults, meshcat
        self.builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlant(self.run.plant, self.builder)
        self.logged: dict[str, OutputPort] = {}

    def add(self, name: str, system: Any) -> Any:
        """``system`` added to the diagram under ``name``."""
        return self.builder.AddNamedSystem(name, system)

    def connect(self, source: OutputPort, destination: InputPort) -> None:
        self.builder.Connect(source, destination)

    def log(self, **ports: OutputPort) -> None:
        """Log each port under its name (sampled at ``run.log_period_s``)."""
        self.logged.update(ports)

    def add_operator(self, operator: Callable, controls: Sequence, outputs: dict) -> OperatorInputs:
        """An operator's controls (``core.interactive``): ``operator(controls)`` is the
        source (live Meshcat or a recorded session), ``outputs`` the ports derived from
        them; the controls are logged as ``operator_controls``."""
        block = self.add(
            "operator",
            OperatorInputs(controls=controls, source=operator(controls), outputs=outputs),
        )
        self.log(operator_controls=block.GetOutputPort("controls"))
        return block

    def measured(self, port: OutputPort, period_s: float) -> OutputPort:
        """What a controller reads of ``port``: behind a ``SensorDropout`` when the
        scenario has dropout faults (sampled every ``period_s``)."""
        return with_dropout(self.builder, port, self.faults, period_s)

    def frame(
        self,
        target_m: Any,
        size_m: float,
        follow: Any = None,
        view_from: Sequence[float] = (1.3, -1.1, 0.55),
    ) -> None:
        """Point Meshcat's camera (live and the replay's start) at ``target_m`` (world,
        m), from ``size_m`` × ``view_from`` away (by default ahead and to the side, a
        little above), so a robot of ``size_m`` fills much of the view. ``follow``: a
        plant body, starting at ``target_m``, whose travel the view follows
        (``MeshcatFollow``), for a robot that flies away from its start."""
        if self.meshcat is None:
            return
        import numpy as np

        target = np.asarray(target_m, float)
        offset = size_m * np.asarray(view_from, float)
        self.meshcat.SetCameraPose(target + offset, target)
        if follow is not None:
            period_s = self.run.visualization.publish_period
            follower = MeshcatFollow(self.meshcat, follow.index(), target, period_s)
            camera = self.add("follow_camera", follower)
            self.connect(self.plant.get_body_poses_output_port(), camera.get_input_port())

    def build(self, name: str) -> tuple[Diagram, dict]:
        """(diagram, loggers): the logged ports' sinks and Meshcat added, the diagram
        built and named; call once the plant is finalised and wired."""
        if self.faults:
            self.log(fault_active=self.add("faults", FaultActivity(self.faults)).get_output_port())
        self.log(plant_state=self.plant.get_state_output_port())  # a replay from the log
        loggers = add_logs_and_visualization(
            self.builder, self.logged, self.run, meshcat=self.meshcat
        )
        diagram = self.builder.Build()
        diagram.set_name(name)
        return diagram, loggers
