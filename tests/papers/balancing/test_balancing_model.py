"""Groundwork for Nava et al. 2016: the 23-joint balancer model and Lemma 1.

Lemma 1 (T(q) of (4), M_bar (6a), J_bar (6d), h_bar) is checked against the plant on the
shipped icub_balancer and, where ../shared exists, on iCubGenova04 with the joints
outside the paper's 23 locked: block diagonality, M_b = blkdiag(m 1, I) with I Drake's
composite inertia about the CoM, v_bar = (CoM velocity, average angular velocity), the
closed form of J_bar_b, and the transformed equations of motion (5).
"""

import floating_states
import numpy as np
import pytest
from numpy.testing import assert_allclose
from paths import GENOVA04, needs
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces

from drake_flight.balancing.law import wrench_constraints
from drake_flight.balancing.model import BalancingModel
from drake_flight.core.quaternion import skew
from drake_flight.core.resources import MODELS_DIR
from drake_flight.humanoid.centroidal import bias_and_gravity
from drake_flight.humanoid.plant import add_robot
from drake_flight.humanoid.robot import load_robot
from drake_flight.humanoid.sdf import humanoid_sdf, robot_yaml

GENOVA = GENOVA04
MODELS = [
    ("icub_balancer", None),
    pytest.param("icub_genova04", str(GENOVA), marks=needs(GENOVA), id="icub_genova04"),
]


def make(name, model_file):
    robot, path = load_robot(name, model_file)
    plant = MultibodyPlant(0.0)
    instance = add_robot(plant, robot, path)
    plant.Finalize()
    return plant, instance, robot, BalancingModel(plant, instance, robot)


def random_state(plant, rng, scale=0.3):
    return floating_states.random_state(plant, rng, scale)


def contact_jacobian_base(p_contact, com):
    """J_bar_b of Lemma 1 for one contact, closed form: [[1, -S(p_C - x_c)], [0, 1]]."""
    J = np.eye(6)
    J[0:3, 3:6] = -skew(np.asarray(p_contact) - np.asarray(com))
    return J


def test_shipped_balancer_matches_its_generator():
    assert (MODELS_DIR / "icub_balancer.sdf").read_text() == humanoid_sdf("icub_balancer")
    assert (MODELS_DIR / "icub_balancer.yaml").read_text() == robot_yaml("icub_balancer")
    plant, _, robot, model = make("icub_balancer", None)
    assert [len(g.joints) for g in robot.joint_groups] == [3, 4, 4, 6, 6]
    assert plant.num_velocities() == 6 + 23
    assert [f.frame for f in robot.feet] == ["l_sole", "r_sole"]


@pytest.mark.parametrize("name,model_file", MODELS)
def test_bias_and_gravity(name, model_file, rng):
    plant, _, _, _ = make(name, model_file)
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, random_state(plant, rng))
    v = plant.GetVelocities(ctx)
    damping = np.zeros(plant.num_velocities())
    for i in plant.GetJointIndices():
        joint = plant.get_joint(i)
        if joint.num_velocities() == 1:
            damping[joint.velocity_start()] = joint.default_damping() * v[joint.velocity_start()]
    expected = plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx) + damping
    assert_allclose(bias_and_gravity(plant, ctx, MultibodyForces(plant)), expected, atol=1e-9)


@pytest.mark.parametrize("name,model_file", MODELS)
def test_com_and_qdot_without_the_plant(name, model_file, rng):
    """What the ticks read off M and the state instead of asking the plant: the CoM from
    M's base block and q_dot = N(q) v of the floating base, against Drake's
    CalcCenterOfMassPositionInWorld and MapVelocityToQDot at random states."""
    from drake_flight.humanoid.centroidal import com_from_mass_matrix, floating_base_qdot

    plant, instance, robot, model = make(name, model_file)
    ctx = plant.CreateDefaultContext()
    for _ in range(5):
        x = random_state(plant, rng)
        plant.SetPositionsAndVelocities(ctx, x)
        com = com_from_mass_matrix(plant.CalcMassMatrix(ctx), x[4:7], model.mass)
        assert_allclose(
            com, plant.CalcCenterOfMassPositionInWorld(ctx, [instance]), rtol=0, atol=1e-12
        )
        nq = plant.num_positions()
        qdot = floating_base_qdot(x, nq, model.joint_q, model.joint_v)
        assert_allclose(qdot, plant.MapVelocityToQDot(ctx, x[nq:]), rtol=0, atol=1e-12)
        # the step ahead of T_dot nu's forward difference: Drake's own integration of
        # q_dot = N(q) v over eps, to first order (the quaternion renormalised)
        eps = 1e-6
        plant.SetPositions(ctx, x[:nq])
        drake_ahead = x[:nq] + eps * plant.MapVelocityToQDot(ctx, x[nq:])
        drake_ahead[0:4] /= np.linalg.norm(drake_ahead[0:4])
        assert_allclose(model.positions_ahead(x, eps), drake_ahead, rtol=0, atol=1e-14)


@pytest.mark.parametrize("name,model_file", MODELS)
def test_lemma_1_against_the_plant(name, model_file, rng):
    plant, instance, robot, model = make(name, model_file)
    for _ in range(3):
        x = random_state(plant, rng)
        q = model.compute(x, ["left", "right"])
        L = q.lemma1
        scale = np.abs(L.M_bar).max()
        T_inv = np.linalg.inv(L.T)  # the closed forms against a plain inversion
        assert_allclose(L.T_inv, T_inv, atol=1e-10)
        M_bar = T_inv.T @ q.M @ T_inv  # (6a)
        assert np.abs(M_bar[0:6, 6:]).max() < 1e-10 * scale  # block diagonal
        assert_allclose(L.M_bar, M_bar, atol=1e-10 * scale)
        ctx = model.context
        inertia = plant.CalcSpatialInertia(
            ctx, plant.world_frame(), plant.GetBodyIndices(instance)
        ).Shift(q.com)
        M_b = np.zeros((6, 6))
        M_b[0:3, 0:3] = q.mass * np.eye(3)
        M_b[3:6, 3:6] = inertia.CalcRotationalInertia().CopyToFullMatrix3()
        assert_allclose(L.M_b, M_b, atol=1e-9 * scale)
        v_bar = L.T @ q.nu
        assert_allclose(
            v_bar[0:3],
            plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx, [instance]),
            atol=1e-10,
        )
        h = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, [instance], q.com)
        assert_allclose(M_b[3:6, 3:6] @ v_bar[3:6], h.rotational(), atol=1e-10)  # omega_c
        assert_allclose(q.H, np.concatenate([h.translational(), h.rotational()]), atol=1e-10)
        assert_allclose(v_bar[6:], q.q_j_dot)
        J_bar = L.jacobian(q.J)
        for k, p_C in enumerate(q.sole_positions):  # J_bar_b closed form of Lemma 1
            assert_allclose(
                J_bar[6 * k : 6 * k + 6, 0:6], contact_jacobian_base(p_C, q.com), atol=1e-9
            )


