"""Nava et al. 2016's equations, each against a computation that does not use the code
under test, where the term is active: the momentum-rate command (11a) with Lemma 2's
integral (22) at a posture 0.15 rad off q_j^d, and the QP short-cut's dual feasibility."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.multibody.tree import JacobianWrtVariable

from drake_flight.balancing.diagram import build_balancing_diagram
from drake_flight.core.config import load_scenario


@pytest.fixture(scope="module")
def one_foot():
    scenario = load_scenario("balancing_one_foot_stable")
    return scenario, build_balancing_diagram(scenario)


def angular_momentum_jacobian_at(model, x, foot_frame):
    """J_G^omega(q_j) of (20) from Drake: for each joint velocity alone, the base velocity
    that keeps the stance foot still (J_foot nu = 0), and the robot's angular momentum
    about its CoM that motion has (Drake's spatial momentum)."""
    plant, instance = model.plant, model.model
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    world = plant.world_frame()
    J = plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, foot_frame, np.zeros(3), world, world
    )
    columns = []
    for j in model.joint_v:
        v = np.zeros(plant.num_velocities())
        v[j] = 1.0
        v[0:6] = np.linalg.solve(J[:, 0:6], -J[:, j])
        plant.SetVelocities(context, v)
        com = plant.CalcCenterOfMassPositionInWorld(context, [instance])
        momentum = plant.CalcSpatialMomentumInWorldAboutPoint(context, [instance], com)
        columns.append(momentum.rotational())
    return np.array(columns).T


def test_momentum_rate_command_with_lemma_2s_integral_at_an_offset_posture(one_foot, rng):
    """At joints 0.15 rad off q_j^d (and moving): H~ = H - H_d with H Drake's centroidal
    momentum, I = [m (x_c - x_c^d), J_G^omega(q_j^d) (q_j - q_j^d)] of (22) with the
    Jacobian taken at q_j^d (not at q_j: 0.15 rad changes it by ~10 %), and
    H_dot* = H_dot_d - K_p H~ - K_i I of (11a)."""
    scenario, built = one_foot
    law, model = built.controller.law, built.model
    gains = scenario.resolve().gains
    x_d = built.model_state
    q_d = x_d[model.joint_q]
    foot = model.feet[built.controller.feet[0]]
    J_G_d = angular_momentum_jacobian_at(model, x_d, foot)
    x = x_d.copy()
    x[model.joint_q] += 0.15 * rng.choice([-1.0, 1.0], len(q_d))
    x[model.nq :][model.joint_v] = rng.uniform(-0.2, 0.2, len(q_d))
    x[model.nq : model.nq + 6] = rng.uniform(-0.1, 0.1, 6)
    J_G_here = angular_momentum_jacobian_at(model, x, foot)
    assert np.abs(J_G_here - J_G_d).max() > 0.05 * np.abs(J_G_d).max()  # where it matters
    q = model.compute(x, built.controller.feet)
    ref = np.concatenate([q.com + [0.0, 0.02, 0.0], [0.0, 0.05, 0.0], [0.0, -0.1, 0.0]])
    terms = law.terms(q, ref, np.zeros(3), "stable")

    plant, instance = model.plant, model.model
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    mass = plant.CalcTotalMass(context, [instance])
    com = plant.CalcCenterOfMassPositionInWorld(context, [instance])
    spatial = plant.CalcSpatialMomentumInWorldAboutPoint(context, [instance], com)
    H = np.concatenate([spatial.translational(), spatial.rotational()])
    H_d = np.concatenate([mass * ref[3:6], np.zeros(3)])
    H_d_dot = np.concatenate([mass * ref[6:9], np.zeros(3)])
    I = np.concatenate([mass * (com - ref[0:3]), J_G_d @ (x[model.joint_q] - q_d)])
    expected = H_d_dot - np.diag(gains.k_p) @ (H - H_d) - np.diag(gains.k_i) @ I
    assert_allclose(terms["H_tilde"], H - H_d, rtol=1e-9, atol=1e-9)
    assert_allclose(terms["H_star"], expected, rtol=1e-8, atol=1e-8)
    assert np.abs(np.asarray(gains.k_i)[3:] * I[3:]).max() > 1.0  # (22)'s term is active


def test_the_qp_short_cut_refuses_an_active_set_whose_multiplier_is_negative():
    """min 1/2 |x|^2 - (1, 1) x subject to x_1 <= 2: the optimum (1, 1) leaves the row
    inactive. Taking it as active gives x = (2, 1), which meets the row but with the
    multiplier 1 - 2 = -1 < 0: only the multiplier's sign says it is not the optimum. The
    short-cut refuses it (readable and compiled) and answers (1, 1) with no row active."""
    from drake_flight.core.osqp import (
        active_set_minimum,
        compiled_exact_qp_solution,
        exact_qp_solution,
        kkt_step,
    )

    H, g = np.eye(2), np.array([-1.0, -1.0])
    A, b = np.zeros((0, 2)), np.zeros(0)
    C, d = np.array([[1.0, 0.0]]), np.array([2.0])
    guess = np.array([True])
    # primal feasible with the row active: the KKT solve's x, written here
    assert np.all(C @ np.array([2.0, 1.0]) <= d)
    assert active_set_minimum(H, g, A, b, C, d, guess) is None
    x, after, optimal, solved = kkt_step(H, g, A, b, C, d, guess)
    assert solved and not optimal and x == pytest.approx([2.0, 1.0])
    assert not after.any()  # the step drops the row with the negative multiplier
    x, active = exact_qp_solution(H, g, A, b, C, d, hint=guess)
    assert x == pytest.approx([1.0, 1.0]) and not active.any()
    x, active, accepted = compiled_exact_qp_solution(H, g, A, b, C, d, guess)
    assert accepted and x == pytest.approx([1.0, 1.0]) and not active.any()


