"""Centroidal quantities of a floating-base MultibodyPlant, and Lemma 1 of Nava et al. 2016.

Drake's generalized velocity of a floating base is v = [w_B, v_B, q_dot_j] (world frame,
angular first); the papers write nu = (v_B, w_B, q_dot_j). ``core.state.paper_order``
gives the permutation between the two; everything called "paper" below uses nu's order and wrenches
as (force, torque).
"""

from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import Context

from drake_flight.core.linalg import solve_spd
from drake_flight.core.quaternion import skew


def centroidal_momentum_matrix(M: np.ndarray, p_base: np.ndarray, com: np.ndarray) -> np.ndarray:
    """J_h (6 x nv, rows: linear, angular about the CoM, world) with h = J_h v (Drake v).

    The base rows of M v are the spatial momentum about the base origin (the generalized
    force conjugate to [w_B, v_B] is the spatial force there); shifting it to the CoM
    gives h (tested against Drake's CalcSpatialMomentumInWorldAboutPoint).
    """
    base_rows = M[0:6]  # [angular about Bo; linear]
    r = np.asarray(p_base) - np.asarray(com)
    return np.vstack([base_rows[3:6], base_rows[0:3] + skew(r) @ base_rows[3:6]])


def com_from_mass_matrix(M: np.ndarray, p_base: np.ndarray, mass: float) -> np.ndarray:
    """The centre of mass (world) from a floating-base mass matrix M (Drake v order):
    its base block is the whole tree's spatial inertia about the base origin, whose
    off-diagonal block M[0:3, 3:6] is mass S(c - p_base) (tested against Drake's
    CalcCenterOfMassPositionInWorld); saves a plant call per evaluation."""
    S = M[0:3, 3:6]
    return np.asarray(p_base) + np.array([S[2, 1], S[0, 2], S[1, 0]]) / mass


def check_com_from_mass_matrix(
    plant: MultibodyPlant, context: Context, model: Any, base: Any
) -> None:
    """ValueError unless ``com_from_mass_matrix`` gives Drake's CoM of ``model`` at
    ``context`` (it does when the model instance is the whole tree outboard of its
    floating ``base``)."""
    M = plant.CalcMassMatrix(context)
    com = plant.CalcCenterOfMassPositionInWorld(context, [model])
    p_B = plant.EvalBodyPoseInWorld(context, base).translation()
    mass = plant.CalcTotalMass(context, [model])
    if not np.allclose(com_from_mass_matrix(M, p_B, mass), com, rtol=0, atol=1e-9):
        raise ValueError(
            "the robot's model instance is not the whole tree outboard of its "
            f"floating base {base.name()}: its CoM does not follow from M"
        )


def floating_base_qdot(
    x: np.ndarray, nq: int, joint_q: np.ndarray, joint_v: np.ndarray
) -> np.ndarray:
    """q_dot = N(q) v of a plant whose floating base comes first (q = [quaternion
    (w, x, y, z), position], v = [w_W, v_W], world frame) and whose other positions are
    1-dof joints (q_dot_j = v_j): the quaternion's rate is (0, w_W) q / 2 (tested
    against Drake's MapVelocityToQDot); plain floats, no plant context. The readable
    base of ``BalancingModel.positions_ahead``."""
    qdot = np.empty(nq)
    w0, w1, w2 = x[nq : nq + 3].tolist()
    qw, qx, qy, qz = x[0:4].tolist()
    qdot[0:4] = (
        0.5 * (-w0 * qx - w1 * qy - w2 * qz),
        0.5 * (w0 * qw + w1 * qz - w2 * qy),
        0.5 * (w1 * qw + w2 * qx - w0 * qz),
        0.5 * (w2 * qw + w0 * qy - w1 * qx),
    )
    qdot[4:7] = x[nq + 3 : nq + 6]
    qdot[joint_q] = x[nq:][joint_v]
    return qdot


def bias_and_gravity(
    plant: MultibodyPlant, context: Context, forces: MultibodyForces
) -> np.ndarray:
    """C(q, v) v + G(q) (Drake v order) in one inverse-dynamics call with v_dot = 0,
    plus the model's other force elements (joint damping D v for URDFs that declare it).

    ``forces`` (a ``MultibodyForces`` scratch) is refilled with the force elements --
    gravity among them: ``CalcInverseDynamics`` alone leaves gravity out.
    """
    forces.SetZero()
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, np.zeros(plant.num_velocities()), forces)


@dataclass
class BlockDiagonalization:
    """Lemma 1: v_bar = T nu = (c_dot, omega_c, q_dot_j); M_bar = T^-T M T^-1 (6a)."""

    T: np.ndarray
    T_inv: np.ndarray
    M_bar: np.ndarray

    @property
    def M_b(self) -> np.ndarray:
        return self.M_bar[0:6, 0:6]

    @property
    def M_j(self) -> np.ndarray:
        return self.M_bar[6:, 6:]

    def jacobian(self, J: np.ndarray) -> np.ndarray:
        """J_bar = J T^-1 (6d) for a paper-order Jacobian J."""
        return J @ self.T_inv

    def generalized_forces(self, F: np.ndarray) -> np.ndarray:
        """T^-T F: generalized forces in the new coordinates (e.g. h_bar without the
        velocity term of (6b))."""
        return self.T_inv.T @ F


def block_diagonalize(M: np.ndarray, p_base: np.ndarray, com: np.ndarray) -> BlockDiagonalization:
    """Lemma 1 (4)-(6) for the paper-order mass matrix M (nu = (v_B, w_B, q_dot_j)).

    Closed forms, no inversion beyond M_b's: with X of (4b) and A = M_b^-1 M_bj,
    T = [[X, X A], [0, 1]], T^-1 = [[X^-1, -A], [0, 1]] (X^-1 = [[1, S(r)], [0, 1]]) and
    M_bar = blkdiag(X^-T M_b X^-1, M_j - M_jb A) (the tests check it against T^-T M T^-1)."""
    nv = len(M)
    S = skew(np.asarray(com) - np.asarray(p_base))
    X, X_inv = np.eye(6), np.eye(6)
    X[0:3, 3:6], X_inv[0:3, 3:6] = -S, S  # (4b)
    A = solve_spd(M[0:6, 0:6], M[0:6, 6:])
    T, T_inv = np.eye(nv), np.eye(nv)
    T[0:6, 0:6], T[0:6, 6:] = X, X @ A  # (4a)
    T_inv[0:6, 0:6], T_inv[0:6, 6:] = X_inv, -A
    M_bar = np.zeros_like(M)
    M_bar[0:6, 0:6] = X_inv.T @ M[0:6, 0:6] @ X_inv
    M_bar[6:, 6:] = M[6:, 6:] - M[6:, 0:6] @ A
    return BlockDiagonalization(T=T, T_inv=T_inv, M_bar=M_bar)
