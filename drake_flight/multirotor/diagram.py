"""Diagram of a multirotor scenario (Michieletto et al. 2020, Fig. 2 plus Sec. 7's effects).

plant state -> [noise] -> [100 Hz sampling] -> [12 ms delay] -> ZeroMomentController
  -> [ESC] -> [motor] -> [rotor noise] -> Propeller -> MultibodyPlant (discrete).
References (p_r, d*, q_r, k_q) come from piecewise-constant ``TrajectorySource`` blocks.
Every bracketed block is a Drake C++ block switched on in the scenario.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, Propeller, PropellerInfo
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder, ConstantVectorSource, DiscreteTimeDelay, MatrixGain, Multiplexer, RandomSource,
    TrajectorySource, ZeroOrderHold)
from pydrake.trajectories import PiecewisePolynomial

from drake_flight.core.faults import FaultActivity, of_kind, with_dropout
from drake_flight.core.interactive import OperatorInputs
from drake_flight.core.model_files import add_model_file
from drake_flight.core.quaternion import rpy_to_quat
from drake_flight.core.state import STATE_SIZE, join_free_body_state, split_free_body_log
from drake_flight.multirotor.vehicle import (
    control_matrices, inertia_matrix, load_vehicle, rotor_arrays, rotor_frame_rotation)
from drake_flight.multirotor.sdf import vehicle_sdf
from drake_flight.core.simulation import add_logs_and_visualization, simulate_scenario
from drake_flight.multirotor.rotor_drive import (
    ROTOR_FAULTS, Esc, RotorFaults, make_motor, make_thrust_command)
from drake_flight.multirotor.controller import ZeroMomentController, ZeroMomentLaw
from drake_flight.multirotor.interactive import operator_controls


@dataclass
class MultirotorDiagram:
    """A built diagram and the handles a user needs."""

    diagram: object
    plant: object
    controller: ZeroMomentController
    vehicle: object
    loggers: dict = field(default_factory=dict)  # log name -> VectorLogSink
    initial_state: np.ndarray = None  # plant state (13,)
    initial_controller_state: tuple = None  # (q_d, f)
    meshcat: object = None  # the Meshcat drawn into, or None
    held_blocks: list = field(default_factory=list)  # sampling/delay/ESC blocks to pre-fill
    motor: object = None  # the motor block (its speed state is pre-set), or None
    model_instance: object = None


def _schedule(phases, duration_s, values):
    breaks = [ph.start_s for ph in phases] + [max(duration_s, phases[-1].start_s) + 1.0]
    data = np.column_stack(values + [values[-1]])
    return TrajectorySource(PiecewisePolynomial.ZeroOrderHold(breaks, data))


def build_multirotor_diagram(scenario, *, initial_rpy_rad=None, meshcat=None,
                             constant_command=False, operator=None):
    """Build the diagram of a multirotor ``Scenario`` (its ``multirotor`` section and run
    block).

    ``initial_rpy_rad`` replaces the scenario's initial attitude (the Fig. 5 grid).
    ``meshcat``: a ``pydrake.geometry.Meshcat`` to visualise into (optional).
    ``constant_command``: replace the controller by a C++ ``ConstantVectorSource`` of the
    hover command u_bar m g (the benchmark's floor: the same diagram without the
    controller's Python).
    ``operator``: ``make_source(controls)`` of ``core.interactive`` (live Meshcat or a
    recorded session): the references and a rotor mask then come from the operator's
    controls (``multirotor.interactive``) instead of the phase schedule.
    """
    run, faults, scenario = scenario.run, scenario.faults, scenario.section
    vehicle = load_vehicle(scenario.vehicle)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(run.plant, builder)
    if vehicle.model_file:  # the user's URDF/SDF (load_vehicle resolved it)
        model = add_model_file(plant, vehicle.model_file, field="vehicle.model_file")
        body = plant.GetBodyByName(vehicle.body_link, model)
    else:
        model = Parser(plant).AddModelsFromString(vehicle_sdf(vehicle), "sdf")[0]
        body = plant.GetBodyByName("body", model)
    rpy0 = scenario.initial_rpy_rad if initial_rpy_rad is None else initial_rpy_rad
    p0 = np.asarray(scenario.initial_position_m, float)
    if scenario.ground:  # a 40 m x 40 m slab whose top is under the landing gear
        X_ground = RigidTransform([0, 0, p0[2] - vehicle.landing_gear_height_m - 0.5])
        slab = Box(40.0, 40.0, 1.0)
        plant.RegisterCollisionGeometry(plant.world_body(), X_ground, slab, "ground",
                                        CoulombFriction(0.8, 0.6))
        plant.RegisterVisualGeometry(plant.world_body(), X_ground, slab, "ground",
                                     np.array([0.85, 0.85, 0.8, 1.0]))
    plant.Finalize()

    # Rotors: Drake's Propeller, thrust c_f u and moment (signed c_tau) u along z_Pi.
    positions, _, c_f, c_tau, _ = rotor_arrays(vehicle)
    infos = []
    for i, rotor in enumerate(vehicle.rotors):
        X_BP = RigidTransform(RotationMatrix(rotor_frame_rotation(rotor)), positions[i])
        infos.append(PropellerInfo(body.index(), X_BP, c_f[i], c_tau[i]))
    propeller = builder.AddNamedSystem("propellers", Propeller(infos))
    builder.Connect(propeller.get_output_port(), plant.get_applied_spatial_force_input_port())
    builder.Connect(plant.get_body_poses_output_port(), propeller.get_body_poses_input_port())

    # Controller.
    F, M = control_matrices(vehicle)
    c = scenario.controller
    law = ZeroMomentLaw(F=F, M=M, mass_kg=vehicle.mass_kg, inertia=inertia_matrix(vehicle),
                        gains=c.gains, omega_dd_form=c.omega_dd_form)
    f0 = c.initial_force_fraction * vehicle.mass_kg * law.g
    phases = scenario.phases
    controller = ZeroMomentController(
        law=law, d_star=phases[0].zero_moment_direction, period_s=c.period_s,
        initial_force_N=f0)
    if not constant_command:
        builder.AddNamedSystem("controller", controller)
    controller_inputs = {}
    refs = {
        "reference_position": [np.asarray(ph.reference_position_m, float) for ph in phases],
        "zero_moment_direction": [np.asarray(ph.zero_moment_direction, float) for ph in phases],
        "reference_orientation": [rpy_to_quat(ph.reference_rpy_rad) for ph in phases],
        "orientation_gain": [np.array([ph.k_q]) for ph in phases],
    }
    loggers = {}
    rotor_mask = None
    if operator is None:
        for name, values in refs.items():
            src = builder.AddNamedSystem(f"{name}_schedule", _schedule(
                phases, run.duration_s, values))
            controller_inputs[name] = src.get_output_port()
            loggers[name] = src.get_output_port()
    else:
        controls, outputs = operator_controls(scenario, vehicle)
        block = builder.AddNamedSystem("operator", OperatorInputs(
            controls=controls, source=operator(controls), outputs=outputs))
        for name in refs:
            controller_inputs[name] = loggers[name] = block.GetOutputPort(name)
        loggers["operator_controls"] = block.GetOutputPort("controls")
        rotor_mask = loggers["rotor_mask"] = block.GetOutputPort("rotor_mask")

    # Feedback path: noise -> sampling -> delay.
    nonideal = scenario.nonidealities
    feedback = plant.get_state_output_port(model)
    sample_period = (1.0 / nonideal.feedback_sampling.rate_hz
                     if nonideal.feedback_sampling.enabled else c.period_s)
    noise = nonideal.measurement_noise
    if noise.enabled:
        std = np.concatenate([np.full(4, noise.quaternion), np.full(3, noise.position_m),
                              np.full(3, noise.angular_velocity_rad_s),
                              np.full(3, noise.velocity_m_s)])
        source = builder.AddNamedSystem("measurement_noise_source", RandomSource(
            RandomDistribution.kGaussian, STATE_SIZE, sample_period))
        gain = builder.AddNamedSystem("measurement_noise_std", MatrixGain(np.diag(std)))
        adder = builder.AddNamedSystem("measurement_noise", Adder(2, STATE_SIZE))
        builder.Connect(source.get_output_port(), gain.get_input_port())
        builder.Connect(gain.get_output_port(), adder.get_input_port(1))
        builder.Connect(feedback, adder.get_input_port(0))
        feedback = adder.get_output_port()
    held = []
    if nonideal.feedback_sampling.enabled:
        zoh = builder.AddNamedSystem("feedback_sampling", ZeroOrderHold(sample_period,
                                                                        STATE_SIZE))
        builder.Connect(feedback, zoh.get_input_port())
        feedback = zoh.get_output_port()
        held.append(zoh)
    if nonideal.feedback_delay.enabled:
        steps = int(round(nonideal.feedback_delay.delay_s / c.period_s))
        delay = builder.AddNamedSystem("feedback_delay", DiscreteTimeDelay(
            c.period_s, steps, STATE_SIZE))
        builder.Connect(feedback, delay.get_input_port())
        feedback = delay.get_output_port()
        held.append(delay)
    controller_inputs["measured_state"] = with_dropout(builder, feedback, faults,
                                                       c.period_s or 0.001)

    # Actuation path: ESC -> motor -> rotor noise -> Propeller.
    n = len(vehicle.rotors)
    if constant_command:
        u_hover = law.allocation(controller.d_star).u_bar * vehicle.mass_kg * law.g
        command = builder.AddNamedSystem("constant_command",
                                         ConstantVectorSource(u_hover)).get_output_port()
    else:
        for name, port in controller_inputs.items():
            builder.Connect(port, controller.GetInputPort(name))
        command = controller.get_rotor_command_output_port()
    loggers["rotor_command"] = command
    motor = None
    if nonideal.any_actuator():
        esc = builder.AddSystem(Esc(
            n=n, min_speed=vehicle.min_rotor_speed_rad_s,
            max_speed=vehicle.max_rotor_speed_rad_s,
            bits=nonideal.esc_quantization.bits if nonideal.esc_quantization.enabled else 0,
            period_s=c.period_s or run.plant.time_step or 0.001,
            offset_s=run.plant.time_step))
        builder.Connect(command, esc.get_input_port())
        speed = esc.get_output_port()
        held.append(esc)
        if nonideal.motor.enabled:
            motor = builder.AddSystem(make_motor(
                n=n, time_constant_s=nonideal.motor.time_constant_s,
                period_s=run.plant.time_step))
            builder.Connect(speed, motor.get_input_port())
            speed = motor.get_output_port()
        loggers["rotor_speed"] = speed
        std = nonideal.rotor_noise.relative_std if nonideal.rotor_noise.enabled else 0.0
        thrust = builder.AddSystem(make_thrust_command(n=n, relative_noise_std=std))
        if std > 0:
            mux = builder.AddSystem(Multiplexer([n, n]))
            w = builder.AddNamedSystem("rotor_noise_source", RandomSource(
                RandomDistribution.kGaussian, n, run.plant.time_step or 0.001))
            builder.Connect(speed, mux.get_input_port(0))
            builder.Connect(w.get_output_port(), mux.get_input_port(1))
            builder.Connect(mux.get_output_port(), thrust.get_input_port())
        else:
            builder.Connect(speed, thrust.get_input_port())
        command = thrust.get_output_port()
    if rotor_mask is not None or of_kind(faults, *ROTOR_FAULTS):  # failed rotors
        rotor_faults = builder.AddNamedSystem("rotor_faults", RotorFaults(n=n, faults=faults))
        builder.Connect(command, rotor_faults.GetInputPort("command"))
        if rotor_mask is not None:  # the operator's "Fail rotor" buttons
            builder.Connect(rotor_mask, rotor_faults.GetInputPort("operator_mask"))
        command = loggers["applied_rotor_command"] = rotor_faults.GetOutputPort("applied")
        if any(f.controller_knows for f in faults) and not constant_command:
            builder.Connect(rotor_faults.GetOutputPort("rotor_health"),
                            controller.GetInputPort("rotor_health"))
            loggers["rotor_health"] = rotor_faults.GetOutputPort("rotor_health")
    if faults:
        loggers["fault_active"] = builder.AddNamedSystem(
            "faults", FaultActivity(faults)).get_output_port()
    builder.Connect(command, propeller.get_command_input_port())

    # Logging (Drake's LogVectorOutput) and visualisation.
    loggers["state"] = plant.get_state_output_port(model)
    if not constant_command:
        for name in ("diagnostics", "controller_state"):  # one logger for the six
            loggers[name] = controller.GetOutputPort(name)
    sinks = add_logs_and_visualization(builder, loggers, run, meshcat=meshcat)
    diagram = builder.Build()
    diagram.set_name(f"multirotor_{vehicle.name}")

    q0 = rpy_to_quat(rpy0)
    x0 = join_free_body_state(p0, q0, np.zeros(3), np.zeros(3))
    q_d0 = rpy_to_quat(scenario.initial_desired_rpy_rad) if scenario.initial_desired_rpy_rad \
        else q0
    result = MultirotorDiagram(diagram=diagram, plant=plant, controller=controller,
                               vehicle=vehicle, loggers=sinks, initial_state=x0,
                               initial_controller_state=(q_d0, f0), meshcat=meshcat,
                               held_blocks=held, motor=motor, model_instance=model)
    return result


def set_initial_conditions(built, root_context):
    """Plant at rest at the initial pose; q_d(0) (``initial_desired_rpy_rad``, default
    q(0)), f(0); sensor buffers pre-filled."""
    plant_context = built.plant.GetMyMutableContextFromRoot(root_context)
    built.plant.SetPositionsAndVelocities(plant_context, built.model_instance, built.initial_state)
    q_d, f = built.initial_controller_state
    if built.diagram.HasSubsystemNamed("controller"):
        built.controller.set_controller_state(
            built.controller.GetMyMutableContextFromRoot(root_context), q_d=q_d, f=f)
    u0 = built.controller.law.allocation(built.controller.d_star).u_bar * f
    for block in built.held_blocks:
        if isinstance(block, Esc):
            block.set_speed_command(root_context, block.speed_command(u0))
            continue
        ctx = block.GetMyMutableContextFromRoot(root_context)
        size = ctx.get_discrete_state_vector().size()
        ctx.SetDiscreteState(np.tile(built.initial_state, size // STATE_SIZE))
    if built.motor is not None and built.motor.num_discrete_state_groups():
        built.motor.GetMyMutableContextFromRoot(root_context).SetDiscreteState(
            np.sqrt(np.maximum(u0, 0.0)))
    elif built.motor is not None:
        built.motor.GetMyMutableContextFromRoot(root_context).SetContinuousState(
            np.sqrt(np.maximum(u0, 0.0)))


def multirotor_signals(raw):
    """Named signals of a multirotor run from the raw loggers' arrays (SI units).

    Adds ``position``, ``quaternion`` (w,x,y,z), ``velocity`` (world) and
    ``angular_velocity`` (body) from the plant state, and ``desired_quaternion`` and ``f``
    from the controller state. Without a motor model ``rotor_speed`` is sqrt(max(u, 0)).
    """
    logs = dict(raw)
    state = logs.pop("state")
    if "diagnostics" in logs:  # the controller's six diagnostics, stacked
        stacked, start = logs.pop("diagnostics"), 0
        for name, size, _ in ZeroMomentController.DIAGNOSTICS:
            logs[name], start = stacked[:, start:start + size], start + size
    logs["position"], logs["quaternion"], logs["velocity"], logs["angular_velocity"] = \
        split_free_body_log(state)
    xc = logs.pop("controller_state")
    logs["desired_quaternion"], logs["f"] = xc[:, :4], xc[:, 4:5]
    if "rotor_speed" not in logs:
        logs["rotor_speed"] = np.sqrt(np.maximum(logs["rotor_command"], 0.0))
    logs["reference_position"] = logs.pop("reference_position")
    return logs


def simulate_multirotor(*, scenario, duration_s=None, initial_rpy_rad=None, meshcat=None,
                        progress=False, realtime_rate=0.0, operator=None, **session):
    """Build and simulate a multirotor ``Scenario``; returns a ``SimulationResult``.

    ``operator``: see ``build_multirotor_diagram``; ``session``: ``session_buttons`` and
    ``live_panel`` of an interactive run (``core.simulation.simulate_scenario``).

    ``result.logs`` holds ``time`` and the signals of ``multirotor_signals``; on failure
    ``result.failure`` says when and why, and the logs run up to that time.
    """
    built = build_multirotor_diagram(scenario, initial_rpy_rad=initial_rpy_rad,
                                     meshcat=meshcat, operator=operator)
    return simulate_scenario(
        built, scenario, multirotor_signals, duration_s=duration_s, progress=progress,
        realtime_rate=realtime_rate,
        set_initial_conditions=lambda ctx: set_initial_conditions(built, ctx),
        what="vehicle", **session)
