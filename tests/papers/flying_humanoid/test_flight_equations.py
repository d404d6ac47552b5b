"""Pucci et al. 2017's equations, each checked against a computation that does not use the
code under test, at states where the term is active: QP (23)'s optimality conditions from
the paper's cost near hover (most variables free), the torque loop (24)-(25) through
Drake's own equations of motion, and the rotation error of (20)."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable

from drake_flight.core.config import load_scenario
from drake_flight.flying_humanoid.diagram import build_flying_humanoid_diagram
from drake_flight.flying_humanoid.systems import JointVelocityTorqueLoop
from drake_flight.humanoid.plant import thruster_frame_pose

#: Sec. IV-A of the paper, typed here: lambda_m, lambda_p, lambda_s, |W_s|.
PAPER_LAMBDA_M, PAPER_LAMBDA_P, PAPER_LAMBDA_S, PAPER_W_S = 50.0, 1.0, 50.0, 0.34


@pytest.fixture(scope="module")
def hover():
    """The shipped flyer at its hover posture and thrusts (simulation 1's start)."""
    built = build_flying_humanoid_diagram(load_scenario("flying_humanoid_sim1"))
    return built


def paper_cost_gradient(u, A, B, delta, p, k):
    """The gradient of (23): lambda_m |delta + A u1 + B u2|^2 + lambda_p |u2 - p|^2 +
    lambda_s |u2|^2 + u1^T W u1, W = 1 + W_s, W_s = |W_s| (1 - 11^T/k)."""
    W = np.eye(k) + PAPER_W_S * (np.eye(k) - np.ones((k, k)) / k)
    u1, u2 = u[:k], u[k:]
    r = delta + A @ u1 + B @ u2
    return np.concatenate(
        [
            2 * PAPER_LAMBDA_M * A.T @ r + 2 * W @ u1,
            2 * PAPER_LAMBDA_M * B.T @ r + 2 * PAPER_LAMBDA_P * (u2 - p) + 2 * PAPER_LAMBDA_S * u2,
        ]
    )


def test_qp_23_near_hover_meets_the_papers_optimality_conditions(hover, rng):
    """Near hover (joints within 0.03 rad of the posture, the base turning slowly, thrusts
    within 2 N of hover, a CoM reference 2 cm away) most of the 29 variables are free:
    there the answer's gradient of the paper's cost vanishes, and on a bound it points
    outwards. Halving lambda_s, or W = 1 - W_s, moves the answer off these conditions."""
    ctrl, x0, T0 = hover.controller, hover.initial_state, hover.initial_thrust
    model, k = ctrl.model, ctrl.k
    free_counts = []
    for _ in range(4):
        x = x0.copy()
        x[model.joint_q] += rng.uniform(-0.03, 0.03, len(model.joint_q))
        x[model.nq : model.nq + 6] = rng.uniform(-0.05, 0.05, 6)
        x[model.nq + np.asarray(model.joint_v)] = rng.uniform(-0.05, 0.05, len(model.joint_v))
        T = T0 + rng.uniform(-2.0, 2.0, k)
        com = model.compute(x, T, dynamics=False).com
        ref = np.concatenate([com + rng.uniform(-0.02, 0.02, 3), np.zeros(9)])
        terms = ctrl.terms(x, T, ref, np.array([1.0, 0, 0, 0]), np.zeros(6))
        ws = ctrl.new_workspace()
        u1, u2, _, cause = ctrl.solve(0.0, terms, T, np.zeros(k + ctrl.n), x[model.joint_q], ws)
        assert cause == ""
        bounds = ws.bounds.evaluator()
        lo, hi = bounds.lower_bound(), bounds.upper_bound()
        u = np.concatenate([u1, u2])
        grad = paper_cost_gradient(u, terms["A"], terms["B"], terms["delta"], terms["p"], k)
        span = 1e-7 * (1 + np.abs(u).max())
        free = (u > lo + span) & (u < hi - span)
        free_counts.append(int(free.sum()))
        scale = np.abs(grad).max() + 1e-3
        assert np.abs(grad[free]).max() <= 1e-6 * scale, np.abs(grad[free]).max()
        assert np.all(grad[u >= hi - span] <= 1e-6 * scale)  # on a bound, the cost pushes out
        assert np.all(grad[u <= lo + span] >= -1e-6 * scale)
    assert min(free_counts) >= 20, free_counts  # the conditions see most of the variables


def jets_generalized_force(plant, context, instance, robot, T):
    """The jets' generalized force, J_i^T (T_i z_i) summed, from Drake's kinematics: each
    jet pushes along its frame's z axis (the ``Propeller`` convention)."""
    world = plant.world_frame()
    total = np.zeros(plant.num_velocities())
    for thrust, jet in zip(T, robot.thrusters):
        body, X_BP = thruster_frame_pose(plant, instance, jet)
        X_WP = body.EvalPoseInWorld(context) @ X_BP
        J = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, body.body_frame(), X_BP.translation(), world, world
        )
        total += J.T @ (thrust * X_WP.rotation().matrix()[:, 2])
    return total


