"""Diagram of a multirotor scenario (Michieletto et al. 2020, Fig. 2 plus Sec. 7's effects).

plant state -> [noise] -> [100 Hz sampling] -> [12 ms delay] -> ZeroMomentController
  -> [ESC] -> [motor] -> [rotor noise] -> [rotor faults] -> Propeller -> MultibodyPlant.
References (p_r, d*, q_r, k_q) come from the phases' piecewise-constant sources (or an
operator's sliders). Every bracketed block is a Drake C++ block switched on in the
scenario, but the rotor faults.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import CoulombFriction, Propeller, PropellerInfo
from pydrake.systems.framework import Context, InputPort, OutputPort
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    DiscreteTimeDelay,
    MatrixGain,
    Multiplexer,
    RandomSource,
    ZeroOrderHold,
)

from drake_flight.core.contract import ControllerSetup, connect_present, make_controller
from drake_flight.core.errors import ConfigError
from drake_flight.core.model_files import add_model_file
from drake_flight.core.quaternion import rpy_to_quat
from drake_flight.core.scenario import Scenario
from drake_flight.core.simulation import SimulationResult, simulate_scenario
from drake_flight.core.state import STATE_SIZE, join_free_body_state, split_free_body_log
from drake_flight.core.wiring import Wiring
from drake_flight.multirotor.contract import contract, paper_controller
from drake_flight.multirotor.interactive import operator_controls
from drake_flight.multirotor.kernels import DIAGNOSTICS
from drake_flight.multirotor.law import ZeroMomentLaw
from drake_flight.multirotor.references import REFERENCES, phase_schedule, phase_values
from drake_flight.multirotor.rotor_drive import (
    ROTOR_FAULTS,
    Esc,
    RotorFaults,
    make_motor,
    make_thrust_command,
)
from drake_flight.multirotor.sdf import vehicle_sdf
from drake_flight.multirotor.vehicle import VehicleConfig, rotor_arrays, rotor_frame_rotation


@dataclass
class MultirotorDiagram:
    """A built diagram and the handles a user needs."""

    diagram: Any
    plant: Any
    controller: Any  # the controller block (the paper's ZeroMomentController by default)
    vehicle: Any
    loggers: dict = field(default_factory=dict)  # log name -> VectorLogSink
    initial_state: np.ndarray | None = None  # plant state (13,)
    initial_command: np.ndarray | None = None  # u(0) the sensor/ESC buffers hold
    meshcat: Any = None  # the Meshcat drawn into, or None
    held_blocks: list = field(default_factory=list)  # sampling/delay/ESC blocks to pre-fill
    motor: Any = None  # the motor block (its speed state is pre-set), or None
    model_instance: Any = None


def make_law(setup: Any, controller_config: Any) -> ZeroMomentLaw:
    """The ``ZeroMomentLaw`` of a resolved vehicle (``MultirotorSetup``) and the section's
    ``controller`` block (gains, omega_dd form)."""
    return ZeroMomentLaw(
        F=setup.F,
        M=setup.M,
        mass_kg=setup.vehicle.mass_kg,
        inertia=setup.inertia,
        gains=controller_config.gains,
        omega_dd_form=controller_config.omega_dd_form,
    )


def add_vehicle(wiring: Wiring, vehicle: VehicleConfig, section: Any) -> tuple[Any, Any]:
    """The vehicle (its own URDF/SDF, or the model generated from its YAML) and, with
    ``section.ground``, a 40 m slab under the landing gear; finalises the plant. Returns
    (model instance, body)."""
    plant = wiring.plant
    if vehicle.model_file:  # the user's URDF/SDF (load_vehicle resolved it)
        model = add_model_file(plant, vehicle.model_file, field="vehicle.model_file")
        body = plant.GetBodyByName(vehicle.body_link, model)
    else:
        model = Parser(plant).AddModelsFromString(vehicle_sdf(vehicle), "sdf")[0]
        body = plant.GetBodyByName("body", model)
    if section.ground:
        z = section.initial_position_m[2] - vehicle.landing_gear_height_m - 0.5
        X_ground, slab = RigidTransform([0, 0, z]), Box(40.0, 40.0, 1.0)
        plant.RegisterCollisionGeometry(
            plant.world_body(), X_ground, slab, "ground", CoulombFriction(0.8, 0.6)
        )
        plant.RegisterVisualGeometry(
            plant.world_body(), X_ground, slab, "ground", np.array([0.85, 0.85, 0.8, 1.0])
        )
    plant.Finalize()
    return model, body


def add_propellers(wiring: Wiring, vehicle: VehicleConfig, body: Any) -> InputPort:
    """Drake's ``Propeller`` (thrust c_f u and moment signed c_tau u along each z_Pi) on
    the plant; returns its command input port."""
    positions, _, c_f, c_tau, _ = rotor_arrays(vehicle)
    infos = [
        PropellerInfo(
            body.index(),
            RigidTransform(RotationMatrix(rotor_frame_rotation(rotor)), positions[i]),
            c_f[i],
            c_tau[i],
        )
        for i, rotor in enumerate(vehicle.rotors)
    ]
    propeller = wiring.add("propellers", Propeller(infos))
    wiring.connect(propeller.get_output_port(), wiring.plant.get_applied_spatial_force_input_port())
    wiring.connect(wiring.plant.get_body_poses_output_port(), propeller.get_body_poses_input_port())
    return propeller.get_command_input_port()


def add_references(
    wiring: Wiring, section: Any, setup: Any, operator: Any
) -> tuple[dict[str, OutputPort], OutputPort | None]:
    """{reference: port} (``references.REFERENCES``) from the phase schedule, or from an
    operator's controls; and the operator's rotor mask port (None without one)."""
    if operator is not None:
        block = wiring.add_operator(operator, *operator_controls(section, setup.vehicle))
        ports = {name: block.GetOutputPort(name) for name in REFERENCES}
        mask = block.GetOutputPort("rotor_mask")
        wiring.log(**ports, rotor_mask=mask)
        return ports, mask
    ports = {
        name: wiring.add(
            f"{name}_schedule", phase_schedule(section.phases, wiring.run.duration_s, values)
        ).get_output_port()
        for name, values in phase_values(section.phases).items()
    }
    wiring.log(**ports)
    return ports, None


def add_feedback(
    wiring: Wiring, model: Any, nonideal: Any, period_s: float
) -> tuple[OutputPort, list]:
    """The measured state: plant state -> [Gaussian noise] -> [sampling] -> [delay] ->
    [dropout]; returns (port, the sampling and delay blocks to pre-fill)."""
    feedback, held = wiring.plant.get_state_output_port(model), []
    sample_period = (
        1.0 / nonideal.feedback_sampling.rate_hz if nonideal.feedback_sampling.enabled else period_s
    )
    noise = nonideal.measurement_noise
    if noise.enabled:
        std = np.concatenate(
            [
                np.full(4, noise.quaternion),
                np.full(3, noise.position_m),
                np.full(3, noise.angular_velocity_rad_s),
                np.full(3, noise.velocity_m_s),
            ]
        )
        source = wiring.add(
            "measurement_noise_source",
            RandomSource(RandomDistribution.kGaussian, STATE_SIZE, sample_period),
        )
        gain = wiring.add("measurement_noise_std", MatrixGain(np.diag(std)))
        adder = wiring.add("measurement_noise", Adder(2, STATE_SIZE))
        wiring.connect(source.get_output_port(), gain.get_input_port())
        wiring.connect(gain.get_output_port(), adder.get_input_port(1))
        wiring.connect(feedback, adder.get_input_port(0))
        feedback = adder.get_output_port()
    if nonideal.feedback_sampling.enabled:
        held.append(wiring.add("feedback_sampling", ZeroOrderHold(sample_period, STATE_SIZE)))
    if nonideal.feedback_delay.enabled:
        steps = int(round(nonideal.feedback_delay.delay_s / period_s))
        held.append(wiring.add("feedback_delay", DiscreteTimeDelay(period_s, steps, STATE_SIZE)))
    for block in held:
        wiring.connect(feedback, block.get_input_port())
        feedback = block.get_output_port()
    return wiring.measured(feedback, period_s or 0.001), held


def add_rotor_drive(
    wiring: Wiring, command: OutputPort, vehicle: VehicleConfig, nonideal: Any, period_s: float
) -> tuple[OutputPort, Any, Any]:
    """u -> [ESC] -> [motor] -> [rotor noise] -> u applied (C++ blocks); returns (the
    applied command port, the ESC or None, the motor or None)."""
    if not nonideal.any_actuator():
        return command, None, None
    n, h = len(vehicle.rotors), wiring.run.plant.time_step
    esc = wiring.add(
        "esc",
        Esc(
            n=n,
            min_speed=vehicle.min_rotor_speed_rad_s,
            max_speed=vehicle.max_rotor_speed_rad_s,
            bits=nonideal.esc_quantization.bits if nonideal.esc_quantization.enabled else 0,
            period_s=period_s or h or 0.001,
            offset_s=h,
        ),
    )
    wiring.connect(command, esc.get_input_port())
    speed, motor = esc.get_output_port(), None
    if nonideal.motor.enabled:
        motor = wiring.add(
            "motor", make_motor(n=n, time_constant_s=nonideal.motor.time_constant_s, period_s=h)
        )
        wiring.connect(speed, motor.get_input_port())
        speed = motor.get_output_port()
    wiring.log(rotor_speed=speed)
    std = nonideal.rotor_noise.relative_std if nonideal.rotor_noise.enabled else 0.0
    thrust = wiring.add("rotor_thrust_command", make_thrust_command(n=n, relative_noise_std=std))
    if std > 0:
        mux = wiring.add("rotor_noise_mux", Multiplexer([n, n]))
        noise = wiring.add(
            "rotor_noise_source", RandomSource(RandomDistribution.kGaussian, n, h or 0.001)
        )
        wiring.connect(speed, mux.get_input_port(0))
        wiring.connect(noise.get_output_port(), mux.get_input_port(1))
        wiring.connect(mux.get_output_port(), thrust.get_input_port())
    else:
        wiring.connect(speed, thrust.get_input_port())
    return thrust.get_output_port(), esc, motor


def add_rotor_faults(
    wiring: Wiring, command: OutputPort, n: int, mask: OutputPort | None, controller: Any = None
) -> OutputPort:
    """The scenario's rotor faults and an operator's rotor mask between the command and
    the propellers (``RotorFaults``), the controller told of known faults; returns the
    applied command."""
    faults = wiring.faults
    if mask is None and not any(f.kind in ROTOR_FAULTS for f in faults):
        return command
    block = wiring.add("rotor_faults", RotorFaults(n=n, faults=faults))
    wiring.connect(command, block.GetInputPort("command"))
    if mask is not None:  # the operator's "Fail rotor" buttons
        wiring.connect(mask, block.GetInputPort("operator_mask"))
    applied = block.GetOutputPort("applied")
    wiring.log(applied_rotor_command=applied)
    if controller is not None and any(f.controller_knows for f in faults):
        if not controller.HasInputPort("rotor_health"):
            raise ConfigError(
                "faults.controller_knows",
                "a controller with the optional input rotor_health (this one has none: "
                "set controller_knows: false)",
                True,
            )
        health = block.GetOutputPort("rotor_health")
        wiring.connect(health, controller.GetInputPort("rotor_health"))
        wiring.log(rotor_health=health)
    return applied


def add_controller(wiring: Wiring, controller: Any, inputs: dict[str, OutputPort]) -> OutputPort:
    """The controller (``multirotor.contract``) reading those of ``inputs`` ({its input
    port: source}) it has, its optional diagnostics and state logged when it has them;
    returns its rotor-command port."""
    wiring.add("controller", controller)
    connect_present(wiring.builder, controller, inputs, required=("measured_state",))
    wiring.log(
        **{
            name: controller.GetOutputPort(name)
            for name in ("diagnostics", "controller_state")
            if controller.HasOutputPort(name)
        }
    )
    return controller.GetOutputPort("rotor_command")


def initial_states(
    section: Any, initial_rpy_rad: Sequence[float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(plant state x(0) at rest at the initial pose, q_d(0)): the attitude
    ``initial_rpy_rad`` (default the section's), q_d(0) from ``initial_desired_rpy_rad``
    (default q(0))."""
    rpy0 = section.initial_rpy_rad if initial_rpy_rad is None else initial_rpy_rad
    q0 = rpy_to_quat(rpy0)
    q_d0 = rpy_to_quat(section.initial_desired_rpy_rad) if section.initial_desired_rpy_rad else q0
    x0 = join_free_body_state(
        np.asarray(section.initial_position_m, float), q0, np.zeros(3), np.zeros(3)
    )
    return x0, q_d0


