"""Model quantities of a balancing humanoid (Nava et al. 2016, eqs. (1)-(10), Lemma 1).

``BalancingModel.compute(x, feet)`` returns, in the paper's coordinates (nu = (v_B, w_B,
q_dot_j), wrenches (force, torque)), the mass matrix M and h = C nu + G, Lemma 1's
block diagonalisation with h_bar = T^-T (h - M T^-1 T_dot nu) (T_dot nu by a forward
difference of T(q) nu along q_dot), and per contact foot its Jacobian J (rows: sole
velocity, angular velocity), J_dot nu and sole pose.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_flight.core.linalg import solve_spd
from drake_flight.core.quaternion import skew
from drake_flight.humanoid.centroidal import (
    bias_and_gravity, block_diagonalize, check_com_from_mass_matrix, com_from_mass_matrix,
    floating_base_qdot)
from drake_flight.core.state import paper_order, spatial_jacobian_to_paper
from drake_flight.humanoid.plant import PlantScratch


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


@dataclass
class PlantTerms:
    """What ``BalancingModel.plant_terms`` reads off the plant, in Drake's order (v =
    [w_B, v_B, joints], spatial vectors [angular; linear]); ``order`` gives the paper's
    (``core.state.paper_order``): ``compute`` and the compiled kernel permute."""

    M: np.ndarray  # Drake order
    com: np.ndarray
    p_B: np.ndarray  # base origin
    M_ahead: np.ndarray  # the same three at x advanced by eps along q_dot
    com_ahead: np.ndarray
    p_B_ahead: np.ndarray
    eps: float  # s
    h: np.ndarray  # C v + G, Drake order
    v: np.ndarray
    J: np.ndarray  # per foot its spatial Jacobian, stacked (6 per foot: [w; v]), Drake v
    J_dot_v: np.ndarray  # per foot its bias spatial acceleration [angular; linear]
    sole_poses: np.ndarray  # (feet, 3, 4): [R | p] of each sole in world
    q_j: np.ndarray
    q_j_dot: np.ndarray

    @property
    def sole_positions(self):
        return self.sole_poses[:, :, 3]

    @property
    def sole_rotations(self):
        return self.sole_poses[:, :, 0:3]


class BalancingModel:
    """Evaluates ``BalancingQuantities`` on a scratch plant context: ``scratch`` from
    ``new_scratch()`` (one per Drake context in the balancer), or its own default one for
    offline use."""

    def __init__(self, plant, model, robot):
        self.plant, self.model, self.robot = plant, model, robot
        self.context = plant.CreateDefaultContext()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        self.base = plant.GetBodyByName(robot.base_link, model)
        assert self.base.floating_velocities_start_in_v() == 0
        assert self.base.floating_positions_start() == 0  # q = [quaternion, position, ...]
        self.joint_q = np.array([plant.GetJointByName(j, model).position_start()
                                 for j in robot.joint_names()])
        self.joint_v = np.array([plant.GetJointByName(j, model).velocity_start()
                                 for j in robot.joint_names()])
        if sorted(self.joint_v) != list(range(6, self.nv)):
            raise ValueError("every non-base velocity must be a controlled joint")
        self.feet = {f.name: plant.GetFrameByName(f.frame, model) for f in robot.feet}
        self.order = paper_order(self.nv, self.joint_v)  # nu = v[order], joints by group
        self._paper_rows_cols = np.ix_(self.order, self.order)
        self.mass = plant.CalcTotalMass(self.context, [model])
        self.forces = MultibodyForces(plant)
        self._origin = np.zeros(3)
        self.world = plant.world_frame()
        check_com_from_mass_matrix(plant, self.context, model, self.base)

    def new_scratch(self):
        """A ``PlantScratch`` of its own for ``compute``."""
        return PlantScratch(self.plant.CreateDefaultContext(), MultibodyForces(self.plant))

    @staticmethod
    def _centroidal_velocity(M, com, p_B, nu):
        """(c_dot, omega_c), the first six rows of T(q) nu (Lemma 1): X M_b^-1 (M nu)_b."""
        v = solve_spd(M[0:6, 0:6], M[0:6] @ nu)
        v[0:3] -= skew(com - p_B) @ v[3:6]  # X of (4b)
        return v

    def plant_terms(self, x, feet, eps=1e-7, scratch=None):
        """The Drake evaluations a tick needs at state ``x`` (``PlantTerms``, Drake
        order), nothing else: the mass matrix, CoM and base origin at x and at x
        advanced by ``eps`` seconds along q_dot = N(q) v (for T_dot nu), h, and per foot
        in ``feet`` its Jacobian, bias acceleration and sole pose (``scratch``: a
        ``new_scratch()``)."""
        ctx, forces = (self.context, self.forces) if scratch is None \
            else (scratch.context, scratch.forces)
        plant, W, nq, mass = self.plant, self.world, self.nq, self.mass
        v = x[nq:]
        xs = x.copy()
        xs[:nq] += eps * floating_base_qdot(x, nq, self.joint_q, self.joint_v)
        w, qx, qy, qz = xs[0:4].tolist()
        xs[0:4] /= math.sqrt(w * w + qx * qx + qy * qy + qz * qz)
        # the base origin is in the state, the CoM follows from M (no plant calls)
        plant.SetPositionsAndVelocities(ctx, xs)  # ahead first: the context ends at x
        M_ahead = plant.CalcMassMatrix(ctx)
        p_B_ahead = xs[4:7]
        com_ahead = com_from_mass_matrix(M_ahead, p_B_ahead, mass)
        plant.SetPositionsAndVelocities(ctx, x)
        M = plant.CalcMassMatrix(ctx)
        p_B = x[4:7].copy()
        com = com_from_mass_matrix(M, p_B, mass)
        h = bias_and_gravity(plant, ctx, forces)
        frames = [self.feet[name] for name in feet]
        J = np.array([plant.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, frame, self._origin, W, W) for frame in frames])
        J_dot_v = np.array([plant.CalcBiasSpatialAcceleration(
            ctx, JacobianWrtVariable.kV, frame, self._origin, W, W).get_coeffs()
            for frame in frames])
        poses = np.array([frame.CalcPoseInWorld(ctx).GetAsMatrix34() for frame in frames])
        n_f = len(frames)
        return PlantTerms(M=M, com=com, p_B=p_B, M_ahead=M_ahead, com_ahead=com_ahead,
                          p_B_ahead=p_B_ahead, eps=eps, h=h, v=v,
                          J=J.reshape(6 * n_f, self.nv), J_dot_v=J_dot_v.reshape(6 * n_f),
                          sole_poses=poses.reshape(n_f, 3, 4), q_j=x[self.joint_q],
                          q_j_dot=v[self.joint_v])

    def compute(self, x, feet, eps=1e-7, scratch=None):
        """Quantities at Drake state ``x`` for the contact feet named in ``feet``
        (``scratch``: a ``new_scratch()`` to evaluate on; default the model's own)."""
        t = self.plant_terms(x, feet, eps, scratch)
        order, paper = self.order, self._paper_rows_cols
        M, com, p_B, nu, h = t.M[paper], t.com, t.p_B, t.v[order], t.h[order]
        J = np.vstack([spatial_jacobian_to_paper(t.J[6 * k:6 * k + 6], order)
                       for k in range(len(feet))]) if feet else np.zeros((0, self.nv))
        J_dot_nu = np.concatenate([np.concatenate([t.J_dot_v[6 * k + 3:6 * k + 6],
                                                   t.J_dot_v[6 * k:6 * k + 3]])
                                   for k in range(len(feet))]) if feet else np.zeros(0)
        # T_dot nu by a forward difference of T(q) nu along q_dot (only T's first six
        # rows depend on q); ``eps`` is the step in seconds.
        ahead = self._centroidal_velocity(t.M_ahead[paper], t.com_ahead, t.p_B_ahead, nu)
        T_dot_nu = np.zeros(self.nv)
        lemma1 = block_diagonalize(M, p_B, com)
        T_dot_nu[0:6] = (ahead - lemma1.T[0:6] @ nu) / eps
        h_bar = lemma1.generalized_forces(h - M @ (lemma1.T_inv @ T_dot_nu))
        H = M[0:6] @ nu  # spatial momentum about the base origin, (linear, angular) ...
        H[3:6] -= skew(com - p_B) @ H[0:3]  # ... shifted to the CoM
        return BalancingQuantities(
            mass=self.mass, com=com, nu=nu, M=M, h=h, lemma1=lemma1, h_bar=h_bar, H=H,
            J=J, J_dot_nu=J_dot_nu, sole_positions=t.sole_positions.copy(),
            sole_rotations=t.sole_rotations.copy(), q_j=t.q_j, q_j_dot=t.q_j_dot)
