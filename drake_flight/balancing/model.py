"""Model quantities of a balancing humanoid (Nava et al. 2016, eqs. (1)-(10), Lemma 1).

``BalancingModel.compute(x, feet)`` returns, in the paper's coordinates (nu = (v_B, w_B,
q_dot_j), wrenches (force, torque)), the mass matrix M and h = C nu + G, Lemma 1's
block diagonalisation with h_bar = T^-T (h - M T^-1 T_dot nu) (T_dot nu by a forward
difference of T(q) nu along q_dot), and per contact foot its Jacobian J (rows: sole
velocity, angular velocity), J_dot nu and sole pose.

The torques need h_bar's joint rows alone, and those are T^-T h's: M_bar = T^-T M T^-1 is
block diagonal and T_dot nu has no joint rows, so M_bar T_dot nu has none either. A tick
(``plant_terms``) therefore evaluates no mass matrix ahead; ``compute`` keeps the whole
h_bar, its base rows included, for (5) and for users.
"""

from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_flight.balancing.kernels import PLANT_TERMS
from drake_flight.core.linalg import solve_spd
from drake_flight.core.quaternion import skew
from drake_flight.core.state import paper_order, spatial_jacobian_to_paper
from drake_flight.humanoid.centroidal import (
    BlockDiagonalization,
    bias_and_gravity,
    block_diagonalize,
    check_com_from_mass_matrix,
    com_from_mass_matrix,
    floating_base_qdot,
)
from drake_flight.humanoid.plant import PlantScratch
from drake_flight.humanoid.robot import RobotConfig


