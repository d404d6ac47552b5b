"""The flying humanoid's compiled kernels: the model's algebra after the Drake calls
(``model_terms``, ``jet_terms``), the momentum controller's tick (``flight_tick``:
``law.FlightLaw.terms`` + ``qp``; QP (23)'s exact short-cut is the caller's) and the torque loop
(``torque_loop_kernel``: ``law.torque_loop``). Tests check each against its readable
form to 1e-10.

Layouts (``core.kernels.KernelLayout``; dimensions ``nv`` velocities, ``k`` jets, ``n``
controlled joints):

- ``QUANTITIES``: the model's quantities at one state (``FlyingHumanoidModel.compute``
  fills M and b from Drake, ``model_terms`` the rest).
- ``JETS``: the model's constants for ``model_terms``.
- ``FLIGHT``: the controller's constants (``MomentumFlightController``, packed once).
- ``DIAGNOSTICS``: h, h_d, h~, xi, I end to end (the controller's state group).
- ``FLIGHT_WORKSPACE``: what a tick writes: u = (u1, u2), the diagnostics, QP (23)'s H,
  c, lo, hi and the active-set hint of the short-cut.
- ``TORQUE_LOOP``: the torque loop's constants.
"""

import numpy as np

from drake_flight.core.kernels import (
    KernelLayout,
    cholesky,
    cholesky_solve_many,
    cross,
    kernel,
    matmul,
    matvec,
    put,
    put_block,
    rotation_matrix,
    skew,
)

QUANTITIES = KernelLayout(
    "FlightModelQuantities",
    (
        ("mass", ()),
        ("com", (3,)),
        ("J_h", (6, "nv")),
        ("A", (6, "k")),
        ("Lambda", (6, "nv")),
        ("M", ("nv", "nv")),
        ("b", ("nv",)),
        ("f", ("nv",)),
        ("locked_inertia", (3, 3)),
        ("R_B", (3, 3)),
        ("thrust_axes", ("k", 3)),
        ("thrust_points", ("k", 3)),
    ),
)

JETS = KernelLayout("FlightModelJets", (("mass", ()), ("axes_in_frame", ("k", 3))))

FLIGHT = KernelLayout(
    "FlightConstants",
    (
        ("factor", ()),
        ("form", (), int),
        ("gravity", ()),
        ("K_P", (6, 6)),
        ("K_D", (6, 6)),
        ("K_tilde", (6, 6)),
        ("posture_gains", ("n",)),
        ("s_r", ("n",)),
        ("Q", ("u", "u")),
        ("lambda_m", ()),
        ("lambda_p", ()),
        ("T_lo", ("k",)),
        ("max_thrust_rate", ()),
        ("max_joint_velocity", ()),
        ("s_lo", ("n",)),
        ("s_hi", ("n",)),
        ("horizon_s", ()),
        ("period_s", ()),
        ("nq", (), int),
        ("joint_q", ("n",), int),
        ("joint_v", ("n",), int),
    ),
)

DIAGNOSTICS = KernelLayout(
    "FlightDiagnostics",
    (
        ("momentum", (6,)),
        ("momentum_reference", (6,)),
        ("momentum_error", (6,)),
        ("xi", (6,)),
        ("integral_term", (6,)),
    ),
)

FLIGHT_WORKSPACE = KernelLayout(
    "FlightWorkspace",
    (
        ("u", ("u",)),
        ("diagnostics", (DIAGNOSTICS.size(),)),
        ("H", ("u", "u")),
        ("c", ("u",)),
        ("lo", ("u",)),
        ("hi", ("u",)),
        ("hint", ("u",), np.int8),
    ),
)

TORQUE_LOOP = KernelLayout(
    "TorqueLoopConstants", (("factor", ()), ("k_p", ()), ("k_i", ()), ("joint_v", ("n",), int))
)

_at = DIAGNOSTICS.slices()
H, H_D, H_TILDE, XI, I_TERM = (_at[name].start for name in DIAGNOSTICS.names)


