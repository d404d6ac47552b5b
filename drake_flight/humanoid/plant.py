"""Putting a humanoid (``RobotConfig``) into a ``MultibodyPlant``: parsing with joint
locking, joint actuators, thruster frames, and the plant-side helpers both humanoid
papers use (posed states, CoM of logged states, the joint-torque input)."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import MatrixGain

from drake_flight.core.errors import ConfigError
from drake_flight.core.faults import FaultKind, of_kind
from drake_flight.core.model_files import add_model_file
from drake_flight.core.quaternion import frame_with_z_axis


@dataclass
class PlantScratch:
    """A plant context and force buffer that a model evaluation overwrites entirely (the
    humanoid models' ``new_scratch()``; one per Drake context in the controllers)."""

    context: object
    forces: object


def add_robot(plant, config, model_path, prefix="robot"):
    """Add the robot to ``plant`` (not finalised); returns its model instance.

    Joints outside the joint groups are locked (URDF and SDF alike); every controlled
    joint gets a joint actuator if the model has none for it (effort limit
    ``config.joint_effort_limit_N_m``). Names are checked here (``ConfigError``)."""
    model_path = Path(model_path)
    model = add_model_file(plant, model_path, config.joint_names(), f"{prefix}.model_file")
    for kind_name, items in (("thrusters", config.thrusters), ("feet", config.feet)):
        for i, item in enumerate(items):
            if not plant.HasFrameNamed(item.frame, model):
                raise ConfigError(f"{prefix}.{kind_name}[{i}].frame",
                                  f"a frame of {model_path.name}", item.frame)
    for group in config.joint_groups:
        for j in group.joints:
            if not plant.HasJointNamed(j, model):
                raise ConfigError(f"{prefix}.joint_groups.{group.name}",
                                  f"joints of {model_path.name}", j)
            if plant.GetJointByName(j, model).num_velocities() != 1:
                raise ConfigError(f"{prefix}.joint_groups.{group.name}",
                                  "one-degree-of-freedom joints (revolute or prismatic)", j)
    if not plant.HasBodyNamed(config.base_link, model):
        raise ConfigError(f"{prefix}.base_link", f"a link of {model_path.name}",
                          config.base_link)
    actuated = {a.joint().name() for a in model_actuators(plant, model)}
    for name in config.joint_names():
        if name not in actuated:
            plant.AddJointActuator(f"{name}_actuator", plant.GetJointByName(name, model),
                                   config.joint_effort_limit_N_m)
    return model


def model_actuators(plant, model):
    """The joint actuators of ``model`` in actuation-input order (works before Finalize,
    where ``GetJointActuatorIndices(model)`` is still empty)."""
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    return [a for a in actuators if a.joint().model_instance() == model]


#: Finalised continuous plants of ``robot_plant``, by (robot, model file, weld).
_ROBOT_PLANTS = {}


def robot_plant(robot, model_path, prefix="robot", welded_frame=None):
    """(plant, model instance): a finalised continuous ``MultibodyPlant`` holding only the
    robot (``add_robot``), with ``welded_frame`` (a frame name of the robot) welded to the
    world if given. For controller models and analyses, which only read the plant
    (each on its own contexts): one is parsed per robot config, model file (its path,
    size and modification time) and weld, and shared; parsing the iCub costs ~35 ms."""
    model_path = Path(model_path)
    stat = model_path.stat() if model_path.is_file() else None
    key = (repr(robot), str(model_path), stat and (stat.st_size, stat.st_mtime_ns),
           welded_frame)
    if key not in _ROBOT_PLANTS:
        plant = MultibodyPlant(0.0)
        model = add_robot(plant, robot, model_path, prefix)
        if welded_frame is not None:
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(welded_frame, model))
        plant.Finalize()
        _ROBOT_PLANTS[key] = (plant, model)
    return _ROBOT_PLANTS[key]


def check_robot_model(robot, model_path, prefix="robot"):
    """Parse the robot into a plant (``robot_plant``): the model file, its frames, joints
    and base link are checked (``ConfigError``) before any diagram is built; returns the
    plant."""
    return robot_plant(robot, model_path, prefix)[0]


def check_within_limits(plant, joint_positions_rad, field):
    """``ConfigError`` unless every {joint: rad} of ``joint_positions_rad`` is within the
    model's position limits (``field`` names the values in the error)."""
    for name, value in joint_positions_rad.items():
        joint = plant.GetJointByName(name)
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if not lower <= value <= upper:
            raise ConfigError(f"{field}.{name}", f"a position within the model's limits "
                              f"[{lower:g}, {upper:g}] rad", value)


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
    lo = np.concatenate([plant.GetJointByName(j).position_lower_limits()
                         for j in robot.joint_names()])
    hi = np.concatenate([plant.GetJointByName(j).position_upper_limits()
                         for j in robot.joint_names()])
    return lo + margin, hi - margin


