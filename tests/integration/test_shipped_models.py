"""The shipped iCub models against the real one (iCubGenova04, robotology/icub-models):
every controlled joint's axis and range, its effort limit and its drive."""

import numpy as np
import pytest
from joint_axes import joints_in_the_sole_frame, raw_joints_in_the_sole_frame
from paths import GAZEBO_V2_5, GENOVA04, needs
from pydrake.multibody.plant import MultibodyPlant

from drake_flight.humanoid.plant import add_robot
from drake_flight.humanoid.robot import load_robot


@needs(GENOVA04)
@pytest.mark.parametrize("shipped", ["icub_balancer", "icub_flyer"])
def test_every_controlled_joint_matches_icub_genova04_mirrored_by_its_axis(shipped):
    """Each joint's axis is the iCub's or its opposite (|cos| > 0.9 in the left sole frame);
    its range is the iCub's (to 2 mrad), negated where the axis is; where iCubGenova04's
    robot YAML controls the joint too, the effort limit and the drive's reflected inertia
    are the same."""
    ours = joints_in_the_sole_frame(shipped)
    real = raw_joints_in_the_sole_frame(GENOVA04)
    real_drives = joints_in_the_sole_frame("icub_genova04", GENOVA04)
    for name, (axis, lower, upper, effort, reflected) in ours.items():
        real_axis, real_lower, real_upper = real[name]
        cos = float(axis @ real_axis)
        assert abs(cos) > 0.9, f"{name}: axis {axis} vs the iCub's {real_axis}"
        expected = (real_lower, real_upper) if cos > 0 else (-real_upper, -real_lower)
        np.testing.assert_allclose((lower, upper), expected, atol=2e-3, err_msg=name)
        if name in real_drives:
            assert effort == pytest.approx(real_drives[name][3]), name
            assert reflected == pytest.approx(real_drives[name][4], rel=1e-9), name


@needs(GAZEBO_V2_5)
def test_the_gazebo_robot_yaml_has_the_gazebo_models_damping_and_no_drives():
    """``icub_gazebo_v2_5`` on the user's iCubGazeboV2_5.urdf: the 23 joints of the
    paper, each with the URDF's viscous damping (1.0 N m s/rad on the legs, torso and arm
    joints) and no reflected rotor inertia (Gazebo simulated the links alone); the axes
    are iCubGenova04's."""
    ours = joints_in_the_sole_frame("icub_gazebo_v2_5", GAZEBO_V2_5)
    real = raw_joints_in_the_sole_frame(GENOVA04) if GENOVA04.exists() else None
    assert len(ours) == 23
    robot, path = load_robot("icub_gazebo_v2_5", GAZEBO_V2_5)
    plant = MultibodyPlant(0.001)
    model = add_robot(plant, robot, path)
    plant.Finalize()
    for name, (axis, *_rest, reflected) in ours.items():
        assert plant.GetJointByName(name, model).default_damping() == pytest.approx(1.0), name
        assert reflected == 0.0, name
        if real is not None:
            assert float(axis @ real[name][0]) == pytest.approx(1.0, abs=1e-6), name
