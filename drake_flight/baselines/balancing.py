"""A balancing baseline: joint-space PD about the standing posture with gravity
compensation -- written only against ``balancing.contract``.

``factory: drake_flight.baselines.balancing:make_joint_pd`` in a balancing scenario's
``controller:`` slot. It ignores the CoM reference (no momentum control): the robot stands
still while the paper's law moves its CoM with the sinusoid.
"""

from typing import Any

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class JointPdGravity(LeafSystem):
    """Ports (``balancing.contract``): inputs ``state`` (floating-base state) and
    ``com_reference`` (9, unused); output ``joint_torque`` (n, N m), held between ticks of
    ``period_s``: tau = g_j(q) - kp (q_j - q_j^d) - kd q_dot_j, g_j the joints' rows of the
    controller's own plant's gravity torque (the feet's wrenches take the rest)."""

    def __init__(
        self,
        *,
        plant: Any,
        joint_names: list[str],
        posture_rad: np.ndarray,
        period_s: float,
        kp: float,
        kd: float,
    ) -> None:
        super().__init__()
        self.plant, self._context = plant, plant.CreateDefaultContext()
        joints = [plant.GetJointByName(name) for name in joint_names]
        self.q_index = np.array([j.position_start() for j in joints])
        self.v_index = np.array([j.velocity_start() for j in joints])
        self.q_d, self.kp, self.kd = np.asarray(posture_rad), kp, kd
        size = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("state", size)
        self.DeclareVectorInputPort("com_reference", 9)
        self._tau = self.DeclareDiscreteState(BasicVector(np.zeros(len(joints))))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._tick)
        self.DeclareStateOutputPort("joint_torque", self._tau)

    def _tick(self, context: Any, state: Any) -> None:
        x = self._state.Eval(context)
        self.plant.SetPositionsAndVelocities(self._context, x)
        gravity = -self.plant.CalcGravityGeneralizedForces(self._context)
        q, v = x[self.q_index], x[self.plant.num_positions() + self.v_index]
        tau = gravity[self.v_index] - self.kp * (q - self.q_d) - self.kd * v
        state.get_mutable_vector(self._tau).SetFromVector(tau)


def make_joint_pd(setup: Any, kp: float = 200.0, kd: float = 10.0) -> JointPdGravity:
    """The baseline for a balancing ``core.contract.ControllerSetup``: gains kp (N m/rad),
    kd (N m s/rad) on every joint, at the scenario's controller period (5 ms if it is
    continuous), about ``setup.initial["joint_positions"]``."""
    robot = setup.resolved.robot
    return JointPdGravity(
        plant=robot.plant,
        joint_names=robot.config.joint_names(),
        posture_rad=setup.initial["joint_positions"],
        period_s=setup.period_s or 0.005,
        kp=kp,
        kd=kd,
    )