def joint_damping_force(plant, context):
    """-d q_dot of every joint's viscous damping (the drives' friction), from Drake."""
    from pydrake.multibody.tree import JointIndex

    force = np.zeros(plant.num_velocities())
    v = plant.GetVelocities(context)
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        rows = slice(joint.velocity_start(), joint.velocity_start() + joint.num_velocities())
        force[rows] -= joint.GetDampingVector(context) * v[rows]
    return force


def test_the_torque_loop_makes_drakes_joint_accelerations_follow_24_25(hover, rng):
    """tau of (24)-(25) applied to Drake's own equations of motion (M v_dot + C v = tau_g
    - D q_dot + S tau + sum J_i^T T_i z_i) gives joint accelerations K_P^s (u2* - s_dot) +
    K_I^s int(u2* - s_dot), whatever the base does: the compiled loop and its readable
    twin. Dropping (24b)'s base coupling leaves the base's reaction in them."""
    model = hover.controller.model  # the controller's own plant of the robot
    plant, instance, robot = model.plant, model.model, model.robot
    loop = JointVelocityTorqueLoop(model=model, k_i=1e3)
    context = plant.CreateDefaultContext()
    jv = np.asarray(model.joint_v)
    for _ in range(3):
        x = hover.initial_state.copy()
        x[model.joint_q] += rng.uniform(-0.3, 0.3, len(jv))
        x[model.nq :] = rng.uniform(-0.5, 0.5, model.nv)
        T = rng.uniform(20.0, 90.0, len(model.jets))
        u2, integral = rng.uniform(-0.5, 0.5, len(jv)), rng.uniform(-0.01, 0.01, len(jv))
        plant.SetPositionsAndVelocities(context, x)
        M = plant.CalcMassMatrix(context)
        Cv = plant.CalcBiasTerm(context)
        tau_g = plant.CalcGravityGeneralizedForces(context)
        f = jets_generalized_force(plant, context, instance, robot, T)
        f += joint_damping_force(plant, context)
        expected = loop.k_p * (u2 - x[model.nq + jv]) + loop.k_i * integral
        for torque in (loop.torque, loop.torque_reference):
            tau, _ = torque(x, T, u2, integral)
            generalized = np.zeros(model.nv)
            generalized[jv] = tau  # each joint's torque on its own velocity
            v_dot = np.linalg.solve(M, generalized + tau_g + f - Cv)
            np.testing.assert_allclose(v_dot[jv], expected, rtol=1e-7, atol=1e-7)
            assert np.abs(v_dot[:6]).max() > 1e-3  # the base does move: (24b) is active


def test_the_rotation_error_of_20_is_that_of_r_d_transposed_times_r_b(hover):
    """I^omega of (20) = J_locked vee((R_d^T R_B - R_B^T R_d) / 2): the base turned by
    +0.2 rad about z from R_d = 1 gives J_locked (0, 0, sin 0.2); R_B^T R_d (transposed)
    gives its opposite."""
    from drake_flight.flying_humanoid.law import FlightLaw

    ctrl, x = hover.controller, hover.initial_state.copy()
    model = ctrl.model
    angle = 0.2
    q = RotationMatrix.MakeZRotation(angle).ToQuaternion()
    x[0:4] = [q.w(), q.x(), q.y(), q.z()]
    law = FlightLaw(
        gains=ctrl.gains,
        joint_q=model.joint_q,
        joint_v=model.joint_v,
        nq=model.nq,
        period_s=ctrl.period_s,
        integral_form="20",
        model_error_factor=1.0,
        posture_reference=x[model.joint_q],
        min_thrust_N=[0] * ctrl.k,
        max_thrust_N=[100] * ctrl.k,
    )
    mq = model.compute(x, hover.initial_thrust, dynamics=False)
    terms = law.terms(
        mq, x, hover.initial_thrust, np.zeros(12), np.array([1.0, 0, 0, 0]), np.zeros(6)
    )
    # the locked inertia about the CoM, from Drake: the spatial inertia of the whole robot
    plant, context = model.plant, model.plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    inertia = (
        plant.CalcSpatialInertia(context, plant.world_frame(), plant.GetBodyIndices(model.model))
        .Shift(com)
        .CalcRotationalInertia()
        .CopyToFullMatrix3()
    )
    np.testing.assert_allclose(
        terms["I"][3:6], inertia @ np.array([0.0, 0.0, np.sin(angle)]), rtol=1e-9, atol=1e-9
    )