@kernel
def jet_terms(jacobians, rotations, axes_in_frame, points, T, com, J_h_linear, mass):
    """(axes (k, 3), A (6 x k), Lambda (6 x nv), f (nv)) of the jets: per jet i with
    world axis a_i = R_i axis_i, origin o_i, Jacobian J_i = [J_w; J_v] (Drake v),
    r_i = o_i - c and J_c = J_h^l / m: A's column (a_i, r_i x a_i) (7), f += T_i a_i^T J_v
    (the jets' generalized force), Lambda -= T_i (S(a_i) J_w, S(a_i)(J_v - J_c) +
    S(r_i) S(a_i) J_w) (the derivative of A T along v, tested against central
    differences)."""
    k, nv = len(T), jacobians.shape[2]
    axes, A = np.zeros((k, 3)), np.zeros((6, k))
    Lambda, f = np.zeros((6, nv)), np.zeros(nv)
    for i in range(k):  # column by column: small products in loops, no BLAS calls
        R, e = rotations[i], axes_in_frame[i]
        a = (
            R[0, 0] * e[0] + R[0, 1] * e[1] + R[0, 2] * e[2],
            R[1, 0] * e[0] + R[1, 1] * e[1] + R[1, 2] * e[2],
            R[2, 0] * e[0] + R[2, 1] * e[1] + R[2, 2] * e[2],
        )
        r = (points[i, 0] - com[0], points[i, 1] - com[1], points[i, 2] - com[2])
        r_x_a = cross(r, a)
        for j in range(3):
            axes[i, j] = a[j]
            A[j, i] = a[j]
            A[3 + j, i] = r_x_a[j]
        a0, a1, a2, r0, r1, r2, Ti = a[0], a[1], a[2], r[0], r[1], r[2], T[i]
        for c in range(nv):  # scalars only: no allocation per column
            w0, w1, w2 = jacobians[i, 0, c], jacobians[i, 1, c], jacobians[i, 2, c]
            v0, v1, v2 = jacobians[i, 3, c], jacobians[i, 4, c], jacobians[i, 5, c]
            u0, u1, u2 = (
                v0 - J_h_linear[0, c] / mass,
                v1 - J_h_linear[1, c] / mass,
                v2 - J_h_linear[2, c] / mass,
            )  # J_v - J_c
            f[c] += Ti * (a0 * v0 + a1 * v1 + a2 * v2)
            s0, s1, s2 = a1 * w2 - a2 * w1, a2 * w0 - a0 * w2, a0 * w1 - a1 * w0  # a x w
            Lambda[0, c] -= Ti * s0
            Lambda[1, c] -= Ti * s1
            Lambda[2, c] -= Ti * s2
            Lambda[3, c] -= Ti * ((a1 * u2 - a2 * u1) + (r1 * s2 - r2 * s1))
            Lambda[4, c] -= Ti * ((a2 * u0 - a0 * u2) + (r2 * s0 - r0 * s2))
            Lambda[5, c] -= Ti * ((a0 * u1 - a1 * u0) + (r0 * s1 - r1 * s0))
    return axes, A, Lambda, f


@kernel
def model_terms(quantities, x, jacobians, poses, jets, T):
    """Fills ``QUANTITIES`` (``quantities``; M and b already from Drake) at plant state
    ``x`` with thrusts T, from each jet's Jacobian [J_w; J_v] (6 x nv) and pose [R | o]
    (3 x 4) in world (``jets``: the ``JETS`` constants).

    The CoM from M's base block (``humanoid.centroidal.com_from_mass_matrix``); J_h: the
    base rows of M v are the spatial momentum about the base origin (angular, linear),
    shifted to the CoM gives h = J_h v (``centroidal_momentum_matrix``, tested against
    Drake's spatial momentum); the locked inertia (20)-(21) is the angular momentum of
    the rigid motion (omega, v_Bo = omega x (p_B - c)); the jets' terms are
    ``jet_terms``."""
    q, constants = quantities[0], jets[0]
    M, mass = q.M, constants.mass
    p_B = x[4:7].copy()  # the base pose is in the state, the CoM follows from M
    com = p_B.copy()
    com[0] += M[2, 4] / mass
    com[1] += M[0, 5] / mass
    com[2] += M[1, 3] / mass
    S_r = skew(p_B - com)
    J_h = q.J_h
    put_block(J_h, 0, 0, M[3:6])
    put_block(J_h, 3, 0, M[0:3] + matmul(S_r, M[3:6]))
    locked = J_h[3:6, 0:3] - matmul(J_h[3:6, 3:6], S_r)
    put_block(q.locked_inertia, 0, 0, 0.5 * (locked + locked.T))
    k = len(T)
    rotations, points = np.empty((k, 3, 3)), np.empty((k, 3))
    for i in range(k):
        for r in range(3):
            points[i, r] = poses[i, r, 3]
            for col in range(3):
                rotations[i, r, col] = poses[i, r, col]
    axes, A, Lambda, f = jet_terms(
        jacobians,
        rotations,
        constants.axes_in_frame,
        points,
        T,
        com,
        np.ascontiguousarray(J_h[0:3]),
        mass,
    )
    q.mass = mass
    put(q.com, 0, com)
    put_block(q.A, 0, 0, A)
    put_block(q.Lambda, 0, 0, Lambda)
    put(q.f, 0, f)
    put_block(q.R_B, 0, 0, rotation_matrix(x[0:4]))
    put_block(q.thrust_axes, 0, 0, axes)
    put_block(q.thrust_points, 0, 0, points)


