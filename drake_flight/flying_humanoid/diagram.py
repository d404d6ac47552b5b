"""Diagram of a flying-humanoid scenario (Pucci et al. 2017, Sec. IV).

ComReference -> MomentumFlightController (100 Hz, QP (23)) -> u1 -> ThrustRateIntegrator
  -> T -> [jet faults] -> Propeller (one per jet, thrust along the jet axis) -> plant
           u2* -> JointVelocityTorqueLoop (1 kHz) -> tau -> the plant's actuation
The controller and the torque loop read the evaluations of the controller's own copy of
the robot model from ``ModelQuantities`` (one per state, shared whenever both tick; each
scales it by ``model_error_factor``); the simulated robot is exact.
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.multibody.plant import Propeller, PropellerInfo
from pydrake.systems.framework import OutputPort
from pydrake.systems.primitives import ConstantVectorSource
from scipy.optimize import lsq_linear

from drake_flight.core.constants import GRAVITY
from drake_flight.core.contract import ControllerSetup, connect_present, make_controller
from drake_flight.core.errors import ConfigError
from drake_flight.core.faults import of_kind
from drake_flight.core.scenario import Scenario
from drake_flight.core.simulation import SimulationResult, simulate_scenario
from drake_flight.core.wiring import Wiring
from drake_flight.flying_humanoid.contract import contract, paper_controller
from drake_flight.flying_humanoid.interactive import operator_controls
from drake_flight.flying_humanoid.model import (
    FlyingHumanoidModel,
    HumanoidQuantities,
    hover_posture,
)
from drake_flight.flying_humanoid.references import (
    ComReference,
    VelocityComReference,
    yawed_orientation,
)
from drake_flight.flying_humanoid.systems import (
    JET_FAULTS,
    JetFaults,
    JointVelocityTorqueLoop,
    ModelQuantities,
    MomentumFlightController,
    ThrustRateIntegrator,
    compile_flight_kernels,
)
from drake_flight.humanoid.faults import add_base_force
from drake_flight.humanoid.plant import (
    connect_joint_torques,
    posed_context,
    thruster_frame_pose,
)
from drake_flight.humanoid.robot import RobotConfig
from drake_flight.humanoid.sensors import measured_state
from drake_flight.humanoid.signals import humanoid_signals


@dataclass
class FlyingHumanoidDiagram:
    diagram: Any
    plant: Any
    model_instance: Any
    controller: Any  # the flight controller (the paper's MomentumFlightController by default)
    torque_loop: JointVelocityTorqueLoop
    integrator: ThrustRateIntegrator
    robot: Any
    model: FlyingHumanoidModel  # of the simulated plant (for post-processing)
    loggers: dict = field(default_factory=dict)
    initial_state: np.ndarray | None = None
    initial_thrust: np.ndarray | None = None
    orientation_reference: np.ndarray | None = None  # R_d as a quaternion (w, x, y, z)
    meshcat: Any = None  # the Meshcat drawn into, or None


def hover_thrust(quantities: Any, robot: RobotConfig) -> np.ndarray:
    """T within limits minimising |A T - m g e3| (the static hover of (9))."""
    lo = [t.min_thrust_N for t in robot.thrusters]
    hi = [t.max_thrust_N for t in robot.thrusters]
    target = np.array([0, 0, quantities.mass * GRAVITY, 0, 0, 0])
    return lsq_linear(quantities.A, target, bounds=(lo, hi)).x


def initial_conditions(
    model: FlyingHumanoidModel, section: Any, robot: RobotConfig
) -> tuple[np.ndarray, np.ndarray, HumanoidQuantities]:
    """(x(0), T(0), the model's quantities there): the base at the origin at rest, the
    joints at ``initial_joint_positions_rad`` (or, with ``initial_posture: hover``, the
    nearest posture whose jets hold the weight) and T(0) the static hover's thrusts."""
    x0 = model.plant.GetPositionsAndVelocities(
        posed_context(model.plant, model.model, section.initial_joint_positions_rad)
    )
    q0 = model.compute(x0, np.zeros(len(robot.thrusters)))
    if sum(t.max_thrust_N for t in robot.thrusters) < q0.mass * GRAVITY:
        raise ConfigError(
            "flying_humanoid.robot.thrusters",
            f"total max thrust above the weight {q0.mass * GRAVITY:.1f} N",
            sum(t.max_thrust_N for t in robot.thrusters),
        )
    if section.initial_posture == "hover":
        x0, T0, _ = hover_posture(model, x0, gravity=GRAVITY)
        return x0, T0, model.compute(x0, T0)
    return x0, hover_thrust(q0, robot), q0


def add_controllers(
    wiring: Wiring,
    scenario: Scenario,
    x0: np.ndarray,
    T0: np.ndarray,
    sim_model: FlyingHumanoidModel,
    known_faults: bool,
    factory: Callable[..., Any] | None = None,
) -> tuple[Any, JointVelocityTorqueLoop, ThrustRateIntegrator]:
    """The flight controller (``flying_humanoid.contract``: the scenario's slot, or
    ``factory``, else the paper's momentum controller), the torque loop, the thrust
    integrator and the shared model evaluation on the controller's own plant, reading the
    measured state; returns (controller, torque loop, integrator)."""
    setup, section = scenario.resolve(), scenario.section
    robot, c = setup.robot, section.controller
    lo = [t.min_thrust_N for t in robot.config.thrusters]
    hi = [t.max_thrust_N for t in robot.config.thrusters]

    def controller_model():  # each system evaluates it on its own scratch contexts
        return FlyingHumanoidModel(robot.plant, robot.instance, robot.config)

    initial = {"state": x0, "thrust_N": T0, "joint_positions": x0[sim_model.joint_q]}
    cs = ControllerSetup(
        scenario,
        setup,
        wiring.plant,
        sim_model.model,
        c.period_s,
        contract(setup, len(x0)),
        initial,
    )
    slot = factory if factory is not None else scenario.controller
    controller = wiring.add("controller", make_controller(slot, paper_controller, cs))
    loop = wiring.add(
        "torque_loop",
        JointVelocityTorqueLoop(
            model=controller_model(),
            period_s=section.torque_loop.period_s,
            k_i=section.torque_loop.k_i,
            model_error_factor=c.model_error_factor,
            quantities_period_s=c.period_s,
        ),
    )
    integrator = wiring.add(
        "thrust_integrator",
        ThrustRateIntegrator(
            min_thrust_N=lo,
            max_thrust_N=hi,
            period_s=c.period_s,
            initial_thrust_N=T0,
            cap_input=known_faults,
        ),
    )
    quantities = wiring.add("model_quantities", ModelQuantities(model=controller_model()))
    measured = wiring.measured(
        measured_state(
            wiring.builder,
            wiring.plant.get_state_output_port(sim_model.model),
            sim_model,
            section.sensor_noise,
            c.period_s,
        ),
        c.period_s,
    )
    thrust = integrator.GetOutputPort("thrust")
    for system in (loop, quantities):
        wiring.connect(measured, system.GetInputPort("state"))
        wiring.connect(thrust, system.GetInputPort("thrust"))
    sources = {"state": measured, "thrust": thrust, "quantities": quantities.get_output_port()}
    connect_present(wiring.builder, controller, sources, required=("state",))
    if controller.HasInputPort("quantities"):  # else the loop evaluates its own terms
        wiring.connect(quantities.get_output_port(), loop.GetInputPort("quantities"))
    wiring.connect(controller.GetOutputPort("thrust_rate"), integrator.GetInputPort("thrust_rate"))
    wiring.connect(
        controller.GetOutputPort("joint_velocity_reference"),
        loop.GetInputPort("joint_velocity_reference"),
    )
    return controller, loop, integrator


def add_references(
    wiring: Wiring, section: Any, robot: RobotConfig, q0: HumanoidQuantities, operator: Any
) -> tuple[OutputPort, OutputPort, np.ndarray, OutputPort | None]:
    """(CoM reference port, R_d port, R_d(0) as a quaternion, the operator's jet mask or
    None): the section's ``ComReference`` and constant R_d, or an operator's velocity
    and yaw sliders."""
    r = section.reference
    R_d = yawed_orientation(section.orientation_yaw_offset_deg, q0.R_B)
    if operator is None:
        reference = wiring.add(
            "com_reference",
            ComReference(
                kind=r.kind,
                start=q0.com,
                velocities=r.velocities_m_s,
                switch_times=r.switch_times_s,
                radius=r.radius_m,
                ramp_s=r.ramp_s,
                omega=r.angular_rate_rad_s,
                climb=r.climb_m_s,
            ),
        )
        orientation = wiring.add("orientation_reference", ConstantVectorSource(R_d))
        return reference.get_output_port(), orientation.get_output_port(), R_d, None
    block = wiring.add_operator(operator, *operator_controls(section, robot, q0.R_B))
    reference = wiring.add(
        "com_reference", VelocityComReference(start=q0.com, period_s=section.controller.period_s)
    )
    wiring.connect(block.GetOutputPort("com_velocity"), reference.get_input_port())
    orientation, mask = (
        block.GetOutputPort("orientation_reference"),
        block.GetOutputPort("jet_mask"),
    )
    wiring.log(jet_mask=mask, orientation_reference=orientation)
    return reference.get_output_port(), orientation, R_d, mask


def add_jets(
    wiring: Wiring,
    robot: RobotConfig,
    model: Any,
    thrust: OutputPort,
    mask: OutputPort | None,
    controller: Any,
    integrator: ThrustRateIntegrator,
) -> None:
    """The jets: the thrust state -> [``JetFaults``: the scenario's jet faults and an
    operator's jet mask; known faults told to the controller and the integrator] ->
    one Drake ``Propeller`` per jet (thrust along its axis) on the plant."""
    infos = []
    for t in robot.thrusters:
        body, X_BP = thruster_frame_pose(wiring.plant, model, t)
        infos.append(PropellerInfo(body.index(), X_BP, 1.0, 0.0))
    jets = wiring.add("jets", Propeller(infos))
    applied = thrust
    if mask is not None or of_kind(wiring.faults, *JET_FAULTS):  # failed or capped jets
        faults = wiring.add(
            "jet_faults",
            JetFaults(max_thrust_N=[t.max_thrust_N for t in robot.thrusters], faults=wiring.faults),
        )
        wiring.connect(thrust, faults.GetInputPort("thrust"))
        if mask is not None:  # the operator's "Fail jet" buttons
            wiring.connect(mask, faults.GetInputPort("operator_mask"))
        applied = faults.GetOutputPort("applied")
        wiring.log(applied_thrust=applied)
        if any(f.controller_knows for f in of_kind(wiring.faults, *JET_FAULTS)):
            known = faults.GetOutputPort("max_thrust")
            if controller.HasInputPort("max_thrust"):
                wiring.connect(known, controller.GetInputPort("max_thrust"))
            wiring.connect(known, integrator.GetInputPort("max_thrust"))
            wiring.log(max_thrust=known)
    wiring.connect(applied, jets.get_command_input_port())
    wiring.connect(wiring.plant.get_body_poses_output_port(), jets.get_body_poses_input_port())
    wiring.connect(jets.get_output_port(), wiring.plant.get_applied_spatial_force_input_port())


def build_flying_humanoid_diagram(
    scenario: Scenario,
    *,
    meshcat: Any = None,
    operator: Any = None,
    controller: Callable[..., Any] | None = None,
) -> FlyingHumanoidDiagram:
    """Build the diagram of a flying-humanoid ``Scenario``; returns its handles.

    ``operator``: ``make_source(controls)`` of ``core.interactive`` (live Meshcat or a
    recorded session): the CoM velocity reference, R_d's yaw and jet failures then come
    from the operator's controls (``flying_humanoid.interactive``). ``controller``: a
    factory ``f(setup: core.contract.ControllerSetup)`` of a system meeting
    ``flying_humanoid.contract`` (default: the scenario's ``controller:`` slot, else the
    paper's ``MomentumFlightController``)."""
    setup, section = scenario.resolve(), scenario.section
    robot = setup.robot.config
    wiring = Wiring(scenario, meshcat=meshcat)
    model = setup.robot.add_to(wiring.plant, "flying_humanoid.robot")
    wiring.plant.Finalize()
    sim_model = FlyingHumanoidModel(wiring.plant, model, robot)
    compile_flight_kernels(sim_model)  # a first run: its kernels side by side
    x0, T0, q0 = initial_conditions(sim_model, section, robot)
    known = any(f.controller_knows for f in of_kind(scenario.faults, *JET_FAULTS))
    system, loop, integrator = add_controllers(
        wiring, scenario, x0, T0, sim_model, known, controller
    )
    reference, orientation, R_d, mask = add_references(wiring, section, robot, q0, operator)
    connect_present(
        wiring.builder,
        system,
        {"com_reference": reference, "orientation_reference": orientation},
        required=("com_reference",),
    )
    thrust = integrator.GetOutputPort("thrust")
    add_jets(wiring, robot, model, thrust, mask, system, integrator)
    push = add_base_force(wiring.builder, wiring.plant, scenario.faults)
    if push is not None:
        wiring.log(base_force=push)
    connect_joint_torques(
        wiring.builder, wiring.plant, model, robot, loop.GetOutputPort("joint_torque")
    )
    wiring.log(
        state=wiring.plant.get_state_output_port(model),
        thrust=thrust,
        com_reference=reference,
        joint_torque=loop.GetOutputPort("joint_torque"),
        **{
            name: system.GetOutputPort(name)
            for name in (
                "thrust_rate",
                "joint_velocity_reference",
                *(name for name, _ in MomentumFlightController.OUTPUTS),
            )
            if system.HasOutputPort(name)
        },
    )
    base = wiring.plant.GetBodyByName(robot.base_link, model)
    wiring.frame(x0[4:7], 0.8, follow=base)  # the robot (~1 m) about 45 % of the view, followed
    diagram, loggers = wiring.build("flying_humanoid")
    return FlyingHumanoidDiagram(
        diagram=diagram,
        plant=wiring.plant,
        model_instance=model,
        controller=system,
        torque_loop=loop,
        integrator=integrator,
        robot=robot,
        model=sim_model,
        loggers=loggers,
        initial_state=x0,
        initial_thrust=T0,
        orientation_reference=R_d,
        meshcat=meshcat,
    )


def flying_humanoid_signals(raw: dict, built: FlyingHumanoidDiagram) -> dict:
    """Named signals: adds ``com_position``, ``base_quaternion``, ``base_position``,
    ``joint_position`` and ``joint_velocity`` from the logged state."""
    m = built.model
    logs, x = humanoid_signals(raw, m)
    logs["joint_velocity"] = x[:, m.nq :][:, m.joint_v]
    return logs


def simulate_flying_humanoid(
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
    """Build and simulate a flying-humanoid ``Scenario``; returns a ``SimulationResult``
    (``operator`` and ``session``: an interactive run; ``on_built``: see
    ``simulate_scenario``)."""
    built = build_flying_humanoid_diagram(scenario, meshcat=meshcat, operator=operator)
    return simulate_scenario(
        built,
        scenario,
        lambda logs: flying_humanoid_signals(logs, built),
        duration_s=duration_s,
        progress=progress,
        realtime_rate=realtime_rate,
        on_built=on_built,
        **session,
    )