@pytest.mark.parametrize("name,model_file", MODELS)
def test_transformed_equations_of_motion(name, model_file, rng):
    """(5): M_bar v_bar_dot + h_bar = B tau + J_bar^T f for the nu_dot of (1)."""
    plant, _, robot, model = make(name, model_file)
    x = random_state(plant, rng)
    q = model.compute(x, ["left"])
    n = len(robot.joint_names())
    tau, f = rng.normal(size=n) * 5, rng.normal(size=6) * 20
    B = np.zeros((q.M.shape[0], n))
    B[6:] = np.eye(n)
    nu_dot = np.linalg.solve(q.M, B @ tau + q.J.T @ f - q.h)  # (1), paper order
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, x)
    q_dot = plant.MapVelocityToQDot(ctx, x[plant.num_positions() :])
    eps = 1e-6

    def T_at(sign):
        xs = x.copy()
        xs[: plant.num_positions()] += sign * eps * q_dot
        xs[:4] /= np.linalg.norm(xs[:4])
        return model.compute(xs, []).lemma1.T

    T_dot = (T_at(1) - T_at(-1)) / (2 * eps)
    v_bar_dot = q.lemma1.T @ nu_dot + T_dot @ q.nu
    lhs = q.lemma1.M_bar @ v_bar_dot + q.h_bar
    rhs = B @ tau + q.lemma1.jacobian(q.J).T @ f
    assert_allclose(lhs, rhs, atol=1e-5 * np.abs(rhs).max())
    # The joint rows of h_bar (all the torques use) are T^-T h's: M_bar is block
    # diagonal and T_dot nu has no joint rows (what lets a tick skip T_dot nu); its base
    # rows are not (T_dot nu is not zero here)
    plain = q.lemma1.generalized_forces(q.h)
    assert_allclose(q.h_bar[6:], plain[6:], rtol=0, atol=1e-9 * np.abs(q.h).max())
    assert np.abs(q.h_bar[0:6] - plain[0:6]).max() > 1e-3 * np.abs(q.h).max()
    # Gravity enters the base rows as m g e3 only (6c).
    q_static = model.compute(
        np.concatenate([x[: plant.num_positions()], np.zeros(plant.num_velocities())]), []
    )
    assert_allclose(q_static.h_bar[0:6], [0, 0, q.mass * 9.81, 0, 0, 0], atol=1e-8)


def balancer(variant, feet=("left",)):
    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.core.config import load_scenario

    scenario = load_scenario(f"balancing_one_foot_{variant}")
    return scenario, build_balancing_diagram(scenario)


@pytest.mark.parametrize("variant", ["classical", "stable"])
def test_one_foot_torques_realise_the_commanded_wrench(variant, rng):
    """(13)-(15): with the torques, nu_dot of (1) keeps the sole still (9) and the
    momentum rate J_h nu_dot (at rest) equals H_dot* (10)-(11)."""
    scenario, built = balancer(variant)
    c, m = built.controller, built.model
    x = built.model_state.copy()
    x[m.joint_q] += rng.normal(size=c.n) * 0.05  # away from q_j^d, at rest
    ref = np.concatenate(
        [m.compute(built.model_state, []).com + [0, 0.02, 0], [0, 0.1, 0], [0, -0.2, 0]]
    )
    tau, f, H_tilde, H_star, q, _ = c.control(x, ref, np.zeros(3))
    B = np.zeros((q.M.shape[0], c.n))
    B[6:] = np.eye(c.n)
    nu_dot = np.linalg.solve(q.M, B @ tau + q.J.T @ f - q.h)
    assert_allclose(q.J @ nu_dot + q.J_dot_nu, 0, atol=1e-8)  # (9)
    from drake_flight.humanoid.centroidal import centroidal_momentum_matrix

    plant = m.plant
    plant.SetPositionsAndVelocities(m.context, x)
    P = np.eye(m.nv)[m.order]  # nu = P v
    J_h = centroidal_momentum_matrix(
        P.T @ q.M @ P, plant.EvalBodyPoseInWorld(m.context, m.base).translation(), q.com
    )
    assert_allclose(J_h @ (P.T @ nu_dot), H_star, atol=1e-7 * max(1, np.abs(H_star).max()))
    assert np.abs(H_star).max() > 1.0  # a non-trivial command


def paper_A1_A2(scenario, model, x_d):
    """[[0, 1], [A_1, A_2]] of (30), written here from the paper (Appendix, Lemma 2) and
    the model's quantities at q_j^d alone: Lambda = J_j M_j^-1, Lambda^+ the scenario's
    (Moore-Penrose, or W Lambda^T (Lambda W Lambda^T)^-1 with W = M_j^2), N = 1 -
    Lambda^+ Lambda, K_i with (12)'s zero angular block for the classical law, and the
    postural gains of (15c) (plain, the classical law) or of (23) (K_bar N M_j)."""
    section, gains = scenario.section, scenario.resolve().gains
    q = model.compute(x_d, section.feet)
    L = q.lemma1
    J_bar = L.jacobian(q.J)
    J_b, J_j, M_b, M_j = J_bar[:, 0:6], J_bar[:, 6:], L.M_b, L.M_j
    n = len(M_j)
    Lam = J_j @ np.linalg.inv(M_j)
    if section.pseudo_inverse == "moore_penrose":
        assert section.pseudo_inverse_damping == 0.0  # the paper's, exact
        Lam_pinv = np.linalg.pinv(Lam)
    else:
        assert section.pseudo_inverse == "least_acceleration"
        W = M_j @ M_j
        Lam_pinv = W @ Lam.T @ np.linalg.inv(Lam @ W @ Lam.T)
    N = np.eye(n) - Lam_pinv @ Lam
    kp = np.broadcast_to(gains.posture_kp, n) * np.eye(n)
    kd = np.broadcast_to(gains.posture_kd, n) * np.eye(n)
    K_i = np.diag(gains.k_i)
    if section.variant == "classical":
        K_i[3:6, 3:6] = 0.0  # (12)
        K_pj, K_dj = kp, kd  # (15c)
    else:
        K_pj, K_dj = kp @ N @ M_j, kd @ N @ M_j  # (23)
    M_j_inv, G = np.linalg.inv(M_j), J_b @ np.linalg.inv(M_b)
    W_b = M_b @ np.linalg.solve(J_b, J_j)
    A1 = -M_j_inv @ Lam_pinv @ G @ K_i @ W_b - M_j_inv @ N @ K_pj
    A2 = -M_j_inv @ Lam_pinv @ G @ np.diag(gains.k_p) @ W_b - M_j_inv @ N @ K_dj
    return np.block([[np.zeros((n, n)), np.eye(n)], [A1, A2]])


