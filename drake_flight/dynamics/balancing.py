"""Model quantities of a balancing humanoid (Nava et al. 2016, eqs. (1)-(10), Lemma 1).

``BalancingModel.compute(x, feet)`` returns, in the paper's coordinates (nu = (v_B, w_B,
q_dot_j), wrenches (force, torque)), the mass matrix M and h = C nu + G, Lemma 1's
block diagonalisation with h_bar = T^-T (h - M T^-1 T_dot nu) (T_dot by central
differences of T along nu), and per contact foot its Jacobian J (rows: sole velocity,
angular velocity), J_dot nu and sole pose.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_flight.dynamics.centroidal import (
    bias_and_gravity, block_diagonalize, centroidal_momentum_matrix, drake_to_paper, spatial_jacobian_to_paper)


@dataclass
class BalancingQuantities:
    mass: float
    com: np.ndarray
    nu: np.ndarray  # paper order
    M: np.ndarray
    h: np.ndarray
    lemma1: object  # BlockDiagonalization
    h_bar: np.ndarray
    H: np.ndarray  # centroidal momentum (linear, angular)
    J: np.ndarray  # stacked contact Jacobians (6 per foot)
    J_dot_nu: np.ndarray
    sole_positions: np.ndarray  # (feet, 3)
    sole_rotations: np.ndarray  # (feet, 3, 3)
    q_j: np.ndarray
    q_j_dot: np.ndarray


class BalancingModel:
    """Evaluates ``BalancingQuantities`` on its own scratch plant context."""

    def __init__(self, plant, model, robot):
        self.plant, self.model, self.robot = plant, model, robot
        self.context = plant.CreateDefaultContext()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        self.base = plant.GetBodyByName(robot.base_link, model)
        assert self.base.floating_velocities_start_in_v() == 0
        self.joint_q = np.array([plant.GetJointByName(j, model).position_start()
                                 for j in robot.joint_names()])
        self.joint_v = np.array([plant.GetJointByName(j, model).velocity_start()
                                 for j in robot.joint_names()])
        if sorted(self.joint_v) != list(range(6, self.nv)):
            raise ValueError("every non-base velocity must be a controlled joint")
        self.feet = {f.name: plant.GetFrameByName(f.frame, model) for f in robot.feet}
        self.P = drake_to_paper(self.nv, self.joint_v)  # joints in the groups' order
        self.mass = plant.CalcTotalMass(self.context, [model])
        self.forces = MultibodyForces(plant)

    def _lemma1(self, x):
        plant, ctx = self.plant, self.context
        plant.SetPositionsAndVelocities(ctx, x)
        M = self.P @ plant.CalcMassMatrix(ctx) @ self.P.T
        com = plant.CalcCenterOfMassPositionInWorld(ctx, [self.model])
        p_B = plant.EvalBodyPoseInWorld(ctx, self.base).translation()
        return M, com, p_B, block_diagonalize(M, p_B, com)

    def compute(self, x, feet, eps=1e-6):
        """Quantities at Drake state ``x`` for the contact feet named in ``feet``."""
        plant, ctx, W = self.plant, self.context, self.plant.world_frame()
        nq = self.nq
        v = x[nq:]
        nu = self.P @ v
        # T_dot nu by central differences of T along q_dot = N(q) v.
        plant.SetPositionsAndVelocities(ctx, x)
        q_dot = plant.MapVelocityToQDot(ctx, v)
        T_rate = []
        for sign in (1.0, -1.0):
            xs = x.copy()
            xs[:nq] += sign * eps * q_dot
            xs[:4] /= np.linalg.norm(xs[:4])
            T_rate.append(self._lemma1(xs)[3].T)
        T_dot = (T_rate[0] - T_rate[1]) / (2 * eps)
        M, com, p_B, lemma1 = self._lemma1(x)
        h = self.P @ bias_and_gravity(plant, ctx, self.forces)
        h_bar = lemma1.generalized_forces(h - M @ lemma1.T_inv @ T_dot @ nu)
        H = centroidal_momentum_matrix(self.P.T @ M @ self.P, p_B, com) @ v
        Js, Jdots, ps, Rs = [], [], [], []
        for name in feet:
            frame = self.feet[name]
            J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame,
                                                  np.zeros(3), W, W)
            Js.append(spatial_jacobian_to_paper(J, self.P))
            a = plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, frame,
                                                  np.zeros(3), W, W)
            Jdots.append(np.concatenate([a.translational(), a.rotational()]))
            X = frame.CalcPoseInWorld(ctx)
            ps.append(X.translation())
            Rs.append(X.rotation().matrix())
        return BalancingQuantities(
            mass=self.mass, com=com, nu=nu, M=M, h=h, lemma1=lemma1, h_bar=h_bar, H=H,
            J=np.vstack(Js) if Js else np.zeros((0, self.nv)),
            J_dot_nu=np.concatenate(Jdots) if Jdots else np.zeros(0),
            sole_positions=np.array(ps), sole_rotations=np.array(Rs),
            q_j=x[self.joint_q], q_j_dot=v[self.joint_v])
