"""Momentum-based balancing of Nava, Romano, Nori, Pucci 2016 as readable numpy (no
Drake): the classical law (11)-(15) with K_i as (12), and the stable variant of Lemma 2
((22) and the postural gains (23)). ``balancing.kernels`` is the same maths compiled
(tests check the two agree to 1e-10).

One foot (Assumption 1), closed form: f = J_b^-T (H_dot* + m g e3) (13) and
tau = Lambda^+ (J M^-1 (h - J^T f) - J_dot nu) + N_Lambda tau_0 (14)-(15), with Lambda =
J_bar_j M_bar_j^-1 (Lemma 1 coordinates; Lambda and the first term are the same in the
original coordinates, where they are evaluated) and
tau_0 = h_bar_j - J_bar_j^T f - K_p^j (q_j - q_j^d) - K_d^j q_dot_j (15c).

Integral terms: I^L = m (x_c - x_c^d) for both (the integral of H~^L with a matching
initial value); I^omega: classical integrates H~^omega but K_i^omega = 0 (12); stable
uses (22), whose integral is J_bar_G^omega(q_j^d) (q_j - q_j^d) (24)-(25).

Lambda^+ (``pseudo_inverse``): the paper's is Moore-Penrose (least |tau|), regularised as
the authors' code does (``pinvDamped``: Lambda^T (Lambda Lambda^T + rho 1)^-1, rho =
``pseudo_inverse_damping``, 0.01 in their code). Under the stable law's gains (23),
K_p^j = K_bar_p N_Lambda M_j, the linearised steady state under a slow CoM reference
obeys N_Lambda K_bar_p N_Lambda M_j dq = 0, which for any positive definite K_bar_p
(N_Lambda symmetric) means N_Lambda M_j dq = 0: the joint motion that follows the CoM
lies in range(M_j^-2 J_j^T), whatever the postural gains. With the light links of an
iCub model without drive inertia (ankle and shoulder-yaw inertias near 1e-3 kg m^2)
that is radians. A weighted inverse W Lambda^T (Lambda W Lambda^T)^-1 moves that subspace
to range(M_j^-1 W M_j^-1 J_j^T); ``least_acceleration`` (W = M_j^2, i.e. Lambda^+ =
M_j J_bar_j^T (J_bar_j J_bar_j^T)^-1: the torques whose joint accelerations have least
norm) makes it range(J_j^T), the least joint motion that moves the CoM and holds (22)'s
angular integral. ``inertia_weighted`` (W = M_j) sits between. The equilibrium,
(13)-(15)'s wrench and the constraint are unchanged.

Two feet: the torques (17)-(18) are affine in the contact wrenches, tau*(f) = a + T_f f
(the same expression with the stacked Jacobian); the QP (16) minimises |tau*(f)|^2 (plus
a small regularisation of f) subject to (16c) sum_k J_bar_b,k^T f_k = H_dot* + m g e3 and,
per foot in its sole frame, a minimum normal force, the friction pyramid inscribed in the
cone of coefficient mu, the centre-of-pressure rectangle of the sole (scaled by
``center_of_pressure_fraction``) and a torsional limit (``sole_rows``).
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from drake_flight.core.constants import E3_WRENCH, GRAVITY
from drake_flight.core.linalg import solve_spd
from drake_flight.core.quaternion import skew
from drake_flight.humanoid.robot import per_joint

#: Forms of Lambda^+ (``pseudo_inverse``), the kernel's codes in this order.
PSEUDO_INVERSES = ("moore_penrose", "inertia_weighted", "least_acceleration")
#: Forms of the classical law's postural gains K_p^j, K_d^j of (15c), codes in order.
CLASSICAL_POSTURES = ("plain", "inertia_scaled")
#: Forms of the stable law's postural gains, codes in order: "paper" is (23); "authors"
#: is the authors' balancing code's (``balancingController.m``).
STABLE_POSTURES = ("paper", "authors")
#: The authors' regularisations of their postural form: pinv's tolerance on N_Lambda M_j's
#: singular values and the identity added to the impedances (``gains.m``: reg.pinvTol,
#: reg.impedances).
AUTHORS_PINV_TOLERANCE, AUTHORS_IMPEDANCE_REGULARISATION = 1e-5, 0.1
#: The laws, codes in order.
VARIANTS = ("classical", "stable")
#: The wrench on one foot: "closed_form" is the paper's (13); "qp" the authors' code's
#: (``balancingController.m``): min |J_bar_b^T f - b_eq|^2 + reg |f|^2 under the sole's
#: limits (16b), the centre-of-pressure box among them.
ONE_FOOT_WRENCHES = ("closed_form", "qp")
#: What a failed contact QP gives for its tick: "keep_last" (the previous tick's
#: wrenches) or "unconstrained" (its minimiser without the inequalities (16b), the
#: authors' fallback, ``QpBalancing.m``: -inv(H) g).
QP_FALLBACKS = ("keep_last", "unconstrained")


def pinv_with_tolerance(A: np.ndarray, tolerance: float) -> np.ndarray:
    """MATLAB's pinv(A, tol): the pseudo-inverse keeping singular values above ``tol``."""
    U, sigma, Vt = np.linalg.svd(A)
    kept = sigma > tolerance
    return (Vt[kept].T / sigma[kept]) @ U[:, kept].T


