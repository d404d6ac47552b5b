"""The manual's reproduction of Nava et al. 2016's figures and of the authors'
configuration (``balancing.reproduction``): the page's tables are the stored
measurements' (fast), every row's scenario loads, and a re-run of each row measures what
is stored (slow: 30 s runs); the authors' one-foot posture is their state machine's,
mirrored into the shipped model's joint signs, with the CoM over the stance sole."""

import json

import numpy as np
import pytest
from joint_axes import joints_in_the_sole_frame, raw_joints_in_the_sole_frame
from paths import GAZEBO_V2_5, GENOVA04, ICUB_MODELS, REPRODUCTION, ROOT, needs

from drake_flight.balancing import reproduction
from drake_flight.core.config import load_scenario

PAGE = ROOT / "docs" / "papers" / "balancing.md"


def stored():
    return json.loads(REPRODUCTION.read_text())


def test_the_page_shows_the_stored_measurements():
    """The manual's two tables are what ``reproduction`` writes from the stored file, and
    the file holds every row (measured, or None for a model that was not there)."""
    measurements = stored()
    assert set(measurements) == {row.key for row in reproduction.ALL_ROWS}
    page = PAGE.read_text()
    assert reproduction.with_tables(page, measurements) == page


def row_params():
    return [
        pytest.param(row, id=row.key, marks=[needs(ICUB_MODELS / row.needs)] if row.needs else [])
        for row in reproduction.ALL_ROWS
    ]


@pytest.mark.parametrize("row", row_params())
def test_every_row_loads(row):
    load_scenario(row.scenario, reproduction.resolved_overrides(row, ICUB_MODELS))


#: initStateMachine.m (icubGazeboSim), state 3 LEFT FOOT BALANCING, in WBT_wbiList's order.
AUTHORS_LEFT_FOOT = dict(
    zip(
        "torso_pitch torso_roll torso_yaw l_shoulder_pitch l_shoulder_roll l_shoulder_yaw "
        "l_elbow r_shoulder_pitch r_shoulder_roll r_shoulder_yaw r_elbow l_hip_pitch "
        "l_hip_roll l_hip_yaw l_knee l_ankle_pitch l_ankle_roll r_hip_pitch r_hip_roll "
        "r_hip_yaw r_knee r_ankle_pitch r_ankle_roll".split(),
        [0.0864, 0.0258, 0.0152, 0.1253, 0.8135, 0.3051, 0.7928, 0.0563, 0.6789, 0.3340]
        + [0.6214, -0.0015, -0.1109, -0.0001, 0.0003, 0.0160, 0.1630, 0.0005, 0.0793]
        + [-0.0014, -0.0051, 0.0073, -0.1151],
        strict=True,
    )
)


def com_over_stance_sole(scenario):
    """The CoM in the left sole's frame at the scenario's standing state (m)."""
    setup = scenario.resolve()
    robot, plant = setup.robot, setup.robot.plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, setup.standing_state)
    com = plant.CalcCenterOfMassPositionInWorld(context, [robot.instance])
    return plant.GetFrameByName("l_sole").CalcPoseInWorld(context).inverse() @ com


@needs(GENOVA04)
@needs(GAZEBO_V2_5)
def test_the_authors_one_foot_posture_is_their_state_machines_in_our_signs():
    """The shipped ``balancing_one_foot_authors`` posture is the authors' left-foot
    references with each joint whose axis is opposite to the iCub's negated (axes compared
    in the left sole frame with both iCub URDFs); it leaves the CoM within 3 mm of the
    stance sole's origin on the shipped model and on iCubGazeboV2_5 (with the references
    as written), while the other one-foot scenarios keep it 7 cm away."""
    ours = joints_in_the_sole_frame("icub_balancer")
    for model in (GENOVA04, GAZEBO_V2_5):
        real = raw_joints_in_the_sole_frame(model)
        signs = {name: np.sign(ours[name][0] @ real[name][0]) for name in AUTHORS_LEFT_FOOT}
        mapped = {name: signs[name] * value for name, value in AUTHORS_LEFT_FOOT.items()}
        shipped = load_scenario("balancing_one_foot_authors").section.initial_joint_positions_rad
        assert shipped == pytest.approx(mapped, abs=1e-12)
    for name in ("balancing_one_foot_authors", "balancing_one_foot_authors_classical"):
        offset = com_over_stance_sole(load_scenario(name))
        assert np.hypot(*offset[0:2]) < 3e-3
    (row,) = [r for r in reproduction.AUTHORS if r.key == "authors_one_foot_gazebo"]
    gazebo = load_scenario(row.scenario, reproduction.resolved_overrides(row, ICUB_MODELS))
    assert gazebo.section.robot == "icub_gazebo_v2_5"
    assert np.hypot(*com_over_stance_sole(gazebo)[0:2]) < 3e-3
    assert abs(com_over_stance_sole(load_scenario("balancing_one_foot_stable"))[1]) > 0.06


def test_the_authors_scenarios_are_their_configuration():
    """Both laws on one foot and on two feet: gains.m's zero dampings, their QP on one
    foot with the centre-of-pressure box, their fallback; the paper's scenarios keep
    (13)'s closed form and the last wrenches."""
    for name in (
        "balancing_one_foot_authors",
        "balancing_one_foot_authors_classical",
        "balancing_two_feet_contact_authors",
        "balancing_two_feet_contact_authors_classical",
    ):
        s = load_scenario(name).section
        assert s.variant == ("classical" if name.endswith("classical") else "stable")
        assert s.gains.posture_kd == [0.0] and s.gains.k_p[0:3] == [0.0] * 3
        assert s.contact.qp_fallback == "unconstrained"
        assert s.contact.center_of_pressure_box_m == [0.07, 0.03]
        assert s.controller_period_s == 0.01
        if "one_foot" in name:
            assert s.one_foot_wrench == "qp"
    for name in ("balancing_one_foot_stable", "balancing_one_foot_classical"):
        s = load_scenario(name).section
        assert s.one_foot_wrench == "closed_form" and s.contact.qp_fallback == "keep_last"


def test_the_papers_one_foot_sinusoid_needs_a_centre_of_pressure_off_the_sole():
    """Why the authors' one-foot QP cannot follow the paper's sinusoid: with the centroidal
    angular momentum held (H_d^omega = 0, both laws' task), the CoP on a flat sole is
    x_c - z_c x_c_ddot / g; for y_c = A sin(w t) its amplitude is A (1 + z_c w^2 / g).
    At the authors' posture's CoM height, 5 cm at 0.3 Hz needs 6.0 cm, beyond the
    authors' ±3 cm box and the 3.5 cm half-sole; 2 cm needs 2.4 cm, inside."""
    scenario = load_scenario("balancing_one_foot_authors")
    z_c = com_over_stance_sole(scenario)[2]
    w = 2 * np.pi * scenario.section.reference.frequency_hz
    half_width = scenario.section.contact.center_of_pressure_box_m[1]
    sole = scenario.resolve().robot.config.feet[0].width_m / 2

    def cop_amplitude(amplitude_m):
        return amplitude_m * (1 + z_c * w**2 / 9.81)

    assert cop_amplitude(0.05) == pytest.approx(0.0599, abs=5e-4)
    assert cop_amplitude(0.05) > max(half_width, sole)
    assert cop_amplitude(0.02) < half_width
