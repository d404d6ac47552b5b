"""The balancer's law (``balancing.law.BalancingLaw``) as compiled kernels.

``tick_terms`` takes what the plant gives (``BalancingModel.plant_terms``) and does the
rest of a tick in compiled code, in two kernels (a first run compiles them side by side):
``momentum_terms`` the CoM and base origin from M and x, Lemma 1 (T, T^-1, M_bar), h_bar's
joint rows, the centroidal momentum, (11a), J_bar and Lambda;
``torque_map`` Lambda's pseudo-inverse, N_Lambda, the postural torque (15c)/(23) and
tau*(f) = a + T_f f. On one foot the balancer adds (13) in numpy; on two feet
``contact_qp`` poses QP (16) and ``core.osqp.compiled_exact_qp_solution`` tries its exact
optimum. Each is called from Python, none from another (a kernel that calls another
compiles that one into itself again). Tests check them against the readable law to 1e-10
on random states.

Layouts (``core.kernels.KernelLayout``; dimensions ``nq``, ``nv``, ``n`` joints, ``c``
constraint rows of QP (16b)):

- ``PLANT_TERMS``: the Drake evaluations of one tick (Drake's order: v = [w_B, v_B,
  joints], spatial vectors [angular; linear]).
- ``LAW``: one law's constants (the model's indices, the gains as diagonals, q_j^d,
  M_j(q_j^d), J_G^omega(q_j^d), the codes of ``law.VARIANTS``, ``CLASSICAL_POSTURES``,
  ``STABLE_POSTURES``, ``PSEUDO_INVERSES``; the Moore-Penrose regularisation), packed
  once per law.
- ``CONTACT``: the contact QP's constants (the regularisation, the feet's sole-frame
  rows and bounds).
- ``WELDED_CHAIN``: the joints from the base to a body welded to the world, for
  ``floating_state_of_welded`` (the rigid setups' floating-base state, ``k`` joints).
"""

import numpy as np

from drake_flight.balancing.law import AUTHORS_IMPEDANCE_REGULARISATION, AUTHORS_PINV_TOLERANCE
from drake_flight.core.kernels import (
    KernelLayout,
    cholesky,
    cholesky_solve_many,
    kernel,
    matmul,
    matvec,
    put,
    put_block,
    quaternion_of_rotation,
    skew,
)

#: The most feet a tick stands on (the paper's two).
MAX_FEET = 2

PLANT_TERMS = KernelLayout(
    "BalancerPlantTerms",
    (
        ("x", ("x",)),  # the plant state (nq + nv)
        ("M", ("nv", "nv")),  # the mass matrix at x
        ("h", ("nv",)),  # C v + G
        # the contact feet's spatial Jacobians, stacked ([w; v] per foot), their bias
        # spatial accelerations and [R | p] of each sole in world: room for MAX_FEET (one
        # compiled tick for one foot and two), the first n_feet used
        ("J", (6 * MAX_FEET, "nv")),
        ("J_dot_v", (6 * MAX_FEET,)),
        ("sole_poses", (MAX_FEET, 3, 4)),
        ("n_feet", (), int),
    ),
)

LAW = KernelLayout(
    "BalancerLaw",
    (
        ("nq", (), int),
        ("joint_q", ("n",), int),
        ("joint_v", ("n",), int),
        ("order", ("nv",), int),  # nu = v[order] (core.state.paper_order)
        ("mass", ()),
        ("gravity", ()),
        ("k_p", (6,)),
        ("k_i", (6,)),
        ("posture_kp", ("n",)),
        ("posture_kd", ("n",)),
        ("q_d", ("n",)),
        ("M_j_d", ("n", "n")),
        ("J_G_omega_d", (3, "n")),
        ("law", (), int),
        ("posture", (), int),
        ("stable_posture", (), int),
        ("inverse", (), int),
        ("damping", ()),
    ),
)

CONTACT = KernelLayout(
    "BalancerContact", (("regularisation", ()), ("sole_rows", ("c", 6)), ("sole_bounds", ("c",)))
)