#: The defaults a balancer block and a balancing scenario share (one source): the postural
#: gains when neither the scenario nor the robot YAML gives them, Lambda^+'s form, the
#: controller's period (s).
DEFAULT_POSTURE_KP, DEFAULT_POSTURE_KD = [10.0], [6.3]
DEFAULT_PSEUDO_INVERSE = "moore_penrose"
DEFAULT_PERIOD_S = 0.005


@dataclass
class BalancingGains:
    """Gains of (11), (12), (15c), (23); diagonal entries.

    The postural gains ``posture_kp``/``posture_kd`` have one entry per controlled joint
    (the robot's joint-group order) or one for all; empty: the robot YAML's
    ``balancing_posture_kp``/``balancing_posture_kd``. Classical law (15c): with
    ``classical_posture: plain`` (the paper's) K_p^j = diag(posture_kp) (N m/rad) and
    K_d^j = diag(posture_kd) (N m s/rad); with ``inertia_scaled`` K_p^j =
    diag(posture_kp) M_j(q_j^d) (1/s^2, 1/s). Stable law, ``stable_posture: paper`` (23):
    K_p^j = K_bar_p N_Lambda M_j with K_bar_p = diag(posture_kp) (1/s^2), K_d^j likewise
    with diag(posture_kd) (1/s); ``authors`` (their balancing code): K_p^j = (diag(posture_kp)
    pinv(N_Lambda M_j, 1e-5) + 0.1 1) N_Lambda M_j (posture_kp in N m/rad), K_d^j =
    diag(posture_kd) pinv(N_Lambda M_j, 1e-5) N_Lambda M_j.
    """

    k_p: list[float] = field(default_factory=lambda: [10.0] * 6)  # K_p of (11a), 1/s
    k_i: list[float] = field(default_factory=lambda: [30.0] * 3 + [10.0] * 3)  # 1/s^2
    posture_kp: list[float] = field(default_factory=list)
    posture_kd: list[float] = field(default_factory=list)
    classical_posture: str = "plain"
    stable_posture: str = "paper"


@dataclass
class ContactLimits:
    """Per-foot wrench limits of the two-feet QP (16b)."""

    friction_coefficient: float = 0.5
    min_normal_force_N: float = 10.0
    torsional_friction_m: float = 0.01  # |tau_z| <= this * f_z
    # The CoP stays inside the sole rectangle scaled by this (1: the whole sole). A CoP on
    # the sole's edge leaves a compliant foot on the verge of tilting; 0.5 keeps a margin.
    center_of_pressure_fraction: float = 0.5
    # (half length, half width) of the CoP rectangle about the sole frame (m), replacing
    # the fraction when given (the authors': 0.07 x 0.03)
    center_of_pressure_box_m: list[float] = field(default_factory=list)
    regularisation: float = 1e-6  # weight of |f|^2 next to |tau|^2
    # a failed solve keeps the previous wrenches, at most this many ticks in a row; one
    # more stops the run (qp_failed). A push beyond the contact limits leaves (16)
    # infeasible for a while (100 N for 0.1 s on two feet: 291 ticks) and holding the
    # last wrenches recovers, hence 0.5 s at 1 kHz.
    max_qp_failure_ticks: int = 500
    # what a failed solve's tick uses (``QP_FALLBACKS``): the previous wrenches, or the
    # QP's minimiser without (16b) (the authors')
    qp_fallback: str = "keep_last"


