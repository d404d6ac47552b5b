"""Flying humanoid (Pucci et al. 2017): model quantities, Theorem 1, simulations, validation.

Model identities are checked on the shipped icub_flyer and, where ../shared exists, on
the real iRonCub-Mk1 URDF: J_h v equals Drake's spatial momentum about the CoM; A(q) T
equals the net wrench of Drake's Propeller forces about the CoM; d(A T)/dt along a
motion equals A u1 + Lambda v (11c) by central differences.
"""

import floating_states
import numpy as np
import pytest
from numpy.testing import assert_allclose
from paths import IRONCUB_MK1, needs
from pydrake.multibody.plant import MultibodyPlant, Propeller, PropellerInfo

from drake_flight.core.config import load_scenario
from drake_flight.core.errors import ConfigError
from drake_flight.core.resources import MODELS_DIR
from drake_flight.flying_humanoid.model import FlyingHumanoidModel
from drake_flight.humanoid.plant import add_robot, thruster_frame_pose
from drake_flight.humanoid.robot import load_robot
from drake_flight.humanoid.sdf import humanoid_sdf, robot_yaml

IRONCUB = IRONCUB_MK1
needs_shared = needs(IRONCUB)


def make_model(name="icub_flyer", model_file=None):
    robot, path = load_robot(name, model_file)
    plant = MultibodyPlant(0.0)
    instance = add_robot(plant, robot, path)
    plant.Finalize()
    return plant, instance, robot, FlyingHumanoidModel(plant, instance, robot)


def make_controller(model, robot, **options):
    """The flight controller on ``model`` with the tests' settings (1 ms, integral form
    (18), zero posture reference, thrusts in [0, 100] N); ``options`` override them."""
    from drake_flight.flying_humanoid.law import FlightGains
    from drake_flight.flying_humanoid.systems import MomentumFlightController

    settings = dict(
        gains=FlightGains(posture=robot.posture_gains),
        period_s=1e-3,
        integral_form="18",
        posture_reference=np.zeros(25),
        min_thrust_N=[0] * 4,
        max_thrust_N=[100] * 4,
    )
    return MomentumFlightController(model=model, **{**settings, **options})


def random_state(plant, rng, scale=0.4):
    return floating_states.random_state(plant, rng, scale)


MODELS = [
    ("icub_flyer", None),
    pytest.param("ironcub_mk1", str(IRONCUB), marks=needs_shared, id="ironcub_mk1"),
]


def test_shipped_humanoid_matches_its_generator():
    assert (MODELS_DIR / "icub_flyer.sdf").read_text() == humanoid_sdf()
    assert (MODELS_DIR / "icub_flyer.yaml").read_text() == robot_yaml()
    plant, _, robot, model = make_model()
    assert len(robot.joint_names()) == 25
    assert [len(g.joints) for g in robot.joint_groups] == [3, 5, 5, 6, 6]
    assert 28 < model.mass < 36  # about 30 kg with four 1.05 kg jets


@pytest.mark.parametrize("name,model_file", MODELS)
def test_centroidal_momentum_matrix_against_drake(name, model_file, rng):
    plant, instance, robot, model = make_model(name, model_file)
    for _ in range(5):
        x = random_state(plant, rng)
        q = model.compute(x, np.zeros(len(robot.thrusters)))
        h = plant.CalcSpatialMomentumInWorldAboutPoint(model.context, [instance], q.com)
        v = x[plant.num_positions() :]
        assert_allclose(q.J_h @ v, np.concatenate([h.translational(), h.rotational()]), atol=1e-10)
        inertia = plant.CalcSpatialInertia(
            model.context, plant.world_frame(), plant.GetBodyIndices(instance)
        ).Shift(q.com)
        assert_allclose(
            q.locked_inertia, inertia.CalcRotationalInertia().CopyToFullMatrix3(), atol=1e-10
        )


@pytest.mark.parametrize("name,model_file", MODELS)
def test_thrust_map_against_propeller_forces(name, model_file, rng):
    plant, instance, robot, model = make_model(name, model_file)
    infos = []
    for t in robot.thrusters:
        body, X_BP = thruster_frame_pose(plant, instance, t)
        infos.append(PropellerInfo(body.index(), X_BP, 1.0, 0.0))
    jets = Propeller(infos)
    ctx = jets.CreateDefaultContext()
    for _ in range(3):
        x = random_state(plant, rng)
        T = rng.uniform(10, 100, len(robot.thrusters))
        q = model.compute(x, T)
        jets.get_command_input_port().FixValue(ctx, T)
        jets.get_body_poses_input_port().FixValue(
            ctx, plant.get_body_poses_output_port().Eval(model.context)
        )
        wrench = np.zeros(6)
        for f in jets.get_spatial_forces_output_port().Eval(ctx):
            body = plant.get_body(f.body_index)
            X_WB = plant.EvalBodyPoseInWorld(model.context, body)
            p = X_WB @ f.p_BoBq_B
            force = f.F_Bq_W.translational()
            wrench[:3] += force
            wrench[3:] += f.F_Bq_W.rotational() + np.cross(p - q.com, force)
        assert_allclose(q.A @ T, wrench, atol=1e-9)