#: The joint chain from the base to a body welded to the world (``support.WeldedSoleState``):
#: per joint (``k`` of them, base first) its position index in the welded plant's state
#: (-1: a weld), the axis in its parent-side frame F, the poses [R | p] of F in the parent
#: body and of the child body in the child-side frame M; the welded body's pose in world.
WELDED_CHAIN = KernelLayout(
    "BalancerWeldedChain",
    (
        ("welded_q", ("n",), int),  # each robot joint's position index in the welded plant
        ("welded_v", ("n",), int),
        ("model_q", ("n",), int),  # ... and in the floating model's
        ("model_v", ("n",), int),
        ("model_nq", (), int),
        ("joint", ("k",), int),
        ("joint_v", ("k",), int),
        ("axis", ("k", 3)),
        ("X_PF", ("k", 3, 4)),
        ("X_MC", ("k", 3, 4)),
        ("X_W_welded", (3, 4)),
    ),
)


@kernel
def _rigid_step(R, p, X):
    """(R X_R, R X_p + p): the pose [R | p] followed by the 3 x 4 pose X, by plain loops
    (3 x 3 products through BLAS cost more than they compute)."""
    R2, p2 = np.empty((3, 3)), np.empty(3)
    for i in range(3):
        for j in range(3):
            R2[i, j] = R[i, 0] * X[0, j] + R[i, 1] * X[1, j] + R[i, 2] * X[2, j]
        p2[i] = R[i, 0] * X[0, 3] + R[i, 1] * X[1, 3] + R[i, 2] * X[2, 3] + p[i]
    return R2, p2


@kernel
def floating_state_of_welded(x_welded, chain):
    """The floating model's state (base pose and twist, joints) of a robot whose sole is
    welded to the world, from the welded plant's state ``x_welded`` and the
    ``WELDED_CHAIN`` group: the base pose by the chain's forward kinematics from the
    base to the welded body S, the base twist from S's zero twist."""
    c = chain[0]
    nw, n, k = len(x_welded) // 2, len(c.welded_q), len(c.joint)
    R, p = np.eye(3), np.zeros(3)  # the current body in the base frame B
    axes, points = np.zeros((k, 3)), np.zeros((k, 3))  # each joint's axis and origin in B
    rates = np.zeros(k)
    X = np.zeros((3, 4))  # a joint's rotation about its axis
    for i in range(k):
        R, p = _rigid_step(R, p, c.X_PF[i])
        if c.joint[i] >= 0:  # a revolute joint: M is F rotated by q about the axis
            a, angle = c.axis[i], x_welded[c.joint[i]]
            for r in range(3):
                axes[i, r] = R[r, 0] * a[0] + R[r, 1] * a[1] + R[r, 2] * a[2]
                points[i, r] = p[r]
            rates[i] = x_welded[nw + c.joint_v[i]]
            sn, cs = np.sin(angle), np.cos(angle)
            for r in range(3):  # Rodrigues: cos 1 + sin S(a) + (1 - cos) a a^T
                for col in range(3):
                    X[r, col] = (1.0 - cs) * a[r] * a[col] + (cs if r == col else 0.0)
            X[0, 1] -= sn * a[2]
            X[0, 2] += sn * a[1]
            X[1, 0] += sn * a[2]
            X[1, 2] -= sn * a[0]
            X[2, 0] -= sn * a[1]
            X[2, 1] += sn * a[0]
            R, p = _rigid_step(R, p, X)
        R, p = _rigid_step(R, p, c.X_MC[i])
    R_BS, p_BS = R, p  # the welded body S in B
    R_WB, p_WB = np.empty((3, 3)), np.empty(3)
    for i in range(3):  # X_WB = X_WS X_BS^-1
        for j in range(3):
            R_WB[i, j] = (
                c.X_W_welded[i, 0] * R_BS[j, 0]
                + c.X_W_welded[i, 1] * R_BS[j, 1]
                + c.X_W_welded[i, 2] * R_BS[j, 2]
            )
    for i in range(3):
        p_WB[i] = c.X_W_welded[i, 3] - (
            R_WB[i, 0] * p_BS[0] + R_WB[i, 1] * p_BS[1] + R_WB[i, 2] * p_BS[2]
        )
    w_BS, v_BS = np.zeros(3), np.zeros(3)  # S's twist in B (at its origin)
    for i in range(k):
        a, r = axes[i], p_BS - points[i]
        w_BS += rates[i] * a
        v_BS[0] += rates[i] * (a[1] * r[2] - a[2] * r[1])
        v_BS[1] += rates[i] * (a[2] * r[0] - a[0] * r[2])
        v_BS[2] += rates[i] * (a[0] * r[1] - a[1] * r[0])
    w_WB, v_WB = np.empty(3), np.empty(3)  # S still: w_WB + w_BS = 0, v_WS = 0
    for i in range(3):
        w_WB[i] = -(R_WB[i, 0] * w_BS[0] + R_WB[i, 1] * w_BS[1] + R_WB[i, 2] * w_BS[2])
        v_WB[i] = -(R_WB[i, 0] * v_BS[0] + R_WB[i, 1] * v_BS[1] + R_WB[i, 2] * v_BS[2])
    d = p_WB - c.X_W_welded[:, 3]  # v_WB -= w_WB x (p_WS - p_WB)
    v_WB[0] += w_WB[1] * d[2] - w_WB[2] * d[1]
    v_WB[1] += w_WB[2] * d[0] - w_WB[0] * d[2]
    v_WB[2] += w_WB[0] * d[1] - w_WB[1] * d[0]
    nq = c.model_nq
    x = np.zeros(nq + 6 + n)
    put(x, 0, quaternion_of_rotation(R_WB))
    put(x, 4, p_WB)
    put(x, nq, w_WB)
    put(x, nq + 3, v_WB)
    for i in range(n):
        x[c.model_q[i]] = x_welded[c.welded_q[i]]
        x[nq + c.model_v[i]] = x_welded[nw + c.welded_v[i]]
    return x


