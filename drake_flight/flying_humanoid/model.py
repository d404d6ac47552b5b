"""Model quantities of a jet-powered humanoid (Pucci et al. 2017, eqs. (1)-(13), (24)).

Conventions: Drake's generalized velocity v = [w_B (world), v_B (world), s_dot] for the
floating base (angular first) is used as is for nu; the paper's base-velocity order
(linear first) never matters because v_B only enters through products with J_h^b and
Lambda_b computed here in Drake's order. Momenta follow the paper: h = (linear, angular)
about the centre of mass, world frame.

``FlyingHumanoidModel.compute(state, T)`` returns, for one state of the plant:

- ``J_h`` (6 x nv): centroidal momentum matrix, h = J_h v (13)
  (``humanoid.centroidal.centroidal_momentum_matrix``).
- ``A`` (6 x k): the thrust map of (8), A T = net jet wrench about the CoM.
- ``Lambda`` (6 x nv): (12), d(A)/dt T = Lambda v.
- ``M``, ``b`` = C v + G, ``f`` = sum J_i^T i_i T_i: the terms of (3) and (24).
- ``locked_inertia`` (3 x 3): the robot's rotational inertia about its CoM (20)-(21).
"""

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_flight.core.compiled import kernel, skew as compiled_skew
from drake_flight.humanoid.centroidal import bias_and_gravity, centroidal_momentum_matrix
from drake_flight.core.quaternion import skew
from drake_flight.core.constants import GRAVITY
from drake_flight.humanoid.plant import PlantScratch, joint_limits, thruster_frame_pose


@dataclass
class HumanoidQuantities:
    mass: float
    com: np.ndarray
    J_h: np.ndarray
    A: np.ndarray
    Lambda: np.ndarray
    M: np.ndarray
    b: np.ndarray
    f: np.ndarray
    locked_inertia: np.ndarray
    R_B: np.ndarray  # base orientation
    thrust_axes: np.ndarray  # (k, 3) world
    thrust_points: np.ndarray  # (k, 3) world


class FlyingHumanoidModel:
    """Evaluates ``HumanoidQuantities`` on a scratch plant context: ``scratch`` from
    ``new_scratch()`` (one per Drake context in the LeafSystems), or its own default one
    for offline use; nothing is carried from one call to the next."""

    def __init__(self, plant, model, robot):
        self.plant, self.model, self.robot = plant, model, robot
        self.context = plant.CreateDefaultContext()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        base = plant.GetBodyByName(robot.base_link, model)
        self.base = base
        if not base.is_floating_base_body():
            raise ValueError(f"{robot.base_link} is not the floating base of the model")
        self.base_v = base.floating_velocities_start_in_v()
        assert self.base_v == 0, "the floating base's velocities must come first"
        self.joint_v = np.array([plant.GetJointByName(j, model).velocity_start()
                                 for j in robot.joint_names()])
        self.joint_q = np.array([plant.GetJointByName(j, model).position_start()
                                 for j in robot.joint_names()])
        self.jets = [thruster_frame_pose(plant, model, t) for t in robot.thrusters]
        self.jet_frames = [plant.GetFrameByName(t.frame, model) for t in robot.thrusters]
        self.axes_in_frame = [np.asarray(t.axis, float) for t in robot.thrusters]
        self.axes_array = np.array(self.axes_in_frame).reshape(-1, 3)
        self.mass = plant.CalcTotalMass(self.context, [model])
        self.world = plant.world_frame()
        self.forces = MultibodyForces(plant)

    def new_scratch(self):
        """A ``PlantScratch`` of its own for ``compute``."""
        return PlantScratch(self.plant.CreateDefaultContext(), MultibodyForces(self.plant))

    def compute(self, x, T, *, momentum=True, dynamics=True, scratch=None):
        """Quantities at plant state ``x`` (nq + nv) with jet thrusts ``T`` (k, N).

        ``momentum``: J_h, A, Lambda, locked inertia (the momentum controller's needs);
        ``dynamics``: b and f (the torque loop's); skipped fields are None.
        ``scratch``: a ``new_scratch()`` to evaluate on (default: the model's own).
        """
        ctx, forces = (self.context, self.forces) if scratch is None \
            else (scratch.context, scratch.forces)
        plant, W = self.plant, self.world
        plant.SetPositionsAndVelocities(ctx, x)
        com = plant.CalcCenterOfMassPositionInWorld(ctx, [self.model])
        M = plant.CalcMassMatrix(ctx)
        b = bias_and_gravity(plant, ctx, forces) if dynamics else None  # C v + G
        X_WB = plant.EvalBodyPoseInWorld(ctx, self.base)
        J_h = A = Lambda = locked = None
        if momentum:
            J_h = centroidal_momentum_matrix(M, X_WB.translation(), com)
            r = X_WB.translation() - com
            # Locked inertia: angular momentum of the rigid motion (omega, v_Bo = omega x r).
            locked = J_h[3:6, 0:3] - J_h[3:6, 3:6] @ skew(r)
            locked = 0.5 * (locked + locked.T)
        k_jets = len(self.jet_frames)
        jacobians, rotations = np.zeros((k_jets, 6, self.nv)), np.zeros((k_jets, 3, 3))
        points = np.zeros((k_jets, 3))
        for i, frame in enumerate(self.jet_frames):  # the Drake calls; the algebra below
            X_WF = frame.CalcPoseInWorld(ctx)
            rotations[i], points[i] = X_WF.rotation().matrix(), X_WF.translation()
            jacobians[i] = plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, frame, np.zeros(3), W, W)  # [w; v_o]
        axes, A_jets, Lambda_jets, f_jets = jet_terms(
            jacobians, rotations, self.axes_array, points, np.asarray(T, float), com,
            np.zeros((3, self.nv)) if J_h is None else np.ascontiguousarray(J_h[0:3]),
            self.mass)
        if momentum:
            A, Lambda = A_jets, Lambda_jets
        f = f_jets if dynamics else None
        return HumanoidQuantities(
            mass=self.mass, com=com, J_h=J_h, A=A, Lambda=Lambda, M=M, b=b, f=f,
            locked_inertia=locked, R_B=X_WB.rotation().matrix(), thrust_axes=axes,
            thrust_points=points)