@pytest.mark.parametrize("name,model_file", MODELS)
def test_thrust_map_rate_eq_11c(name, model_file, rng):
    """d(A(q(t)) T(t))/dt = A u1 + Lambda v, by central differences along q_dot = N(q) v."""
    plant, instance, robot, model = make_model(name, model_file)
    k = len(robot.thrusters)
    for _ in range(3):
        x = random_state(plant, rng)
        T, u1 = rng.uniform(10, 100, k), rng.normal(size=k) * 20
        nq = plant.num_positions()
        v = x[nq:]
        ctx = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(ctx, x)
        qdot = plant.MapVelocityToQDot(ctx, v)
        h = 1e-6

        def AT(sign):
            xs = x.copy()
            xs[:nq] += sign * h * qdot
            xs[:4] /= np.linalg.norm(xs[:4])
            return model.compute(xs, T + sign * h * u1).A @ (T + sign * h * u1)

        fd = (AT(1) - AT(-1)) / (2 * h)
        q = model.compute(x, T)
        assert_allclose(q.A @ u1 + q.Lambda @ v, fd, atol=1e-5 * max(1, np.abs(fd).max()))


def test_theorem_1_lyapunov_derivative(rng):
    """With (15) solved exactly, V of (29) has V_dot = -h~'K_D h~ - xi~'K_O xi~ <= 0.

    Pointwise check: V_dot from central differences of (I, h~, xi~) along the motion that
    Assumption 1 prescribes (s_dot = u2, T_dot = u1, base velocity as given, momentum
    rate A T - m g e3 from the Newton-Euler equations).
    """
    from drake_flight.core.constants import GRAVITY

    plant, instance, robot, model = make_model()
    nq, jv = plant.num_positions(), model.joint_v
    ctrl = make_controller(model, robot, solver="exact")
    K_P, K_D, K_O = ctrl.law.K_P, ctrl.law.K_D, ctrl.law.K_O
    ref = lambda t: np.concatenate([[0.1 * t, 0, 0.2 + 0.5 * t], [0.1, 0, 0.5], np.zeros(6)])
    for _ in range(4):
        x = random_state(plant, rng, 0.2)
        T = rng.uniform(60, 95, 4)
        integral = rng.normal(size=6) * 0.1
        terms = ctrl.terms(x, T, ref(0.0), np.array([1.0, 0, 0, 0]), integral)
        u1, u2, _, _ = ctrl.solve(0.0, terms, T, None)
        x_star = x.copy()
        x_star[nq:][jv] = u2  # Assumption 1: s_dot = u2
        terms = ctrl.terms(x_star, T, ref(0.0), np.array([1.0, 0, 0, 0]), integral)
        assert_allclose(terms["delta"] + terms["A"] @ u1 + terms["B"] @ u2, 0, atol=1e-8)

        def lyapunov_parts(dt):
            xs = x_star.copy()
            ctx = plant.CreateDefaultContext()
            plant.SetPositionsAndVelocities(ctx, x_star)
            xs[:nq] += dt * plant.MapVelocityToQDot(ctx, x_star[nq:])
            xs[:4] /= np.linalg.norm(xs[:4])
            # Momentum evolves by Newton-Euler: h(dt) = h + dt (A T - m g e3); realise it
            # by moving the base linear/angular velocity so that J_h v matches.
            q0 = model.compute(x_star, T)
            h_new = q0.J_h @ x_star[nq:] + dt * (
                q0.A @ T - q0.mass * GRAVITY * np.r_[0, 0, 1, 0, 0, 0]
            )
            qs = model.compute(xs, T + dt * u1)
            v = xs[nq:]
            v[0:6] = np.linalg.solve(qs.J_h[:, 0:6], h_new - qs.J_h[:, 6:] @ v[6:])
            xs[nq:] = v
            t = ctrl.terms(
                xs, T + dt * u1, ref(dt), np.array([1.0, 0, 0, 0]), integral + dt * terms["h_tilde"]
            )
            return t["I"], t["h_tilde"], t["xi"]

        def V(parts):
            I, h, xi = parts
            return 0.5 * I @ K_P @ I + 0.5 * h @ h + 0.5 * xi @ K_O @ xi

        dt = 1e-6
        V_dot = (V(lyapunov_parts(dt)) - V(lyapunov_parts(-dt))) / (2 * dt)
        h_t, xi = terms["h_tilde"], terms["xi"]
        expected = -h_t @ K_D @ h_t - xi @ K_O @ xi
        assert expected < 0
        assert V_dot == pytest.approx(expected, rel=1e-3, abs=1e-6)