def test_the_qp_short_cut_steps_to_the_optimum_from_a_wrong_guess():
    """Random strictly convex QPs of (16)'s shape (12 unknowns, 6 equalities, 22 rows)
    whose optimum has rows active: from no row active (a wrong guess each time), the
    active-set steps reach the optimum in most draws, and what they accept is scipy's
    optimum: it meets the KKT conditions (multipliers by least squares) and is scipy's
    SLSQP optimum (1e-5) at no higher cost; the compiled form answers the same."""
    from scipy.optimize import minimize

    from drake_flight.core.osqp import compiled_exact_qp_solution, exact_qp_solution

    rng = np.random.default_rng(7)
    n, m, r, reached, with_rows, solved_by_scipy = 12, 6, 22, 0, 0, 0
    for _ in range(60):
        L = rng.normal(size=(n, n))
        H, g = L @ L.T + 0.1 * np.eye(n), 5 * rng.normal(size=n)
        A, b = rng.normal(size=(m, n)), rng.normal(size=m)
        C, d = rng.normal(size=(r, n)), rng.uniform(0.5, 3.0, r)
        no_row = np.zeros(r, bool)
        answer = exact_qp_solution(H, g, A, b, C, d, no_row)
        x_c, active_c, accepted_c = compiled_exact_qp_solution(H, g, A, b, C, d, no_row)
        assert accepted_c == (answer is not None)
        if answer is None:
            continue
        x, active = answer
        assert_allclose(x_c, x, rtol=0, atol=1e-10)
        assert np.array_equal(active_c, active)
        reached += 1
        with_rows += bool(active.any())
        # the KKT conditions, the multipliers by least squares (not the KKT solve)
        assert_allclose(A @ x, b, rtol=0, atol=1e-9)
        assert np.all(C @ x <= d + 1e-9) and np.allclose(C[active] @ x, d[active], atol=1e-9)
        normals = np.vstack([A, C[active]]).T
        multipliers = np.linalg.lstsq(normals, -(H @ x + g), rcond=None)[0]
        assert_allclose(normals @ multipliers, -(H @ x + g), rtol=0, atol=1e-8)
        assert np.all(multipliers[m:] >= -1e-9)
        solution = minimize(
            lambda v: 0.5 * v @ H @ v + g @ v,
            x + 0.1 * rng.normal(size=n),
            jac=lambda v: H @ v + g,
            constraints=[
                {"type": "eq", "fun": lambda v: A @ v - b, "jac": lambda v: A},
                {"type": "ineq", "fun": lambda v: d - C @ v, "jac": lambda v: -C},
            ],
            method="SLSQP",
            options={"ftol": 1e-12, "maxiter": 500},
        )
        if solution.success:
            solved_by_scipy += 1
            assert_allclose(x, solution.x, rtol=0, atol=1e-5)
            assert 0.5 * x @ H @ x + g @ x <= solution.fun + 1e-9 * (1 + abs(solution.fun))
    assert reached >= 20 and with_rows >= 15 and solved_by_scipy >= 20


def test_the_com_sinusoid_in_cpp_blocks_is_the_readable_one():
    """The CoM reference of Sec. V without a ramp, from Drake's C++ blocks, equals the
    readable ``ComSinusoid`` (to 1e-15) at times across a period, whose velocity and
    acceleration are its central differences (1e-6)."""
    from drake_flight.balancing.references import ComSinusoid, CppComSinusoid

    start = np.array([0.01, -0.02, 0.53])
    settings = {"start": start, "amplitude_m": 0.05, "frequency_hz": 0.3, "axis": 1}
    cpp, readable = CppComSinusoid(**settings), ComSinusoid(**settings)
    context = cpp.CreateDefaultContext()
    h = 1e-4
    for t in np.linspace(0.0, 4.0, 17):
        context.SetTime(t)
        value = cpp.GetOutputPort("com_reference").Eval(context)
        assert_allclose(value, readable.at(t), rtol=0, atol=1e-15)
        before, after = readable.at(t - h), readable.at(t + h)
        assert_allclose((after[0:6] - before[0:6]) / (2 * h), value[3:9], rtol=0, atol=1e-6)
    assert_allclose(readable.at(0.0)[0:3], start, rtol=0, atol=0)
