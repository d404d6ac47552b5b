"""A researcher's own controller in the papers' experiments, through public names only:
the ``controller:`` slot (a module beside the scenario), its checks, its record in the run
folder, ``compare``, and the contracts the shipped controllers and baselines meet."""

import json
import re
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest
from cli_process import cli

from drake_flight.core.config import load_scenario
from drake_flight.core.contract import check_controller
from drake_flight.core.registry import get_paper
from drake_flight.core.resources import MODELS_DIR

ROOT = Path(__file__).resolve().parents[2]

#: What a user writes: a hover PD on position with a pseudo-inverse allocation of the
#: body force alone, for any multirotor of the slot's setup.
USER_CONTROLLER = textwrap.dedent(
    """
    import numpy as np
    from pydrake.systems.framework import BasicVector, LeafSystem

    class MyPd(LeafSystem):
        def __init__(self, F, M, mass, J, kp, kd, period):
            super().__init__()
            self.A, self.m, self.kp, self.kd = np.linalg.pinv(np.vstack([F, M])), mass, kp, kd
            self.J = J
            self.x = self.DeclareVectorInputPort("measured_state", 13)
            self.p_r = self.DeclareVectorInputPort("reference_position", 3)
            self.u = self.DeclareDiscreteState(BasicVector(np.zeros(F.shape[1])))
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self.tick)
            self.DeclareStateOutputPort("rotor_command", self.u)

        def tick(self, context, state):
            x = self.x.Eval(context)
            w, i, j, k = x[:4]
            R = np.array([[1-2*(j*j+k*k), 2*(i*j-w*k), 2*(i*k+w*j)],
                          [2*(i*j+w*k), 1-2*(i*i+k*k), 2*(j*k-w*i)],
                          [2*(i*k-w*j), 2*(j*k+w*i), 1-2*(i*i+j*j)]])
            f = self.m * (np.array([0, 0, 9.81]) + self.kp * (self.p_r.Eval(context) - x[4:7])
                          - self.kd * x[10:13])
            omega = R.T @ x[7:10]
            tilt = np.sign(w) * np.array([i, j, k])
            wrench = np.concatenate([R.T @ f, self.J @ (-80.0 * tilt - 12.0 * omega)])
            state.get_mutable_vector(self.u).SetFromVector(np.maximum(self.A @ wrench, 0.0))

    def make(setup, kp=4.0, kd=4.0):
        v = setup.resolved
        return MyPd(v.F, v.M, v.vehicle.mass_kg, v.inertia, kp, kd, setup.period_s)

    def flyer(setup, kp=3.0):
        from drake_flight.baselines.flying_humanoid import make_height_pd
        return make_height_pd(setup, kp=kp)

    def balancer(setup, kp=150.0):
        from drake_flight.baselines.balancing import make_joint_pd
        return make_joint_pd(setup, kp=kp)

    def raising(setup):
        raise RuntimeError("my bug")

    def broken(setup):
        from pydrake.systems.framework import LeafSystem
        system = LeafSystem()
        system.DeclareVectorInputPort("measured_state", 12)
        return system
    """
)


@pytest.fixture
def bundle(tmp_path):
    """A scenario folder as a user shares it: the scenario, its controller module and its
    vehicle, referenced by paths relative to the scenario file."""
    folder = tmp_path / "bundle"
    (folder / "models").mkdir(parents=True)
    (folder / "my_controller.py").write_text(USER_CONTROLLER)
    shutil.copy(MODELS_DIR / "tilted_hexarotor.yaml", folder / "models" / "my_hex.yaml")
    (folder / "mine.yaml").write_text(
        textwrap.dedent(
            """
            description: my PD in the hover-and-move experiment, rotor 4 at half efficiency at 2 s
            run: {duration_s: 4.0}
            controller:
              factory: my_controller.py:make
              params: {kp: 5.0}
            multirotor:
              vehicle: models/my_hex.yaml
              ground: false
              initial_position_m: [0.0, 0.0, 1.0]
              phases:
                - {start_s: 0.0, reference_position_m: [0.0, 0.0, 1.0]}
                - {start_s: 1.0, reference_position_m: [0.5, 0.0, 1.2]}
            faults:
              - {time_s: 2.0, kind: rotor_efficiency, target: 4, value: [0.5]}
            """
        )
    )
    return folder


