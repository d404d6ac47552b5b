"""Diagram of a balancing scenario (Nava et al. 2016): the robot standing rigidly (its
stance soles welded: the "rigid" setup) or on a ground slab (the "contact" setup; see
``balancing.support``), the ``MomentumBalancer`` at its period with its own model of the
robot, torques through the plant's actuation input, and the CoM reference (the paper's
sinusoid, or an operator's).
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.systems.framework import OutputPort
from pydrake.systems.primitives import ConstantVectorSource

from drake_flight.balancing.config import BalancingSetup
from drake_flight.balancing.contract import contract, paper_controller
from drake_flight.balancing.interactive import operator_controls
from drake_flight.balancing.model import BalancingModel
from drake_flight.balancing.references import SteeredComSinusoid, com_sinusoid
from drake_flight.balancing.support import (
    FloatingStateOfWeldedRobot,
    SoleNormalForces,
    WeldedSoleState,
    add_ground,
    add_sole_box_if_missing,
    exclude_self_collisions,
    sole_frame,
    weld_soles,
)
from drake_flight.balancing.systems import MomentumBalancer
from drake_flight.core.contract import ControllerSetup, connect_present, make_controller
from drake_flight.core.kernels import CompileBeside
from drake_flight.core.scenario import Scenario
from drake_flight.core.simulation import SimulationResult, simulate_scenario
from drake_flight.core.wiring import Wiring
from drake_flight.humanoid.faults import add_base_force
from drake_flight.humanoid.plant import connect_joint_torques, model_actuators, posed_context
from drake_flight.humanoid.sensors import measured_state
from drake_flight.humanoid.signals import humanoid_signals


@dataclass
class BalancingDiagram:
    diagram: Any
    plant: Any
    model_instance: Any
    controller: Any  # the balancer (the paper's MomentumBalancer by default), or None
    robot: Any
    model: BalancingModel  # the robot's floating-base model, for post-processing
    feet: list = field(default_factory=list)  # the stance feet
    joint_position_reference: np.ndarray | None = None  # q_j^d (rad): the standing posture
    loggers: dict = field(default_factory=dict)
    initial_state: np.ndarray | None = None  # the plant's (its model instance's) layout
    meshcat: Any = None  # the Meshcat drawn into, or None
    # the initial state as the controller's floating-base model holds it (the plant's
    # own layout has the joints alone when a sole is welded in the tree)
    model_state: np.ndarray | None = None


def make_balancer(
    setup: BalancingSetup,
    section: Any,
    *,
    variant: str | None = None,
    feet: list[str] | None = None,
    pseudo_inverse: str | None = None,
) -> MomentumBalancer:
    """The ``MomentumBalancer`` of a resolved balancing section on the controller's plant
    (``variant``, ``feet``, ``pseudo_inverse`` replace the section's)."""
    robot = setup.robot
    return MomentumBalancer(
        model=BalancingModel(robot.plant, robot.instance, robot.config),
        gains=setup.gains,
        variant=variant or section.variant,
        feet=feet or section.feet,
        initial_state=setup.standing_state,
        period_s=section.controller_period_s,
        contact=section.contact,
        pseudo_inverse=pseudo_inverse or section.pseudo_inverse,
        pseudo_inverse_damping=section.pseudo_inverse_damping,
        one_foot_wrench=section.one_foot_wrench,
    )


def add_stance(wiring: Wiring, setup: BalancingSetup, section: Any) -> Any:
    """The robot on the plant, standing as ``section.setup`` says (soles welded, or on
    the ground): rigid, the first stance sole is welded into the kinematic tree (the
    joints are then the robot's coordinates, as in Assumption 1) and a second one to an
    anchor by a SAP weld constraint; its actuators limited by ``joint_torque_limit_N_m`` if
    set; finalises the plant. Returns the robot's model instance."""
    robot, plant = setup.robot.config, wiring.plant
    model = setup.robot.add_to(plant, "balancing.robot")
    if section.setup == "rigid":  # the first sole in the tree, a second by a SAP weld
        sole = plant.GetFrameByName(sole_frame(robot, section.feet[0]), model)
        context = posed_context(setup.robot.plant, None, state=setup.standing_state)
        X_W_sole = setup.robot.plant.GetFrameByName(sole.name()).CalcPoseInWorld(context)
        plant.WeldFrames(plant.world_frame(), sole, X_W_sole)
        if len(section.feet) > 1:  # (check_run: a discrete plant)
            weld_soles(
                plant, model, robot, section.feet[1:], setup.robot.plant, setup.standing_state
            )
    else:  # "contact": the feet's collision geometry on a rigid-hydroelastic ground slab
        for name in section.feet:
            add_sole_box_if_missing(plant, model, robot, name)
        add_ground(plant, wiring.scene_graph, model, robot, section)
    if section.joint_torque_limit_N_m > 0:  # the balancer's torques saturate here
        for actuator in model_actuators(plant, model):
            actuator.set_effort_limit(section.joint_torque_limit_N_m)
    plant.Finalize()
    exclude_self_collisions(plant, wiring.scene_graph, model)
    return model


def add_reference(
    wiring: Wiring, section: Any, com0: np.ndarray, operator: Any
) -> tuple[OutputPort, Any]:
    """The CoM reference port (the paper's sinusoid about the initial CoM, or one an
    operator steers) and the operator's block (None without one)."""
    r = section.reference
    if operator is None:
        return wiring.add(
            "com_reference",
            com_sinusoid(
                start=com0,
                amplitude_m=r.amplitude_m,
                frequency_hz=r.frequency_hz,
                axis=r.axis,
                ramp_s=r.ramp_s,
            ),
        ).get_output_port(), None
    block = wiring.add_operator(operator, *operator_controls(section))
    reference = wiring.add(
        "com_reference",
        SteeredComSinusoid(start=com0, axis=r.axis, period_s=section.controller_period_s),
    )
    wiring.connect(block.GetOutputPort("sinusoid"), reference.get_input_port())
    wiring.log(push_force=block.GetOutputPort("push_force"), law=block.GetOutputPort("law"))
    return reference.get_output_port(), block


def add_balancer(
    wiring: Wiring,
    controller: Any,
    model: BalancingModel,
    section: Any,
    state: OutputPort,
    reference: OutputPort,
    operator_block: Any,
) -> OutputPort:
    """The balancer (``balancing.contract``) reading the measured state (noise, dropouts;
    ``model``: the robot's floating-base model) and the reference (and the operator's law
    switch, if it has that input), its optional outputs logged; returns its joint-torque
    port."""
    wiring.add("balancer", controller)
    measured = measured_state(
        wiring.builder, state, model, section.sensor_noise, section.controller_period_s
    )
    sources = {
        "state": wiring.measured(measured, section.controller_period_s),
        "com_reference": reference,
    }
    if operator_block is not None:
        sources["law"] = operator_block.GetOutputPort("law")
    connect_present(wiring.builder, controller, sources, required=("state", "com_reference"))
    optional = ("contact_wrench", *(name for name, _ in MomentumBalancer.OUTPUTS))
    wiring.log(
        **{
            name: controller.GetOutputPort(name)
            for name in optional
            if controller.HasOutputPort(name)
        }
    )
    return controller.GetOutputPort("joint_torque")


def add_floating_state(
    wiring: Wiring, setup: BalancingSetup, section: Any, model: Any, floating_model: BalancingModel
) -> tuple[OutputPort, np.ndarray, CompileBeside]:
    """(the port of the robot's state as the controller's floating-base model holds it,
    the plant's initial state, its kernels compiling beside the build: ``join()`` them
    before a simulation): the plant's own state port on the ground; in the rigid setup (a
    sole welded in the tree: the joints alone) a ``FloatingStateOfWeldedRobot``."""
    plant_state = wiring.plant.get_state_output_port(model)
    if section.setup != "rigid":
        return plant_state, setup.initial_state, CompileBeside([])
    welded = WeldedSoleState(wiring.plant, model, setup.robot.config, floating_model)
    floating = wiring.add("floating_state", FloatingStateOfWeldedRobot(welded))
    wiring.connect(plant_state, floating.get_input_port())
    compiling = CompileBeside(welded.kernel_signatures())
    return floating.get_output_port(), welded.welded_state(setup.initial_state), compiling


def build_balancing_diagram(
    scenario: Scenario,
    *,
    meshcat: Any = None,
    zero_torque: bool = False,
    operator: Any = None,
    controller: Callable[..., Any] | None = None,
) -> BalancingDiagram:
    """Build the diagram of a balancing ``Scenario``.

    ``operator``: ``make_source(controls)`` of ``core.interactive`` (live Meshcat or a
    recorded session): the CoM sinusoid, a push on the base and the law then come from
    the operator's controls (``balancing.interactive``). ``zero_torque``: the balancer's
    torques replaced by a C++ zero source (the benchmark's floor). ``controller``: a
    factory ``f(setup: core.contract.ControllerSetup)`` of a system meeting
    ``balancing.contract`` (default: the scenario's ``controller:`` slot, else the
    paper's ``MomentumBalancer``)."""
    setup, section = scenario.resolve(), scenario.section
    robot = setup.robot.config
    wiring = Wiring(scenario, meshcat=meshcat)
    model = add_stance(wiring, setup, section)
    floating = BalancingModel(setup.robot.plant, setup.robot.instance, robot)
    state, initial_state, compiling = add_floating_state(wiring, setup, section, model, floating)
    initial = {
        "state": setup.standing_state,
        "joint_positions": setup.standing_state[floating.joint_q],
    }
    cs = ControllerSetup(
        scenario,
        setup,
        wiring.plant,
        model,
        section.controller_period_s,
        contract(setup, len(section.feet)),
        initial,
    )
    slot = controller if controller is not None else scenario.controller
    try:
        system = None if zero_torque else make_controller(slot, paper_controller, cs)
    except BaseException:
        compiling.cancel()
        raise
    compiling.join()
    com0 = floating.compute(setup.standing_state, []).com
    reference, operator_block = add_reference(wiring, section, com0, operator)
    push = add_base_force(
        wiring.builder,
        wiring.plant,
        scenario.faults,
        None if operator_block is None else operator_block.GetOutputPort("push_force"),
    )
    if push is not None:
        wiring.log(base_force=push)
    if zero_torque:
        torque = wiring.add(
            "zero_torque", ConstantVectorSource(np.zeros(len(robot.joint_names())))
        ).get_output_port()
    else:
        torque = add_balancer(wiring, system, floating, section, state, reference, operator_block)
        wiring.log(joint_torque=torque)
    connect_joint_torques(wiring.builder, wiring.plant, model, robot, torque)
    wiring.log(state=state, com_reference=reference)
    if section.setup == "contact":  # the simulated normal forces beside the commanded ones
        normal = wiring.add(
            "sole_normal_forces",
            SoleNormalForces(wiring.plant, wiring.scene_graph, model, robot, section.feet),
        )
        wiring.connect(wiring.plant.get_contact_results_output_port(), normal.get_input_port())
        wiring.log(sole_normal_force=normal.get_output_port())
    wiring.frame(com0, 0.8)  # the iCub (~1.1 m tall) about 45 % of the view's height
    diagram, loggers = wiring.build("balancing")
    return BalancingDiagram(
        diagram=diagram,
        plant=wiring.plant,
        model_instance=model,
        controller=system,
        robot=robot,
        model=floating,
        feet=list(section.feet),
        joint_position_reference=initial["joint_positions"],
        loggers=loggers,
        initial_state=initial_state,
        meshcat=meshcat,
        model_state=setup.initial_state,
    )


def sole_motion(model: BalancingModel, states: np.ndarray, feet: list[str]) -> np.ndarray:
    """(N, 2 per foot): each stance sole's distance from its initial position (m) and
    its rotation angle from its initial orientation (rad), per logged plant state."""
    frames = [model.feet[name] for name in feet]
    poses = []
    for x in states:
        model.plant.SetPositionsAndVelocities(model.context, model.model, x)
        poses.append([frame.CalcPoseInWorld(model.context) for frame in frames])
    out = np.zeros((len(states), 2 * len(frames)))
    for i, row in enumerate(poses):
        for k, (X, X0) in enumerate(zip(row, poses[0])):
            out[i, 2 * k] = np.linalg.norm(X.translation() - X0.translation())
            out[i, 2 * k + 1] = (X0.rotation().inverse() @ X.rotation()).ToAngleAxis().angle()
    return out


def balancing_signals(raw: dict, built: BalancingDiagram) -> dict:
    """Adds ``com_position``, ``joint_position``, ``joint_position_reference`` and
    ``sole_motion`` (see ``sole_motion``)."""
    m = built.model
    logs, x = humanoid_signals(raw, m)
    logs["joint_position_reference"] = np.tile(built.joint_position_reference, (len(x), 1))
    logs["sole_motion"] = sole_motion(m, x, built.feet)
    if "joint_error_norm" not in logs:  # a controller without that optional output
        e = logs["joint_position"] - logs["joint_position_reference"]
        logs["joint_error_norm"] = np.linalg.norm(e, axis=1)[:, None]
    return logs


def simulate_balancing(
    *,
    scenario: Scenario,
    duration_s: float | None = None,
    meshcat: Any = None,
    progress: bool = False,
    realtime_rate: float = 0.0,
    operator: Any = None,
    on_built: Callable[[Any], None] | None = None,
    **session: Any,
) -> SimulationResult:
    """Build and simulate a balancing ``Scenario``; returns a ``SimulationResult``
    (``operator`` and ``session``: an interactive run; ``on_built``: see
    ``simulate_scenario``)."""
    built = build_balancing_diagram(scenario, meshcat=meshcat, operator=operator)
    return simulate_scenario(
        built,
        scenario,
        lambda logs: balancing_signals(logs, built),
        monitor_signals=lambda logs: humanoid_signals(logs, built.model)[0],
        duration_s=duration_s,
        progress=progress,
        realtime_rate=realtime_rate,
        on_built=on_built,
        **session,
    )
