"""Momentum-based balancing of Nava et al. 2016: the classical law (11)-(15) with K_i as
(12), and the stable variant of Lemma 2 ((22) and the postural gains (23)).

One foot (Assumption 1), closed form: f = J_b^-T (H_dot* + m g e3) (13) and
tau = Lambda^+ (J M^-1 (h - J^T f) - J_dot nu) + N_Lambda tau_0 (14)-(15), with Lambda =
J_bar_j M_bar_j^-1 (Lemma 1 coordinates; Lambda and the first term are the same in the
original coordinates, where they are evaluated) and
tau_0 = h_bar_j - J_bar_j^T f - K_p^j (q_j - q_j^d) - K_d^j q_dot_j (15c).

Integral terms: I^L = m (x_c - x_c^d) for both (the integral of H~^L with a matching
initial value); I^omega: classical integrates H~^omega but K_i^omega = 0 (12); stable
uses (22), whose integral is J_bar_G^omega(q_j^d) (q_j - q_j^d) (24)-(25).
"""

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_flight.math.quaternion import skew

GRAVITY = 9.81
E3 = np.array([0, 0, 1.0, 0, 0, 0])


@dataclass
class BalancingGains:
    """Gains of (11), (12), (15c), (23); diagonal entries."""

    k_p: list[float] = field(default_factory=lambda: [10.0] * 6)  # K_p of (11a), 1/s
    k_i: list[float] = field(default_factory=lambda: [30.0] * 3 + [10.0] * 3)  # 1/s^2
    # Postural task (1/s^2, 1/s): classical K_p^j = posture_kp M_j(q_j^d), K_d^j =
    # posture_kd M_j(q_j^d); stable (23) K_p^j = posture_kp N_Lambda M_j, likewise K_d^j.
    posture_kp: float = 10.0
    posture_kd: float = 6.3


def contact_jacobian_base(p_contact, com):
    """J_bar_b of Lemma 1 for one contact: [[1, -S(p_C - p_c)], [0, 1]]."""
    J = np.eye(6)
    J[0:3, 3:6] = -skew(np.asarray(p_contact) - np.asarray(com))
    return J


