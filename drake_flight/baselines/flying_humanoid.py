"""A flying-humanoid baseline: the jets' thrusts scaled together by a PD on the CoM height,
the joints held at their initial posture -- written only against
``flying_humanoid.contract``.

``factory: drake_flight.baselines.flying_humanoid:make_height_pd`` in a flying-humanoid
scenario's ``controller:`` slot. It has no lateral or attitude control (the momentum
controller's point): it climbs with the reference and drifts off a lateral one.
"""

from typing import Any

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_flight.core.constants import GRAVITY


class HeightPd(LeafSystem):
    """Ports (``flying_humanoid.contract``): inputs ``state`` (the robot's plant state),
    ``com_reference`` (12: r, r_dot, ... m, m/s), ``thrust`` (k, N); outputs
    ``thrust_rate`` (k, N/s) and ``joint_velocity_reference`` (n, rad/s), held between
    ticks of ``period_s``.

    T_d = T_hover (1 + (kp (r_z - c_z) + kd (r_dot_z - c_dot_z)) / g), thrust rate
    k_T (T_d - T); joint velocities -k_s (s - s_0). The CoM c is the controller's own
    plant's (``plant``, its ``instance``)."""

    def __init__(
        self,
        *,
        plant: Any,
        hover_thrust_N: np.ndarray,
        posture_rad: np.ndarray,
        joint_positions: np.ndarray,
        period_s: float,
        kp: float,
        kd: float,
        k_thrust: float,
        k_posture: float,
    ) -> None:
        super().__init__()
        self.plant, self._plant_context = plant, plant.CreateDefaultContext()
        self.hover, self.s0 = np.asarray(hover_thrust_N), np.asarray(posture_rad)
        self.joints = np.asarray(joint_positions)  # indices of the joints in q
        self.gains = (kp, kd, k_thrust, k_posture)
        k, n = len(self.hover), len(self.s0)
        size = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("state", size)
        self._reference = self.DeclareVectorInputPort("com_reference", 12)
        self._thrust = self.DeclareVectorInputPort("thrust", k)
        self._u1 = self.DeclareDiscreteState(BasicVector(np.zeros(k)))
        self._u2 = self.DeclareDiscreteState(BasicVector(np.zeros(n)))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._tick)
        self.DeclareStateOutputPort("thrust_rate", self._u1)
        self.DeclareStateOutputPort("joint_velocity_reference", self._u2)

    def _tick(self, context: Any, state: Any) -> None:
        kp, kd, k_thrust, k_posture = self.gains
        x, r = self._state.Eval(context), self._reference.Eval(context)
        self.plant.SetPositionsAndVelocities(self._plant_context, x)
        c = self.plant.CalcCenterOfMassPositionInWorld(self._plant_context)
        c_dot = self.plant.CalcCenterOfMassTranslationalVelocityInWorld(self._plant_context)
        scale = 1.0 + (kp * (r[2] - c[2]) + kd * (r[5] - c_dot[2])) / GRAVITY
        u1 = k_thrust * (self.hover * scale - self._thrust.Eval(context))
        u2 = -k_posture * (x[self.joints] - self.s0)
        state.get_mutable_vector(self._u1).SetFromVector(u1)
        state.get_mutable_vector(self._u2).SetFromVector(u2)


def make_height_pd(
    setup: Any,
    kp: float = 4.0,
    kd: float = 4.0,
    k_thrust: float = 20.0,
    k_posture: float = 2.0,
) -> HeightPd:
    """The baseline for a flying-humanoid ``core.contract.ControllerSetup``: CoM-height PD
    gains kp (1/s^2), kd (1/s), thrust tracking k_thrust (1/s), posture k_posture (1/s),
    at the scenario's controller period; the hover thrusts and posture from
    ``setup.initial``."""
    from drake_flight.flying_humanoid.model import FlyingHumanoidModel

    robot = setup.resolved.robot
    model = FlyingHumanoidModel(robot.plant, robot.instance, robot.config)
    return HeightPd(
        plant=robot.plant,
        hover_thrust_N=setup.initial["thrust_N"],
        posture_rad=setup.initial["joint_positions"],
        joint_positions=model.joint_q,
        period_s=setup.period_s,
        kp=kp,
        kd=kd,
        k_thrust=k_thrust,
        k_posture=k_posture,
    )