@kernel
def _in_paper_order(M, order):
    """M[order][:, order] (a Drake-order mass matrix in the paper's order)."""
    n = len(order)
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            out[i, j] = M[order[i], order[j]]
    return out


@kernel
def _com(M, p_B, mass):
    """``humanoid.centroidal.com_from_mass_matrix``: p_B + vee(M[0:3, 3:6]) / mass."""
    c = p_B.copy()
    c[0] += M[2, 4] / mass
    c[1] += M[0, 5] / mass
    c[2] += M[1, 3] / mass
    return c


@kernel
def momentum_terms(plant, law, ref, integral_omega):
    """The first half of a tick (``tick_terms``) from the ``PLANT_TERMS`` and ``LAW``
    groups, the CoM reference (9) and the classical law's integral of H~^omega (3):
    (H_tilde, b_eq, A_eq, com) and what ``torque_map`` takes (Lambda, M_j, J M^-1 [h,
    J^T], J_bar_j, h_bar_j, q_j - q_j^d, q_dot_j, J_dot nu)."""
    p, c = plant[0], law[0]
    nq, joint_q, joint_v, order, mass = c.nq, c.joint_q, c.joint_v, c.order, c.mass
    x = p.x
    nv = len(x) - nq
    v = x[nq:]
    q_j, q_j_dot = np.empty(len(joint_q)), np.empty(len(joint_q))
    for i in range(len(joint_q)):
        q_j[i], q_j_dot[i] = x[joint_q[i]], v[joint_v[i]]
    p_B = x[4:7].copy()
    com = _com(p.M, p_B, mass)
    M = _in_paper_order(p.M, order)
    nu, h = np.empty(nv), np.empty(nv)
    for i in range(nv):
        nu[i], h[i] = v[order[i]], p.h[order[i]]
    k = 6 * p.n_feet
    J, J_dot_nu = np.empty((k, nv)), np.empty(k)
    for row in range(k):  # spatial [w; v] rows to the paper's (v; w), columns to nu
        source = row - row % 6 + (row % 6 + 3) % 6
        J_dot_nu[row] = p.J_dot_v[source]
        for col in range(nv):
            J[row, col] = p.J[source, order[col]]
    # Lemma 1 (block_diagonalize), by blocks: T = [[X, X A], [0, 1]],
    # T^-1 = [[X^-1, -A], [0, 1]], A = M_b^-1 M_bj
    S = skew(com - p_B)
    M_b = np.ascontiguousarray(M[0:6, 0:6])
    L_b = cholesky(M_b)
    A = cholesky_solve_many(L_b, np.ascontiguousarray(M[0:6, 6:]))
    M_j = M[6:, 6:] - matmul(M[6:, 0:6], A)
    M_j = 0.5 * (M_j + M_j.T)
    # h_bar's joint rows: T^-T h's. (h_bar = T^-T h - M_bar T_dot nu, and M_bar is
    # block diagonal while T_dot nu has no joint rows: T_dot nu leaves them alone.)
    h_bar_j = h[6:] - matvec(A.T, h[0:6])
    H = matvec(M[0:6], nu)  # spatial momentum about the base origin, shifted to the CoM
    put(H, 3, matvec(S, H[0:3]), -1.0)
    # (11a)
    H_tilde = H.copy()
    put(H_tilde, 0, mass * ref[3:6], -1.0)
    e_q = q_j - c.q_d
    I = np.zeros(6)
    put(I, 0, mass * (com - ref[0:3]))
    if c.law == 1:
        put(I, 3, matvec(c.J_G_omega_d, e_q))
    else:
        put(I, 3, integral_omega)
    H_star = -c.k_p * H_tilde - c.k_i * I  # k_i: the law's, (12) for the classical one
    put(H_star, 0, mass * ref[6:9], 1.0)
    # J_bar = J T^-1 by blocks, Lambda, its pseudo-inverse; N_Lambda = 1 - Lam^+ Lam is
    # applied as v - Lam^+ (Lam v), never formed
    J_b = np.ascontiguousarray(J[:, 0:6])
    J_bar_b = J_b.copy()
    put_block(J_bar_b, 0, 3, matmul(J_b[:, 0:3], S), 1.0)
    J_bar_j = J[:, 6:] - matmul(J_b, A)
    # One solve with M_j gives Lambda = J_bar_j M_j^-1, which also serves J M^-1 [h, J^T]:
    # M^-1 = T^-1 M_bar^-1 T^-T (Lemma 1, M_bar = blkdiag(M_bar_b, M_j)), so J M^-1 x =
    # J_bar_b M_bar_b^-1 y_b + Lambda y_j with y = T^-T x: y_b = X^-T x_b, y_j = x_j -
    # A^T x_b.
    x_rhs = np.empty((nv, 1 + k))
    for i in range(nv):
        x_rhs[i, 0] = h[i]
    put_block(x_rhs, 0, 1, J.T)
    y_b = x_rhs[0:6].copy()
    put_block(y_b, 3, 0, matmul(S.T, x_rhs[0:3]), 1.0)
    y_j = x_rhs[6:] - matmul(A.T, x_rhs[0:6])
    Lam = np.ascontiguousarray(cholesky_solve_many(cholesky(M_j), J_bar_j.T).T)
    X_inv = np.eye(6)
    put_block(X_inv, 0, 3, S)
    M_bar_b = matmul(matmul(X_inv.T, M_b), X_inv)
    J_M_inv = matmul(J_bar_b, cholesky_solve_many(cholesky(M_bar_b), y_b)) + matmul(Lam, y_j)
    b_eq = H_star.copy()
    b_eq[2] += mass * c.gravity
    return (
        H_tilde,
        b_eq,
        np.ascontiguousarray(J_bar_b.T),
        com,
        Lam,
        M_j,
        J_M_inv,
        J_bar_j,
        h_bar_j,
        e_q,
        q_j_dot,
        J_dot_nu,
    )