def test_one_foot_linearisation_classical_vs_lemma_2():
    """Lemma 2 / (30): the closed-loop Jacobian by central differences of the simulated
    (compiled) law equals the paper's [[0, 1], [A_1, A_2]] built in the test from the
    paper's formulas (``paper_A1_A2``), and the library's own (30) (``paper_jacobian``,
    for the stability report) equals both; the classical law (K_i^omega = 0, (12)) leaves
    three zero eigenvalues (the zero dynamics are not asymptotically stable), the stable
    law has every eigenvalue in the open left half-plane. Per-joint postural gains: with
    one value for all joints K_bar N = N K_bar, and (23)'s inner N_Lambda could not be
    told from its absence."""
    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.balancing.stability import (
        FixedFootClosedLoop,
        closed_loop_jacobian,
        paper_jacobian,
    )
    from drake_flight.core.config import load_scenario

    kp = np.linspace(5.0, 20.0, 23).round(2).tolist()
    results = {}
    for variant in ("classical", "stable"):
        kd = [0.0] if variant == "classical" else np.linspace(3.0, 9.0, 23).round(2).tolist()
        per_joint = [f"balancing.gains.posture_kp={kp}", f"balancing.gains.posture_kd={kd}"]
        for overrides in ([], per_joint):  # the shipped gains (one for all), per-joint ones
            scenario = load_scenario(f"balancing_one_foot_{variant}", overrides)
            built = build_balancing_diagram(scenario)
            loop = FixedFootClosedLoop(built.controller, scenario.resolve().robot, ["left"])
            x0 = built.model_state
            A = closed_loop_jacobian(loop, x0[built.model.joint_q], built.model.compute(x0, []).com)
            A_test = paper_A1_A2(scenario, built.model, x0)
            assert np.abs(A - A_test).max() < 1e-6 * np.abs(A).max(), (variant, overrides)
            scale = np.abs(A_test).max()
            assert np.abs(paper_jacobian(built.controller, x0) - A_test).max() < 1e-9 * scale
            if not overrides:
                results[variant] = np.linalg.eigvals(A)
    classical, stable = results["classical"], results["stable"]
    assert np.sum(np.abs(classical) < 1e-6) == 3
    assert np.max(classical.real) < 1e-6  # the rest are stable
    assert np.max(stable.real) < -0.5


def two_feet_balancer(variant="stable"):
    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.core.config import load_scenario

    scenario = load_scenario(f"balancing_two_feet_{variant}")
    return scenario, build_balancing_diagram(scenario)


def sole_constraints(contact, feet, sole_rotations):
    """(C, d) of (16b)/(19) written here from the paper, over world-axis wrenches: per
    foot, in its sole frame (w_s = R^T w), f_z >= f_min, the friction pyramid inscribed
    in the cone mu (|f_x|, |f_y| <= mu / sqrt 2 f_z), the centre of pressure inside the
    sole scaled by ``center_of_pressure_fraction`` (|tau_x| <= c w/2 f_z,
    |tau_y| <= c l/2 f_z) and the torsional limit (|tau_z| <= t f_z)."""
    rows, bounds = [], []
    mu, c = contact.friction_coefficient / np.sqrt(2), contact.center_of_pressure_fraction
    for k, (foot, R) in enumerate(zip(feet, sole_rotations)):

        def row(force, torque, bound=0.0, k=k, R=R):
            r = np.zeros(12)
            r[6 * k : 6 * k + 3], r[6 * k + 3 : 6 * k + 6] = R @ force, R @ torque
            rows.append(r)
            bounds.append(bound)

        row([0, 0, -1], [0, 0, 0], -contact.min_normal_force_N)
        for axis in (0, 1):
            for sign in (1, -1):
                force = np.zeros(3)
                force[axis], force[2] = sign, -mu
                row(force, [0, 0, 0])
        for axis, half in (
            (0, c * foot.width_m / 2),
            (1, c * foot.length_m / 2),
            (2, contact.torsional_friction_m),
        ):
            for sign in (1, -1):
                torque = np.zeros(3)
                torque[axis] = sign
                row([0, 0, -half], torque)
    return np.array(rows), np.array(bounds)


def torque_map_from_the_paper(q, gains, q_d):
    """(a, T_f) of tau*(f) = a + T_f f, (17)-(18), from the model quantities ``q``, the
    paper's Moore-Penrose Lambda^+ and (23)'s K_p^j = K_bar_p N M_j, K_d^j = K_bar_d N M_j
    (written here, not the law's)."""
    L, n = q.lemma1, len(q_d)
    J_bar_j, M_j = L.jacobian(q.J)[:, 6:], L.M_j
    Lam = J_bar_j @ np.linalg.inv(M_j)
    Lam_pinv = np.linalg.pinv(Lam)
    N = np.eye(n) - Lam_pinv @ Lam
    K_pj = np.broadcast_to(gains.posture_kp, n) * np.eye(n) @ N @ M_j
    K_dj = np.broadcast_to(gains.posture_kd, n) * np.eye(n) @ N @ M_j
    e_q = q.q_j - q_d
    a = Lam_pinv @ (q.J @ np.linalg.solve(q.M, q.h) - q.J_dot_nu) + N @ (
        q.h_bar[6:] - K_pj @ e_q - K_dj @ q.q_j_dot
    )
    T_f = -Lam_pinv @ q.J @ np.linalg.solve(q.M, q.J.T) - N @ J_bar_j.T
    return a, T_f


def slsqp_solve(a, T_f, reg, A_eq, b_eq, C, d, start):
    """QP (16) posed here, min |a + T_f f|^2 + reg |f|^2 s.t. A_eq f = b_eq, C f <= d,
    solved by scipy's SLSQP from ``start``: (the objective, scipy's result)."""
    from scipy.optimize import minimize

    def objective(g):
        return np.sum((a + T_f @ g) ** 2) + reg * g @ g

    solution = minimize(
        objective,
        start,
        jac=lambda g: 2 * T_f.T @ (a + T_f @ g) + 2 * reg * g,
        method="SLSQP",
        constraints=[
            *(
                [{"type": "eq", "fun": lambda g: A_eq @ g - b_eq, "jac": lambda g: A_eq}]
                if len(A_eq)
                else []
            ),
            {"type": "ineq", "fun": lambda g: d - C @ g, "jac": lambda g: -C},
        ],
        options={"ftol": 1e-12, "maxiter": 1000},
    )
    return objective, solution