@pytest.mark.parametrize(
    "override,field",
    [
        (
            "flying_humanoid.controller.gains.k_p=[5, 5, 5, 50, -1, 50]",
            "flying_humanoid.controller.gains.k_p",
        ),
        (
            "flying_humanoid.controller.integral_form='19'",
            "flying_humanoid.controller.integral_form",
        ),
        ("flying_humanoid.reference.switch_times_s=[]", "flying_humanoid.reference.switch_times_s"),
        (
            "flying_humanoid.initial_joint_positions_rad={no_such_joint: 1}",
            "flying_humanoid.initial_joint_positions_rad",
        ),
    ],
)
def test_bad_flight_settings_are_rejected(override, field):
    with pytest.raises(ConfigError) as err:
        load_scenario("flying_humanoid_sim1", [override])
    assert err.value.field == field


def robot_variant(tmp_path, edit):
    text = (
        (MODELS_DIR / "icub_flyer.yaml")
        .read_text()
        .replace("model_file: icub_flyer.sdf", f"model_file: {MODELS_DIR / 'icub_flyer.sdf'}")
    )
    path = tmp_path / "robot.yaml"
    path.write_text(edit(text))
    return path


def test_missing_thruster_frame_and_bad_limits_are_rejected(tmp_path):
    from drake_flight.flying_humanoid.diagram import build_flying_humanoid_diagram

    bad_frame = robot_variant(tmp_path, lambda t: t.replace("l_hand_jet", "l_hand_jat", 1))
    with pytest.raises(ConfigError, match=r"thrusters\[0\].frame.*l_hand_jat"):
        load_scenario("flying_humanoid_sim1", [f"flying_humanoid.robot={bad_frame}"])
    bad_limits = robot_variant(
        tmp_path, lambda t: t.replace("min_thrust_N: 0.0", "min_thrust_N: 150.0", 1)
    )
    with pytest.raises(ConfigError, match=r"thrusters\[0\].*min_thrust_N < max_thrust_N"):
        load_scenario("flying_humanoid_sim1", [f"flying_humanoid.robot={bad_limits}"])
    weak = robot_variant(tmp_path, lambda t: t.replace("max_thrust_N: 100.0", "max_thrust_N: 50.0"))
    scenario = load_scenario("flying_humanoid_sim1", [f"flying_humanoid.robot={weak}"])
    with pytest.raises(ConfigError, match="total max thrust above the weight"):
        build_flying_humanoid_diagram(scenario)


@needs_shared
def test_ironcub_mk1_loads_with_its_real_jets():
    plant, instance, robot, model = make_model("ironcub_mk1", str(IRONCUB))
    assert plant.num_velocities() == 6 + 23  # neck locked
    assert 43 < model.mass < 44


@pytest.mark.slow
def test_simulation_1_converges():
    from drake_flight.flying_humanoid.diagram import simulate_flying_humanoid

    scenario = load_scenario("flying_humanoid_sim1")
    result = simulate_flying_humanoid(scenario=scenario)
    assert result.failure is None
    logs, t = result.logs, result.logs["time"]
    e_c = np.linalg.norm(logs["com_position"] - logs["com_reference"], axis=1)
    # Within 6 s of the start and of the 10 s switch the CoM error is below 5 cm.
    assert e_c[(t > 6) & (t < 10)].max() < 0.05
    assert e_c[t > 16].max() < 0.05
    assert e_c[-1] < 0.01
    # the QP's bound (23c) on the thrust rates u1 (the integrator clamps T, not u1): met
    # to OSQP's accuracy, and reached while the robot accelerates
    rates = np.abs(logs["thrust_rate"])
    assert rates.max() <= 100.0 + 1e-6 and rates.max() > 50.0
    e_s = np.linalg.norm(logs["joint_velocity_reference"] - logs["joint_velocity"], axis=1)
    assert e_s[-1] < 1e-3
    assert np.linalg.norm(logs["momentum_error"][-1, 3:]) < 1e-2


