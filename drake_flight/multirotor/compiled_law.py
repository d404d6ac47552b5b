"""The zero-moment law of ``controller.ZeroMomentLaw.evaluate`` as one compiled kernel.

A line-by-line transcription (same equations) of the readable law, with the discrete step
of the controller state folded in, so one tick is one call. ``tests/test_zero_moment_law.py``
checks it against the readable law to 1e-10 on random states.

Layouts (all float arrays):
  params: m, g, k_pp, k_pd, k_delta, k_ap, k_ad, omega_dd form (0 exact, 1 printed,
          2 printed_k1), period h (s)
  state:  Drake free-body state (13); x_c = (q_d (4), f)
  out:    x_c after one period (5) | dq_d/dt (4) | f_dot | f_delta (3) | q_delta (4) |
          omega_delta (3) | omega_d (3) | nu (3) | omega_dd (3) | u (n)
"""

import numpy as np

from drake_flight.core.compiled import kernel

#: Offsets into ``out``.
X_C, Q_D_DOT, F_DOT, DIAGNOSTICS, U = 0, 5, 9, 10, 29


@kernel
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@kernel
def _qmul(a, b):
    return np.array([a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                     a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                     a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                     a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])


@kernel
def _conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


@kernel
def _rotate(q, v):
    """R(q) v: v + w t + e x t with t = 2 e x v (as ``core.vec3.rotate``)."""
    e = q[1:]
    t = 2.0 * _cross(e, v)
    return v + q[0] * t + _cross(e, t)


@kernel
def zero_moment_tick(params, M_K_pinv, u_bar, d, J, x_c, state, p_r, q_r, k_q, out):
    m, g, kpp, kpd, kD, kap, kad = params[0], params[1], params[2], params[3], params[4], \
        params[5], params[6]
    form, h = params[7], params[8]
    n = len(u_bar)
    # measured state (split_free_body_state)
    qn = np.sqrt(state[0] ** 2 + state[1] ** 2 + state[2] ** 2 + state[3] ** 2)
    q = state[0:4] / qn
    p, v = state[4:7], state[10:13]
    omega = _rotate(_conj(q), state[7:10])
    f = x_c[4]
    q_d = x_c[0:4] / np.sqrt(x_c[0] ** 2 + x_c[1] ** 2 + x_c[2] ** 2 + x_c[3] ** 2)
    e_p = p - p_r
    e_v = v
    f_r = -kpp * e_p - kpd * e_v  # (25)
    f_r[2] += m * g
    Rd_d = _rotate(q_d, d)
    f_delta = Rd_d * f - f_r  # (27)
    c_p, c_v, c_f = kpd * kpp / m, kpd * kpd / m - kpp, kpd / m + kD
    nu = c_p * e_p + c_v * e_v - c_f * f_delta  # (30)
    a = _rotate(_conj(q_d), nu)
    omega_d0 = _cross(d, a) / f  # (28)
    f_dot = Rd_d[0] * nu[0] + Rd_d[1] * nu[1] + Rd_d[2] * nu[2]  # (29)
    q_dr = _qmul(_conj(q_r), q_d)  # Remark 3
    c_q = -k_q * (d[0] * q_dr[1] + d[1] * q_dr[2] + d[2] * q_dr[3])
    omega_dp = c_q * d
    omega_d = omega_d0 + omega_dp  # (66)
    d_a = d[0] * a[0] + d[1] * a[1] + d[2] * a[2]
    k1_paper = c_v / m  # (34)
    if form == 1.0:  # as printed
        kappa = -2.0 * d_a / f
        k1 = k1_paper
        k2 = -(kpd * kpd * kpp / m ** 2 + kpp * kpp / m + kappa * c_p)
        k3 = k2
        k4 = k1_paper + kpd * kD / m + kD * kD + kappa * c_f
    else:
        k1 = c_v / m - c_f * kpd / m if form == 0.0 else k1_paper
        kappa = 2.0 * d_a / f
        k2 = -(k1_paper * kpp + kappa * c_p)
        k3 = c_p - k1_paper * kpd - kappa * c_v
        k4 = k1_paper + c_f * kD + kappa * c_f
    R_d_vec = _rotate(q, d)
    bracket = k1 * (R_d_vec - Rd_d) * f + k2 * e_p + k3 * e_v + k4 * f_delta
    omega_dd = _cross(d, _rotate(_conj(q_d), bracket)) / f
    if k_q != 0.0:
        w = q_dr[0]
        eps_dot = 0.5 * (w * omega_d + _cross(q_dr[1:], omega_d))
        c = k_q * (d[0] * eps_dot[0] + d[1] * eps_dot[1] + d[2] * eps_dot[2])
        extra = _cross(d, _cross(omega_dp, a))
        omega_dd = omega_dd - extra / f - c * d
    q_delta = _qmul(_conj(q_d), q)  # (31)-(32)
    omega_delta = omega - omega_d
    gyro = _cross(omega, J @ omega)
    tau_r = -kap * q_delta[1:] - kad * omega_delta + gyro + J @ omega_dd
    u = M_K_pinv @ tau_r + u_bar * f  # (22)
    w_q = np.zeros(4)
    w_q[1:] = omega_d
    q_d_dot = 0.5 * _qmul(q_d, w_q)  # (26)
    # discrete step: q_d by the exact quaternion exponential, f by Euler
    x = omega_d * h
    angle = np.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2)
    step = np.empty(4)
    if angle < 1e-12:
        step[0] = 1.0
        step[1:] = 0.5 * x
    else:
        step[0] = np.cos(angle / 2)
        step[1:] = np.sin(angle / 2) / angle * x
    q_next = _qmul(x_c[0:4], step)
    q_next = q_next / np.sqrt(q_next[0] ** 2 + q_next[1] ** 2 + q_next[2] ** 2
                              + q_next[3] ** 2)
    out[0:4] = q_next
    out[4] = f + h * f_dot
    out[5:9] = q_d_dot
    out[9] = f_dot
    out[10:13] = f_delta
    out[13:17] = q_delta
    out[17:20] = omega_delta
    out[20:23] = omega_d
    out[23:26] = nu
    out[26:29] = omega_dd
    out[29:29 + n] = u