def test_two_feet_qp_respects_cones_and_matches_an_independent_solve(rng):
    """QP (16)-(19) on a fixed state: the balancer's wrenches satisfy (16c), the friction
    pyramid (mu / sqrt 2 per component), the minimum normal force and the CoP limits, its
    torques are (17)-(18) built here from the model quantities with Lambda^+, N_Lambda and
    (23)'s gains written from the paper, and they equal scipy's SLSQP solve of QP (16)
    posed here from those and ``sole_constraints`` (to 1e-2 N: SLSQP's answer differs by
    5.2e-3 N of ~180 N on this state, at no lower cost)."""

    from drake_flight.core.constants import E3_WRENCH as E3
    from drake_flight.core.constants import GRAVITY

    scenario, built = two_feet_balancer()
    c, m = built.controller, built.model
    contact, gains = scenario.section.contact, scenario.resolve().gains
    assert scenario.section.pseudo_inverse == "moore_penrose"
    assert scenario.section.pseudo_inverse_damping == 0.0
    x = built.model_state.copy()
    x[m.joint_q] += rng.normal(size=c.n) * 0.03
    x[m.nq :][m.joint_v] = rng.normal(size=c.n) * 0.1
    com = m.compute(built.model_state, []).com
    # A feasible demand: a lateral CoM offset of 1 cm (a 3 cm one asks for more moment
    # about the CoM than the two soles' centre-of-pressure limits allow).
    ref = np.concatenate([com + [0, 0.01, 0], [0, 0.02, 0], [0, 0.0, 0]])
    tau, f, _, H_star, q, status = c.control(x, ref, np.zeros(3))
    assert status == 1.0
    assert np.abs(H_star).max() > 1.0
    A_eq = np.hstack([contact_jacobian_base(p, q.com).T for p in q.sole_positions])
    assert_allclose(A_eq @ f, H_star + q.mass * GRAVITY * E3, atol=1e-5)  # (16c)
    mu, cop = contact.friction_coefficient / np.sqrt(2), contact.center_of_pressure_fraction
    tol = 1e-4  # OSQP's accuracy at eps = 1e-6 (an active CoP limit: OSQP solves this one)
    for k, (R, foot) in enumerate(zip(q.sole_rotations, built.robot.feet)):
        force, torque = R.T @ f[6 * k : 6 * k + 3], R.T @ f[6 * k + 3 : 6 * k + 6]
        assert force[2] >= contact.min_normal_force_N - tol
        assert abs(force[0]) <= mu * force[2] + tol  # the pyramid inscribed in the cone
        assert abs(force[1]) <= mu * force[2] + tol
        assert abs(torque[0]) <= cop * foot.width_m / 2 * force[2] + tol  # CoP along y
        assert abs(torque[1]) <= cop * foot.length_m / 2 * force[2] + tol  # CoP along x
    a, T_f = torque_map_from_the_paper(q, gains, c.q_d)
    assert_allclose(a + T_f @ f, tau, atol=1e-8)
    C, d = sole_constraints(contact, built.robot.feet, q.sole_rotations)
    reg = contact.regularisation

    objective, solution = slsqp_solve(
        a, T_f, reg, A_eq, H_star + q.mass * GRAVITY * E3, C, d, f + rng.normal(size=12)
    )
    assert solution.success
    assert np.all(C @ f <= d + tol)
    assert objective(f) <= objective(solution.x) * (1 + 1e-4) + 1e-9
    assert_allclose(f, solution.x, rtol=0, atol=1e-2)


def test_two_feet_qp_short_cut_equals_osqp(rng, monkeypatch):
    """Where no inequality of (16) is active, the equality-constrained KKT solve that the
    balancer uses first is the QP's optimum: its wrenches satisfy every inequality and
    OSQP on the same problem (the short-cut disabled) agrees to its accuracy."""
    import drake_flight.balancing.systems as balancer

    scenario, built = two_feet_balancer()
    c, m = built.controller, built.model
    x = built.model_state.copy()
    x[m.joint_q] += rng.normal(size=c.n) * 0.01
    ref = np.concatenate([m.compute(built.model_state, []).com, np.zeros(6)])
    _, f, _, _, q, status = c.control(x, ref, np.zeros(3))
    C, d = wrench_constraints(c.sole_rows, q.sole_rotations)
    assert status == 1.0 and np.all(C @ f <= d + 1e-9)
    monkeypatch.setattr(balancer, "exact_qp_solution", lambda *args: None)  # OSQP only
    _, f_osqp, _, _, _, status = c.control(x, ref, np.zeros(3), workspace=c.new_workspace())
    assert status == 1.0
    # by cost, with a margin over OSQP's measured accuracy: on these states OSQP (eps
    # 1e-6) reaches the exact optimum's cost to 1e-14..6e-10 of it and meets (16c) to
    # 2e-5; the margins (1e-7, 1e-4) are over 100 x those
    H, g, A, b, _, _ = c.qp_problem(x, ref, np.zeros(3))

    def cost(w):
        return 0.5 * w @ H @ w + g @ w

    assert cost(f) <= cost(f_osqp) + 1e-9 * abs(cost(f))  # the exact answer is optimal
    assert cost(f_osqp) - cost(f) <= 1e-7 * abs(cost(f))
    assert np.abs(A @ f_osqp - b).max() <= 1e-4 * (1 + np.abs(b).max())


def one_foot_qp_balancer(box_m):
    """The one-foot Lemma 2 balancer with the authors' wrench: the QP under the sole's
    limits with a centre-of-pressure box of half extents ``box_m``."""
    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.core.config import load_scenario

    scenario = load_scenario(
        "balancing_one_foot_stable",
        [
            "balancing.one_foot_wrench=qp",
            f"balancing.contact.center_of_pressure_box_m={list(box_m)}",
        ],
    )
    return scenario, build_balancing_diagram(scenario)


def one_foot_limits(contact, box_m, R):
    """(C, d) over one foot's world-axis wrench, written here: in the sole frame f_z >=
    f_min, |f_x|, |f_y| <= mu / sqrt 2 f_z, |tau_x| <= box_y f_z, |tau_y| <= box_x f_z,
    |tau_z| <= t f_z."""
    mu = contact.friction_coefficient / np.sqrt(2)
    sole_rows = [([0, 0, -1], [0, 0, 0])]
    for axis in (0, 1):
        for sign in (1, -1):
            force = np.zeros(3)
            force[axis], force[2] = sign, -mu
            sole_rows.append((force, [0, 0, 0]))
    for axis, half in ((0, box_m[1]), (1, box_m[0]), (2, contact.torsional_friction_m)):
        for sign in (1, -1):
            torque = np.zeros(3)
            torque[axis] = sign
            sole_rows.append(([0, 0, -half], torque))
    C = np.array(
        [np.concatenate([R @ np.asarray(f, float), R @ np.asarray(t, float)]) for f, t in sole_rows]
    )
    d = np.zeros(len(C))
    d[0] = -contact.min_normal_force_N
    return C, d