def build_multirotor_diagram(
    scenario: Scenario,
    *,
    initial_rpy_rad: Sequence[float] | None = None,
    meshcat: Any = None,
    constant_command: bool = False,
    operator: Any = None,
    controller: Callable[..., Any] | None = None,
) -> MultirotorDiagram:
    """Build the diagram of a multirotor ``Scenario`` (its ``multirotor`` section).

    ``initial_rpy_rad`` replaces the section's initial attitude (the Fig. 5 grid);
    ``meshcat``: a Meshcat to draw into; ``constant_command``: a C++ source of the hover
    command u_bar m g instead of the controller (the benchmark's floor); ``operator``:
    ``make_source(controls)`` of ``core.interactive`` (live Meshcat or a recorded
    session): the references and a rotor mask then come from the operator's controls.
    ``controller``: a factory ``f(setup: core.contract.ControllerSetup)`` returning a
    system that meets ``multirotor.contract`` (default: the scenario's ``controller:``
    slot, else the paper's ``ZeroMomentController``)."""
    setup, section = scenario.resolve(), scenario.section
    vehicle, c, nonideal = setup.vehicle, section.controller, section.nonidealities
    wiring = Wiring(scenario, meshcat=meshcat)
    model, body = add_vehicle(wiring, vehicle, section)
    propellers = add_propellers(wiring, vehicle, body)
    x0, q_d0 = initial_states(section, initial_rpy_rad)
    law = make_law(setup, c)  # the paper's model: the hover command, the buffers' u(0)
    d0 = law.allocation(section.phases[0].zero_moment_direction).d_star
    f0 = c.initial_force_fraction * vehicle.mass_kg * law.g
    u0 = law.allocation(d0).u_bar * f0
    references, mask = add_references(wiring, section, setup, operator)
    feedback, held = add_feedback(wiring, model, nonideal, c.period_s)
    system = None
    if constant_command:
        u_hover = law.allocation(d0).u_bar * vehicle.mass_kg * law.g
        command = wiring.add("constant_command", ConstantVectorSource(u_hover)).get_output_port()
    else:
        initial = {
            "state": x0,
            "desired_quaternion": q_d0,
            "force_N": f0,
            "zero_moment_direction": d0,
        }
        slot = controller if controller is not None else scenario.controller
        cs = ControllerSetup(
            scenario, setup, wiring.plant, model, c.period_s, contract(setup), initial
        )
        system = make_controller(slot, paper_controller, cs)
        command = add_controller(wiring, system, {**references, "measured_state": feedback})
    wiring.log(rotor_command=command, state=wiring.plant.get_state_output_port(model))
    command, esc, motor = add_rotor_drive(wiring, command, vehicle, nonideal, c.period_s)
    wiring.connect(add_rotor_faults(wiring, command, len(vehicle.rotors), mask, system), propellers)
    # the vehicle at its start, seen from above (its rotors' plane), followed along its path
    span = 2 * max(np.linalg.norm(r.position_m) for r in vehicle.rotors)
    wiring.frame(section.initial_position_m, 0.75 * span, follow=body, view_from=(1.0, -0.8, 1.0))
    diagram, loggers = wiring.build(f"multirotor_{vehicle.name}")
    return MultirotorDiagram(
        diagram=diagram,
        plant=wiring.plant,
        controller=system,
        vehicle=vehicle,
        loggers=loggers,
        initial_state=x0,
        initial_command=u0,
        meshcat=meshcat,
        held_blocks=held + ([esc] if esc is not None else []),
        motor=motor,
        model_instance=model,
    )


