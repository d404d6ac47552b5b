"""A PD multirotor baseline: position and attitude PD, the full wrench allocated by the
pseudo-inverse of [F; M] -- written only against ``multirotor.contract``.

``factory: drake_flight.baselines.multirotor:make_pd`` in a multirotor scenario's
``controller:`` slot flies the paper's experiments with it. It keeps the body level (or
at the phase's q_r when k_q > 0); unlike the zero-moment-direction law it commands a
moment, which a vehicle whose [F; M] has rank 6 (the paper's tilted hexarotor) can
produce.
"""

from typing import Any

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_flight.core.constants import GRAVITY


def _rotation(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


class PdPseudoInverse(LeafSystem):
    """Ports (``multirotor.contract``): inputs ``measured_state`` (13), ``reference_position``
    (3, m), ``reference_orientation`` (4) and ``orientation_gain`` (1/s; > 0: hold q_r,
    else level); output ``rotor_command`` (n, (rad/s)^2), held between ticks of
    ``period_s``.

    Force (world) f = m (g e3 + kp (p_r - p) - kd v); moment (body)
    tau = J (-kr e_R - kw w) + w x J w with e_R = vee(R_d^T R - R^T R_d) / 2; then
    u = pinv([F; M]) [R^T f; tau], clipped to the ESC range."""

    def __init__(
        self,
        *,
        F: np.ndarray,
        M: np.ndarray,
        mass_kg: float,
        inertia: np.ndarray,
        u_range: tuple[float, float],
        period_s: float,
        kp: float,
        kd: float,
        kr: float,
        kw: float,
    ) -> None:
        super().__init__()
        self.allocation = np.linalg.pinv(np.vstack([F, M]))
        self.m, self.J, self.u_range = mass_kg, np.asarray(inertia), u_range
        self.gains = (kp, kd, kr, kw)
        n = F.shape[1]
        self._state = self.DeclareVectorInputPort("measured_state", 13)
        self._p_r = self.DeclareVectorInputPort("reference_position", 3)
        self._q_r = self.DeclareVectorInputPort("reference_orientation", 4)
        self._k_q = self.DeclareVectorInputPort("orientation_gain", 1)
        hover = self.allocation @ np.concatenate([[0, 0, mass_kg * GRAVITY], np.zeros(3)])
        self._u = self.DeclareDiscreteState(BasicVector(np.clip(hover, *u_range)))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._tick)
        self.DeclareStateOutputPort("rotor_command", self._u)
        assert self.get_output_port().size() == n

    def _tick(self, context: Any, state: Any) -> None:
        x = self._state.Eval(context)
        q, p, w_world, v = x[:4], x[4:7], x[7:10], x[10:13]
        kp, kd, kr, kw = self.gains
        R = _rotation(q)
        force = self.m * (np.array([0, 0, GRAVITY]) + kp * (self._p_r.Eval(context) - p) - kd * v)
        hold = self._k_q.HasValue(context) and self._k_q.Eval(context)[0] > 0
        R_d = _rotation(self._q_r.Eval(context)) if hold else np.eye(3)
        E = R_d.T @ R - R.T @ R_d
        e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])
        w = R.T @ w_world
        moment = self.J @ (-kr * e_R - kw * w) + np.cross(w, self.J @ w)
        u = self.allocation @ np.concatenate([R.T @ force, moment])
        state.get_mutable_vector(self._u).SetFromVector(np.clip(u, *self.u_range))


def make_pd(
    setup: Any,
    kp: float = 4.0,
    kd: float = 4.0,
    kr: float = 40.0,
    kw: float = 12.0,
    period_s: float | None = None,
) -> PdPseudoInverse:
    """The baseline for a ``core.contract.ControllerSetup`` of the multirotor: gains kp,
    kd (1/s^2, 1/s: critically damped at 2 rad/s), kr, kw (1/s^2, 1/s) and the period
    (default the scenario's controller period, 2 ms if that is continuous)."""
    vehicle = setup.resolved.vehicle
    return PdPseudoInverse(
        F=setup.resolved.F,
        M=setup.resolved.M,
        mass_kg=vehicle.mass_kg,
        inertia=setup.resolved.inertia,
        u_range=(vehicle.min_rotor_speed_rad_s**2, vehicle.max_rotor_speed_rad_s**2),
        period_s=period_s or setup.period_s or 0.002,
        kp=kp,
        kd=kd,
        kr=kr,
        kw=kw,
    )