def test_one_foot_qp_wrench_is_13_when_no_limit_binds(rng):
    """The authors' one-foot wrench, min |J_bar_b^T f - b|^2 + reg |f|^2 under the sole's
    limits, equals (13)'s closed form (to the regularisation's 1e-6) when no limit binds
    (a box as large as the robot), and its torques the closed-form balancer's."""
    _, qp_built = one_foot_qp_balancer([1.0, 1.0])
    scenario, built = balancer("stable")
    m = built.model
    x = built.model_state.copy()
    x[m.joint_q] += rng.normal(size=built.controller.n) * 0.01
    ref = np.concatenate([m.compute(built.model_state, []).com, np.zeros(6)])
    tau, f, *_ = built.controller.control(x, ref, np.zeros(3))
    tau_qp, f_qp, _, _, _, status = qp_built.controller.control(x, ref, np.zeros(3))
    assert status == 1.0
    assert_allclose(f_qp, f, rtol=0, atol=1e-4 * np.abs(f).max())
    assert_allclose(tau_qp, tau, rtol=0, atol=1e-4 * np.abs(tau).max())
    tau_c, f_c, _, status_c = qp_built.controller.tick(x, ref, np.zeros(3))
    assert status_c == 1.0
    assert_allclose(f_c, f_qp, rtol=0, atol=1e-9 * np.abs(f).max())


def test_one_foot_qp_wrench_with_the_authors_box_matches_an_independent_solve(rng):
    """With the authors' ±7 x ±3 cm centre-of-pressure box and a lateral CoM demand the
    box binds: the wrench meets every limit (written here), equals scipy's SLSQP solve of
    the least squares posed here from the sole's Jacobian (to 1e-2 N), differs from (13)
    (which leaves the box), and its torques are (17)-(18)'s map of it (from the paper)."""
    from drake_flight.core.constants import E3_WRENCH as E3
    from drake_flight.core.constants import GRAVITY

    box = [0.07, 0.03]
    scenario, built = one_foot_qp_balancer(box)
    c, m = built.controller, built.model
    contact, gains = scenario.section.contact, scenario.resolve().gains
    x = built.model_state.copy()
    x[m.joint_q] += rng.normal(size=c.n) * 0.01
    com = m.compute(built.model_state, []).com
    ref = np.concatenate([com + [0, 0.03, 0], [0, 0.1, 0], np.zeros(3)])
    tau, f, _, H_star, q, status = c.control(x, ref, np.zeros(3))
    assert status == 1.0
    A = contact_jacobian_base(q.sole_positions[0], q.com).T
    b = H_star + q.mass * GRAVITY * E3
    C, d = one_foot_limits(contact, box, q.sole_rotations[0])
    tol = 1e-4
    assert np.all(C @ f <= d + tol)
    f_13 = np.linalg.solve(A, b)
    assert np.any(C @ f_13 > d + 1.0)  # (13) leaves the box: the QP's limits bind
    scale = np.linalg.norm(b)  # the least squares scaled to ~1 (SLSQP's ftol is absolute)
    objective, solution = slsqp_solve(
        -b / scale,
        A / scale,
        contact.regularisation / scale**2,
        np.zeros((0, 6)),
        np.zeros(0),
        C,
        d,
        np.array([0, 0, b[2], 0, 0, 0]),  # from the weight on the sole's centre
    )
    assert solution.success
    assert objective(f) <= objective(solution.x) * (1 + 1e-6) + 1e-9
    assert_allclose(f, solution.x, rtol=0, atol=1e-2)
    a, T_f = torque_map_from_the_paper(q, gains, c.q_d)
    assert_allclose(a + T_f @ f, tau, atol=1e-8 * np.abs(tau).max())
    tau_c, f_c, _, status_c = c.tick(x, ref, np.zeros(3), workspace=c.new_workspace())
    assert status_c == 1.0
    assert_allclose(f_c, f, rtol=0, atol=1e-3)


def test_two_feet_qp_failure_can_take_the_unconstrained_minimiser():
    """The authors' fallback (``contact.qp_fallback: unconstrained``): on an infeasible
    demand the tick's wrenches are the QP's minimiser under (16c) alone, which meets
    (16c) and leaves a centre-of-pressure limit (status 0)."""
    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.core.config import load_scenario

    scenario = load_scenario(
        "balancing_two_feet_stable", ["balancing.contact.qp_fallback=unconstrained"]
    )
    built = build_balancing_diagram(scenario)
    c, m = built.controller, built.model
    x = built.model_state
    com = m.compute(x, []).com
    ref = np.concatenate([com + [0, 0.03, 0], [0, 0.1, 0], np.zeros(3)])
    previous = np.concatenate([[0, 0, 140.0, 0, 0, 0]] * 2)
    _, f, _, _, q, status = c.control(x, ref, np.zeros(3), warm_start=previous)
    assert status == 0.0
    H, g, A, b, C, d = c.qp_problem(x, ref, np.zeros(3))
    assert_allclose(A @ f, b, atol=1e-6 * np.abs(b).max())  # (16c)
    assert np.any(C @ f > d + 1e-3)  # an inequality is left
    # stationary under (16c): H f + g lies in the range of A^T
    residual = H @ f + g
    multipliers = np.linalg.lstsq(A.T, residual, rcond=None)[0]
    assert_allclose(A.T @ multipliers, residual, atol=1e-6 * np.abs(residual).max())


def test_two_feet_qp_failure_keeps_the_previous_wrenches():
    """An infeasible demand (more moment than the CoP limits allow): status 0 and the
    previous wrenches are kept for that tick."""
    scenario, built = two_feet_balancer()
    c, m = built.controller, built.model
    x = built.model_state
    com = m.compute(x, []).com
    previous = np.concatenate([[0, 0, 140.0, 0, 0, 0]] * 2)
    ref = np.concatenate([com + [0, 0.03, 0], [0, 0.1, 0], np.zeros(3)])
    _, f, _, _, _, status = c.control(x, ref, np.zeros(3), warm_start=previous)
    assert status == 0.0
    assert_allclose(f, previous)


@pytest.mark.parametrize(
    "override,field",
    [
        ("balancing.contact.friction_coefficient=0", "balancing.contact.friction_coefficient"),
        ("balancing.contact.friction_coefficient=-0.3", "balancing.contact.friction_coefficient"),
        ("balancing.gains.k_p=[1, 2]", "balancing.gains.k_p"),
        ("balancing.feet=[left, nose]", "balancing.feet"),
        ("balancing.variant=fancy", "balancing.variant"),
        (
            "balancing.contact.center_of_pressure_fraction=1.5",
            "balancing.contact.center_of_pressure_fraction",
        ),
    ],
)
def test_bad_balancing_settings_are_rejected(override, field):
    from drake_flight.core.config import load_scenario
    from drake_flight.core.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        load_scenario("balancing_two_feet_stable", [override])
    assert err.value.field == field