def test_a_users_controller_flies_the_experiment_and_its_folder_reruns(tmp_path, bundle):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = cli("run", str(bundle / "mine.yaml"), "--out", "mine", "--quiet", cwd=elsewhere)
    assert proc.returncode == 0, proc.stderr
    out = elsewhere / "mine"
    summary = json.loads((out / "summary.json").read_text())
    slot = summary["configuration"]["controller"]
    assert slot["factory"] == f"{(bundle / 'my_controller.py').resolve()}:make"
    assert slot["params"] == {"kp": 5.0}
    assert summary["status"] == "ok"
    # it flew towards (0.5, 0, 1.2); the half-efficient rotor leaves a PD (no integral) off
    assert summary["results"]["final_position_error_m"] < 0.5
    assert "final_f_over_mg" not in summary["results"]  # no controller_state: not made up
    with np.load(out / "log.npz") as log:
        active = log["fault_active"][:, 0] > 0.5  # rotor 4 at half efficiency from 2 s on
        assert np.array_equal(active, log["time"] >= 2.0 - 1e-9)
        assert "applied_rotor_command" in log.files
        assert "diagnostics" not in log.files and "attitude_error" not in log.files
        first = log["rotor_command"].copy()
    again = cli("run", str(out / "scenario.yaml"), "--out", "again", "--quiet", cwd=elsewhere)
    assert again.returncode == 0, again.stderr
    with np.load(elsewhere / "again" / "log.npz") as log:
        assert np.array_equal(log["rotor_command"], first)  # the same controller, re-run
    paper = cli(
        "run",
        "hexarotor_three_phase_ideal",
        "--duration",
        "4",
        "--out",
        "paper",
        "--quiet",
        cwd=elsewhere,
    )
    assert paper.returncode == 0, paper.stderr
    compared = cli("compare", "mine", "paper", "--out", "cmp", "--quiet", cwd=elsewhere)
    assert compared.returncode == 0, compared.stderr
    table = (elsewhere / "cmp" / "compare.md").read_text()
    assert "my_controller.py:make(kp=5.0)" in table and "the paper's" in table
    assert (elsewhere / "cmp" / "compare.png").read_bytes()[:4] == b"\x89PNG"
    html = (elsewhere / "cmp" / "index.html").read_text()
    assert "../mine/fig4.png" in html and "../paper/replay.html" in html


