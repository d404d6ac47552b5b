"""Putting a humanoid (``RobotConfig``) into a ``MultibodyPlant``: parsing with joint
locking, joint actuators, thruster frames, and the plant-side helpers both humanoid
papers use (posed states, joint and effort limits, the joint-torque input)."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.primitives import MatrixGain

from drake_flight.core.errors import ConfigError
from drake_flight.core.model_files import add_model_file, model_effort_limits
from drake_flight.core.quaternion import frame_with_z_axis


@dataclass
class PlantScratch:
    """A plant context and force buffer that a model evaluation overwrites entirely (the
    humanoid models' ``new_scratch()``; one per Drake context in the controllers), and
    ``terms``: a buffer the model may fill instead of allocating one per call."""

    context: object
    forces: object
    terms: object = None


def add_robot(plant, config, model_path, prefix="robot", drives=True):
    """Add the robot to ``plant`` (not finalised); returns its model instance.

    Joints outside the joint groups are locked (URDF and SDF alike); every controlled
    joint gets a joint actuator if the model has none for it (a URDF without
    transmissions). Its effort limit: ``config.effort_limits_N_m`` if it names the joint,
    else the model file's (URDF ``<limit effort>``, SDF ``<effort>``), else
    ``config.joint_effort_limit_N_m``. Its drive (rotor inertia, gear ratio: Drake's
    reflected inertia in the mass matrix; viscous friction: the joint's damping) is
    ``config.drives``' over the model file's; ``drives=False`` leaves every controlled
    joint without one (the links alone: no reflected inertia, no joint damping). Names are
    checked here (``ConfigError``)."""
    model_path = Path(model_path)
    model = add_model_file(plant, model_path, config.joint_names(), f"{prefix}.model_file")
    for kind_name, items in (("thrusters", config.thrusters), ("feet", config.feet)):
        for i, item in enumerate(items):
            if not plant.HasFrameNamed(item.frame, model):
                raise ConfigError(
                    f"{prefix}.{kind_name}[{i}].frame", f"a frame of {model_path.name}", item.frame
                )
    for group in config.joint_groups:
        for j in group.joints:
            if not plant.HasJointNamed(j, model):
                raise ConfigError(
                    f"{prefix}.joint_groups.{group.name}", f"joints of {model_path.name}", j
                )
            if plant.GetJointByName(j, model).num_velocities() != 1:
                raise ConfigError(
                    f"{prefix}.joint_groups.{group.name}",
                    "one-degree-of-freedom joints (revolute or prismatic)",
                    j,
                )
    if not plant.HasBodyNamed(config.base_link, model):
        raise ConfigError(f"{prefix}.base_link", f"a link of {model_path.name}", config.base_link)
    actuators = {a.joint().name(): a for a in model_actuators(plant, model)}
    from_file = model_effort_limits(model_path)
    for name in config.joint_names():
        limit = config.effort_limits_N_m.get(
            name, from_file.get(name, config.joint_effort_limit_N_m)
        )
        if name in actuators:
            actuators[name].set_effort_limit(limit)
        else:
            actuators[name] = plant.AddJointActuator(
                f"{name}_actuator", plant.GetJointByName(name, model), limit
            )
    for drive in config.drives:
        for name in config.expand_joints(drive.joints):
            actuators[name].set_default_rotor_inertia(drive.rotor_inertia_kg_m2)
            actuators[name].set_default_gear_ratio(drive.gear_ratio)
            if drive.viscous_friction_N_m_s_per_rad >= 0:
                actuators[name].joint().set_default_damping(drive.viscous_friction_N_m_s_per_rad)
    if not drives:
        for name in config.joint_names():
            actuators[name].set_default_rotor_inertia(0.0)
            actuators[name].joint().set_default_damping(0.0)
    return model


def model_actuators(plant, model):
    """The joint actuators of ``model`` in actuation-input order (works before Finalize,
    where ``GetJointActuatorIndices(model)`` is still empty)."""
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    return [a for a in actuators if a.joint().model_instance() == model]


def check_within_limits(plant, joint_positions_rad, field):
    """``ConfigError`` unless every {joint: rad} of ``joint_positions_rad`` is within the
    model's position limits (``field`` names the values in the error)."""
    for name, value in joint_positions_rad.items():
        joint = plant.GetJointByName(name)
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if not lower <= value <= upper:
            raise ConfigError(
                f"{field}.{name}",
                f"a position within the model's limits [{lower:g}, {upper:g}] rad",
                value,
            )


def connect_joint_torques(builder, plant, model, robot, torque_port):
    """Connect ``torque_port`` (one torque per controlled joint, N m, in
    ``robot.joint_names()`` order) to the plant's actuation input of ``model``; a
    permutation gain is inserted only if the actuators are in another order."""
    names = robot.joint_names()
    order = [a.joint().name() for a in model_actuators(plant, model)]
    port = plant.get_actuation_input_port(model)
    if order == names:
        builder.Connect(torque_port, port)
        return
    B = np.zeros((len(order), len(names)))
    for row, name in enumerate(order):
        if name in names:
            B[row, names.index(name)] = 1.0
    gain = builder.AddNamedSystem("joint_torque_to_actuators", MatrixGain(B))
    builder.Connect(torque_port, gain.get_input_port())
    builder.Connect(gain.get_output_port(), port)


def joint_limits(plant, robot, margin=0.0):
    """(lower, upper) position limits (rad) of the controlled joints, ``margin`` inside."""
    lo = np.concatenate(
        [plant.GetJointByName(j).position_lower_limits() for j in robot.joint_names()]
    )
    hi = np.concatenate(
        [plant.GetJointByName(j).position_upper_limits() for j in robot.joint_names()]
    )
    return lo + margin, hi - margin


def effort_limits(plant, model, robot):
    """Effort limit (N m) of each controlled joint's actuator, in ``robot.joint_names()``
    order (inf where unlimited)."""
    limits = {a.joint().name(): a.effort_limit() for a in model_actuators(plant, model)}
    return np.array([limits.get(name, np.inf) for name in robot.joint_names()])


def thruster_frame_pose(plant, model, thruster):
    """X_BP: pose in its body of a frame whose +z is the thrust direction (for Propeller)."""
    frame = plant.GetFrameByName(thruster.frame, model)
    R_FP = RotationMatrix(frame_with_z_axis(thruster.axis))
    return frame.body(), frame.GetFixedPoseInBodyFrame() @ RigidTransform(R_FP)


def posed_context(plant, model, joint_positions_rad=None, state=None):
    """A new plant context at ``state`` (or the default state), with the named joints of
    ``joint_positions_rad`` ({name: rad}) set."""
    context = plant.CreateDefaultContext()
    if state is not None:
        plant.SetPositionsAndVelocities(context, state)
    for name, value in (joint_positions_rad or {}).items():
        plant.GetJointByName(name, model).set_angle(context, value)
    return context