@kernel
def jet_terms(jacobians, rotations, axes_in_frame, points, T, com, J_h_linear, mass):
    """(axes (k, 3), A (6 x k), Lambda (6 x nv), f (nv)) of the jets, compiled: per jet i
    with world axis a_i = R_i axis_i, origin o_i, Jacobian J_i = [J_w; J_v] (Drake v),
    r_i = o_i - c and J_c = J_h^l / m: A's column (a_i, r_i x a_i) (7), f += T_i a_i^T J_v
    (the jets' generalized force), Lambda -= T_i (S(a_i) J_w, S(a_i)(J_v - J_c) +
    S(r_i) S(a_i) J_w) (the derivative of A T along v, tested against central
    differences)."""
    k, nv = len(T), jacobians.shape[2]
    axes, A = np.zeros((k, 3)), np.zeros((6, k))
    Lambda, f = np.zeros((6, nv)), np.zeros(nv)
    J_c = J_h_linear / mass
    for i in range(k):
        a = rotations[i] @ axes_in_frame[i]
        axes[i] = a
        r = points[i] - com
        J_w, J_v = np.ascontiguousarray(jacobians[i, 0:3]), np.ascontiguousarray(
            jacobians[i, 3:6])
        f += T[i] * (a @ J_v)
        S_a, S_r = compiled_skew(a), compiled_skew(r)
        A[0:3, i] = a
        A[3:6, i] = S_r @ a
        S_w = S_a @ J_w
        Lambda[0:3] -= T[i] * S_w
        Lambda[3:6] -= T[i] * (S_a @ (J_v - J_c) + S_r @ S_w)
    return axes, A, Lambda, f


def hover_posture(model, x0, *, gravity=GRAVITY, margin_rad=0.05, posture_weight=0.3,
                  thrust_weight=0.02):
    """Joint angles near those of ``x0`` and thrusts within limits that balance the weight.

    Solves min |A(q) T - m g e3|^2 + w_s^2 |s - s0|^2 + w_T^2 |T - 0.6 T_max|^2 over the
    controlled joints s (inside their limits by ``margin_rad``) and T (within the jet
    limits) with scipy's bounded least squares. Returns (x, T, residual norm).
    """
    from scipy.optimize import least_squares

    robot = model.robot
    lo, hi = joint_limits(model.plant, robot, margin_rad)
    T_lo = np.array([t.min_thrust_N for t in robot.thrusters])
    T_hi = np.array([t.max_thrust_N for t in robot.thrusters])
    s0 = np.clip(x0[model.joint_q], lo, hi)
    n = len(s0)
    weight = np.array([0, 0, model.mass * gravity, 0, 0, 0])

    def state(s):
        x = x0.copy()
        x[model.joint_q] = s
        return x

    def residual(z):
        s, T = z[:n], z[n:]
        return np.concatenate([model.compute(state(s), T).A @ T - weight,
                               posture_weight * (s - s0),
                               thrust_weight * (T - 0.6 * T_hi)])

    z0 = np.concatenate([s0, np.clip(0.6 * T_hi, T_lo, T_hi)])
    solution = least_squares(residual, z0, bounds=(np.concatenate([lo, T_lo]),
                                                   np.concatenate([hi, T_hi])))
    s, T = solution.x[:n], solution.x[n:]
    return state(s), T, float(np.linalg.norm(residual(solution.x)[:6]))