@dataclass
class BalancingQuantities:
    mass: float
    com: np.ndarray
    nu: np.ndarray  # paper order
    M: np.ndarray
    h: np.ndarray
    lemma1: BlockDiagonalization
    h_bar: np.ndarray
    H: np.ndarray  # centroidal momentum (linear, angular)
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

    def __init__(self, plant: MultibodyPlant, model: Any, robot: RobotConfig) -> None:
        self.plant, self.model, self.robot = plant, model, robot
        self.context = plant.CreateDefaultContext()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        # the dimensions of a tick's PLANT_TERMS group (the same for one foot and two)
        self.plant_terms_dims = {"x": self.nq + self.nv, "nq": self.nq, "nv": self.nv}
        self.base = plant.GetBodyByName(robot.base_link, model)
        assert self.base.floating_velocities_start_in_v() == 0
        assert self.base.floating_positions_start() == 0  # q = [quaternion, position, ...]
        self.joint_q = np.array(
            [plant.GetJointByName(j, model).position_start() for j in robot.joint_names()]
        )
        self.joint_v = np.array(
            [plant.GetJointByName(j, model).velocity_start() for j in robot.joint_names()]
        )
        if sorted(self.joint_v) != list(range(6, self.nv)):
            from pydrake.multibody.tree import JointIndex

            controlled = set(self.joint_v)
            others = [
                f"{plant.GetModelInstanceName(j.model_instance())}:{j.name()}"
                for j in (plant.get_joint(JointIndex(i)) for i in range(plant.num_joints()))
                if j.num_velocities() > 0
                and j.velocity_start() >= 6
                and not controlled
                & set(range(j.velocity_start(), j.velocity_start() + j.num_velocities()))
            ]
            raise ValueError(
                "the balancer's model plant must hold the robot alone, its floating base and "
                f"its controlled joints; it also moves {', '.join(others[:8]) or 'other bodies'}"
                " (build the model on a plant of the robot, e.g. humanoid.resolve."
                "robot_plant, and feed the block your plant's state of the robot's model "
                "instance; or list those joints in the robot YAML's groups, or lock them)"
            )
        self.feet = {f.name: plant.GetFrameByName(f.frame, model) for f in robot.feet}
        self.order = paper_order(self.nv, self.joint_v)  # nu = v[order], joints by group
        self._paper_rows_cols = np.ix_(self.order, self.order)
        self.mass = plant.CalcTotalMass(self.context, [model])
        self.forces = MultibodyForces(plant)
        self._origin = np.zeros(3)
        self.world = plant.world_frame()
        check_com_from_mass_matrix(plant, self.context, model, self.base)

    def new_scratch(self) -> PlantScratch:
        """A ``PlantScratch`` of its own for ``compute`` and ``plant_terms``."""
        return PlantScratch(
            self.plant.CreateDefaultContext(),
            MultibodyForces(self.plant),
            PLANT_TERMS.zeros(self.plant_terms_dims),
        )

    def positions_ahead(self, x: np.ndarray, eps: float) -> np.ndarray:
        """q + eps q_dot at Drake state ``x`` (q_dot = N(q) v), the base quaternion
        renormalised: where ``compute`` evaluates M for T_dot nu."""
        q = x[: self.nq] + eps * floating_base_qdot(x, self.nq, self.joint_q, self.joint_v)
        q[0:4] /= np.linalg.norm(q[0:4])
        return q

    @staticmethod
    def _centroidal_velocity(M, com, p_B, nu):
        """(c_dot, omega_c), the first six rows of T(q) nu (Lemma 1): X M_b^-1 (M nu)_b."""
        v = solve_spd(M[0:6, 0:6], M[0:6] @ nu)
        v[0:3] -= skew(com - p_B) @ v[3:6]  # X of (4b)
        return v

    def plant_terms(self, x: np.ndarray, feet: list[str], scratch: Any = None) -> np.ndarray:
        """The Drake evaluations a tick needs at state ``x``, nothing else, as the
        ``kernels.PLANT_TERMS`` group (Drake's order): the mass matrix, h, and per foot in
        ``feet`` its Jacobian, bias acceleration and sole pose (``scratch``: a
        ``new_scratch()``; its context is left at ``x``, and the group returned is its
        ``terms`` buffer, overwritten by the next call on it; without one, a new group)."""
        if scratch is None:
            ctx, forces, terms = self.context, self.forces, PLANT_TERMS.zeros(self.plant_terms_dims)
        else:
            ctx, forces, terms = scratch.context, scratch.forces, scratch.terms
        plant, W, origin = self.plant, self.world, self._origin
        t = terms[0]
        t["x"], t["n_feet"] = x, len(feet)
        plant.SetPositionsAndVelocities(ctx, x)
        t["M"] = plant.CalcMassMatrix(ctx)
        t["h"] = bias_and_gravity(plant, ctx, forces)
        J, J_dot_v, poses = t["J"], t["J_dot_v"], t["sole_poses"]
        for k, name in enumerate(feet):
            frame = self.feet[name]
            J[6 * k : 6 * k + 6] = plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, frame, origin, W, W
            )
            J_dot_v[6 * k : 6 * k + 6] = plant.CalcBiasSpatialAcceleration(
                ctx, JacobianWrtVariable.kV, frame, origin, W, W
            ).get_coeffs()
            poses[k] = frame.CalcPoseInWorld(ctx).GetAsMatrix34()
        return terms

    def compute(
        self, x: np.ndarray, feet: list[str], eps: float = 1e-7, scratch: Any = None
    ) -> BalancingQuantities:
        """Quantities at Drake state ``x`` for the contact feet named in ``feet``
        (``scratch``: a ``new_scratch()`` to evaluate on; default the model's own; ``eps``:
        the step of T_dot nu's forward difference, s)."""
        ctx = self.context if scratch is None else scratch.context
        q_ahead = self.positions_ahead(x, eps)
        self.plant.SetPositions(ctx, q_ahead)
        M_ahead = self.plant.CalcMassMatrix(ctx)
        t = self.plant_terms(x, feet, scratch)[0]
        order, paper = self.order, self._paper_rows_cols
        p_B, p_B_ahead = x[4:7], q_ahead[4:7]
        com = com_from_mass_matrix(t["M"], p_B, self.mass)
        com_ahead = com_from_mass_matrix(M_ahead, p_B_ahead, self.mass)
        M, nu, h = t["M"][paper], x[self.nq :][order], t["h"][order]
        J = (
            np.vstack(
                [
                    spatial_jacobian_to_paper(t["J"][6 * k : 6 * k + 6], order)
                    for k in range(len(feet))
                ]
            )
            if feet
            else np.zeros((0, self.nv))
        )
        J_dot_nu = (
            np.concatenate(
                [
                    np.concatenate(
                        [t["J_dot_v"][6 * k + 3 : 6 * k + 6], t["J_dot_v"][6 * k : 6 * k + 3]]
                    )
                    for k in range(len(feet))
                ]
            )
            if feet
            else np.zeros(0)
        )
        # T_dot nu by a forward difference of T(q) nu along q_dot (only T's first six
        # rows depend on q); ``eps`` is the step in seconds.
        ahead = self._centroidal_velocity(M_ahead[paper], com_ahead, p_B_ahead, nu)
        T_dot_nu = np.zeros(self.nv)
        lemma1 = block_diagonalize(M, p_B, com)
        T_dot_nu[0:6] = (ahead - lemma1.T[0:6] @ nu) / eps
        h_bar = lemma1.generalized_forces(h - M @ (lemma1.T_inv @ T_dot_nu))
        H = M[0:6] @ nu  # spatial momentum about the base origin, (linear, angular) ...
        H[3:6] -= skew(com - p_B) @ H[0:3]  # ... shifted to the CoM
        return BalancingQuantities(
            mass=self.mass,
            com=com,
            nu=nu,
            M=M,
            h=h,
            lemma1=lemma1,
            h_bar=h_bar,
            H=H,
            J=J,
            J_dot_nu=J_dot_nu,
            sole_positions=t["sole_poses"][: len(feet), :, 3].copy(),
            sole_rotations=t["sole_poses"][: len(feet), :, 0:3].copy(),
            q_j=x[self.joint_q],
            q_j_dot=x[self.nq :][self.joint_v],
        )