@kernel
def flight_tick(flight, quantities, x, T, T_hi, ref, q_Rd, integral, workspace):
    """One tick of the momentum controller (``FLIGHT`` constants ``flight``, the model's
    ``QUANTITIES``) at plant state ``x`` with thrusts T, upper thrust limits ``T_hi`` (k,
    N: a known fault lowers them), the CoM reference (12), R_d (quaternion) and the
    integral of h~: fills ``FLIGHT_WORKSPACE``'s diagnostics and QP (23)'s H, c, lo, hi
    (the caller then tries ``core.osqp.exact_box_qp_solution`` from the hint, else
    OSQP: called from Python, neither kernel compiles the other into itself)."""
    c, q, ws = flight[0], quantities[0], workspace[0]
    k, n = len(T), len(c.joint_v)
    v = x[c.nq :]
    s = np.empty(n)
    for j in range(n):
        s[j] = x[c.joint_q[j]]
    m = c.factor * q.mass
    J = c.factor * q.J_h
    h = matvec(J, v)
    h_d, h_d_dot, h_d_ddot = np.zeros(6), np.zeros(6), np.zeros(6)
    put(h_d, 0, m * ref[3:6])
    put(h_d_dot, 0, m * ref[6:9])
    put(h_d_ddot, 0, m * ref[9:12])
    h_tilde = h - h_d  # (6)
    I = integral.copy()
    if c.form != 1:  # (18), (21)
        put(I, 0, m * (q.com - ref[0:3]))
    if c.form != 0:  # (20), (21): (skew(R_d^T R_B))^vee
        E = matmul(rotation_matrix(q_Rd).T, q.R_B)
        vee = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]]) * 0.5
        put(I, 3, c.factor * matvec(q.locked_inertia, vee))
    AT = matvec(q.A, T)
    weight = np.zeros(6)
    weight[2] = m * c.gravity
    h_tilde_dot = AT - weight - h_d_dot  # (7a)
    K_P_I = matvec(c.K_P, I)
    xi = AT - weight - h_d_dot + matvec(c.K_D, h_tilde) + K_P_I  # (10)
    J_b = np.ascontiguousarray(J[:, 0:6])
    delta = (
        matvec(q.Lambda[:, 0:6] + matmul(c.K_tilde, J_b), v[0:6])
        + h_tilde_dot
        + matvec(c.K_D, h_tilde_dot)
        + K_P_I
        - h_d_ddot
        - matvec(c.K_tilde, h_d)
    )  # (14a)
    G = np.empty((6, k + n))  # [A, B], B of (14b)
    put_block(G, 0, 0, q.A)
    J_s = np.empty((6, n))
    for col in range(n):
        for r in range(6):
            J_s[r, col] = J[r, c.joint_v[col]]
    B = matmul(c.K_tilde, J_s)
    for col in range(n):
        for r in range(6):
            G[r, k + col] = q.Lambda[r, c.joint_v[col]] + B[r, col]
    p = -c.posture_gains * (s - c.s_r)  # (22)
    # QP (23): min lambda_m |G u + delta|^2 + u^T Q u - 2 lambda_p p^T u2 over the box
    put_block(ws.H, 0, 0, 2.0 * (c.lambda_m * matmul(G.T, G) + c.Q))
    put(ws.c, 0, 2.0 * c.lambda_m * matvec(G.T, delta))
    for j in range(n):
        ws.c[k + j] -= 2.0 * c.lambda_p * p[j]
    for i in range(k):
        ws.lo[i] = max(-c.max_thrust_rate, (c.T_lo[i] - T[i]) / c.period_s)
        ws.hi[i] = min(c.max_thrust_rate, (T_hi[i] - T[i]) / c.period_s)
    for j in range(n):  # keep clear of the joint limits
        ws.lo[k + j] = max(-c.max_joint_velocity, min((c.s_lo[j] - s[j]) / c.horizon_s, 0.0))
        ws.hi[k + j] = min(c.max_joint_velocity, max((c.s_hi[j] - s[j]) / c.horizon_s, 0.0))
    for i in range(k + n):
        ws.hi[i] = max(ws.hi[i], ws.lo[i])
    d = ws.diagnostics
    for i in range(6):
        d[H + i], d[H_D + i], d[H_TILDE + i] = h[i], h_d[i], h_tilde[i]
        d[XI + i], d[I_TERM + i] = xi[i], I[i]


@kernel
def torque_loop_kernel(loop, M, b, f, v, u2, integral):
    """``law.torque_loop`` compiled (``TORQUE_LOOP`` constants ``loop``): (tau,
    u2 - s_dot) from the Drake-order M, b = C v + G, the jets' generalized force f and the
    plant velocity v."""
    c = loop[0]
    jv, factor = c.joint_v, c.factor
    n = len(jv)
    I_bb = factor * np.ascontiguousarray(M[0:6, 0:6])
    F_bs = np.empty((6, n))
    H_ss = np.empty((n, n))
    for col in range(n):
        for r in range(6):
            F_bs[r, col] = factor * M[r, jv[col]]
        for r in range(n):
            H_ss[r, col] = factor * M[jv[r], jv[col]]
    # the base's (locked) spatial inertia is positive definite: F^T I^-1 by Cholesky
    F_I = cholesky_solve_many(cholesky(I_bb), F_bs).T.copy()
    M_bar = H_ss - matmul(F_I, F_bs)  # (24b)
    b_j, f_j, v_j = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        b_j[i], f_j[i], v_j[i] = factor * b[jv[i]], f[jv[i]], v[jv[i]]
    b_bar = b_j - f_j + matvec(F_I, f[0:6] - factor * b[0:6])
    error = u2 - v_j
    return b_bar + matvec(M_bar, c.k_p * error + c.k_i * integral), error
