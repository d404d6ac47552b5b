"""Model quantities of a balancing humanoid (Nava et al. 2016, eqs. (1)-(10), Lemma 1).

``BalancingModel.compute(x, feet)`` returns, in the paper's coordinates (nu = (v_B, w_B,
q_dot_j), wrenches (force, torque)), the mass matrix M and h = C nu + G, Lemma 1's
block diagonalisation with h_bar = T^-T (h - M T^-1 T_dot nu) (T_dot nu by a forward
difference of T(q) nu along q_dot), and per contact foot its Jacobian J (rows: sole
velocity, angular velocity), J_dot nu and sole pose.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_flight.core.linalg import solve_spd
from drake_flight.core.quaternion import skew
from drake_flight.humanoid.centroidal import (
    bias_and_gravity, block_diagonalize)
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
    """What ``BalancingModel.plant_terms`` reads off the plant (paper order)."""

    M: np.ndarray
    com: np.ndarray
    p_B: np.ndarray  # base origin
    M_ahead: np.ndarray  # the same three at x advanced by eps along q_dot
    com_ahead: np.ndarray
    p_B_ahead: np.ndarray
    eps: float  # s
    h: np.ndarray
    nu: np.ndarray
    J: np.ndarray  # stacked contact Jacobians (6 per foot)
    J_dot_nu: np.ndarray
    sole_positions: np.ndarray  # (feet, 3)
    sole_rotations: np.ndarray  # (feet, 3, 3)
    q_j: np.ndarray
    q_j_dot: np.ndarray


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

    def new_scratch(self):
        """A ``PlantScratch`` of its own for ``compute``."""
        return PlantScratch(self.plant.CreateDefaultContext(), MultibodyForces(self.plant))

    def _paper_mass_matrix(self, x, ctx):
        """(M in the paper's order, CoM, base origin) at Drake state ``x``."""
        plant = self.plant
        plant.SetPositionsAndVelocities(ctx, x)
        M = plant.CalcMassMatrix(ctx)[self._paper_rows_cols]
        com = plant.CalcCenterOfMassPositionInWorld(ctx, [self.model])
        return M, com, plant.EvalBodyPoseInWorld(ctx, self.base).translation()

    @staticmethod
    def _centroidal_velocity(M, com, p_B, nu):
        """(c_dot, omega_c), the first six rows of T(q) nu (Lemma 1): X M_b^-1 (M nu)_b."""
        v = solve_spd(M[0:6, 0:6], M[0:6] @ nu)
        v[0:3] -= skew(com - p_B) @ v[3:6]  # X of (4b)
        return v

    def plant_terms(self, x, feet, eps=1e-7, scratch=None):
        """The Drake evaluations a tick needs at state ``x`` (``PlantTerms``), nothing
        else: the paper-order mass matrix, CoM and base origin at x and at x advanced by
        ``eps`` seconds along q_dot = N(q) v (for T_dot nu), h, and per foot in ``feet``
        its Jacobian, J_dot nu and sole pose (``scratch``: a ``new_scratch()``)."""
        ctx, forces = (self.context, self.forces) if scratch is None \
            else (scratch.context, scratch.forces)
        plant, W = self.plant, self.plant.world_frame()
        nq = self.nq
        v = x[nq:]
        plant.SetPositionsAndVelocities(ctx, x)
        xs = x.copy()
        xs[:nq] += eps * plant.MapVelocityToQDot(ctx, v)
        xs[:4] /= np.linalg.norm(xs[:4])
        ahead = self._paper_mass_matrix(xs, ctx)
        M, com, p_B = self._paper_mass_matrix(x, ctx)
        h = bias_and_gravity(plant, ctx, forces)[self.order]
        n_f = len(feet)
        J, J_dot_nu = np.zeros((6 * n_f, self.nv)), np.zeros(6 * n_f)
        ps, Rs = np.zeros((n_f, 3)), np.zeros((n_f, 3, 3))
        for k, name in enumerate(feet):
            frame = self.feet[name]
            J[6 * k:6 * k + 6] = spatial_jacobian_to_paper(plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, frame, np.zeros(3), W, W), self.order)
            a = plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, frame,
                                                  np.zeros(3), W, W)
            J_dot_nu[6 * k:6 * k + 3], J_dot_nu[6 * k + 3:6 * k + 6] = \
                a.translational(), a.rotational()
            X = frame.CalcPoseInWorld(ctx)
            ps[k], Rs[k] = X.translation(), X.rotation().matrix()
        return PlantTerms(M=M, com=com, p_B=p_B, M_ahead=ahead[0], com_ahead=ahead[1],
                          p_B_ahead=ahead[2], eps=eps, h=h, nu=v[self.order], J=J,
                          J_dot_nu=J_dot_nu, sole_positions=ps, sole_rotations=Rs,
                          q_j=x[self.joint_q], q_j_dot=v[self.joint_v])

    def compute(self, x, feet, eps=1e-7, scratch=None):
        """Quantities at Drake state ``x`` for the contact feet named in ``feet``
        (``scratch``: a ``new_scratch()`` to evaluate on; default the model's own)."""
        t = self.plant_terms(x, feet, eps, scratch)
        M, com, p_B, nu = t.M, t.com, t.p_B, t.nu
        # T_dot nu by a forward difference of T(q) nu along q_dot (only T's first six
        # rows depend on q); ``eps`` is the step in seconds.
        ahead = self._centroidal_velocity(t.M_ahead, t.com_ahead, t.p_B_ahead, nu)
        T_dot_nu = np.zeros(self.nv)
        lemma1 = block_diagonalize(M, p_B, com)
        T_dot_nu[0:6] = (ahead - lemma1.T[0:6] @ nu) / eps
        h_bar = lemma1.generalized_forces(t.h - M @ (lemma1.T_inv @ T_dot_nu))
        H = M[0:6] @ nu  # spatial momentum about the base origin, (linear, angular) ...
        H[3:6] -= skew(com - p_B) @ H[0:3]  # ... shifted to the CoM
        return BalancingQuantities(
            mass=self.mass, com=com, nu=nu, M=M, h=t.h, lemma1=lemma1, h_bar=h_bar, H=H,
            J=t.J, J_dot_nu=t.J_dot_nu, sole_positions=t.sole_positions,
            sole_rotations=t.sole_rotations, q_j=t.q_j, q_j_dot=t.q_j_dot)