def effort_limits(plant, model, robot):
    """Effort limit (N m) of each controlled joint's actuator, in ``robot.joint_names()``
    order (inf where unlimited)."""
    limits = {a.joint().name(): a.effort_limit() for a in model_actuators(plant, model)}
    return np.array([limits.get(name, np.inf) for name in robot.joint_names()])


def limit_counts(logs, plant, model, robot, margin_rad=1e-3):
    """Logged samples (at run.log_period_s) with a controlled joint within ``margin_rad``
    of a position limit, and with a joint torque at its actuator's effort limit."""
    lo, hi = joint_limits(plant, robot)
    q = logs["joint_position"]
    at_limit = np.any((q <= lo + margin_rad) | (q >= hi - margin_rad), axis=1)
    tau = logs.get("joint_torque")
    saturated = np.zeros(len(q), bool) if tau is None else np.any(
        np.abs(tau) >= effort_limits(plant, model, robot) - 1e-9, axis=1)
    return {"joint_limit_samples": int(at_limit.sum()),
            "saturated_torque_samples": int(saturated.sum())}, saturated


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


def humanoid_signals(raw, model):
    """The signals both humanoid papers log, from the raw loggers' arrays: ``state`` is
    taken out and ``com_position``, ``joint_position`` (controlled joints, rad),
    ``base_quaternion`` (w, x, y, z), ``base_position`` and the position part of
    ``com_reference`` are added; returns (logs, states (N, nq + nv)).
    ``model``: a humanoid model (``plant``, ``context``, ``model``, ``joint_q``)."""
    logs = dict(raw)
    x = logs.pop("state")
    logs["com_position"] = com_positions(model.plant, model.context, model.model, x)
    logs["com_reference"] = logs["com_reference"][:, 0:3]
    logs["joint_position"] = x[:, model.joint_q]
    logs["base_quaternion"], logs["base_position"] = x[:, 0:4], x[:, 4:7]
    return logs, x


def com_tracking_error(logs):
    """|c - r| (N,): distance (m) of the CoM from its reference, per logged sample."""
    return np.linalg.norm(logs["com_position"] - logs["com_reference"], axis=1)


def com_positions(plant, context, model_instance, states):
    """CoM (N, 3) of ``model_instance`` for each logged plant state (N, nq + nv)."""
    com = []
    for x in states:
        plant.SetPositionsAndVelocities(context, model_instance, x)
        com.append(plant.CalcCenterOfMassPositionInWorld(context, [model_instance]))
    return np.array(com)


#: The push fault of both humanoid papers.
PUSH = FaultKind("a force on the base (world axes, at its origin) for duration_s", "",
                 3, "the force, N, world x y z")


class BaseForce(LeafSystem):
    """A force on the floating base at its origin (world axes): the scenario's push
    faults plus, if connected, the optional input ``operator_force`` (3, N); output
    ``generalized_force`` (nv) for the plant's applied-generalized-force input (the
    base's linear velocity is v[3:6] in Drake's floating-base layout)."""

    def __init__(self, *, nv, faults):
        super().__init__()
        self.nv, self.pushes = nv, tuple(of_kind(faults, "push"))
        self._operator = self.DeclareVectorInputPort("operator_force", 3)
        self.DeclareVectorOutputPort("generalized_force", nv, self._calc)

    def force(self, context):
        t = context.get_time()
        force = sum((np.asarray(f.value, float) for f in self.pushes if f.active(t)),
                    np.zeros(3))
        if self._operator.HasValue(context):
            force = force + self._operator.Eval(context)
        return force

    def _calc(self, context, output):
        generalized = np.zeros(self.nv)
        generalized[3:6] = self.force(context)
        output.SetFromVector(generalized)


def add_base_force(builder, plant, faults, operator_force=None):
    """A ``BaseForce`` on the plant's applied generalized force when the scenario pushes
    or an operator does (``operator_force``: a 3-vector port); returns its output port,
    or None."""
    if not of_kind(faults, "push") and operator_force is None:
        return None
    block = builder.AddNamedSystem("base_force", BaseForce(nv=plant.num_velocities(),
                                                           faults=faults))
    if operator_force is not None:
        builder.Connect(operator_force, block.GetInputPort("operator_force"))
    builder.Connect(block.get_output_port(), plant.get_applied_generalized_force_input_port())
    return block.get_output_port()
