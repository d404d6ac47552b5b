"""Bad input, table-driven: every case exits with status 2 before simulating, names the
dotted field (and what was expected), prints no traceback and writes no run folder."""

import pytest

from drake_flight.cli import main

HEX, FLY, BAL = "hexarotor_three_phase", "flying_humanoid_sim1", "balancing_one_foot_stable"

# (scenario, --set overrides, the field the message must name)
OVERRIDES = [
    # the shared run block
    (HEX, ["run.duration_s=-3"], "run.duration_s"),
    (HEX, ["run.duration_s=.inf"], "run.duration_s"),
    (HEX, ["run.duration_s=.nan"], "run.duration_s"),
    (HEX, ["run.duration_s=abc"], "run.duration_s"),
    (HEX, ["run.random_seed=-1"], "run.random_seed"),
    (HEX, ["run.random_seed=1.5"], "run.random_seed"),
    (HEX, ["run.random_seed=5000000000"], "run.random_seed"),
    (FLY, ["run.plant.time_step=-1"], "run.plant.time_step"),
    (BAL, ["run.log_period_s=-1"], "run.log_period_s"),
    (FLY, ["run.log_period_s=0"], "run.log_period_s"),
    (HEX, ["run.log_period_s=100"], "run.log_period_s"),
    (HEX, ["run.simulator.integration_scheme=bogus"], "run.simulator.integration_scheme"),
    (HEX, ["run.simulator.accuracy=0"], "run.simulator.accuracy"),
    (FLY, ["run.visualization.publish_period=0"], "run.visualization.publish_period"),
    (HEX, ["run.visualization.publish_contacts=3"], "run.visualization.publish_contacts"),
    (HEX, ["run.limits.max_tilt_deg=-5"], "run.limits.max_tilt_deg"),
    (HEX, ["run.dureation_s=3"], "run.dureation_s"),
    (HEX, ["multirotor.duration_s=3"], "multirotor.duration_s"),  # moved to run:
    # multirotor
    (HEX, ["multirotor.controller.gains.k_pp=abc"], "multirotor.controller.gains.k_pp"),
    (HEX, ["multirotor.controller.gains.k_pp=0"], "multirotor.controller.gains.k_pp"),
    (HEX, ["multirotor.controller.gains.k_delta=.nan"], "multirotor.controller.gains.k_delta"),
    (HEX, ["multirotor.controller.gains.k_q=-1"], "multirotor.controller.gains.k_q"),
    (HEX, ["multirotor.controller.period_s=-0.002"], "multirotor.controller.period_s"),
    (HEX, ["multirotor.controller.period_s=0"], "multirotor.controller.period_s"),
    (
        HEX,
        ["multirotor.controller.initial_force_fraction=0"],
        "multirotor.controller.initial_force_fraction",
    ),
    (HEX, ["multirotor.initial_position_m=[0, 0]"], "multirotor.initial_position_m"),
    (HEX, ["multirotor.initial_position_m=[0, .nan, 0]"], "multirotor.initial_position_m"),
    (HEX, ["multirotor.initial_rpy_rad=[0, 0, .inf]"], "multirotor.initial_rpy_rad"),
    (HEX, ["multirotor.phases=[]"], "multirotor.phases"),
    (HEX, ["multirotor.phases.1.start_s=0"], "multirotor.phases[1].start_s"),
    (HEX, ["multirotor.phases.0.start_s=1"], "multirotor.phases[0].start_s"),
    (
        HEX,
        ["multirotor.phases.0.zero_moment_direction=[0, 0, 2]"],
        "multirotor.phases[0].zero_moment_direction",
    ),
    (
        HEX,
        ["multirotor.phases.0.reference_position_m=[1, 2]"],
        "multirotor.phases[0].reference_position_m",
    ),
    (HEX, ["multirotor.phases.2.k_q=-1"], "multirotor.phases[2].k_q"),
    (HEX, ["multirotor.phases.5.k_q=1"], "multirotor.phases.5"),
    (
        HEX,
        ["multirotor.nonidealities.feedback_delay.delay_s=0.013"],
        "multirotor.nonidealities.feedback_delay.delay_s",
    ),
    (
        HEX,
        ["multirotor.nonidealities.feedback_sampling.rate_hz=0"],
        "multirotor.nonidealities.feedback_sampling.rate_hz",
    ),
    (
        HEX,
        ["multirotor.nonidealities.esc_quantization.bits=0"],
        "multirotor.nonidealities.esc_quantization.bits",
    ),
    (
        HEX,
        ["multirotor.nonidealities.motor.time_constant_s=-1"],
        "multirotor.nonidealities.motor.time_constant_s",
    ),
    (
        HEX,
        ["multirotor.nonidealities.measurement_noise.position_m=-1"],
        "multirotor.nonidealities.measurement_noise.position_m",
    ),
    (
        HEX,
        ["multirotor.nonidealities.rotor_noise.relative_std=-0.1"],
        "multirotor.nonidealities.rotor_noise.relative_std",
    ),
    (HEX, ["multirotor.vehicle=no_such_vehicle"], "multirotor.vehicle"),
    (
        HEX,
        ["multirotor.initial_attitude_grid_rpy_rad=[[0, 0]]"],
        "multirotor.initial_attitude_grid_rpy_rad[0]",
    ),
    (HEX, ["multirotor.ground=maybe"], "multirotor.ground"),
    (HEX, ["multirotor.controler.period_s=0.1"], "multirotor.controler"),
    # flying humanoid
    (
        FLY,
        ["flying_humanoid.initial_joint_positions_rad.l_elbow=.nan"],
        "flying_humanoid.initial_joint_positions_rad.l_elbow",
    ),
    (
        FLY,
        ["flying_humanoid.initial_joint_positions_rad.no_joint=0.1"],
        "flying_humanoid.initial_joint_positions_rad",
    ),
    (
        FLY,
        ["flying_humanoid.reference.switch_times_s=[-5]"],
        "flying_humanoid.reference.switch_times_s",
    ),
    (
        FLY,
        ["flying_humanoid.reference.switch_times_s=[3, 2]"],
        "flying_humanoid.reference.switch_times_s",
    ),
    (
        FLY,
        ["flying_humanoid.reference.velocities_m_s=[[0, 0, .nan], [1, 0, 0]]"],
        "flying_humanoid.reference.velocities_m_s[0]",
    ),
    (FLY, ["flying_humanoid.reference.kind=spiral"], "flying_humanoid.reference.kind"),
    (
        FLY,
        ["flying_humanoid.reference.kind=helix", "flying_humanoid.reference.radius_m=0"],
        "flying_humanoid.reference.radius_m",
    ),
    (
        FLY,
        ["flying_humanoid.reference.kind=helix", "flying_humanoid.reference.climb_m_s=.inf"],
        "flying_humanoid.reference.climb_m_s",
    ),
    (
        FLY,
        ["flying_humanoid.controller.integral_form=19"],
        "flying_humanoid.controller.integral_form",
    ),
    (FLY, ["flying_humanoid.controller.solver=cvx"], "flying_humanoid.controller.solver"),
    (
        FLY,
        ["flying_humanoid.controller.model_error_factor=0"],
        "flying_humanoid.controller.model_error_factor",
    ),
    (
        FLY,
        ["flying_humanoid.controller.gains.k_p=[5, 5, 5, 50, -1, 50]"],
        "flying_humanoid.controller.gains.k_p",
    ),
    (
        FLY,
        ["flying_humanoid.controller.gains.posture=[1, 2]"],
        "flying_humanoid.controller.gains.posture",
    ),
    (
        FLY,
        ["flying_humanoid.controller.max_qp_failure_ticks=-1"],
        "flying_humanoid.controller.max_qp_failure_ticks",
    ),
    (FLY, ["flying_humanoid.torque_loop.k_i=0"], "flying_humanoid.torque_loop.k_i"),
    # the loops tick on plant steps (2 ms by default)
    (FLY, ["flying_humanoid.torque_loop.period_s=0.003"], "flying_humanoid.torque_loop.period_s"),
    (FLY, ["flying_humanoid.controller.period_s=0.005"], "flying_humanoid.controller.period_s"),
    (FLY, ["flying_humanoid.initial_posture=float"], "flying_humanoid.initial_posture"),
    (
        FLY,
        ["flying_humanoid.orientation_yaw_offset_deg=.nan"],
        "flying_humanoid.orientation_yaw_offset_deg",
    ),
    (
        FLY,
        ["flying_humanoid.sensor_noise.joint_position_rad=-1"],
        "flying_humanoid.sensor_noise.joint_position_rad",
    ),
    (FLY, ["flying_humanoid.robot=no_such_robot"], "flying_humanoid.robot"),
    (FLY, ["flying_humanoid.robot_model_file=/no/such.urdf"], "flying_humanoid.robot.model_file"),
    # balancing
    (BAL, ["balancing.variant=robust"], "balancing.variant"),
    (BAL, ["balancing.setup=water"], "balancing.setup"),
    (BAL, ["balancing.feet=[left, left]"], "balancing.feet"),
    (BAL, ["balancing.pseudo_inverse=damped"], "balancing.pseudo_inverse"),
    (
        BAL,
        ["balancing.initial_joint_positions_rad.l_knee=-0.5"],
        "balancing.initial_joint_positions_rad.l_knee",
    ),  # outside the knee range
    (BAL, ["balancing.gains.classical_posture=scaled"], "balancing.gains.classical_posture"),
    (BAL, ["balancing.joint_torque_limit_N_m=-1"], "balancing.joint_torque_limit_N_m"),
    (BAL, ["balancing.reference.ramp_s=-5"], "balancing.reference.ramp_s"),
    (BAL, ["balancing.reference.amplitude_m=-0.05"], "balancing.reference.amplitude_m"),
    (BAL, ["balancing.reference.frequency_hz=0"], "balancing.reference.frequency_hz"),
    (BAL, ["balancing.reference.axis=3"], "balancing.reference.axis"),
    (BAL, ["balancing.gains.k_p=[1, 1, 1]"], "balancing.gains.k_p"),
    (BAL, ["balancing.gains.posture_kp=0"], "balancing.gains.posture_kp"),
    (BAL, ["balancing.contact.friction_coefficient=0"], "balancing.contact.friction_coefficient"),
    (
        BAL,
        ["balancing.contact.center_of_pressure_fraction=2"],
        "balancing.contact.center_of_pressure_fraction",
    ),
    (BAL, ["balancing.contact.max_qp_failure_ticks=-2"], "balancing.contact.max_qp_failure_ticks"),
    (BAL, ["balancing.ground_friction_coefficient=5"], "balancing.ground_friction_coefficient"),
    (BAL, ["balancing.controller_period_s=0"], "balancing.controller_period_s"),
    # a controller faster than the plant, or off its steps (the plant steps at 2 ms)
    (BAL, ["balancing.controller_period_s=0.001"], "balancing.controller_period_s"),
    (BAL, ["balancing.controller_period_s=0.003"], "balancing.controller_period_s"),
    (
        BAL,
        ["balancing.initial_joint_velocities_rad_s.l_knee=.inf"],
        "balancing.initial_joint_velocities_rad_s.l_knee",
    ),
    (BAL, ["balancing.sensor_noise.base_position_m=-1"], "balancing.sensor_noise.base_position_m"),
    # faults
    (HEX, ["faults=[{time_s: 1, kind: rotor_off, target: 9}]"], "faults[0].target"),
    (FLY, ["faults=[{time_s: 1, kind: jet_cap, target: 1}]"], "faults[0].value"),
    (BAL, ["faults=[{time_s: 1, kind: rotor_off, target: 1}]"], "faults[0].kind"),
]


