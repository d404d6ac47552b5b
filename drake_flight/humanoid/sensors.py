"""What the humanoid controllers measure: the plant state with optional Gaussian noise
(the papers' simulations have none; off by default), so that seeded studies of both
humanoid papers are meaningful.

Neither controller measures contact wrenches (the balancer computes them, the flight
controller has none), so there is no wrench noise to add.
"""

from dataclasses import dataclass, fields

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import RandomSource

from drake_flight.core.quaternion import quat_exp, quat_mul
from drake_flight.core.validation import check_non_negative


@dataclass
class SensorNoise:
    """Standard deviations of the measurement noise (0: none). The base orientation is
    perturbed by a rotation of that many radians about each body axis."""

    joint_position_rad: float = 0.0
    joint_velocity_rad_s: float = 0.0
    base_position_m: float = 0.0
    base_orientation_rad: float = 0.0
    base_linear_velocity_m_s: float = 0.0
    base_angular_velocity_rad_s: float = 0.0

    def enabled(self):
        return any(getattr(self, f.name) > 0 for f in fields(self))


def validate_sensor_noise(noise, prefix):
    for f in fields(noise):
        check_non_negative(
            getattr(noise, f.name), f"{prefix}.{f.name}", "a standard deviation >= 0"
        )


class NoisyState(LeafSystem):
    """Input ``state`` (a floating-base plant state, Drake layout: quaternion, position,
    angular and linear velocity, joints) and ``noise`` (unit Gaussian samples, 12 + 2 n);
    output ``measured_state``: the state with ``SensorNoise`` added (the quaternion
    rotated and kept unit). ``joint_q``, ``joint_v``: the controlled joints' indices."""

    def __init__(self, *, size, joint_q, joint_v, noise):
        super().__init__()
        self.joint_q, self.joint_v, self.noise = np.asarray(joint_q), np.asarray(joint_v), noise
        self.nq = size - (len(joint_v) + 6)
        self._state = self.DeclareVectorInputPort("state", size)
        self._w = self.DeclareVectorInputPort("noise", 12 + 2 * len(joint_q))
        self.DeclareVectorOutputPort(  # a function of the inputs alone (no time)
            "measured_state",
            size,
            self._calc,
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )

    def _calc(self, context, output):
        x = self._state.Eval(context).copy()
        w = self._w.Eval(context)
        s, n = self.noise, len(self.joint_q)
        x[0:4] = quat_mul(x[0:4], quat_exp(s.base_orientation_rad * w[0:3]))
        x[0:4] /= np.linalg.norm(x[0:4])
        x[4:7] += s.base_position_m * w[3:6]
        v = x[self.nq :]  # a view: [w_WB, v_WB, joints]
        v[0:3] += s.base_angular_velocity_rad_s * w[6:9]
        v[3:6] += s.base_linear_velocity_m_s * w[9:12]
        x[self.joint_q] += s.joint_position_rad * w[12 : 12 + n]
        v[self.joint_v] += s.joint_velocity_rad_s * w[12 + n : 12 + 2 * n]
        output.SetFromVector(x)


def measured_state(builder, state_port, model, noise, period_s):
    """The port the controllers read: ``state_port`` itself, or with ``noise`` on, a
    ``NoisyState`` fed by a Gaussian ``RandomSource`` sampled every ``period_s``."""
    if not noise.enabled():
        return state_port
    noisy = builder.AddNamedSystem(
        "sensor_noise",
        NoisyState(
            size=state_port.size(), joint_q=model.joint_q, joint_v=model.joint_v, noise=noise
        ),
    )
    source = builder.AddNamedSystem(
        "sensor_noise_source",
        RandomSource(RandomDistribution.kGaussian, noisy.GetInputPort("noise").size(), period_s),
    )
    builder.Connect(state_port, noisy.GetInputPort("state"))
    builder.Connect(source.get_output_port(), noisy.GetInputPort("noise"))
    return noisy.GetOutputPort("measured_state")