@kernel
def torque_map(law, Lam, M_j, J_M_inv, J_bar_j, h_bar_j, e_q, q_j_dot, J_dot_nu):
    """The second half of a tick (``tick_terms``): Lambda^+ of (14), the postural torque
    (15c) / (23) and tau*(f) = a + T_f f, as (a, T_f), from ``momentum_terms``'
    results."""
    c = law[0]
    k = Lam.shape[0]
    if c.inverse == 0:  # Moore-Penrose, damped
        L = cholesky(matmul(Lam, Lam.T) + c.damping * np.eye(k))
        Lam_pinv = cholesky_solve_many(L, Lam).T.copy()
    else:
        W_Lam_t = matmul(M_j, Lam.T)
        if c.inverse == 2:
            W_Lam_t = matmul(M_j, W_Lam_t)
        L = cholesky(matmul(Lam, W_Lam_t))  # (Lam W Lam^T symmetric positive definite)
        Lam_pinv = cholesky_solve_many(L, np.ascontiguousarray(W_Lam_t.T)).T.copy()
    # postural torque (15c) / (23)
    if c.law == 1 and c.stable_posture == 0:  # (23)
        u_p = matvec(M_j, e_q)
        u_d = matvec(M_j, q_j_dot)
        postural = c.posture_kp * (u_p - matvec(Lam_pinv, matvec(Lam, u_p))) + c.posture_kd * (
            u_d - matvec(Lam_pinv, matvec(Lam, u_d))
        )
    elif c.law == 1:  # the authors': (diag(k) pinv(N M_j) + reg) N M_j, pinv's row space
        NM = M_j - matmul(Lam_pinv, matmul(Lam, M_j))
        _, sigma, Vt = np.linalg.svd(NM)
        V_r = np.ascontiguousarray(Vt[sigma > AUTHORS_PINV_TOLERANCE].T)
        postural = (
            c.posture_kp * matvec(V_r, matvec(V_r.T, e_q))
            + AUTHORS_IMPEDANCE_REGULARISATION * matvec(NM, e_q)
            + c.posture_kd * matvec(V_r, matvec(V_r.T, q_j_dot))
        )
    elif c.posture == 1:
        postural = c.posture_kp * matvec(c.M_j_d, e_q) + c.posture_kd * matvec(c.M_j_d, q_j_dot)
    else:
        postural = c.posture_kp * e_q + c.posture_kd * q_j_dot
    # tau*(f) = a + T_f f
    y = h_bar_j - postural
    a = matvec(Lam_pinv, J_M_inv[:, 0] - J_dot_nu) + y - matvec(Lam_pinv, matvec(Lam, y))
    J_bar_j_t = np.ascontiguousarray(J_bar_j.T)
    T_f = -matmul(Lam_pinv, J_M_inv[:, 1:]) - (J_bar_j_t - matmul(Lam_pinv, matmul(Lam, J_bar_j_t)))
    return a, T_f