@pytest.mark.parametrize(
    "scenario,overrides,field", OVERRIDES, ids=[" ".join(o) for _, o, _ in OVERRIDES]
)
def test_bad_override_exits_2_naming_the_field(tmp_path, capsys, scenario, overrides, field):
    argv = ["run", scenario, "--out", str(tmp_path / "out"), "--quiet"]
    for text in overrides:
        argv += ["--set", text]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"invalid scenario: {field}" in err and "expected" in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def cli_cases(tmp_path):
    """(argv, the text the message must contain) for files and command-line options."""
    models = __import__("drake_flight.core.resources", fromlist=["x"]).MODELS_DIR
    vehicle = (models / "tilted_hexarotor.yaml").read_text()
    robot = (
        (models / "icub_balancer.yaml")
        .read_text()
        .replace("model_file: icub_balancer.sdf", f"model_file: {models / 'icub_balancer.sdf'}")
    )
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)))
    existing_file = write(tmp_path, "a_file", "not a folder")
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    return [
        (["run", "no_such_scenario"], "SCENARIO"),
        (["run", str(binary)], "a UTF-8 scenario YAML file"),
        (
            ["run", str(write(tmp_path, "syntax.yaml", "multirotor: [\n"))],
            "syntax.yaml:2:1: expected valid YAML",
        ),
        (["run", str(write(tmp_path, "list.yaml", "- 1\n- 2\n"))], "<top level>"),
        (["run", str(write(tmp_path, "none.yaml", "name: x\n"))], "exactly one paper"),
        (
            ["run", str(write(tmp_path, "two.yaml", "multirotor: {}\nbalancing: {}\n"))],
            "exactly one paper",
        ),
        (["run", str(write(tmp_path, "typo.yaml", "multirotr: {}\n"))], "multirotr"),
        (["run", HEX, "--set", "no_equals_sign"], "--set"),
        (["run", HEX, "--duration", "inf"], "--duration"),
        (["run", HEX, "--duration", "-1"], "--duration"),
        (["run", HEX, "--rate", "0", "--meshcat"], "--rate"),
        (["run", HEX, "--interactive"], "--interactive"),
        (["run", HEX, "--replay-controls", str(tmp_path / "none.npz")], "--replay-controls"),
        (
            ["run", "hexarotor_attitude_grid", "--replay-controls", str(tmp_path / "x.npz")],
            "--replay-controls",
        ),
        (["run", HEX, "--out", str(existing_file)], "--out"),
        (["run", HEX, "--out", str(foreign)], "--out"),
        (
            [
                "run",
                HEX,
                "--set",
                "multirotor.vehicle=" + str(write(tmp_path, "v1.yaml", vehicle + "colour: red\n")),
            ],
            "vehicle",
        ),
        (
            [
                "run",
                HEX,
                "--set",
                "multirotor.vehicle="
                + str(write(tmp_path, "v2.yaml", vehicle.replace("mass_kg: 1.5", "mass_kg: -1"))),
            ],
            "vehicle.mass_kg",
        ),
        (
            [
                "run",
                HEX,
                "--set",
                "multirotor.vehicle="
                + str(
                    write(
                        tmp_path,
                        "v3.yaml",
                        vehicle.replace("max_rotor_speed_rad_s: 7", "max_rotor_speed_rad_s: -7"),
                    )
                ),
            ],
            "vehicle.max_rotor_speed_rad_s",
        ),
        (
            [
                "run",
                HEX,
                "--set",
                "multirotor.vehicle="
                + str(write(tmp_path, "v4.yaml", vehicle.replace("c_f: 1.0e-05", "c_f: .nan", 1))),
            ],
            "vehicle.rotors[0].c_f",
        ),
        (
            [
                "run",
                HEX,
                "--set",
                "multirotor.vehicle="
                + str(write(tmp_path, "v5.yaml", vehicle.replace("rotors:", "rotors: ["))),
            ],
            "vehicle",
        ),
        (
            [
                "run",
                BAL,
                "--set",
                "balancing.robot="
                + str(
                    write(
                        tmp_path, "r1.yaml", robot.replace("length_m: 0.15", "length_m: -0.15", 1)
                    )
                ),
            ],
            "feet[0].length_m",
        ),
        (
            [
                "run",
                BAL,
                "--set",
                "balancing.robot="
                + str(write(tmp_path, "r2.yaml", robot.replace("l_knee,", "l_kneee,"))),
            ],
            "joint_groups.left_leg",
        ),
        (
            [
                "run",
                BAL,
                "--set",
                "balancing.robot=" + str(write(tmp_path, "r3.yaml", robot + "unknown_key: 1\n")),
            ],
            "robot",
        ),
        (
            [
                "run",
                BAL,
                "--set",
                "balancing.robot_model_file="
                + str(write(tmp_path, "not_a_model.urdf", "<robot name='x'><link></robot>")),
            ],
            "model_file",
        ),
        (
            [
                "run",
                BAL,
                "--set",
                "balancing.robot_model_file=" + str(write(tmp_path, "model.obj", "v 0 0 0\n")),
            ],
            "model_file",
        ),
        (["sweep", HEX, "--grid", "no_equals", "--out", str(tmp_path / "s1")], "--grid"),
        (
            [
                "sweep",
                HEX,
                "--grid",
                "run.random_seed=1,2",
                "--seeds",
                "2",
                "--out",
                str(tmp_path / "s2"),
            ],
            "--seeds",
        ),
        (
            [
                "sweep",
                "hexarotor_three_phase_ideal",
                "--grid",
                "multirotor.controller.gains.k_pp=1,2",
                "--seeds",
                "3",
                "--out",
                str(tmp_path / "s3"),
            ],
            "--seeds",
        ),
        (
            [
                "sweep",
                HEX,
                "--grid",
                "run.duration_s=1",
                "--workers",
                "0",
                "--out",
                str(tmp_path / "s4"),
            ],
            "--workers",
        ),
    ]


def test_bad_files_and_options_exit_2(tmp_path, capsys):
    cases = cli_cases(tmp_path)
    for argv, text in cases:
        out = ["--out", str(tmp_path / "out")] if argv[0] == "run" and "--out" not in argv else []
        assert main(argv + out + ["--quiet"]) == 2, argv
        err = capsys.readouterr().err
        assert text in err and "expected" in err, (argv, err)
        assert "Traceback" not in err, argv
        assert not (tmp_path / "out").exists(), argv
    assert len(cases) + len(OVERRIDES) >= 60