def test_ground_friction_the_feet_cannot_reach_is_rejected_before_the_run():
    """The ground's coefficient is chosen so that Drake's combination with the feet's
    (1.0) gives the requested one; 2.0 or more cannot be reached."""
    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.core.config import load_scenario
    from drake_flight.core.errors import ConfigError

    scenario = load_scenario(
        "balancing_two_feet_contact_stable", ["balancing.ground_friction_coefficient=2.0"]
    )
    with pytest.raises(ConfigError) as err:
        build_balancing_diagram(scenario)
    assert err.value.field == "balancing.ground_friction_coefficient"
    assert "2 x the feet's coefficient 1" in str(err.value)
    scenario.section.ground_friction_coefficient = 0.6
    built = build_balancing_diagram(scenario)
    plant = built.plant
    context = built.diagram.CreateDefaultContext()
    query = plant.get_geometry_query_input_port().Eval(plant.GetMyContextFromRoot(context))
    frictions = {}
    for geometry in query.inspector().GetAllGeometryIds():
        properties = query.inspector().GetProximityProperties(geometry)
        if properties is not None:
            frictions[query.inspector().GetName(geometry)] = properties.GetProperty(
                "material", "coulomb_friction"
            ).dynamic_friction()
    ground = next(v for k, v in frictions.items() if k.endswith("ground"))
    foot = next(v for k, v in frictions.items() if "l_foot" in k)
    assert_allclose(2 * ground * foot / (ground + foot), 0.6)


GENOVA_POSTURE = (
    "{l_knee: -0.3, r_knee: -0.3, l_hip_pitch: 0.15, r_hip_pitch: 0.15, "
    "l_ankle_pitch: -0.15, r_ankle_pitch: -0.15, l_shoulder_roll: 0.3, "
    "r_shoulder_roll: 0.3, l_elbow: 0.5, r_elbow: 0.5}"
)


@needs(GENOVA)
def test_icub_genova04_runs_the_balancing_scenarios():
    """The real iCub (23 joints controlled, the other 9 locked): the scenarios build and
    run (rigid and on the ground), and the stability report shows the same contrast as on
    the shipped model."""
    from drake_flight.balancing.diagram import simulate_balancing
    from drake_flight.balancing.report import stability_report
    from drake_flight.core.config import load_scenario

    overrides = [
        "balancing.robot=icub_genova04",
        f"balancing.robot_model_file={GENOVA}",
        f"balancing.initial_joint_positions_rad={GENOVA_POSTURE}",
    ]
    for name, duration_s in (
        ("balancing_one_foot_stable", 0.2),
        ("balancing_two_feet_classical", 0.2),
        ("balancing_two_feet_contact_stable", 1.0),
    ):
        scenario = load_scenario(name, overrides)
        result = simulate_balancing(scenario=scenario, duration_s=duration_s)
        assert result.failure is None
        assert len(result.logs["time"]) > 10
        assert result.built.model.nv == 6 + 23  # the controller's floating-base model
    # The URDF's soles have no collision geometry: the contact setup gave them boxes, and
    # the robot stands on them.
    assert result.logs["sole_motion"][:, 0::2].max() < 1e-3
    report = stability_report(load_scenario("balancing_one_foot_stable", overrides))
    assert report["stable"]["max_real_part"] < 0
    assert report["classical"]["zero_eigenvalues"] == 3
    assert report["stable"]["jacobian_vs_paper_A1_A2"] < 1e-6


@pytest.mark.parametrize(
    "name, rtol",
    [("one_foot_stable", 0.02), ("one_foot_classical", 0.05), ("two_feet_stable", 0.17)],
)
def test_forced_response_predicts_the_simulated_joint_swing(name, rtol):
    """The linearised loop (one foot, or the closed chain of two) with the CoM reference
    as input predicts the steady-state amplitude of every joint that moves (> 10 % of the
    largest) in the Drake simulation (rigid feet, 1 cm at 0.3 Hz, fitted over the last
    two periods of 14 s) within ``rtol``: a margin over the measured largest relative
    errors (0.8 %, 3.0 % and 13.4 %: the closed chain of two feet is the least linear)."""
    from drake_flight.balancing.diagram import simulate_balancing
    from drake_flight.balancing.stability import (
        balancing_loop,
        joint_amplitudes,
        reference_jacobians,
    )
    from drake_flight.core.config import load_scenario

    scenario = load_scenario(
        f"balancing_{name}", ["balancing.reference.amplitude_m=0.01", "run.duration_s=14"]
    )
    loop, q_d, com, _, _ = balancing_loop(scenario)
    A, B = reference_jacobians(loop, q_d, com)
    predicted = joint_amplitudes(A, B, 0.3, 0.01, axis=1, basis=loop.basis)
    result = simulate_balancing(scenario=scenario)
    t = result.logs["time"]
    error = result.logs["joint_position"] - result.logs["joint_position_reference"]
    w, window = 2 * np.pi * 0.3, t > 14 - 2 / 0.3
    basis = np.column_stack([np.ones(window.sum()), np.sin(w * t[window]), np.cos(w * t[window])])
    coefficients, *_ = np.linalg.lstsq(basis, error[window], rcond=None)
    simulated = np.hypot(coefficients[1], coefficients[2])
    moving = predicted > 0.1 * predicted.max()
    assert moving.sum() >= 5
    assert_allclose(simulated[moving], predicted[moving], rtol=rtol)


@pytest.mark.parametrize("drive_inertia", ["both", "none"])
@pytest.mark.parametrize("name", ["balancing_one_foot_stable", "balancing_two_feet_stable"])
def test_lemma_2_steady_swing_is_set_by_the_task_inverse_not_the_postural_gains(
    name, drive_inertia, rng
):
    """Under (23) the forced response to the CoM sinusoid does not depend on K_bar_p,
    K_bar_d (two random per-joint sets, factors up to ~e^2 apart: amplitudes equal to
    1e-4 relative (the finite differences), eigenvalues not). With the least-acceleration
    Lambda^+ it is the least joint motion that moves the CoM and holds (22)'s angular
    integral (an independent least-squares solve, to 1e-3); with the paper's Moore-Penrose
    it is near that bound when the drives' reflected inertia is modelled (within 30 %;
    measured 7.6 % one foot, 17.5 % two feet) and radians without it (over 10x the
    bound: the light links swing)."""
    from drake_flight.balancing.stability import (
        balancing_loop,
        joint_amplitudes,
        reference_jacobians,
        steady_state_lower_bound,
    )
    from drake_flight.core.config import load_scenario

    for inverse in ("moore_penrose", "least_acceleration"):
        amplitudes, spectra = [], []
        for _ in range(2):
            overrides = [
                f"balancing.gains.posture_kp={(np.exp(rng.normal(size=23)) * 10).tolist()}",
                f"balancing.gains.posture_kd={(np.exp(rng.normal(size=23)) * 6).tolist()}",
                f"balancing.pseudo_inverse={inverse}",
                "balancing.pseudo_inverse_damping=0",  # exact: (23)'s N_Lambda a projector
                f"balancing.drive_inertia={drive_inertia}",
            ]
            loop, q_d, com, _, _ = balancing_loop(load_scenario(name, overrides))
            A, B = reference_jacobians(loop, q_d, com)
            amplitudes.append(joint_amplitudes(A, B, 0.3, 0.05, basis=loop.basis))
            spectra.append(np.sort(np.linalg.eigvals(A).real))
        assert_allclose(amplitudes[0], amplitudes[1], rtol=1e-4, atol=1e-5)
        assert np.abs(spectra[0] - spectra[1]).max() > 1e-2
        ratio = np.linalg.norm(amplitudes[0]) / steady_state_lower_bound(loop, 0.05)["stable"]
        if inverse == "least_acceleration":
            assert_allclose(ratio, 1.0, rtol=1e-3)
        elif drive_inertia == "both":
            assert 1.0 < ratio < 1.3
        else:
            assert ratio > 10


