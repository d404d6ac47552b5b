"""Linearised one-foot balancing closed loop (Nava et al. 2016, Lemma 2 and eq. (30)).

Minimal coordinates x = (q_j - q_j^d, q_dot_j): the stance sole welded to the world (in
the kinematic tree), the ``MomentumBalancer``'s torques applied to that fixed-foot plant.
Two routes to the Jacobian about the equilibrium (21) with H^d = 0:

- ``closed_loop_jacobian``: central differences of the closed-loop vector field
  (``core.linearization.numeric_jacobian``);
- ``paper_jacobian``: the appendix's closed form [[0, 1], [A_1, A_2]] with
  A_1 = -M_j^-1 Lambda^+ J_b M_b^-1 K_i M_b J_b^-1 J_j - M_j^-1 N_Lambda K_p^j,
  A_2 = -M_j^-1 Lambda^+ J_b M_b^-1 K_p M_b J_b^-1 J_j - M_j^-1 N_Lambda K_d^j
  (Lemma 1 coordinates at q_j^d; K_p^j = K_bar_p N M_j for the stable law (23), and the
  classical PD for the classical law).
"""

import copy

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces

from drake_flight.core.linearization import numeric_jacobian
from drake_flight.humanoid.centroidal import bias_and_gravity
from drake_flight.balancing.balancer import PSEUDO_INVERSES
from drake_flight.balancing.diagram import build_balancing_diagram
from drake_flight.humanoid.plant import add_robot
from drake_flight.humanoid.robot import load_robot


class FixedFootClosedLoop:
    """q_ddot_j = f(q_j, q_dot_j) of a balancer on a foot welded to the world."""

    def __init__(self, controller, robot, model_path, foot):
        self.controller, self.model = controller, controller.model
        plant = MultibodyPlant(0.0)
        instance = add_robot(plant, robot, model_path)
        frame = next(f.frame for f in robot.feet if f.name == foot)
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(frame, instance))
        plant.Finalize()
        self.plant, self.context = plant, plant.CreateDefaultContext()
        self.forces = MultibodyForces(plant)
        self.jq = np.array([plant.GetJointByName(j, instance).position_start()
                            for j in robot.joint_names()])
        self.jv = np.array([plant.GetJointByName(j, instance).velocity_start()
                            for j in robot.joint_names()])
        self.base = plant.GetBodyByName(robot.base_link, instance)

    def floating_state(self, q_j, q_j_dot):
        """The floating-base state (Drake layout of the controller's model) that the fixed
        foot implies."""
        plant, ctx, m = self.plant, self.context, self.model
        q = np.zeros(plant.num_positions())
        v = np.zeros(plant.num_velocities())
        q[self.jq], v[self.jv] = q_j, q_j_dot
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        X = plant.EvalBodyPoseInWorld(ctx, self.base)
        V = plant.EvalBodySpatialVelocityInWorld(ctx, self.base)
        x = np.zeros(m.nq + m.nv)
        x[0:4], x[4:7] = X.rotation().ToQuaternion().wxyz(), X.translation()
        x[m.joint_q] = q_j
        v_full = x[m.nq:]
        v_full[0:3], v_full[3:6] = V.rotational(), V.translational()
        v_full[m.joint_v] = q_j_dot
        return x

    def vector_field(self, z, reference):
        n = len(self.jq)
        x = self.floating_state(z[:n], z[n:])
        tau = self.controller.control(x, reference, np.zeros(3))[0]
        plant, ctx = self.plant, self.context
        u = np.zeros(plant.num_velocities())
        u[self.jv] = tau
        q_ddot = np.linalg.solve(plant.CalcMassMatrix(ctx),
                                 u - bias_and_gravity(plant, ctx, self.forces))
        return np.concatenate([z[n:], q_ddot[self.jv]])


def closed_loop_jacobian(loop, q_d, com_d, eps=1e-6):
    """Central-difference Jacobian (2n x 2n) about (q_j^d, 0), H^d = 0."""
    reference = np.concatenate([com_d, np.zeros(6)])
    z0 = np.concatenate([q_d, np.zeros(len(q_d))])
    return numeric_jacobian(lambda z: loop.vector_field(z, reference), z0, eps)


def reference_jacobians(loop, q_d, com_d, eps=1e-6):
    """(A, B) of the fixed-foot loop linearised about (q_j^d, 0) with the CoM reference
    r = (x_c^d, x_c^d', x_c^d'') as input: z' = A z + B (r - r_0), r_0 = (com_d, 0, 0)."""
    reference = np.concatenate([com_d, np.zeros(6)])
    z0 = np.concatenate([q_d, np.zeros(len(q_d))])
    B = numeric_jacobian(lambda r: loop.vector_field(z0, r), reference, eps)
    return closed_loop_jacobian(loop, q_d, com_d, eps), B