@pytest.mark.slow
def test_simulation_2_errors_stay_bounded():
    """Helix, I of (21), R_d 60 deg away, 10 % model error: bounded (not zero) errors."""
    from drake_flight.flying_humanoid.diagram import simulate_flying_humanoid
    from drake_flight.flying_humanoid.report import orientation_error_angle

    scenario = load_scenario("flying_humanoid_sim2")
    result = simulate_flying_humanoid(scenario=scenario)
    assert result.failure is None
    logs, t = result.logs, result.logs["time"]
    e_c = np.linalg.norm(logs["com_position"] - logs["com_reference"], axis=1)
    angle = np.rad2deg(orientation_error_angle(logs, result.built.orientation_reference))
    assert e_c[t > 5].max() < 1.2  # measured: ~0.98 m, mostly along z (see README)
    assert angle[t > 5].max() < 25.0  # from 60 deg; measured ~13-20 deg
    assert angle[0] == pytest.approx(60.0, abs=0.5)


@needs_shared
@pytest.mark.slow
def test_ironcub_mk1_hovers_and_translates():
    """The real iRonCub-Mk1 (jets 100/100/220/220 N along -z) from its hover posture:
    climbs 0.5 m/s for 3 s, then flies 0.5 m/s along x."""
    from drake_flight.flying_humanoid.diagram import simulate_flying_humanoid

    scenario = load_scenario(
        "ironcub_mk1_hover_translate", [f"flying_humanoid.robot_model_file={IRONCUB}"]
    )
    result = simulate_flying_humanoid(scenario=scenario)
    assert result.failure is None
    logs, t = result.logs, result.logs["time"]
    e_c = np.linalg.norm(logs["com_position"] - logs["com_reference"], axis=1)
    travelled = logs["com_position"][-1] - logs["com_position"][0]
    assert travelled[0] > 2.0 and travelled[2] > 1.2  # it climbed and translated
    assert e_c[t > 7.0].max() < 0.05  # within 4 s of the 3 s switch (measured 3.7 s)
    assert e_c[-1] < 0.02
    limits = np.array([[th.min_thrust_N, th.max_thrust_N] for th in result.built.robot.thrusters])
    assert np.all(logs["thrust"] >= limits[:, 0] - 1e-9)
    assert np.all(logs["thrust"] <= limits[:, 1] + 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("factor", [0.9, 1.1, 1.2])
def test_model_error_offset_is_the_laws_steady_state(factor):
    """Sec. IV-C: with the controller's model scaled by ``factor`` (mass, M, C v + G, J_h)
    and I^l = m (c - r) integrating no position error, hovering settles with the CoM
    above the reference by e_z = (K_D + 1)(1 - 1/factor) g / K_P (below for factor < 1):
    0.976 m for Sec. IV-C's 10 %. Checked within 10 % after 12 s, sign included; no
    horizontal offset (0.1 mm)."""
    scenario = load_scenario(
        "flying_humanoid_sim1",
        [
            f"flying_humanoid.controller.model_error_factor={factor}",
            "flying_humanoid.reference.velocities_m_s=[[0, 0, 0]]",
            "flying_humanoid.reference.switch_times_s=[]",
            "run.duration_s=12",
        ],
    )
    from drake_flight.flying_humanoid.diagram import simulate_flying_humanoid

    result = simulate_flying_humanoid(scenario=scenario)
    assert result.failure is None
    g = scenario.section.controller.gains
    k_p, k_d = g.k_p[2], g.k_d_diag()[2]
    predicted = (k_d + 1) * (1 - 1 / factor) * 9.81 / k_p
    error = result.logs["com_position"][-1] - result.logs["com_reference"][-1]
    assert error[2] == pytest.approx(predicted, rel=0.10)
    assert np.abs(error[:2]).max() < 1e-4  # measured < 6.3e-6 m (the hover posture's asymmetry)


def test_compiled_jet_terms_match_a_numpy_transcription(rng):
    """The compiled jets' algebra (``kernels.jet_terms``) against a plain numpy loop over
    the jets from Drake's frame poses and Jacobians, to 1e-10, at random states."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from drake_flight.core.quaternion import skew

    plant, _, robot, model = make_model()
    W = plant.world_frame()
    for _ in range(5):
        x = random_state(plant, rng)
        T = rng.uniform(10, 100, size=len(robot.thrusters))
        q = model.compute(x, T)
        ctx = model.context
        J_c = q.J_h[0:3] / q.mass
        A, Lambda, f = np.zeros((6, len(T))), np.zeros((6, model.nv)), np.zeros(model.nv)
        for i, frame in enumerate(model.jet_frames):
            X = frame.CalcPoseInWorld(ctx)
            axis = X.rotation().matrix() @ model.axes_in_frame[i]
            r = X.translation() - q.com
            J = plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, frame, np.zeros(3), W, W
            )
            A[:3, i], A[3:, i] = axis, np.cross(r, axis)
            f += T[i] * axis @ J[3:6]
            S_w = skew(axis) @ J[0:3]
            Lambda[0:3] -= T[i] * S_w
            Lambda[3:6] -= T[i] * (skew(axis) @ (J[3:6] - J_c) + skew(r) @ S_w)
        scale = max(1.0, np.abs(Lambda).max())
        assert_allclose(q.A, A, rtol=0, atol=1e-10)
        assert_allclose(q.Lambda, Lambda, rtol=0, atol=1e-10 * scale)
        assert_allclose(q.f, f, rtol=0, atol=1e-10 * max(1.0, np.abs(f).max()))


def test_flight_qp_short_cut_equals_osqp(rng, monkeypatch):
    """QP (23), its cost written here from the paper: lambda_m |delta + A u1 + B u2|^2 +
    lambda_p |u2 - p|^2 + lambda_s |u2|^2 + u1^T W u1 with W = 1 + W_s, |W_s| = 0.34 and
    u1^T W_s u1 = 0 for equal thrust rates (W_s = 0.34 (1 - 11^T/4)). The exact short-cut
    (no bound active, or the previous tick's bounds active) answers with 0 iterations
    only with the optimum: its answer meets the KKT conditions of that cost (within the
    bounds, zero gradient on free variables, multipliers of the right sign), and OSQP
    (the short-cut disabled) reaches the same cost to its accuracy (relative 1e-5; OSQP's
    answer itself leaves the bounds by up to ~4e-5 on this problem, whose Hessian's
    condition number is ~1e6)."""
    import drake_flight.flying_humanoid.systems as systems

    plant, instance, robot, model = make_model()
    ctrl = make_controller(model, robot)
    g, k = ctrl.gains, ctrl.k
    W = np.eye(4) + 0.34 * (np.eye(4) - np.ones((4, 4)) / 4)  # the paper's W
    ref = np.concatenate([[0.1, 0, 0.7], [0.1, 0, 0.5], np.zeros(6)])
    exact_answers = 0
    for scale in (0.05, 0.2, 0.2):
        x = random_state(plant, rng, scale)
        T = rng.uniform(60, 95, 4)
        terms = ctrl.terms(x, T, ref, np.array([1.0, 0, 0, 0]), np.zeros(6))
        A, B, delta, p = terms["A"], terms["B"], terms["delta"], terms["p"]

        def cost(u, A=A, B=B, delta=delta, p=p):  # (23)
            u1, u2 = u[:k], u[k:]
            return (
                g.lambda_m * np.sum((delta + A @ u1 + B @ u2) ** 2)
                + g.lambda_p * np.sum((u2 - p) ** 2)
                + g.lambda_s * u2 @ u2
                + u1 @ W @ u1
            )

        def gradient(u, A=A, B=B, delta=delta, p=p):
            u1, u2 = u[:k], u[k:]
            r = delta + A @ u1 + B @ u2
            return np.concatenate(
                [
                    2 * g.lambda_m * A.T @ r + 2 * W @ u1,
                    2 * g.lambda_m * B.T @ r + 2 * g.lambda_p * (u2 - p) + 2 * g.lambda_s * u2,
                ]
            )

        ws, warm, s = ctrl.new_workspace(), np.zeros(k + 25), x[model.joint_q]
        ctrl.solve(0.0, terms, T, warm, s, ws)
        bounds = ws.bounds.evaluator()
        lo, hi = bounds.lower_bound(), bounds.upper_bound()
        u1, u2, iterations, cause = ctrl.solve(0.0, terms, T, warm, s, ws)  # with the hint
        assert cause == ""
        with monkeypatch.context() as patch:
            patch.setattr(systems, "exact_qp_solution", lambda *args: None)
            o1, o2, osqp_iterations, cause = ctrl.solve(
                0.0, terms, T, warm, s, ctrl.new_workspace()
            )
        assert cause == "" and osqp_iterations > 0
        u, u_osqp = np.concatenate([u1, u2]), np.concatenate([o1, o2])
        assert cost(u) <= cost(u_osqp) + 1e-5 * abs(cost(u_osqp))
        assert abs(cost(u) - cost(u_osqp)) <= 1e-5 * abs(cost(u_osqp))
        if iterations == 0:  # the short-cut answered: the KKT conditions of (23)
            exact_answers += 1
            grad, span = gradient(u), 1e-9 * (1 + np.abs(np.concatenate([lo, hi])).max())
            assert np.all(u >= lo - span) and np.all(u <= hi + span)
            free = (u > lo + span) & (u < hi - span)
            tol = 1e-9 * np.abs(grad).max()
            assert np.all(np.abs(grad[free]) <= tol)
            assert np.all(grad[u >= hi - span] <= tol)  # pushing outward is the cost
            assert np.all(grad[u <= lo + span] >= -tol)
    assert exact_answers >= 2


def test_compiled_torque_loop_matches_its_numpy_reference(rng):
    """(24)-(25) through the compiled kernel against the readable numpy version, to
    1e-10 of the torques' scale, at random states, with a model-error factor. The two
    take the jets' generalized force f two ways: Drake's ``CalcGeneralizedForces`` of the
    applied thrusts (``torque_loop_terms``) and J_v^T a T of ``compute``."""
    from drake_flight.flying_humanoid.systems import JointVelocityTorqueLoop

    plant, _, robot, model = make_model()
    loop = JointVelocityTorqueLoop(model=model, model_error_factor=1.1)
    n = len(model.joint_v)
    for _ in range(5):
        x = random_state(plant, rng)
        T = rng.uniform(10, 100, size=len(robot.thrusters))
        u2, integral = rng.normal(size=n), rng.normal(size=n) * 0.01
        tau, error = loop.torque(x, T, u2, integral)
        tau_ref, error_ref = loop.torque_reference(x, T, u2, integral)
        assert_allclose(tau, tau_ref, rtol=0, atol=1e-10 * max(1.0, np.abs(tau_ref).max()))
        M, b, f = model.torque_loop_terms(x, T)
        q = model.compute(x, T)
        assert_allclose(f, q.f, rtol=0, atol=1e-10 * np.abs(q.f).max())
        assert_allclose(M, q.M, rtol=0, atol=0)
        assert_allclose(b, q.b, rtol=0, atol=0)
        assert_allclose(error, error_ref, rtol=0, atol=1e-12)


def test_the_full_model_is_evaluated_only_on_the_momentum_controllers_ticks(monkeypatch):
    """In the built diagram the torque loop (2 ms) reads the shared ``ModelQuantities``
    only on the momentum controller's ticks (10 ms) and evaluates M, b, f alone on the
    other four of five: over 0.1 s, 12 full evaluations (the initialisation's, t = 0
    after it, 0.01, ..., 0.1 s) and 40 of the loop's own."""
    from drake_flight.core.config import load_scenario
    from drake_flight.core.registry import get_paper
    from drake_flight.flying_humanoid.model import FlyingHumanoidModel

    scenario = load_scenario("flying_humanoid_sim1")
    assert scenario.section.controller.period_s == 0.01
    assert scenario.section.torque_loop.period_s == 0.002
    paper = get_paper(scenario.paper)
    built = paper.build(scenario)
    counts = {"compute": 0, "torque_loop_terms": 0}
    for name in counts:
        original = getattr(FlyingHumanoidModel, name)

        def counted(self, *args, _original=original, _name=name, **kwargs):
            counts[_name] += 1
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(FlyingHumanoidModel, name, counted)
    from drake_flight.core.simulation import simulate_built_robot

    result = simulate_built_robot(built, duration_s=0.1)
    assert result.failure is None
    assert counts == {"compute": 12, "torque_loop_terms": 40}


@pytest.mark.parametrize("form", ["18", "20", "21"])
def test_compiled_flight_tick_matches_terms_and_solve(form, rng):
    """The compiled tick (``flight_tick``: terms, QP (23)'s cost and box, its exact
    short-cut) against the readable ``terms`` + ``solve``, to 1e-10 of each value's
    scale, at random states with a model-error factor, a random integral and R_d; the
    short-cut answers on both paths in most draws (the draws where either falls back to
    OSQP compare only the diagnostics)."""

    plant, _, robot, model = make_model()
    ctrl = make_controller(
        model,
        robot,
        integral_form=form,
        model_error_factor=1.1,
        joint_limits=(np.full(25, -1.0), np.full(25, 1.0)),
    )
    compared = 0
    for scale in (0.02, 0.05, 0.05, 0.1, 0.2, 0.3):
        x = random_state(plant, rng, scale)
        T = rng.uniform(60, 95, 4)
        ref = np.concatenate([rng.normal(size=3) * 0.2, rng.normal(size=9) * 0.1])
        q_Rd = rng.normal(size=4)
        integral = rng.normal(size=6) * 0.1
        ws, c_ws = ctrl.new_workspace(), ctrl.new_workspace()
        terms = ctrl.terms(x, T, ref, q_Rd, integral, ws)
        quantities = model.compute(x, T, dynamics=False)
        for _ in range(2):
            u1, u2, iterations, cause = ctrl.solve(
                0.0, terms, T, np.zeros(29), x[model.joint_q], ws
            )
            c1, c2, c_iterations, c_cause, out = ctrl.tick(
                quantities, x, T, ref, q_Rd, integral, c_ws
            )
        for name, term in (
            ("momentum", "h"),
            ("momentum_reference", "h_d"),
            ("momentum_error", "h_tilde"),
            ("xi", "xi"),
            ("integral_term", "I"),
        ):
            assert_allclose(
                out[name], terms[term], rtol=0, atol=1e-10 * max(1.0, np.abs(terms[term]).max())
            )
        assert cause == c_cause == ""
        if iterations == 0 and c_iterations == 0:
            compared += 1
            u, c_u = np.concatenate([u1, u2]), np.concatenate([c1, c2])
            assert_allclose(c_u, u, rtol=0, atol=1e-10 * max(1.0, np.abs(u).max()))
    assert compared >= 4


def test_compiled_box_short_cut_matches_the_kkt_one(rng):
    """``exact_box_qp_solution`` (compiled, box alone) against ``exact_qp_solution``
    with the box as rows, on random convex QPs and hints: the same verdict (optimum or
    OSQP's turn) and the same answer to 1e-10."""
    from drake_flight.core.osqp import exact_box_qp_solution, exact_qp_solution

    n, accepted = 8, 0
    rows = np.vstack([np.eye(n), -np.eye(n)])
    for draw in range(200):
        L = rng.normal(size=(n, n))
        H = L @ L.T + 0.1 * np.eye(n)
        lo, hi = -rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
        # a QP with a known optimum: active set, x* and multipliers drawn, g from the KKT
        true_active = rng.choice(np.array([-1, 0, 0, 1], np.int8), size=n)
        x_star = np.where(
            true_active == 1, hi, np.where(true_active == -1, lo, 0.5 * rng.uniform(lo, hi))
        )
        g = -H @ x_star - true_active * rng.uniform(0.1, 2.0, n)
        hint = true_active if draw % 2 else rng.choice(np.array([-1, 0, 1], np.int8), n)
        x, active, ok = exact_box_qp_solution(H, g, lo, hi, hint)
        reference = exact_qp_solution(
            H,
            g,
            np.zeros((0, n)),
            np.zeros(0),
            rows,
            np.concatenate([hi, -lo]),
            np.concatenate([hint == 1, hint == -1]),
        )
        assert ok == (reference is not None)
        if ok:
            accepted += 1
            assert_allclose(x, reference[0], rtol=0, atol=1e-10)
            assert_allclose(x, x_star, rtol=0, atol=1e-9)
            assert np.array_equal(np.concatenate([active == 1, active == -1]), reference[1])
    assert accepted >= 90


@pytest.mark.parametrize("cap_input", [False, True])
def test_thrust_integrator_in_cpp_matches_its_formula(cap_input):
    """The C++ thrust integrator (symbolic, state T - T(0)) against T_{j+1} =
    clamp(T_j + h u1, T_min, min(T_max, cap)) iterated in numpy: one update per period
    from t = 0, starting at the initial thrust, each jet reaching its limit at its own
    tick."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_flight.flying_humanoid.systems import ThrustRateIntegrator

    builder = DiagramBuilder()
    integrator = builder.AddSystem(
        ThrustRateIntegrator(
            min_thrust_N=[0, 5, 0, 0],
            max_thrust_N=[100] * 4,
            period_s=1e-3,
            initial_thrust_N=[50, 20, 60, 99],
            cap_input=cap_input,
        )
    )
    u1, cap = np.array([400.0, -300.0, 100.0, 30.0]), np.array([100.0, 100.0, 70.0, 100.0])
    rate = builder.AddSystem(ConstantVectorSource(u1))
    builder.Connect(rate.get_output_port(), integrator.GetInputPort("thrust_rate"))
    if cap_input:
        source = builder.AddSystem(ConstantVectorSource(cap))
        builder.Connect(source.get_output_port(), integrator.GetInputPort("max_thrust"))
    simulator = Simulator(builder.Build())
    T = np.array([50.0, 20.0, 60.0, 99.0])
    context = integrator.GetMyContextFromRoot(simulator.get_context())
    assert_allclose(integrator.GetOutputPort("thrust").Eval(context), T)  # a new context
    for ticks in range(1, 200, 7):  # after the updates at t = 0, 1, ..., ticks - 1 ms
        simulator.AdvanceTo((ticks - 0.5) * 1e-3)
        expected = T.copy()
        for _ in range(ticks):
            expected = integrator.thrust(expected, u1, cap if cap_input else None)
        got = integrator.GetOutputPort("thrust").Eval(
            integrator.GetMyContextFromRoot(simulator.get_context())
        )
        assert_allclose(got, expected, rtol=0, atol=1e-9)
    # after 197 ticks: jet 1 at its maximum, jet 2 at its minimum, jet 3 at its cap or
    # still ramping (60 + 197 x 0.1 N), jet 4 at its maximum
    assert_allclose(got, [100.0, 5.0, 70.0 if cap_input else 79.7, 100.0], atol=1e-9)


def test_t0_outputs_are_what_the_controller_and_torque_loop_compute_at_the_initial_state():
    """After initialisation (what the t = 0 log holds) u2 and the diagnostics are the
    controller's at the initial state, and the joint torque is the loop's (24)-(25) at
    that state with those u2 and a zero integral; nothing is a zero placeholder and no
    integral has advanced yet."""
    from pydrake.systems.analysis import Simulator

    from drake_flight.flying_humanoid.diagram import build_flying_humanoid_diagram

    built = build_flying_humanoid_diagram(load_scenario("flying_humanoid_sim1"))
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    floating_states.set_initial_conditions(built, root)
    loop, controller = built.torque_loop, built.controller
    loop_context = loop.GetMyContextFromRoot(root)
    x0 = loop.GetInputPort("state").Eval(loop_context).copy()
    T0 = loop.GetInputPort("thrust").Eval(loop_context).copy()
    simulator.Initialize()
    c_context = controller.GetMyContextFromRoot(root)
    u2 = controller.GetOutputPort("joint_velocity_reference").Eval(c_context)
    n = len(u2)
    tau, _ = loop.torque_reference(x0, T0, u2, np.zeros(n))  # readable (24)-(25)
    held = loop.GetOutputPort("joint_torque").Eval(loop_context)
    assert np.abs(held).max() > 1.0  # N m: the loop's torque, not a zero placeholder
    assert_allclose(held, tau, rtol=0, atol=1e-9)
    assert np.abs(u2).max() > 0.1  # rad/s
    momentum_error = controller.GetOutputPort("momentum_error").Eval(c_context)
    assert_allclose(np.abs(momentum_error).max(), 33.2, rtol=1e-3)  # m |r_dot(0)|, at rest
    assert not loop_context.get_discrete_state(0).get_value().any()  # integral of (25)
    assert not controller.GetOutputPort("integral_term").Eval(c_context).any()


def test_hover_posture_is_a_stationary_point_of_its_bounded_least_squares():
    """hover_posture (solved on the exact Jacobian, A and Lambda's joint columns) ends at
    a first-order optimum of its own cost, checked on a central-difference gradient of
    that cost: zero within 1e-3 where a variable is inside its bounds, pointing out of
    the box where it is at a bound; and the jets hold the weight (6-row residual < 0.05)."""
    from drake_flight.core.constants import GRAVITY
    from drake_flight.flying_humanoid.model import hover_posture
    from drake_flight.humanoid.plant import joint_limits

    plant, instance, robot, model = make_model()
    x0 = plant.GetPositionsAndVelocities(plant.CreateDefaultContext())
    x0[0] = 1.0  # a unit base quaternion
    x, T, residual = hover_posture(model, x0)
    assert residual < 0.05
    lo, hi = joint_limits(plant, robot, 0.05)
    T_hi = np.array([t.max_thrust_N for t in robot.thrusters])
    T_lo = np.array([t.min_thrust_N for t in robot.thrusters])
    s0 = np.clip(x0[model.joint_q], lo, hi)
    weight = np.array([0, 0, model.mass * GRAVITY, 0, 0, 0])

    def cost(z):  # the documented cost, written here from the docstring
        xs = x0.copy()
        xs[model.joint_q] = z[: len(s0)]
        Tz = z[len(s0) :]
        wrench = model.compute(xs, Tz, dynamics=False).A @ Tz - weight
        return 0.5 * (
            wrench @ wrench
            + 0.3**2 * np.sum((z[: len(s0)] - s0) ** 2)
            + 0.02**2 * np.sum((Tz - 0.6 * T_hi) ** 2)
        )

    z = np.concatenate([x[model.joint_q], T])
    h = 1e-6
    gradient = np.array([(cost(z + h * e) - cost(z - h * e)) / (2 * h) for e in np.eye(len(z))])
    lower, upper = np.concatenate([lo, T_lo]), np.concatenate([hi, T_hi])
    at_lower, at_upper = z <= lower + 1e-6, z >= upper - 1e-6
    inside = ~(at_lower | at_upper)
    assert np.abs(gradient[inside]).max() < 1e-3
    assert np.all(gradient[at_lower] > -1e-3) and np.all(gradient[at_upper] < 1e-3)