@pytest.mark.parametrize(
    "scenario,factory,fault",
    [
        (
            "flying_humanoid_sim1",
            "flyer",
            "{time_s: 1.0, kind: push, value: [0, 20, 0], duration_s: 0.1}",
        ),
        (
            "balancing_two_feet_contact_stable",
            "balancer",
            "{time_s: 1.0, kind: push, value: [20, 0, 0], duration_s: 0.1}",
        ),
    ],
)
def test_a_users_controller_in_the_humanoid_experiments(tmp_path, bundle, scenario, factory, fault):
    out = tmp_path / "run"
    proc = cli(
        "run",
        scenario,
        "--duration",
        "2",
        "--set",
        f"controller={{factory: '{bundle / 'my_controller.py'}:{factory}'}}",
        "--set",
        f"faults=[{fault}]",
        "--out",
        str(out),
        "--quiet",
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["configuration"]["controller"]["factory"].endswith(f":{factory}")
    assert summary["status"] == "ok"
    with np.load(out / "log.npz") as log:
        assert "base_force" in log.files  # the push acted
        assert "momentum_error" not in log.files  # the paper's diagnostics are not made up
    rerun = cli("run", str(out / "scenario.yaml"), "--out", str(tmp_path / "again"), "--quiet")
    assert rerun.returncode == 0, rerun.stderr
    with np.load(out / "log.npz") as a, np.load(tmp_path / "again" / "log.npz") as b:
        assert np.array_equal(a["joint_torque"], b["joint_torque"])


def test_a_controller_that_misses_its_contract_is_one_line_naming_every_port(tmp_path, bundle):
    proc = cli(
        "run",
        "hexarotor_three_phase_ideal",
        "--duration",
        "0.5",
        "--set",
        f"controller={{factory: '{bundle / 'my_controller.py'}:broken'}}",
        "--out",
        str(tmp_path / "r"),
        "--quiet",
    )
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert len(line.splitlines()) == 1 and "controller.factory" in line, proc.stderr
    assert "'measured_state' of size 12, not 13" in line
    assert "no output port 'rotor_command' (6," in line, line
    assert "no input port 'reference_position'" in line


@pytest.mark.parametrize(
    "factory,expected",
    [
        ("no_such_module_here:make", "an importable module"),
        ("drake_flight.baselines.multirotor:no_such_function", "a callable named"),
        ("missing.py:make", "an existing Python file"),
        ("just_a_name", "module:function"),
    ],
)
def test_a_factory_that_cannot_be_loaded_is_refused_before_anything_runs(factory, expected):
    with pytest.raises(Exception) as e:
        load_scenario("hexarotor_three_phase_ideal", [f"controller={{factory: '{factory}'}}"])
    assert e.value.field == "controller.factory" and expected in str(e.value)


def test_runs_of_different_papers_are_not_compared(tmp_path):
    for name, scenario in (
        ("a", "hexarotor_three_phase_ideal"),
        ("b", "balancing_one_foot_stable"),
    ):
        proc = cli(
            "run",
            scenario,
            "--duration",
            "0.3",
            "--outputs",
            "log",
            "--out",
            str(tmp_path / name),
            "--quiet",
        )
        assert proc.returncode == 0, proc.stderr
    proc = cli("compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "c"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "runs of one paper" in proc.stderr


@pytest.mark.parametrize(
    "scenario,baseline",
    [
        ("hexarotor_three_phase", "drake_flight.baselines.multirotor:make_pd"),
        ("flying_humanoid_sim1", "drake_flight.baselines.flying_humanoid:make_height_pd"),
        ("balancing_two_feet_stable", "drake_flight.baselines.balancing:make_joint_pd"),
        ("balancing_one_foot_stable", "drake_flight.baselines.balancing:make_joint_pd"),
    ],
)
def test_the_papers_controllers_and_the_baselines_meet_the_contracts(scenario, baseline):
    paper_scenario = load_scenario(scenario)
    paper = get_paper(paper_scenario.paper)
    contract = paper.contract(paper_scenario)
    check_controller(paper.build(paper_scenario).controller, contract)
    with_baseline = load_scenario(scenario, [f"controller={{factory: '{baseline}'}}"])
    check_controller(paper.build(with_baseline).controller, contract)


def test_the_manual_shows_each_contract_as_the_code_states_it():
    page = (ROOT / "docs" / "controllers.md").read_text()
    for scenario in ("hexarotor_three_phase", "flying_humanoid_sim1", "balancing_two_feet_stable"):
        loaded = load_scenario(scenario)
        table = get_paper(loaded.paper).contract(loaded).table()
        assert table in page, f"docs/controllers.md's {loaded.paper} table is not the code's"


def test_the_tutorials_yaml_runs_as_printed(tmp_path):
    page = (ROOT / "docs" / "controllers.md").read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", page, re.S)
    assert blocks
    for i, block in enumerate(blocks):
        path = tmp_path / f"tutorial_{i}.yaml"
        path.write_text(block)
        loaded = load_scenario(path, ["run.duration_s=0.2"])
        assert loaded.controller is not None


def test_the_balancer_is_a_block_in_a_users_own_diagram_beside_another_free_body():
    """Task 1 of a user: their own plant (the robot and a free box), the balancer built on
    a plant of the robot alone, fed the robot's state by model instance; its torques at
    t = 0 equal those it gives in the paper's experiment at the same state."""
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.multibody.tree import SpatialInertia, UnitInertia
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.balancing.model import BalancingModel
    from drake_flight.balancing.systems import MomentumBalancer
    from drake_flight.humanoid.plant import add_robot, connect_joint_torques
    from drake_flight.humanoid.resolve import robot_plant
    from drake_flight.humanoid.robot import load_robot

    scenario = load_scenario("balancing_two_feet_contact_stable")
    x0 = scenario.resolve().standing_state  # the experiment's standing posture
    paper = build_balancing_diagram(scenario)  # the paper's experiment, for comparison
    paper_sim = Simulator(paper.diagram)
    paper_context = paper_sim.get_mutable_context()
    paper.plant.SetPositionsAndVelocities(
        paper.plant.GetMyMutableContextFromRoot(paper_context), paper.model_instance, x0
    )
    paper_sim.Initialize()
    balancer_context = paper.controller.GetMyContextFromRoot(paper_context)
    reference = paper.controller.GetInputPort("com_reference").Eval(balancer_context)
    expected = paper.controller.GetOutputPort("joint_torque").Eval(balancer_context)

    robot, model_file = load_robot("icub_balancer")
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.005), builder)
    instance = add_robot(plant, robot, model_file)
    plant.AddRigidBody(
        "box",
        plant.AddModelInstance("box"),
        SpatialInertia(2.0, np.zeros(3), UnitInertia.SolidCube(0.2)),
    )
    plant.Finalize()
    balancer = builder.AddSystem(
        MomentumBalancer(
            model=BalancingModel(*robot_plant(robot, model_file), robot),
            gains=scenario.section.gains,  # empty postural gains: the robot YAML's
            variant="stable",
            feet=["left", "right"],
            initial_state=x0,
            contact=scenario.section.contact,
        )
    )
    builder.Connect(plant.get_state_output_port(instance), balancer.GetInputPort("state"))
    com = builder.AddSystem(ConstantVectorSource(np.asarray(reference)))
    builder.Connect(com.get_output_port(), balancer.GetInputPort("com_reference"))
    connect_joint_torques(builder, plant, instance, robot, balancer.GetOutputPort("joint_torque"))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), instance, x0)
    simulator.Initialize()
    mine = balancer.GetOutputPort("joint_torque").Eval(balancer.GetMyContextFromRoot(context))
    assert np.abs(expected).max() > 1.0  # it holds the robot up
    np.testing.assert_allclose(mine, expected, rtol=1e-6, atol=1e-6)
    simulator.AdvanceTo(0.05)  # and it runs there, beside the falling box
    assert np.isfinite(plant.GetPositions(plant.GetMyContextFromRoot(context))).all()


