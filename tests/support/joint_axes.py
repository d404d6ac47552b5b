"""Joint axes and ranges of iCub models in the left sole frame, to compare a shipped model
with the real iCub URDFs (which joints are mirrored)."""

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_flight.humanoid.plant import add_robot
from drake_flight.humanoid.robot import load_robot


def joints_in_the_sole_frame(name, model_file=None):
    """{joint: (axis in the left sole frame at the zero configuration, lower, upper,
    effort limit, reflected inertia)} of a robot's controlled joints."""
    robot, path = load_robot(name, model_file)
    plant = MultibodyPlant(0.0)
    model = add_robot(plant, robot, path)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    R_WS = plant.GetFrameByName("l_sole", model).CalcPoseInWorld(context).rotation().matrix()
    actuators = {
        plant.get_joint_actuator(a).joint().name(): plant.get_joint_actuator(a)
        for a in plant.GetJointActuatorIndices(model)
    }
    out = {}
    for name in robot.joint_names():
        joint = plant.GetJointByName(name, model)
        R_WF = joint.frame_on_child().CalcPoseInWorld(context).rotation().matrix()
        actuator = actuators[name]
        out[name] = (
            R_WS.T @ R_WF @ joint.revolute_axis(),
            joint.position_lower_limits()[0],
            joint.position_upper_limits()[0],
            actuator.effort_limit(),
            actuator.default_rotor_inertia() * actuator.default_gear_ratio() ** 2,
        )
    return out


def raw_joints_in_the_sole_frame(path):
    """{joint: (axis in the left sole frame at the zero configuration, lower, upper)} of
    every revolute joint of a model file, as parsed (nothing locked)."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(path))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    R_WS = plant.GetFrameByName("l_sole").CalcPoseInWorld(context).rotation().matrix()
    out = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.type_name() == "revolute":
            R_WF = joint.frame_on_child().CalcPoseInWorld(context).rotation().matrix()
            out[joint.name()] = (
                R_WS.T @ R_WF @ joint.revolute_axis(),
                joint.position_lower_limits()[0],
                joint.position_upper_limits()[0],
            )
    return out
