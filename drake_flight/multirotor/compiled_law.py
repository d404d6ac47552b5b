"""The zero-moment law of ``controller.ZeroMomentLaw.evaluate`` as one compiled kernel.

A line-by-line transcription (same equations) of the readable law, with the discrete step
of the controller state folded in, so one tick is one call. 3-vectors and quaternions
are tuples of floats (kept on the stack: no allocation per tick). ``tests/test_zero_moment_law.py``
checks it against the readable law to 1e-10 on random states.

Layouts (all float arrays):
  constants: m, g, k_pp, k_pd, k_delta, k_ap, k_ad, omega_dd form (0 exact, 1 printed,
          2 printed_k1), period h (s) | J (3x3, row-major) | d* (3) | u_bar (n) |
          M_K_pinv (n x 3, row-major)  (``pack_constants``)
  state:  Drake free-body state (13); x_c = (q_d (4), f)
  out:    x_c after one period (5) | dq_d/dt (4) | f_dot | f_delta (3) | q_delta (4) |
          omega_delta (3) | omega_d (3) | nu (3) | omega_dd (3) | u (n)
"""

import numpy as np

from drake_flight.core.compiled import kernel

#: Offsets into ``out``.
X_C, Q_D_DOT, F_DOT, DIAGNOSTICS, U = 0, 5, 9, 10, 29


@kernel
def _v(a, i):
    """The 3-vector (tuple) at a[i:i + 3]."""
    return (a[i], a[i + 1], a[i + 2])


@kernel
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@kernel
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@kernel
def _scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


@kernel
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@kernel
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel
def _qmul(a, b):
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


@kernel
def _conj(q):
    return (q[0], -q[1], -q[2], -q[3])


@kernel
def _rotate(q, v):
    """R(q) v: v + w t + e x t with t = 2 e x v (as ``core.vec3.rotate``)."""
    e = (q[1], q[2], q[3])
    t = _scale(2.0, _cross(e, v))
    return _add(_add(v, _scale(q[0], t)), _cross(e, t))


@kernel
def _matvec(J, v):
    """J v for a row-major 3x3 matrix stored flat in J[0:9]."""
    return (J[0] * v[0] + J[1] * v[1] + J[2] * v[2], J[3] * v[0] + J[4] * v[1] + J[5] * v[2],
            J[6] * v[0] + J[7] * v[1] + J[8] * v[2])


PARAMS = 9


def pack_constants(params, J, d_star, u_bar, M_K_pinv):
    """The ``constants`` array of ``zero_moment_tick``."""
    return np.concatenate([params, np.ravel(J), d_star, u_bar, np.ravel(M_K_pinv)])