def joint_amplitudes(A, B, frequency_hz, amplitude_m, axis=1):
    """Steady-state amplitude (rad) of each q_j - q_j^d of the linear loop (A, B) under
    the CoM reference x_c^d = x_c^d(0) + amplitude sin(2 pi f t) e_axis: |z_j| of
    z = (i w - A)^-1 B r, r = amplitude (e, i w e, -w^2 e)."""
    w = 2 * np.pi * frequency_hz
    e = np.zeros(3)
    e[axis] = 1.0
    r = amplitude_m * np.concatenate([e, 1j * w * e, -w * w * e])
    z = np.linalg.solve(1j * w * np.eye(len(A)) - A, B @ r)
    return np.abs(z[:len(A) // 2])


def one_foot_loop(scenario, variant=None, pseudo_inverse=None):
    """(loop, q_j^d, CoM(0), joint names, the built diagram) of a balancing ``Scenario``'s
    first foot, with the law ``variant`` and ``pseudo_inverse`` (default: the scenario's)."""
    one_foot = copy.deepcopy(scenario)
    s = one_foot.section
    s.feet = s.feet[:1]
    s.variant = variant or s.variant
    s.pseudo_inverse = pseudo_inverse or s.pseudo_inverse
    built = build_balancing_diagram(one_foot)
    robot, path = load_robot(s.robot, s.robot_model_file or None)
    loop = FixedFootClosedLoop(built.controller, robot, path, s.feet[0])
    x0 = built.initial_state
    return (loop, x0[built.model.joint_q], built.model.compute(x0, []).com,
            robot.joint_names(), built)


#: Frequencies (Hz) of the forced-response curves of the stability report.
FORCED_RESPONSE_FREQUENCIES_HZ = tuple(np.geomspace(0.05, 2.0, 25))


def forced_response_report(scenario, frequencies_hz=FORCED_RESPONSE_FREQUENCIES_HZ):
    """Forced response of the linearised one-foot loop to the scenario's CoM sinusoid, for
    both laws and both pseudo-inverses: per joint the amplitude (rad) of q_j - q_j^d at
    the reference frequency, and the largest joint amplitude over ``frequencies_hz``."""
    r = scenario.section.reference
    report = {"frequency_hz": r.frequency_hz, "amplitude_m": r.amplitude_m, "axis": r.axis,
              "frequencies_hz": list(frequencies_hz), "cases": {}}
    for variant in ("classical", "stable"):
        for inverse in PSEUDO_INVERSES:
            loop, q_d, com, names, _ = one_foot_loop(scenario, variant, inverse)
            A, B = reference_jacobians(loop, q_d, com)
            at_reference = joint_amplitudes(A, B, r.frequency_hz, r.amplitude_m, r.axis)
            curve = [float(joint_amplitudes(A, B, f, r.amplitude_m, r.axis).max())
                     for f in frequencies_hz]
            report["cases"][f"{variant}, {inverse}"] = {
                "joint_amplitude_rad": dict(zip(names, at_reference.tolist())),
                "max_joint_amplitude_rad": float(at_reference.max()),
                "max_joint_amplitude_curve_rad": curve}
    return report


def paper_jacobian(controller, x_d):
    """[[0, 1], [A_1, A_2]] of (30) at the floating state ``x_d`` (at q_j^d, at rest)."""
    c = controller
    q = c.model.compute(x_d, c.feet)
    L = q.lemma1
    J_bar = L.jacobian(q.J)
    J_b, J_j, M_b, M_j = J_bar[:, 0:6], J_bar[:, 6:], L.M_b, L.M_j
    M_j_inv = np.linalg.inv(M_j)
    Lam = J_j @ M_j_inv
    Lam_pinv, N = c.task_inverse(Lam, M_j)
    K_pj, K_dj = c.postural_gains(N, M_j)
    G = J_b @ np.linalg.solve(M_b, np.eye(6))  # J_b M_b^-1
    W = M_b @ np.linalg.solve(J_b, J_j)  # M_b J_b^-1 J_j
    A1 = -M_j_inv @ Lam_pinv @ G @ c.K_i @ W - M_j_inv @ N @ K_pj
    A2 = -M_j_inv @ Lam_pinv @ G @ c.K_p @ W - M_j_inv @ N @ K_dj
    n = c.n
    return np.block([[np.zeros((n, n)), np.eye(n)], [A1, A2]])


def stability_report(scenario):
    """For a balancing ``Scenario``: eigenvalues of the linearised one-foot loop
    (Assumption 1, on the scenario's first foot) for both laws (both routes above), with the
    scenario's robot and gains."""
    report = {}
    for variant in ("classical", "stable"):
        loop, q_d, com, _, built = one_foot_loop(scenario, variant)
        A = closed_loop_jacobian(loop, q_d, com)
        A_paper = paper_jacobian(built.controller, built.initial_state)
        eig = np.linalg.eigvals(A)
        report[variant] = {
            "eigenvalues": [[float(z.real), float(z.imag)] for z in sorted(eig, key=lambda z: z.real)],
            "max_real_part": float(eig.real.max()),
            "zero_eigenvalues": int(np.sum(np.abs(eig) < 1e-6)),
            "unstable_eigenvalues": int(np.sum(eig.real > 1e-6)),
            "jacobian_vs_paper_A1_A2": float(np.abs(A - A_paper).max() / np.abs(A).max()),
        }
    return report