def test_the_balancers_defaults_are_the_scenarios_and_its_errors_name_the_feet():
    from drake_flight.balancing.config import BalancingScenario
    from drake_flight.balancing.law import BalancingGains
    from drake_flight.balancing.model import BalancingModel
    from drake_flight.balancing.systems import MomentumBalancer
    from drake_flight.humanoid.resolve import robot_plant
    from drake_flight.humanoid.robot import load_robot

    robot, model_file = load_robot("icub_balancer")
    model = BalancingModel(*robot_plant(robot, model_file), robot)
    x0 = load_scenario("balancing_two_feet_stable").resolve().standing_state
    defaults = BalancingScenario()

    block = MomentumBalancer(
        model=model, gains=BalancingGains(), variant="stable", feet=["left"], initial_state=x0
    )
    assert block.period_s == defaults.controller_period_s
    assert block.law.pseudo_inverse == defaults.pseudo_inverse
    with pytest.raises(ValueError, match=r"'l_sole' is foot 'left'.s frame"):
        MomentumBalancer(
            model=model, gains=BalancingGains(), variant="stable", feet=["l_sole"], initial_state=x0
        )


def test_a_sweep_passes_the_slot_and_sweeps_its_parameters(tmp_path, bundle):
    """The slot travels to a sweep's points, its params as grid keys: each point's run
    records the factory and its own kp, and the gains change the flight."""
    out = tmp_path / "sweep"
    proc = cli(
        "sweep",
        str(bundle / "mine.yaml"),
        "--grid",
        "controller.params.kp=2,6",
        "--set",
        "faults=[]",
        "--duration",
        "2",
        "--workers",
        "1",
        "--out",
        str(out),
        "--quiet",
    )
    assert proc.returncode == 0, proc.stderr
    errors = {}
    for row_path in out.glob("runs/*/row.json"):
        row = json.loads(row_path.read_text())
        summary = json.loads((row_path.parent / "summary.json").read_text())
        slot = summary["configuration"]["controller"]
        assert slot["factory"].endswith("my_controller.py:make")
        assert slot["params"]["kp"] == row["controller.params.kp"]
        errors[slot["params"]["kp"]] = row["final_position_error_m"]
    assert set(errors) == {2, 6} and errors[2] != errors[6]


def test_a_factory_that_raises_or_takes_other_params_is_one_line(tmp_path, bundle):
    for factory, params, words in (
        ("raising", "{}", ["controller.factory", "RuntimeError: my bug"]),
        ("make", "{kp: 1, nope: 2}", ["controller.params", "nope"]),
    ):
        proc = cli(
            "run",
            "hexarotor_three_phase_ideal",
            "--duration",
            "0.2",
            "--set",
            f"controller={{factory: '{bundle / 'my_controller.py'}:{factory}', params: {params}}}",
            "--out",
            str(tmp_path / factory),
            "--quiet",
        )
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert all(word in proc.stderr for word in words), proc.stderr