@pytest.mark.parametrize("feet", ["one_foot", "two_feet"])
@pytest.mark.parametrize("inverse", ["moore_penrose", "inertia_weighted", "least_acceleration"])
@pytest.mark.parametrize("posture", ["plain", "inertia_scaled"])
def test_compiled_tick_matches_the_readable_control(feet, inverse, posture, rng):
    """The compiled kernel path (``tick``) against the readable ``control``, to 1e-10 of
    the torques' scale, on random states, both laws; on two feet at states where no
    inequality of (16) is active (both take the exact equality-constrained optimum)."""
    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.core.config import load_scenario

    damping = ["balancing.pseudo_inverse_damping=0.01"] if inverse == "moore_penrose" else []
    scenario = load_scenario(
        f"balancing_{feet}_stable",
        [
            f"balancing.pseudo_inverse={inverse}",
            f"balancing.gains.classical_posture={posture}",
            *damping,
        ],
    )
    built = build_balancing_diagram(scenario)
    c, m = built.controller, built.model
    com = m.compute(built.model_state, []).com
    checked = 0
    spread = 1.0 if feet == "one_foot" else 0.2  # two feet: inside the contact limits
    for variant in ("classical", "stable"):
        for _ in range(8):
            x = built.model_state.copy()
            x[m.joint_q] += rng.normal(size=c.n) * 0.02 * spread
            x[m.nq :] = rng.normal(size=m.nv) * 0.1 * spread
            ref = np.concatenate(
                [
                    com + rng.normal(size=3) * 0.003,
                    rng.normal(size=3) * 0.01,
                    rng.normal(size=3) * 0.01,
                ]
            )
            integral = rng.normal(size=3) * 0.1
            tau, f, H_tilde, _, _, status = c.control(x, ref, integral, variant=variant)
            tau_c, f_c, H_tilde_c, status_c = c.tick(x, ref, integral, variant=variant)
            if len(c.feet) == 2:
                C, d = wrench_constraints(c.sole_rows, m.compute(x, c.feet).sole_rotations)
                if not np.all(C @ f <= d - 1e-6):
                    continue  # an active inequality: OSQP's accuracy, not this test's
            scale = max(1.0, np.abs(tau).max())
            assert_allclose(tau_c, tau, rtol=0, atol=1e-10 * scale)
            assert_allclose(f_c, f, rtol=0, atol=1e-10 * max(1.0, np.abs(f).max()))
            assert_allclose(H_tilde_c, H_tilde, rtol=0, atol=1e-10 * max(1, np.abs(H_tilde).max()))
            assert status_c == status == 1.0
            checked += 1
    assert checked >= 6


def test_two_feet_qp_active_set_short_cut_equals_osqp(rng):
    """With an inequality of (16) active (a centre-of-pressure limit): the first tick is
    OSQP's; the next, from OSQP's active set, is the KKT solve with those rows as
    equalities, accepted only when it satisfies every row and its multipliers are >= 0
    (checked here independently), and equals OSQP's wrenches to OSQP's accuracy."""
    from drake_flight.core.osqp import active_set_minimum

    scenario, built = two_feet_balancer()
    c, m = built.controller, built.model
    x = built.model_state.copy()
    x[m.joint_q] += rng.normal(size=c.n) * 0.03
    com = m.compute(built.model_state, []).com
    ref = np.concatenate([com + [0, 0.01, 0], [0, 0.02, 0], np.zeros(3)])
    ws = c.new_workspace()
    _, f_osqp, _, status = c.tick(x, ref, np.zeros(3), workspace=ws)
    assert status == 1.0 and ws.active is not None and ws.active.any()
    active = ws.active.copy()
    _, f_exact, _, status = c.tick(x, ref, np.zeros(3), workspace=ws)
    assert status == 1.0 and np.array_equal(ws.active, active)
    # by cost, with a margin over OSQP's measured accuracy: OSQP's answer (eps 1e-6)
    # leaves the rows by up to 2e-4 and so undercuts the exact optimum's cost by 3e-8 of
    # it; the margins (1e-6 of the cost, 2e-3 on the rows) are ten times those
    H, g, A, b, C2, d2 = c.qp_problem(x, ref, np.zeros(3))

    def cost(w):
        return 0.5 * w @ H @ w + g @ w

    assert abs(cost(f_osqp) - cost(f_exact)) <= 1e-6 * abs(cost(f_exact))
    assert np.all(C2 @ f_osqp <= d2 + 2e-3 * (1 + np.abs(d2).max()))
    # KKT conditions of the accepted solution, from the problem's own matrices
    q = m.compute(x, c.feet)
    C, d = wrench_constraints(c.sole_rows, q.sole_rotations)
    assert np.all(C @ f_exact <= d + 1e-8 * (1 + np.abs(d).max()))
    assert_allclose((C @ f_exact)[active], d[active], atol=1e-8 * (1 + np.abs(d).max()))
    # the same problem with a wrong active set: none (the equality-only minimiser
    # violates a row) or one inactive row more: refused (here for the rows it then
    # violates; a case refused on a multiplier's sign alone is in test_balancing_equations.py)
    assert_allclose(C2, C, atol=1e-12)
    assert_allclose(active_set_minimum(H, g, A, b, C2, d2, active), f_exact, atol=1e-12)
    assert active_set_minimum(H, g, A, b, C2, d2, np.zeros(len(d2), bool)) is None
    wrong = active.copy()
    wrong[np.flatnonzero(~active)[0]] = True
    assert active_set_minimum(H, g, A, b, C2, d2, wrong) is None


def test_compiled_qp_short_cut_matches_the_numpy_one(rng):
    """``compiled_exact_qp_solution`` (the balancer's tick) against ``exact_qp_solution``
    (the readable path) on random QPs of (16)'s shape (12 unknowns, 6 equalities, 22
    inequalities) and random active-set hints: the same verdict, answer (1e-10) and
    active set; about one in ten draws is answered exactly."""
    from drake_flight.core.osqp import compiled_exact_qp_solution, exact_qp_solution

    n, m, r, accepted = 12, 6, 22, 0
    for _ in range(300):
        L = rng.normal(size=(n, n))
        H, g = L @ L.T + 0.1 * np.eye(n), rng.normal(size=n)
        A, b = rng.normal(size=(m, n)), rng.normal(size=m)
        C, d = rng.normal(size=(r, n)), rng.uniform(0.5, 3.0, r)
        hint = rng.random(r) < 0.1
        x, active, exact = compiled_exact_qp_solution(H, g, A, b, C, d, hint)
        reference = exact_qp_solution(H, g, A, b, C, d, hint)
        assert exact == (reference is not None)
        if exact:
            accepted += 1
            assert_allclose(x, reference[0], rtol=0, atol=1e-10)
            assert np.array_equal(active, reference[1])
    assert accepted >= 15


