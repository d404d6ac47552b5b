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

from typing import Any

import numpy as np
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_flight.core.constants import GRAVITY
from drake_flight.flying_humanoid.kernels import JETS, QUANTITIES, model_terms
from drake_flight.humanoid.centroidal import bias_and_gravity, check_com_from_mass_matrix
from drake_flight.humanoid.plant import PlantScratch, joint_limits, thruster_frame_pose
from drake_flight.humanoid.robot import RobotConfig


class HumanoidQuantities:
    """The model's quantities at one state (``kernels.QUANTITIES``): ``mass`` (kg),
    ``com`` (3, m), ``J_h`` (6 x nv), ``A`` (6 x k), ``Lambda`` (6 x nv), ``M`` (nv x nv),
    ``b`` (nv; zero unless evaluated with dynamics), ``f`` (nv), ``locked_inertia`` (3 x
    3), ``R_B`` (3 x 3), ``thrust_axes`` and ``thrust_points`` (k x 3, world) as
    attributes; ``record``: the group itself, for the kernels."""

    def __init__(self, record: np.ndarray | None) -> None:
        self.record = record

    def __getattr__(self, name):  # only for names not found otherwise: the fields
        record = self.__dict__.get("record")
        if record is None or name not in record.dtype.names:
            raise AttributeError(name)
        return record[name][0]


