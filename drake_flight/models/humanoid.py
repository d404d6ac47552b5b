"""Humanoid robot descriptions: any URDF/SDF plus a small YAML naming its jets and joints.

The YAML (``RobotConfig``) names the model file (relative to the YAML, or absolute), the
floating base link, the thrusters (frame, unit thrust axis in that frame, thrust limits
in N) and the controlled joints in groups; revolute joints of the model that no group
names are locked (turned into fixed joints before parsing). ``models/sdf/icub_flyer.yaml``
is the shipped example; for the real iRonCub-Mk1 the jets are ``l_arm_jet_turbine``,
``r_arm_jet_turbine``, ``chest_l_jet_turbine``, ``chest_r_jet_turbine`` with axis -z.
"""

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser

from drake_flight.errors import ConfigError
from drake_flight.math.quaternion import frame_with_z_axis
from drake_flight.models import MODELS_DIR
from drake_flight.scenarios.validation import check_unit_vector


@dataclass
class ThrusterConfig:
    frame: str = ""
    axis: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])  # in the frame
    max_thrust_N: float = 100.0
    min_thrust_N: float = 0.0


@dataclass
class FootConfig:
    """A foot: its sole frame (origin at the sole centre, z up out of the ground) and the
    rectangular sole (m) that bounds the centre of pressure."""

    name: str = ""
    frame: str = ""
    length_m: float = 0.15  # along the sole frame's x
    width_m: float = 0.07  # along its y


@dataclass
class JointGroup:
    name: str = ""
    joints: list[str] = field(default_factory=list)


@dataclass
class RobotConfig:
    model_file: str = ""
    base_link: str = "root_link"
    thrusters: list[ThrusterConfig] = field(default_factory=list)
    feet: list[FootConfig] = field(default_factory=list)
    joint_groups: list[JointGroup] = field(default_factory=list)

    def joint_names(self):
        return [j for g in self.joint_groups for j in g.joints]


def load_robot(name_or_path, model_file=None, prefix="robot"):
    """(RobotConfig, absolute model path) from a shipped name or a YAML path.

    ``model_file`` replaces the YAML's model file (e.g. a user's copy of a URDF).
    """
    path = Path(name_or_path)
    if not path.suffix:
        path = MODELS_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ConfigError(prefix, "a shipped robot name (models/sdf/<name>.yaml) or a robot "
                          "YAML file", str(name_or_path))
    try:
        config = yaml_load_typed(schema=RobotConfig, filename=str(path))
    except RuntimeError as e:
        raise ConfigError(str(path), "a robot YAML (model_file, base_link, thrusters, "
                          "joint_groups)", str(e)) from e
    model = Path(model_file or config.model_file)
    if not model.is_absolute():
        model = (path.parent if not model_file else Path.cwd()) / model
    if not model.is_file():
        raise ConfigError(f"{prefix}.model_file", "an existing URDF or SDF file", str(model))
    for i, t in enumerate(config.thrusters):
        check_unit_vector(t.axis, f"{prefix}.thrusters[{i}].axis")
        if not 0 <= t.min_thrust_N < t.max_thrust_N:
            raise ConfigError(f"{prefix}.thrusters[{i}]", "0 <= min_thrust_N < max_thrust_N",
                              [t.min_thrust_N, t.max_thrust_N])
    names = config.joint_names()
    if len(set(names)) != len(names) or not names:
        raise ConfigError(f"{prefix}.joint_groups", "distinct joint names, at least one", names)
    return config, model


def _locked_urdf_text(model_path, keep):
    """URDF text with every revolute/prismatic/continuous joint not in ``keep`` fixed."""
    tree = ET.parse(model_path)
    for joint in tree.getroot().iter("joint"):
        if joint.get("type") in ("revolute", "continuous", "prismatic") \
                and joint.get("name") not in keep:
            joint.set("type", "fixed")
            for tag in ("axis", "limit", "dynamics"):
                for child in joint.findall(tag):
                    joint.remove(child)
    return ET.tostring(tree.getroot(), encoding="unicode")


def add_robot(plant, config, model_path, prefix="robot"):
    """Add the robot to ``plant`` (not finalised); returns its model instance.

    For a URDF, joints outside the joint groups are locked. Names are checked here.
    """
    parser = Parser(plant)
    parser.package_map().PopulateFromFolder(str(Path(model_path).parent))
    if str(model_path).endswith(".urdf"):
        model = parser.AddModelsFromString(_locked_urdf_text(model_path,
                                                             set(config.joint_names())),
                                           "urdf")[0]
    else:
        model = parser.AddModels(str(model_path))[0]
    for kind, items in (("thrusters", config.thrusters), ("feet", config.feet)):
        for i, item in enumerate(items):
            if not plant.HasFrameNamed(item.frame, model):
                raise ConfigError(f"{prefix}.{kind}[{i}].frame",
                                  f"a frame of {Path(model_path).name}", item.frame)
    for group in config.joint_groups:
        for j in group.joints:
            if not plant.HasJointNamed(j, model):
                raise ConfigError(f"{prefix}.joint_groups.{group.name}",
                                  f"joints of {Path(model_path).name}", j)
    if not plant.HasBodyNamed(config.base_link, model):
        raise ConfigError(f"{prefix}.base_link", f"a link of {Path(model_path).name}",
                          config.base_link)
    return model


def thruster_frame_pose(plant, model, thruster):
    """X_BP: pose in its body of a frame whose +z is the thrust direction (for Propeller)."""
    frame = plant.GetFrameByName(thruster.frame, model)
    R_FP = RotationMatrix(frame_with_z_axis(thruster.axis))
    return frame.body(), frame.GetFixedPoseInBodyFrame() @ RigidTransform(R_FP)