class MomentumBalancer(LeafSystem):
    """Momentum-based balancer, one foot (closed form (13)-(15)).

    Input ports: ``state`` (Drake plant state), ``com_reference`` (9: x_c^d, its first
    and second derivatives). Output ports (held discrete state): ``joint_torque`` (n,
    N m), ``momentum_error`` (6), ``joint_error_norm`` (1, rad), ``contact_wrench`` (6 per
    foot, force then torque, world axes at the sole), ``qp_status`` (1; 1 = closed form
    solved) and ``qp_solve_time`` (1, s).

    ``variant``: "classical" or "stable"; ``feet``: names of the contact feet (one);
    ``initial_state``: the plant state at q_j^d (for J_bar_G^omega(q_j^d) of (22)).
    """

    OUTPUTS = (("momentum_error", 6), ("joint_error_norm", 1), ("qp_status", 1),
               ("qp_solve_time", 1))

    def __init__(self, *, model, gains, variant, feet, initial_state, period_s=0.001):
        super().__init__()
        if variant not in ("classical", "stable"):
            raise ValueError("variant must be 'classical' or 'stable'")
        if len(feet) != 1:
            raise ValueError("the closed form (13)-(15) is for one foot")
        self.model, self.gains, self.variant, self.feet = model, gains, variant, list(feet)
        self.h = float(period_s)
        self.n = len(model.joint_v)
        self.K_p = np.diag(gains.k_p)
        k_i = np.asarray(gains.k_i, float).copy()
        if variant == "classical":
            k_i[3:6] = 0.0  # (12)
        self.K_i = np.diag(k_i)
        x0 = np.asarray(initial_state, float)
        self.q_d = x0[model.joint_q]
        q0 = model.compute(x0, self.feet)
        J_bar = q0.lemma1.jacobian(q0.J)
        J_G = -q0.lemma1.M_b @ np.linalg.solve(J_bar[:, 0:6], J_bar[:, 6:])  # (20)
        self.J_G_omega_d = J_G[3:6]
        self.M_j_d = q0.lemma1.M_j
        self._state = self.DeclareVectorInputPort("state", model.nq + model.nv)
        self._ref = self.DeclareVectorInputPort("com_reference", 9)
        self._integral = self.DeclareDiscreteState(3)  # int H~^omega (classical)
        self._tau = self.DeclareDiscreteState(self.n)
        self._wrench = self.DeclareDiscreteState(6 * len(self.feet))
        self._out = {name: self.DeclareDiscreteState(size) for name, size in self.OUTPUTS}
        self.DeclarePeriodicDiscreteUpdateEvent(self.h, 0.0, self._update)
        self.DeclareStateOutputPort("joint_torque", self._tau)
        self.DeclareStateOutputPort("contact_wrench", self._wrench)
        for name, _ in self.OUTPUTS:
            self.DeclareStateOutputPort(name, self._out[name])

    def postural_gains(self, N, M_j):
        """(K_p^j, K_d^j): (23) for the stable law, the classical inertia-scaled PD."""
        g = self.gains
        if self.variant == "stable":
            return g.posture_kp * N @ M_j, g.posture_kd * N @ M_j
        return g.posture_kp * self.M_j_d, g.posture_kd * self.M_j_d

    def control(self, x, ref, integral_omega):
        """(tau, f, H~, H_dot*, quantities) at plant state ``x``."""
        q = self.model.compute(x, self.feet)
        L, m = q.lemma1, q.mass
        x_d, xd_dot, xd_ddot = ref[0:3], ref[3:6], ref[6:9]
        H_d = np.concatenate([m * xd_dot, np.zeros(3)])
        H_d_dot = np.concatenate([m * xd_ddot, np.zeros(3)])
        H_tilde = q.H - H_d
        e_q = q.q_j - self.q_d
        I = np.concatenate([m * (q.com - x_d), integral_omega])
        if self.variant == "stable":
            I[3:6] = self.J_G_omega_d @ e_q  # (22), (24)-(25)
        H_star = H_d_dot - self.K_p @ H_tilde - self.K_i @ I  # (11a)
        J_b = contact_jacobian_base(q.sole_positions[0], q.com)
        f = np.linalg.solve(J_b.T, H_star + m * GRAVITY * E3)  # (13)
        J_bar = L.jacobian(q.J)
        J_bar_j = J_bar[:, 6:]
        M_j = L.M_j
        Lam = J_bar_j @ np.linalg.inv(M_j)  # Lambda = J_j M_j^-1
        Lam_pinv = np.linalg.pinv(Lam)
        N = np.eye(self.n) - Lam_pinv @ Lam
        K_pj, K_dj = self.postural_gains(N, M_j)
        tau_0 = q.h_bar[6:] - J_bar_j.T @ f - K_pj @ e_q - K_dj @ q.q_j_dot  # (15c)
        acceleration = q.J @ np.linalg.solve(q.M, q.h - q.J.T @ f) - q.J_dot_nu
        tau = Lam_pinv @ acceleration + N @ tau_0  # (14), (15a)
        return tau, f, H_tilde, H_star, q

    def _update(self, context, state):
        start = time.perf_counter()
        integral = context.get_discrete_state(self._integral).get_value()
        tau, f, H_tilde, _, q = self.control(self._state.Eval(context),
                                             self._ref.Eval(context), integral)
        elapsed = time.perf_counter() - start
        state.set_value(self._integral, integral + self.h * H_tilde[3:6])
        state.set_value(self._tau, tau)
        state.set_value(self._wrench, f)
        for name, value in (("momentum_error", H_tilde),
                            ("joint_error_norm", [np.linalg.norm(q.q_j - self.q_d)]),
                            ("qp_status", [1.0]), ("qp_solve_time", [elapsed])):
            state.set_value(self._out[name], np.asarray(value, float))


class ComSinusoid(LeafSystem):
    """x_c^d(t) = x_c(0) + amplitude sin(2 pi frequency t) e_axis and two derivatives.

    Output ``com_reference`` (9, m, m/s, m/s^2)."""

    def __init__(self, *, start, amplitude_m=0.05, frequency_hz=0.3, axis=1):
        super().__init__()
        self.start, self.a, self.w, self.axis = np.asarray(start, float), amplitude_m, \
            2 * np.pi * frequency_hz, axis
        self.DeclareVectorOutputPort("com_reference", 9, self._calc)

    def at(self, t):
        e = np.zeros(3)
        e[self.axis] = 1.0
        s, c = np.sin(self.w * t), np.cos(self.w * t)
        return np.concatenate([self.start + self.a * s * e, self.a * self.w * c * e,
                               -self.a * self.w ** 2 * s * e])

    def _calc(self, context, output):
        output.SetFromVector(self.at(context.get_time()))