def tick_terms(plant, law, ref, integral_omega):
    """(a, T_f, H_tilde, b_eq, A_eq, com) of a tick: tau*(f) = a + T_f f, the momentum
    error, (16c)'s A_eq f = b_eq (on one foot (13) solves it) and the CoM, from the
    ``PLANT_TERMS`` and ``LAW`` groups, the CoM reference (9) and the classical law's
    integral of H~^omega (3): ``momentum_terms`` then ``torque_map`` (two kernels, so that
    a first run compiles them side by side)."""
    H_tilde, b_eq, A_eq, com, *rest = momentum_terms(plant, law, ref, integral_omega)
    a, T_f = torque_map(law, *rest)
    return a, T_f, H_tilde, b_eq, A_eq, com


@kernel
def contact_qp(plant, contact, a, T_f):
    """QP (16)'s cost and inequalities from a tick's ``tick_terms``: (H, g, C) of min
    1/2 f^T H f + g^T f s.t. (A_eq f = b_eq, ``tick_terms``'), C f <= d, the cost
    |a + T_f f|^2 + regularisation |f|^2; C is (16b) in world axes (``CONTACT``'s
    sole-frame rows rotated by ``PLANT_TERMS``' sole poses; d is their bounds)."""
    sole_rows, sole_poses = contact[0].sole_rows, plant[0].sole_poses
    k = T_f.shape[1]
    Hqp = 2.0 * (matmul(T_f.T, T_f) + contact[0].regularisation * np.eye(k))
    gqp = 2.0 * matvec(T_f.T, a)
    n_feet = k // 6
    per_foot = sole_rows.shape[0] // n_feet
    C = np.zeros((sole_rows.shape[0], k))
    for foot in range(n_feet):  # each foot's sole-frame rows, force and torque rotated
        R_t = np.ascontiguousarray(sole_poses[foot, :, 0:3].T)
        rows = np.ascontiguousarray(sole_rows[foot * per_foot : (foot + 1) * per_foot])
        put_block(C, foot * per_foot, 6 * foot, matmul(rows[:, 0:3], R_t))
        put_block(C, foot * per_foot, 6 * foot + 3, matmul(rows[:, 3:6], R_t))
    return Hqp, gqp, C