class FlyingHumanoidModel:
    """Evaluates ``HumanoidQuantities`` on a scratch plant context: ``scratch`` from
    ``new_scratch()`` (one per Drake context in the LeafSystems), or its own default one
    for offline use; nothing is carried from one call to the next."""

    def __init__(self, plant: MultibodyPlant, model: Any, robot: RobotConfig) -> None:
        self.plant, self.model, self.robot = plant, model, robot
        self.context = plant.CreateDefaultContext()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        base = plant.GetBodyByName(robot.base_link, model)
        self.base = base
        if not base.is_floating_base_body():
            raise ValueError(f"{robot.base_link} is not the floating base of the model")
        self.base_v = base.floating_velocities_start_in_v()
        assert self.base_v == 0, "the floating base's velocities must come first"
        assert base.floating_positions_start() == 0, "q = [quaternion, position, joints]"
        self.joint_v = np.array(
            [plant.GetJointByName(j, model).velocity_start() for j in robot.joint_names()]
        )
        self.joint_q = np.array(
            [plant.GetJointByName(j, model).position_start() for j in robot.joint_names()]
        )
        self.jets = [thruster_frame_pose(plant, model, t) for t in robot.thrusters]
        self.jet_frames = [plant.GetFrameByName(t.frame, model) for t in robot.thrusters]
        self.axes_in_frame = [np.asarray(t.axis, float) for t in robot.thrusters]
        # per jet: its body, the jet origin and the thrust axis in that body (Propeller's
        # X_BP, +z along the thrust), for ``torque_loop_terms``
        self._jet_forces = [
            (body, body.body_frame(), X_BP.translation().copy(), X_BP.rotation().col(2).copy())
            for body, X_BP in self.jets
        ]
        self.mass = plant.CalcTotalMass(self.context, [model])
        self.dims = {"nv": self.nv, "k": len(self.jets)}
        self.jet_constants = JETS.pack(
            self.dims, mass=self.mass, axes_in_frame=np.reshape(self.axes_in_frame, (-1, 3))
        )
        self.world = plant.world_frame()
        self.forces = MultibodyForces(plant)
        self._origin = np.zeros(3)
        check_com_from_mass_matrix(plant, self.context, model, base)

    def new_scratch(self) -> PlantScratch:
        """A ``PlantScratch`` of its own for ``compute``."""
        return PlantScratch(self.plant.CreateDefaultContext(), MultibodyForces(self.plant))

    def torque_loop_terms(
        self, x: np.ndarray, T: np.ndarray, scratch: Any = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, b, f) at plant state ``x`` with jet thrusts ``T`` (k, N), Drake order: the
        mass matrix, b = C v + G and the jets' generalized force f, all that the torque
        loop (24)-(25) needs. f by Drake: each thrust applied at its jet's origin along
        its axis (``RigidBody.AddInForce``) mapped by ``CalcGeneralizedForces`` (no jet
        poses or Jacobians; ``compute``'s f is the same, tested)."""
        ctx, forces = (
            (self.context, self.forces) if scratch is None else (scratch.context, scratch.forces)
        )
        plant = self.plant
        plant.SetPositionsAndVelocities(ctx, x)
        M = plant.CalcMassMatrix(ctx)
        b = bias_and_gravity(plant, ctx, forces)
        forces.SetZero()  # now the jets' forces alone
        zero = np.zeros(3)
        for (body, frame, p_BP, axis), T_i in zip(self._jet_forces, T):
            body.AddInForce(ctx, p_BP, SpatialForce(zero, T_i * axis), frame, forces)
        return M, b, plant.CalcGeneralizedForces(ctx, forces)

    def compute(
        self, x: np.ndarray, T: np.ndarray, *, dynamics: bool = True, scratch: Any = None
    ) -> HumanoidQuantities:
        """Quantities at plant state ``x`` (nq + nv) with jet thrusts ``T`` (k, N).

        ``dynamics``: also b = C v + G (the torque loop's; zero otherwise).
        ``scratch``: a ``new_scratch()`` to evaluate on (default: the model's own).
        The Drake calls are here; the algebra is the compiled ``kernels.model_terms``.
        """
        ctx, forces = (
            (self.context, self.forces) if scratch is None else (scratch.context, scratch.forces)
        )
        plant, W = self.plant, self.world
        plant.SetPositionsAndVelocities(ctx, x)
        record = QUANTITIES.zeros(self.dims)
        record["M"][0] = plant.CalcMassMatrix(ctx)
        if dynamics:
            record["b"][0] = bias_and_gravity(plant, ctx, forces)  # C v + G
        poses = np.array(
            [frame.CalcPoseInWorld(ctx).GetAsMatrix34() for frame in self.jet_frames]
        ).reshape(-1, 3, 4)
        jacobians = np.array(
            [
                plant.CalcJacobianSpatialVelocity(
                    ctx, JacobianWrtVariable.kV, frame, self._origin, W, W
                )  # [w; v_o]
                for frame in self.jet_frames
            ]
        ).reshape(-1, 6, self.nv)
        model_terms(record, x, jacobians, poses, self.jet_constants, np.asarray(T, float))
        return HumanoidQuantities(record)


def hover_posture(
    model: FlyingHumanoidModel,
    x0: np.ndarray,
    *,
    gravity: float = GRAVITY,
    margin_rad: float = 0.05,
    posture_weight: float = 0.3,
    thrust_weight: float = 0.02,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Joint angles near those of ``x0`` and thrusts within limits that balance the weight.

    Solves min |A(q) T - m g e3|^2 + w_s^2 |s - s0|^2 + w_T^2 |T - 0.6 T_max|^2 over the
    controlled joints s (inside their limits by ``margin_rad``) and T (within the jet
    limits) with scipy's bounded least squares, on the exact Jacobian: d(A T)/dT = A and
    d(A T)/ds = Lambda's joint columns (A T's derivative along a unit joint velocity, the
    base held). Returns (x, T, residual norm).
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

    last: dict = {}  # the model's quantities at the last point (the solver asks for the
    # residual and then the Jacobian at the same point: one evaluation serves both)

    def quantities(z):
        key = z.tobytes()
        if key not in last:
            last.clear()
            last[key] = model.compute(state(z[:n]), z[n:], dynamics=False)
        return last[key]

    def residual(z):
        s, T = z[:n], z[n:]
        return np.concatenate(
            [
                quantities(z).A @ T - weight,
                posture_weight * (s - s0),
                thrust_weight * (T - 0.6 * T_hi),
            ]
        )

    k = len(T_hi)
    jacobian = np.zeros((6 + n + k, n + k))
    jacobian[6 : 6 + n, :n] = posture_weight * np.eye(n)
    jacobian[6 + n :, n:] = thrust_weight * np.eye(k)

    def residual_jacobian(z):
        q = quantities(z)
        jacobian[:6, :n], jacobian[:6, n:] = q.Lambda[:, model.joint_v], q.A
        return jacobian.copy()

    z0 = np.concatenate([s0, np.clip(0.6 * T_hi, T_lo, T_hi)])
    solution = least_squares(
        residual,
        z0,
        jac=residual_jacobian,
        bounds=(np.concatenate([lo, T_lo]), np.concatenate([hi, T_hi])),
    )
    s, T = solution.x[:n], solution.x[n:]
    return state(s), T, float(np.linalg.norm(residual(solution.x)[:6]))