@kernel
def zero_moment_tick(constants, x_c, state, p_r, q_r, k_q, out):
    c = constants
    m, g, kpp, kpd, kD, kap, kad, form, h = c[0], c[1], c[2], c[3], c[4], c[5], c[6], \
        c[7], c[8]
    n = (len(c) - PARAMS - 12) // 4
    J = c[PARAMS:PARAMS + 9]
    d = _v(c, PARAMS + 9)
    u_bar, M_K_pinv = PARAMS + 12, PARAMS + 12 + n  # offsets into c
    # measured state (split_free_body_state)
    qn = np.sqrt(state[0] ** 2 + state[1] ** 2 + state[2] ** 2 + state[3] ** 2)
    q = (state[0] / qn, state[1] / qn, state[2] / qn, state[3] / qn)
    p, v = _v(state, 4), _v(state, 10)
    omega = _rotate(_conj(q), _v(state, 7))
    f = x_c[4]
    qdn = np.sqrt(x_c[0] ** 2 + x_c[1] ** 2 + x_c[2] ** 2 + x_c[3] ** 2)
    q_d = (x_c[0] / qdn, x_c[1] / qdn, x_c[2] / qdn, x_c[3] / qdn)
    e_p = _sub(p, _v(p_r, 0))
    e_v = v
    f_r = _sub(_scale(-kpp, e_p), _scale(kpd, e_v))  # (25)
    f_r = (f_r[0], f_r[1], f_r[2] + m * g)
    Rd_d = _rotate(q_d, d)
    f_delta = _sub(_scale(f, Rd_d), f_r)  # (27)
    c_p, c_v, c_f = kpd * kpp / m, kpd * kpd / m - kpp, kpd / m + kD
    nu = _sub(_add(_scale(c_p, e_p), _scale(c_v, e_v)), _scale(c_f, f_delta))  # (30)
    a = _rotate(_conj(q_d), nu)
    omega_d0 = _scale(1.0 / f, _cross(d, a))  # (28)
    f_dot = _dot(Rd_d, nu)  # (29)
    q_dr = _qmul(_conj((q_r[0], q_r[1], q_r[2], q_r[3])), q_d)  # Remark 3
    eps = (q_dr[1], q_dr[2], q_dr[3])
    omega_dp = _scale(-k_q * _dot(d, eps), d)
    omega_d = _add(omega_d0, omega_dp)  # (66)
    d_a = _dot(d, a)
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
    bracket = _add(_add(_scale(k1 * f, _sub(R_d_vec, Rd_d)), _scale(k2, e_p)),
                   _add(_scale(k3, e_v), _scale(k4, f_delta)))
    omega_dd = _scale(1.0 / f, _cross(d, _rotate(_conj(q_d), bracket)))
    if k_q != 0.0:
        eps_dot = _scale(0.5, _add(_scale(q_dr[0], omega_d), _cross(eps, omega_d)))
        extra = _cross(d, _cross(omega_dp, a))
        omega_dd = _sub(_sub(omega_dd, _scale(1.0 / f, extra)),
                        _scale(k_q * _dot(d, eps_dot), d))
    q_delta = _qmul(_conj(q_d), q)  # (31)-(32)
    omega_delta = _sub(omega, omega_d)
    gyro = _cross(omega, _matvec(J, omega))
    tau_r = _add(_sub(_scale(-kap, (q_delta[1], q_delta[2], q_delta[3])),
                      _scale(kad, omega_delta)), _add(gyro, _matvec(J, omega_dd)))
    for i in range(n):  # (22): u = M_K_pinv tau_r + u_bar f
        row = M_K_pinv + 3 * i
        out[U + i] = (c[row] * tau_r[0] + c[row + 1] * tau_r[1] + c[row + 2] * tau_r[2]
                      + c[u_bar + i] * f)
    q_d_dot = _qmul(q_d, (0.0, omega_d[0], omega_d[1], omega_d[2]))  # (26)
    # discrete step: q_d by the exact quaternion exponential, f by Euler
    x = _scale(h, omega_d)
    angle = np.sqrt(_dot(x, x))
    if angle < 1e-12:
        step = (1.0, 0.5 * x[0], 0.5 * x[1], 0.5 * x[2])
    else:
        s = np.sin(angle / 2) / angle
        step = (np.cos(angle / 2), s * x[0], s * x[1], s * x[2])
    q_next = _qmul((x_c[0], x_c[1], x_c[2], x_c[3]), step)
    qnn = np.sqrt(q_next[0] ** 2 + q_next[1] ** 2 + q_next[2] ** 2 + q_next[3] ** 2)
    for i in range(4):
        out[X_C + i] = q_next[i] / qnn
        out[Q_D_DOT + i] = 0.5 * q_d_dot[i]
        out[DIAGNOSTICS + 3 + i] = q_delta[i]
    out[4] = f + h * f_dot
    out[F_DOT] = f_dot
    for i in range(3):
        out[DIAGNOSTICS + i] = f_delta[i]
        out[DIAGNOSTICS + 7 + i] = omega_delta[i]
        out[DIAGNOSTICS + 10 + i] = omega_d[i]
        out[DIAGNOSTICS + 13 + i] = nu[i]
        out[DIAGNOSTICS + 16 + i] = omega_dd[i]