def sole_rows(
    contact: ContactLimits, length_m: float, width_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(C, d): C w <= d for one foot's wrench w = (force, torque) in its sole frame: the
    minimum normal force, the friction pyramid inscribed in the cone mu (mu / sqrt 2),
    the CoP rectangle (``center_of_pressure_box_m``, else the sole scaled by
    ``center_of_pressure_fraction``) and the torsional limit."""
    c = contact
    if c.center_of_pressure_box_m:
        length, width = (2 * half for half in c.center_of_pressure_box_m)
    else:
        length, width = (c.center_of_pressure_fraction * size for size in (length_m, width_m))
    mu = c.friction_coefficient / np.sqrt(2)  # pyramid inscribed in the cone
    C = [
        [0, 0, -1, 0, 0, 0],  # f_z >= f_min
        [1, 0, -mu, 0, 0, 0],
        [-1, 0, -mu, 0, 0, 0],
        [0, 1, -mu, 0, 0, 0],
        [0, -1, -mu, 0, 0, 0],
        [0, 0, -width / 2, 1, 0, 0],
        [0, 0, -width / 2, -1, 0, 0],  # CoP along y
        [0, 0, -length / 2, 0, 1, 0],
        [0, 0, -length / 2, 0, -1, 0],  # CoP along x
        [0, 0, -c.torsional_friction_m, 0, 0, 1],
        [0, 0, -c.torsional_friction_m, 0, 0, -1],
    ]
    d = np.zeros(len(C))
    d[0] = -c.min_normal_force_N
    return np.array(C, float), d


def wrench_constraints(
    rows: Sequence[tuple[np.ndarray, np.ndarray]], sole_rotations: Sequence[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """(C, d) of (16b) over the feet's world-axis wrenches, C f <= d, from each foot's
    sole-frame ``rows`` ((C_k, d_k) of ``sole_rows``) and sole rotations R_k (world)."""
    C = np.zeros((sum(len(C_k) for C_k, _ in rows), 6 * len(rows)))
    row = 0
    for k, ((C_k, _), R) in enumerate(zip(rows, sole_rotations)):
        block = slice(row, row + len(C_k))  # world axes -> sole axes, force and torque
        C[block, 6 * k : 6 * k + 3] = C_k[:, 0:3] @ R.T
        C[block, 6 * k + 3 : 6 * k + 6] = C_k[:, 3:6] @ R.T
        row += len(C_k)
    return C, np.concatenate([d_k for _, d_k in rows])


class BalancingLaw:
    """The balancer's law for one robot: ``gains`` (postural gains filled in), ``n``
    controlled joints, ``q_d`` = q_j^d (rad), ``M_j_d`` = M_bar_j(q_j^d) and
    ``J_G_omega_d`` = J_bar_G^omega(q_j^d) of (22) (both from the standing state), the
    ``pseudo_inverse`` of (14) with its ``pseudo_inverse_damping``."""

    def __init__(
        self,
        *,
        gains: BalancingGains,
        n: int,
        q_d: ArrayLike,
        M_j_d: ArrayLike,
        J_G_omega_d: ArrayLike,
        pseudo_inverse: str = "least_acceleration",
        pseudo_inverse_damping: float = 0.0,
        one_foot_wrench: str = "closed_form",
    ) -> None:
        if pseudo_inverse not in PSEUDO_INVERSES:
            raise ValueError(f"pseudo_inverse must be one of {PSEUDO_INVERSES}")
        if one_foot_wrench not in ONE_FOOT_WRENCHES:
            raise ValueError(f"one_foot_wrench must be one of {ONE_FOOT_WRENCHES}")
        self.one_foot_wrench = one_foot_wrench
        if gains.classical_posture not in CLASSICAL_POSTURES:
            raise ValueError(f"classical_posture must be one of {CLASSICAL_POSTURES}")
        if gains.stable_posture not in STABLE_POSTURES:
            raise ValueError(f"stable_posture must be one of {STABLE_POSTURES}")
        self.gains, self.n = gains, n
        self.pseudo_inverse, self.damping = pseudo_inverse, float(pseudo_inverse_damping)
        self.q_d, self.M_j_d = np.asarray(q_d, float), np.asarray(M_j_d, float)
        self.J_G_omega_d = np.asarray(J_G_omega_d, float)
        self.posture_kp = per_joint(gains.posture_kp, n, "gains.posture_kp")
        self.posture_kd = per_joint(gains.posture_kd, n, "gains.posture_kd")
        self.K_p = np.diag(gains.k_p)
        k_i = np.asarray(gains.k_i, float)
        self.K_i = {
            "stable": np.diag(k_i),
            "classical": np.diag(np.concatenate([k_i[:3], np.zeros(3)])),
        }  # (12)

    def task_inverse(self, Lam: np.ndarray, M_j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lambda^+ of (14) and the projector N_Lambda = 1 - Lambda^+ Lambda.

        "moore_penrose" (the paper's) minimises |tau|, regularised when the damping rho > 0:
        Lambda^T (Lambda Lambda^T + rho 1)^-1; "inertia_weighted" (W = M_j) minimises
        tau^T M_j^-1 tau; "least_acceleration" (W = M_j^2) minimises |M_j^-1 tau|; both
        W Lambda^T (Lambda W Lambda^T)^-1 (see the module docstring)."""
        if self.pseudo_inverse == "moore_penrose":
            inverse = solve_spd(Lam @ Lam.T + self.damping * np.eye(len(Lam)), Lam).T
        else:  # W Lambda^T (Lambda W Lambda^T)^-1, W = M_j or M_j^2
            W_Lam_t = M_j @ Lam.T  # W = M_j
            if self.pseudo_inverse == "least_acceleration":
                W_Lam_t = M_j @ W_Lam_t
            inverse = solve_spd(Lam @ W_Lam_t, W_Lam_t.T).T  # (Lam W Lam^T symmetric)
        return inverse, np.eye(self.n) - inverse @ Lam

    def postural_gains(
        self, N: np.ndarray, M_j: np.ndarray, variant: str
    ) -> tuple[np.ndarray, np.ndarray]:
        """(K_p^j, K_d^j) of (15c) / (23) as matrices (n x n), ``BalancingGains``' forms:
        classical diag(k) (``plain``) or diag(k) M_j(q_j^d) (``inertia_scaled``); stable
        diag(k) N_Lambda M_j (23) or the authors' (diag(k) pinv(N_Lambda M_j) + 0.1 1)
        N_Lambda M_j (damping without the 0.1)."""
        kp, kd = self.posture_kp[:, None], self.posture_kd[:, None]
        if variant == "classical":
            scaled = self.gains.classical_posture == "inertia_scaled"
            shape = self.M_j_d if scaled else np.eye(self.n)
            return kp * shape, kd * shape
        NM = N @ M_j
        if self.gains.stable_posture == "paper":
            return kp * NM, kd * NM
        projected = pinv_with_tolerance(NM, AUTHORS_PINV_TOLERANCE) @ NM
        return kp * projected + AUTHORS_IMPEDANCE_REGULARISATION * NM, kd * projected

    def postural_torque(
        self, N: np.ndarray, M_j: np.ndarray, e_q: np.ndarray, q_j_dot: np.ndarray, variant: str
    ) -> np.ndarray:
        """K_p^j (q_j - q_j^d) + K_d^j q_dot_j of (15c)."""
        K_p, K_d = self.postural_gains(N, M_j, variant)
        return K_p @ e_q + K_d @ q_j_dot

    def terms(self, q: Any, ref: np.ndarray, integral_omega: np.ndarray, variant: str) -> dict:
        """At the model's quantities ``q`` (``BalancingModel.compute`` on the contact
        feet), the CoM reference (9: x_c^d and two derivatives) and the classical law's
        integral of H~^omega: tau*(f) = a + T_f f, H~, H_dot* (11a), and (16c) as
        A_eq f = b_eq."""
        L, m = q.lemma1, q.mass
        x_d, xd_dot, xd_ddot = ref[0:3], ref[3:6], ref[6:9]
        H_d = np.concatenate([m * xd_dot, np.zeros(3)])
        H_d_dot = np.concatenate([m * xd_ddot, np.zeros(3)])
        H_tilde = q.H - H_d
        e_q = q.q_j - self.q_d
        I = np.concatenate([m * (q.com - x_d), integral_omega])
        if variant == "stable":
            I[3:6] = self.J_G_omega_d @ e_q  # (22), (24)-(25)
        H_star = H_d_dot - self.K_p @ H_tilde - self.K_i[variant] @ I  # (11a)
        J_bar = L.jacobian(q.J)
        J_bar_j, M_j = J_bar[:, 6:], L.M_j
        Lam = solve_spd(M_j, J_bar_j.T).T  # Lambda = J_bar_j M_j^-1 (M_j symmetric)
        Lam_pinv, N = self.task_inverse(Lam, M_j)
        M_inv = solve_spd(q.M, np.column_stack([q.h, q.J.T]))  # M^-1 [h, J^T]
        J_M_inv = q.J @ M_inv
        a = Lam_pinv @ (J_M_inv[:, 0] - q.J_dot_nu) + N @ (
            q.h_bar[6:] - self.postural_torque(N, M_j, e_q, q.q_j_dot, variant)
        )
        T_f = -Lam_pinv @ J_M_inv[:, 1:] - N @ J_bar_j.T
        b_eq = H_star + m * GRAVITY * E3_WRENCH  # (10), (16c)
        return dict(a=a, T_f=T_f, H_tilde=H_tilde, H_star=H_star, A_eq=J_bar[:, 0:6].T, b_eq=b_eq)

    @staticmethod
    def closed_form_wrench(
        sole_position: np.ndarray, com: np.ndarray, b_eq: np.ndarray
    ) -> np.ndarray:
        """(13): f = J_bar_b^-T b_eq, J_bar_b^-T = [[1, 0], [-S(p_C - x_c), 1]] (Lemma 1),
        p_C the stance sole's position and x_c the CoM (world)."""
        f = b_eq.copy()
        f[3:6] -= skew(sole_position - com) @ b_eq[0:3]
        return f

    def qp(
        self,
        terms: dict,
        rows: Sequence[tuple[np.ndarray, np.ndarray]],
        sole_rotations: Sequence[np.ndarray],
        regularisation: float,
    ) -> tuple[np.ndarray, ...]:
        """The contact QP as (H, g, A_eq, b_eq, C, d): min 1/2 f^T H f + g^T f, A_eq f =
        b_eq, C f <= d (``rows``: each foot's ``sole_rows``). Two feet, (16):
        |tau*(f)|^2 + regularisation |f|^2 under (16c); one foot (``one_foot_wrench``
        "qp", the authors'): |A_eq f - b_eq|^2 + regularisation |f|^2, no equality."""
        C, d = wrench_constraints(rows, sole_rotations)
        A, b = terms["A_eq"], terms["b_eq"]
        if len(rows) == 1:
            H = 2 * (A.T @ A + regularisation * np.eye(6))
            return H, -2 * A.T @ b, np.zeros((0, 6)), np.zeros(0), C, d
        T_f, k = terms["T_f"], terms["T_f"].shape[1]
        H = 2 * (T_f.T @ T_f + regularisation * np.eye(k))
        g = 2 * T_f.T @ terms["a"]
        return H, g, A, b, C, d

    def control(
        self,
        q: Any,
        ref: np.ndarray,
        integral_omega: np.ndarray,
        variant: str,
        solve_qp: Callable[[dict], tuple[np.ndarray, float]] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """(tau, f, H~, H_dot*, status) at the model's quantities ``q``: one foot by (13)
        (``one_foot_wrench`` "closed_form"), else by the contact QP (``qp``) through
        ``solve_qp(terms) -> (f, status)`` (the caller's solver: it knows the feet's rows;
        status 1 solved, 0 failed)."""
        t = self.terms(q, ref, integral_omega, variant)
        if len(q.J) == 6 and self.one_foot_wrench == "closed_form":
            f, status = self.closed_form_wrench(q.sole_positions[0], q.com, t["b_eq"]), 1.0
        elif solve_qp is None:
            raise ValueError("the contact QP needs a solve_qp")
        else:
            f, status = solve_qp(t)
        return t["a"] + t["T_f"] @ f, f, t["H_tilde"], t["H_star"], status


def with_posture_gains(gains: BalancingGains, robot: Any) -> BalancingGains:
    """``gains`` with empty postural gains filled from the robot YAML's
    ``balancing_posture_kp``/``_kd`` (a ``RobotConfig``), else ``DEFAULT_POSTURE_KP``/``_KD``."""
    from dataclasses import replace

    return replace(
        gains,
        posture_kp=gains.posture_kp or robot.balancing_posture_kp or DEFAULT_POSTURE_KP,
        posture_kd=gains.posture_kd or robot.balancing_posture_kd or DEFAULT_POSTURE_KD,
    )