def test_two_feet_qp_where_friction_and_the_cop_box_bind(rng):
    """A state where (16b) binds: friction 0.15 and a CoM acceleration of (0.5, 0.8, 0)
    m/s^2 put one foot's lateral force on its pyramid (|f_y| = mu / sqrt 2 f_z) and both
    feet's centres of pressure on the box. The balancer's wrenches meet ``sole_constraints``
    (written here from the paper) with those rows active, and the KKT conditions of QP
    (16) posed here: the cost's gradient is a combination of the equality rows and the
    active rows with multipliers >= 0 (a least-squares fit of them leaves a residual within
    1e-3 of the gradient's size: OSQP's accuracy at eps = 1e-6 is ~1e-4 of it), and
    scipy's SLSQP reaches no lower cost (to 1e-6 relative). With the pyramid at mu instead
    of mu / sqrt 2 the friction row is no longer met with equality."""
    from scipy.optimize import nnls

    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.core.config import load_scenario
    from drake_flight.core.constants import E3_WRENCH as E3
    from drake_flight.core.constants import GRAVITY

    scenario = load_scenario(
        "balancing_two_feet_stable", ["balancing.contact.friction_coefficient=0.15"]
    )
    built = build_balancing_diagram(scenario)
    c, m, contact = built.controller, built.model, scenario.section.contact
    x = built.model_state.copy()
    com = m.compute(x, []).com
    ref = np.concatenate([com, np.zeros(3), [0.5, 0.8, 0.0]])
    tau, f, _, H_star, q, status = c.control(x, ref, np.zeros(3))
    assert status == 1.0
    C, d = sole_constraints(contact, built.robot.feet, q.sole_rotations)
    scale = 1 + np.abs(d).max() + np.abs(f).max()
    slack = d - C @ f
    assert np.all(slack >= -1e-4 * scale)
    active = slack <= 1e-4 * scale
    mu = contact.friction_coefficient / np.sqrt(2)
    lateral = [R.T @ f[6 * k : 6 * k + 3] for k, R in enumerate(q.sole_rotations)]
    assert max(abs(w[1]) / w[2] for w in lateral) == pytest.approx(mu, rel=1e-3)  # friction
    assert active[5:9].any() and active[16:20].any()  # a CoP limit on each foot
    # the KKT conditions of QP (16) posed here
    A_eq = np.hstack([contact_jacobian_base(p, q.com).T for p in q.sole_positions])
    b_eq = H_star + q.mass * GRAVITY * E3
    assert_allclose(A_eq @ f, b_eq, atol=1e-5 * scale)
    reg = contact.regularisation
    a, T_f = torque_map_from_the_paper(q, scenario.resolve().gains, c.q_d)
    assert_allclose(a + T_f @ f, tau, atol=1e-7 * scale)
    gradient = 2 * T_f.T @ (a + T_f @ f) + 2 * reg * f
    # -gradient = A_eq^T nu + C_act^T lambda, lambda >= 0: nu free as nu+ - nu-
    basis = np.hstack([A_eq.T, -A_eq.T, C[active].T])
    weights, residual = nnls(basis, -gradient)
    assert residual <= 1e-3 * np.linalg.norm(gradient), residual / np.linalg.norm(gradient)

    objective, solution = slsqp_solve(a, T_f, reg, A_eq, b_eq, C, d, f + rng.normal(size=12))
    assert solution.success
    assert objective(f) <= objective(solution.x) * (1 + 1e-6) + 1e-9


@pytest.mark.parametrize("name", ["balancing_one_foot_stable", "balancing_two_feet_stable"])
def test_floating_state_of_the_welded_robot(name, rng):
    """The rigid setups' floating state of the welded robot: the compiled chain forward
    kinematics equals the Drake evaluation (``from_welded``) to 1e-12, and both put the
    welded sole, on the floating model, where the weld holds it with zero velocity."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.balancing.support import FloatingStateOfWeldedRobot
    from drake_flight.core.config import load_scenario

    scenario = load_scenario(name)
    built = build_balancing_diagram(scenario)
    welded = next(
        s.welded for s in built.diagram.GetSystems() if isinstance(s, FloatingStateOfWeldedRobot)
    )
    assert welded.chain is not None  # iCub's legs: revolute joints and welds only
    model, n = built.model, len(welded.jq)
    sole = model.feet[scenario.section.feet[0]]
    ctx = model.plant.CreateDefaultContext()
    model.plant.SetPositionsAndVelocities(ctx, welded.from_welded(np.zeros(2 * n)))
    X_W_sole = sole.CalcPoseInWorld(ctx)
    for _ in range(10):
        x_welded = rng.uniform(-0.8, 0.8, 2 * n)
        x = welded.from_welded(x_welded)
        assert_allclose(welded.compiled_floating_state(x_welded), x, rtol=0, atol=1e-12)
        model.plant.SetPositionsAndVelocities(ctx, x)
        X = sole.CalcPoseInWorld(ctx)
        assert_allclose(X.GetAsMatrix4(), X_W_sole.GetAsMatrix4(), rtol=0, atol=1e-12)
        J = model.plant.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, sole, np.zeros(3), model.world, model.world
        )
        assert_allclose(J @ x[model.nq :], np.zeros(6), rtol=0, atol=1e-12)
        assert_allclose(x[model.joint_q], x_welded[welded.jq], rtol=0, atol=0)


def test_the_welded_robots_floating_state_is_evaluated_once_per_instant():
    """The rigid setups' floating state depends on the welded plant's state alone: the
    balancer's tick and the state logger reading it at the same instant (every log sample
    falls on a tick) share one evaluation, instead of one each (0.1 s, 5 ms ticks, 10 ms
    log: 21 ticks and 11 samples, 21 evaluations, not 32)."""
    from drake_flight.balancing.diagram import build_balancing_diagram
    from drake_flight.balancing.support import FloatingStateOfWeldedRobot
    from drake_flight.core.config import load_scenario
    from drake_flight.core.simulation import simulate_built_robot

    built = build_balancing_diagram(load_scenario("balancing_two_feet_stable"))
    welded = next(
        s.welded for s in built.diagram.GetSystems() if isinstance(s, FloatingStateOfWeldedRobot)
    )
    evaluations = []
    compiled = welded.compiled_floating_state
    welded.compiled_floating_state = lambda x: evaluations.append(1) or compiled(x)
    result = simulate_built_robot(built, duration_s=0.1)
    assert len(result.logs["time"]) == 11
    assert 21 <= len(evaluations) <= 22  # the initialization event may evaluate once more