def set_initial_conditions(built: MultirotorDiagram, root_context: Context) -> None:
    """Plant at rest at the initial pose; sensor buffers and the ESC pre-filled with the
    initial state and the paper's u(0) (the controller starts from its own default
    state: the paper's q_d(0), f(0) were given to its factory)."""
    plant_context = built.plant.GetMyMutableContextFromRoot(root_context)
    built.plant.SetPositionsAndVelocities(plant_context, built.model_instance, built.initial_state)
    u0 = built.initial_command
    for block in built.held_blocks:
        if isinstance(block, Esc):
            block.set_speed_command(root_context, block.speed_command(u0))
            continue
        ctx = block.GetMyMutableContextFromRoot(root_context)
        size = ctx.get_discrete_state_vector().size()
        ctx.SetDiscreteState(np.tile(built.initial_state, size // STATE_SIZE))
    if built.motor is not None:
        context = built.motor.GetMyMutableContextFromRoot(root_context)
        speeds = np.sqrt(np.maximum(u0, 0.0))
        if built.motor.num_discrete_state_groups():
            context.SetDiscreteState(speeds)
        else:
            context.SetContinuousState(speeds)


def multirotor_signals(raw: dict) -> dict:
    """Named signals of a multirotor run from the raw loggers' arrays (SI units).

    Adds ``position``, ``quaternion`` (w,x,y,z), ``velocity`` (world) and
    ``angular_velocity`` (body) from the plant state, the six diagnostics
    (``kernels.DIAGNOSTICS``), and ``desired_quaternion`` and ``f`` from the controller
    state. Without a motor model ``rotor_speed`` is sqrt(max(u, 0))."""
    logs = dict(raw)
    state = logs.pop("state")
    if "diagnostics" in logs:  # the controller's six diagnostics, stacked
        stacked = logs.pop("diagnostics")
        for name, rows in DIAGNOSTICS.slices().items():
            logs[name] = stacked[:, rows]
    logs["position"], logs["quaternion"], logs["velocity"], logs["angular_velocity"] = (
        split_free_body_log(state)
    )
    if "controller_state" in logs:
        xc = logs.pop("controller_state")
        logs["desired_quaternion"], logs["f"] = xc[:, :4], xc[:, 4:5]
    if "rotor_speed" not in logs:
        logs["rotor_speed"] = np.sqrt(np.maximum(logs["rotor_command"], 0.0))
    return logs


def simulate_multirotor(
    *,
    scenario: Scenario,
    duration_s: float | None = None,
    initial_rpy_rad: Sequence[float] | None = None,
    meshcat: Any = None,
    progress: bool = False,
    realtime_rate: float = 0.0,
    operator: Any = None,
    on_built: Callable[[Any], None] | None = None,
    **session: Any,
) -> SimulationResult:
    """Build and simulate a multirotor ``Scenario``; returns a ``SimulationResult``.

    ``operator``: see ``build_multirotor_diagram``; ``session``: ``session_buttons`` and
    ``live_panel`` of an interactive run, ``on_built`` (``core.simulation.simulate_scenario``).
    ``result.logs`` holds ``time`` and the signals of ``multirotor_signals``; on failure
    ``result.failure`` says when and why, and the logs run up to that time."""
    built = build_multirotor_diagram(
        scenario, initial_rpy_rad=initial_rpy_rad, meshcat=meshcat, operator=operator
    )
    return simulate_scenario(
        built,
        scenario,
        multirotor_signals,
        duration_s=duration_s,
        progress=progress,
        realtime_rate=realtime_rate,
        set_initial_conditions=lambda ctx: set_initial_conditions(built, ctx),
        what="vehicle",
        on_built=on_built,
        **session,
    )
