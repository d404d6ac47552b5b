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

Deviation (default, switchable): the paper's Lambda^+ is Moore-Penrose (least |tau|).
Under the stable law's gains (23), K_p^j = K_bar_p N_Lambda M_j, the linearised steady
state under a slow CoM reference obeys N_Lambda K_bar_p N_Lambda M_j dq = 0, which for
any positive definite K_bar_p (N_Lambda symmetric) means N_Lambda M_j dq = 0: the joint
motion that follows the CoM lies in range(M_j^-2 J_j^T), whatever the postural gains.
With the light links of an iCub (ankle and shoulder-yaw inertias near 1e-3 kg m^2) that
is radians (the 5 cm sinusoid: 6.3 rad of joint-error amplitude on the shipped model on
one foot, 11.4 rad on two feet; damping the inverse as the authors do, 0.01, changes it
by < 0.1 %). A weighted inverse W Lambda^T (Lambda W Lambda^T)^-1 moves that subspace to
range(M_j^-1 W M_j^-1 J_j^T); ``least_acceleration`` (W = M_j^2, i.e. Lambda^+ =
M_j J_bar_j^T (J_bar_j J_bar_j^T)^-1: the torques whose joint accelerations have least
norm) makes it range(J_j^T), the least joint motion that moves the CoM and holds (22)'s
angular integral: the forced response reaches that lower bound (0.193 rad one foot, 0.385
rad two feet, ``stability.steady_state_lower_bound``). ``inertia_weighted`` (W = M_j)
sits between. The equilibrium, (13)-(15)'s wrench and the constraint are unchanged.

Two feet: the torques (17)-(18) are affine in the contact wrenches, tau*(f) = a + T_f f
(the same expression with the stacked Jacobian); the QP (16) minimises |tau*(f)|^2 (plus
a small regularisation of f) subject to (16c) sum_k J_bar_b,k^T f_k = H_dot* + m g e3 and,
per foot in its sole frame, a minimum normal force, the friction pyramid inscribed in the
cone of coefficient mu, the centre-of-pressure rectangle of the sole (scaled by
``center_of_pressure_fraction``, default 0.5: a margin from the edges, without which the
compliant feet of the contact setup roll over) and a torsional limit. Each tick first
tries its exact KKT solution (the previous tick's active set, or none active;
``core.osqp.exact_qp_solution``), else OSQP on the program built once and updated in place
(warm-started, status checked); if a solve fails, the previous wrenches are kept for that
tick and ``qp_status`` reads 0.
"""

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from pydrake.solvers import MathematicalProgram
from pydrake.systems.framework import LeafSystem

from drake_flight.balancing import compiled_balancer
from drake_flight.core.linalg import solve_spd
from drake_flight.core.quaternion import skew
from drake_flight.core.constants import GRAVITY
from drake_flight.core.errors import qp_failure_cause
from drake_flight.core.outputs import declare_output_group
from drake_flight.core.osqp import active_rows, exact_qp_solution, osqp, qp_failure_policy
from drake_flight.core.scratch import declare_scratch
from drake_flight.humanoid.robot import per_joint

E3 = np.array([0, 0, 1.0, 0, 0, 0])
PSEUDO_INVERSES = ("inertia_weighted", "moore_penrose", "least_acceleration")



#: Postural gains of a robot whose YAML gives none (one value for every joint).
DEFAULT_POSTURE_KP, DEFAULT_POSTURE_KD = [10.0], [6.3]
#: Forms of the classical law's postural gains K_p^j, K_d^j of (15c).
CLASSICAL_POSTURES = compiled_balancer.POSTURES


@dataclass
class BalancingGains:
    """Gains of (11), (12), (15c), (23); diagonal entries.

    The postural gains ``posture_kp``/``posture_kd`` have one entry per controlled joint
    (the robot's joint-group order) or one for all; empty: the robot YAML's
    ``balancing_posture_kp``/``balancing_posture_kd``. Classical law (15c): with
    ``classical_posture: plain`` (the paper's) K_p^j = diag(posture_kp) (N m/rad) and
    K_d^j = diag(posture_kd) (N m s/rad); with ``inertia_scaled`` K_p^j =
    diag(posture_kp) M_j(q_j^d) (1/s^2, 1/s). Stable law (23): K_p^j = K_bar_p N_Lambda M_j
    with K_bar_p = diag(posture_kp) (1/s^2), K_d^j likewise with diag(posture_kd) (1/s).
    """

    k_p: list[float] = field(default_factory=lambda: [10.0] * 6)  # K_p of (11a), 1/s
    k_i: list[float] = field(default_factory=lambda: [30.0] * 3 + [10.0] * 3)  # 1/s^2
    posture_kp: list[float] = field(default_factory=list)
    posture_kd: list[float] = field(default_factory=list)
    classical_posture: str = "plain"


@dataclass
class ContactLimits:
    """Per-foot wrench limits of the two-feet QP (16b)."""

    friction_coefficient: float = 0.5
    min_normal_force_N: float = 10.0
    torsional_friction_m: float = 0.01  # |tau_z| <= this * f_z
    # The CoP stays inside the sole rectangle scaled by this (1: the whole sole). A CoP on
    # the sole's edge leaves a compliant foot on the verge of tilting; 0.5 keeps a margin.
    center_of_pressure_fraction: float = 0.5
    regularisation: float = 1e-6  # weight of |f|^2 next to |tau|^2
    # a failed solve keeps the previous wrenches, at most this many ticks in a row; one
    # more stops the run (qp_failed). A push beyond the contact limits leaves (16)
    # infeasible for a while (100 N for 0.1 s on two feet: 291 ticks) and holding the
    # last wrenches recovers, hence 0.5 s at 1 kHz.
    max_qp_failure_ticks: int = 500


class MomentumBalancer(LeafSystem):
    """Momentum-based balancer: one foot (closed form (13)-(15)) or two feet (QP (16)-(19)).

    Input ports: ``state`` (Drake plant state), ``com_reference`` (9: x_c^d, its first
    and second derivatives), ``law`` (optional, 1: 0 classical, 1 stable, read every
    tick; unconnected: ``variant``). Output ports (held discrete state): ``joint_torque`` (n,
    N m), ``momentum_error`` (6), ``joint_error_norm`` (1, rad), ``contact_wrench`` (6 per
    foot, force then torque, world axes at the sole), ``qp_status`` (1; 1 = closed form
    or QP solved, 0 failed) and ``qp_failures`` (2: failed ticks in a row, in total; a
    failed QP keeps the previous wrenches at most ``contact.max_qp_failure_ticks`` ticks
    in a row, one more stops the run with a ``QpFailure``). (No wall-clock values: tick
    times are the benchmarks' to measure.)

    ``variant``: "classical" or "stable"; ``feet``: names of the contact feet (1 or 2);
    ``contact``: ``ContactLimits`` of the two-feet QP;
    ``initial_state``: the plant state at q_j^d (for J_bar_G^omega(q_j^d) of (22)).
    """

    OUTPUTS = (("momentum_error", 6), ("joint_error_norm", 1), ("qp_status", 1),
               ("qp_failures", 2))

    def __init__(self, *, model, gains, variant, feet, initial_state, period_s=0.001,
                 contact=None, pseudo_inverse="least_acceleration", pseudo_inverse_damping=0.0):
        super().__init__()
        if variant not in ("classical", "stable"):
            raise ValueError("variant must be 'classical' or 'stable'")
        if pseudo_inverse not in PSEUDO_INVERSES:
            raise ValueError(f"pseudo_inverse must be one of {PSEUDO_INVERSES}")
        if gains.classical_posture not in CLASSICAL_POSTURES:
            raise ValueError(f"classical_posture must be one of {CLASSICAL_POSTURES}")
        self.pseudo_inverse = pseudo_inverse
        self.pseudo_inverse_damping = float(pseudo_inverse_damping)
        if len(feet) not in (1, 2):
            raise ValueError("one foot (closed form) or two feet (QP (16)-(19))")
        self.model, self.gains, self.variant, self.feet = model, gains, variant, list(feet)
        self.period_s = float(period_s)
        self.n = len(model.joint_v)
        self.posture_kp = per_joint(gains.posture_kp, self.n, "gains.posture_kp")
        self.posture_kd = per_joint(gains.posture_kd, self.n, "gains.posture_kd")
        self.K_p = np.diag(gains.k_p)
        k_i = np.asarray(gains.k_i, float)
        self.K_i_of = {"stable": np.diag(k_i),
                       "classical": np.diag(np.concatenate([k_i[:3], np.zeros(3)]))}  # (12)
        self.K_i = self.K_i_of[variant]
        x0 = np.asarray(initial_state, float)
        self.q_d = x0[model.joint_q]
        q0 = model.compute(x0, self.feet)
        J_bar = q0.lemma1.jacobian(q0.J)
        J_G = -q0.lemma1.M_b @ np.linalg.solve(J_bar[0:6, 0:6], J_bar[0:6, 6:])  # (20)
        self.J_G_omega_d = np.ascontiguousarray(J_G[3:6])
        self.M_j_d = np.ascontiguousarray(q0.lemma1.M_j)
        # the gains as the compiled kernels take them (diagonals, codes), per law
        codes = (compiled_balancer.POSTURES.index(gains.classical_posture),
                 compiled_balancer.INVERSES.index(pseudo_inverse), self.pseudo_inverse_damping)
        self._gain_terms = {law: (
            model.mass, GRAVITY, np.asarray(gains.k_p, float), np.diag(K_i).copy(),
            self.posture_kp, self.posture_kd, self.q_d, self.M_j_d, self.J_G_omega_d,
            int(law == "stable"), *codes) for law, K_i in self.K_i_of.items()}
        self._state = self.DeclareVectorInputPort("state", model.nq + model.nv)
        self._ref = self.DeclareVectorInputPort("com_reference", 9)
        # optional: the law per tick (0 classical, 1 stable; unconnected: ``variant``)
        self._law = self.DeclareVectorInputPort("law", 1)
        self._tau = self.DeclareDiscreteState(self.n)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_torque", self._tau)
        # the wrenches, the diagnostics and int H~^omega (classical) in one state group:
        # one read and one write per tick
        self._group, self._slices = declare_output_group(
            self, (("contact_wrench", 6 * len(self.feet)), *self.OUTPUTS),
            internal=(("integral", 3),))
        self.contact = contact or ContactLimits()
        self.sole_sizes = [(f.length_m, f.width_m) for name in self.feet
                           for f in model.robot.feet if f.name == name]
        if len(self.feet) == 2:
            self.sole_rows = [self._sole_rows(k) for k in range(2)]  # constant per foot
            self.sole_bounds = np.concatenate([d for _, d in self.sole_rows])
            self.no_lower_bounds = np.full(len(self.sole_bounds), -np.inf)
            self._sole_rows_stacked = np.vstack([C_k for C_k, _ in self.sole_rows])
            # 1e-6: the wrenches to ~1e-4 N; the active CoP limits make ADMM slow to
            # settle, re-tuning rho every 5 iterations halves the iterations (~450 -> ~125)
            self.osqp, self.options = osqp(eps=1e-6, adaptive_rho_interval=5)
            self._no_active = np.zeros(len(self.sole_bounds), bool)  # the first hint
        self._scratch = declare_scratch(self, self.new_workspace)
        self._offline = self.new_workspace()  # for calls outside a simulation
        # compile (first use on this machine) or load the kernel now, not in the run, for
        # the argument types of a simulation (the integral: a slice of the state group's
        # writeable copy)
        self.tick(x0, np.concatenate([q0.com, np.zeros(6)]), np.zeros(3))

    def new_workspace(self):
        """Scratch of one context: the model's plant scratch and, on two feet, the QP (16)
        over the 12 contact-wrench components (built once, updated in place)."""
        ws = SimpleNamespace(plant=self.model.new_scratch(), prog=None, failure_cause="",
                             active=None)
        if len(self.feet) == 2:
            ws.prog = MathematicalProgram()
            ws.f = ws.prog.NewContinuousVariables(12, "f")
            ws.cost = ws.prog.AddQuadraticCost(np.eye(12), np.zeros(12), ws.f, is_convex=True)
            ws.equality = ws.prog.AddLinearEqualityConstraint(np.zeros((6, 12)), np.zeros(6),
                                                              ws.f)
            rows = len(self.sole_bounds)
            ws.inequality = ws.prog.AddLinearConstraint(
                np.zeros((rows, 12)), self.no_lower_bounds, np.zeros(rows), ws.f)
        return ws

    def _sole_rows(self, k):
        """(C, d): C w <= d for one foot's wrench w = (force, torque) in its sole frame."""
        c, (length, width) = self.contact, self.sole_sizes[k]
        length, width = (c.center_of_pressure_fraction * size for size in (length, width))
        mu = c.friction_coefficient / np.sqrt(2)  # pyramid inscribed in the cone
        C = [[0, 0, -1, 0, 0, 0],  # f_z >= f_min
             [1, 0, -mu, 0, 0, 0], [-1, 0, -mu, 0, 0, 0],
             [0, 1, -mu, 0, 0, 0], [0, -1, -mu, 0, 0, 0],
             [0, 0, -width / 2, 1, 0, 0], [0, 0, -width / 2, -1, 0, 0],  # CoP along y
             [0, 0, -length / 2, 0, 1, 0], [0, 0, -length / 2, 0, -1, 0],  # CoP along x
             [0, 0, -c.torsional_friction_m, 0, 0, 1], [0, 0, -c.torsional_friction_m, 0, 0, -1]]
        d = np.zeros(len(C))
        d[0] = -c.min_normal_force_N
        return np.array(C, float), d

    def wrench_constraints(self, sole_rotations):
        """(C, d) over both feet's world-axis wrenches: C f <= d (16b)."""
        C = np.zeros((len(self.sole_bounds), 12))
        row = 0
        for k, ((C_k, _), R) in enumerate(zip(self.sole_rows, sole_rotations)):
            rows = slice(row, row + len(C_k))  # world axes -> sole axes, force and torque
            C[rows, 6 * k:6 * k + 3] = C_k[:, 0:3] @ R.T
            C[rows, 6 * k + 3:6 * k + 6] = C_k[:, 3:6] @ R.T
            row += len(C_k)
        return C, self.sole_bounds

    def solve_wrenches(self, t, a, T_f, A_eq, b_eq, sole_rotations, warm_start,
                       workspace=None):
        """f* of (16) (and its status, 1 solved / 0 failed) for tau*(f) = a + T_f f
        (``qp_wrenches``)."""
        H = 2 * (T_f.T @ T_f + self.contact.regularisation * np.eye(12))
        g = 2 * T_f.T @ a
        C, d = self.wrench_constraints(sole_rotations)
        return self.qp_wrenches(H, g, A_eq, b_eq, C, d, warm_start, workspace)

    def qp_wrenches(self, H, g, A_eq, b_eq, C, d, warm_start, workspace=None):
        """(f, status) of QP (16) in the form min 1/2 f^T H f + g^T f, A_eq f = b_eq,
        C f <= d: exactly by its KKT system when no inequality is active, or when the
        previous tick's active set (kept in the workspace) is still the active set
        (``active_set_minimum``); else OSQP, whose active rows are kept for the next
        tick."""
        ws = workspace or self._offline
        exact = exact_qp_solution(H, g, A_eq, b_eq, C, d, ws.active)
        if exact is not None:
            f, ws.active = exact
            return f, 1.0
        f, status = self._solve_with_osqp(H, g, A_eq, b_eq, C, d, warm_start, ws)
        ws.active = active_rows(C, d, f) if status else None
        return f, status

    def _solve_with_osqp(self, H, g, A_eq, b_eq, C, d, warm_start, ws):
        """(f, status) of min 1/2 f^T H f + g^T f s.t. A_eq f = b_eq, C f <= d by OSQP
        on the workspace's program (updated in place, warm-started); a failure keeps
        ``warm_start`` (status 0, cause in ``ws.failure_cause``)."""
        ws.cost.evaluator().UpdateCoefficients(H, g, 0.0, True)
        ws.equality.evaluator().UpdateCoefficients(A_eq, b_eq)
        ws.inequality.evaluator().UpdateCoefficients(C, self.no_lower_bounds, d)
        result = self.osqp.Solve(ws.prog, warm_start, self.options)
        if not result.is_success():
            ws.failure_cause = qp_failure_cause(result.get_solution_result())
            return warm_start, 0.0
        return result.GetSolution(ws.f), 1.0

    def task_inverse(self, Lam, M_j):
        """Lambda^+ of (14) and the projector N_Lambda = 1 - Lambda^+ Lambda.

        "moore_penrose" (the paper's) minimises |tau|, damped as the authors' code does when
        ``pseudo_inverse_damping`` (lambda) > 0: Lambda^T (Lambda Lambda^T + lambda^2 1)^-1;
        "inertia_weighted" (W = M_j) minimises tau^T M_j^-1 tau; "least_acceleration"
        (W = M_j^2) minimises |M_j^-1 tau|; both W Lambda^T (Lambda W Lambda^T)^-1 (see
        the module docstring)."""
        if self.pseudo_inverse == "moore_penrose":
            damping = self.pseudo_inverse_damping ** 2 * np.eye(len(Lam))
            inverse = solve_spd(Lam @ Lam.T + damping, Lam).T
        else:  # W Lambda^T (Lambda W Lambda^T)^-1, W = M_j or M_j^2
            W_Lam_t = M_j @ Lam.T  # W = M_j
            if self.pseudo_inverse == "least_acceleration":
                W_Lam_t = M_j @ W_Lam_t
            inverse = solve_spd(Lam @ W_Lam_t, W_Lam_t.T).T  # (Lam W Lam^T symmetric)
        return inverse, np.eye(self.n) - inverse @ Lam

    def postural_shape(self, N, M_j, variant=None):
        """The matrix S the diagonal postural gains multiply (K_p^j = diag(posture_kp) S):
        N_Lambda M_j for the stable law (23); for the classical law the identity
        (``plain``) or M_j(q_j^d) (``inertia_scaled``)."""
        if (variant or self.variant) == "stable":
            return N @ M_j
        return self.M_j_d if self.gains.classical_posture == "inertia_scaled" else None

    def postural_gains(self, N, M_j, variant=None):
        """(K_p^j, K_d^j) of (15c) as matrices (n x n)."""
        shape = self.postural_shape(N, M_j, variant)
        shape = np.eye(self.n) if shape is None else shape
        return self.posture_kp[:, None] * shape, self.posture_kd[:, None] * shape

    def postural_torque(self, N, M_j, e_q, q_j_dot, variant=None):
        """K_p^j (q_j - q_j^d) + K_d^j q_dot_j of (15c)."""
        shape = self.postural_shape(N, M_j, variant)
        if shape is None:
            return self.posture_kp * e_q + self.posture_kd * q_j_dot
        return self.posture_kp * (shape @ e_q) + self.posture_kd * (shape @ q_j_dot)

    def control(self, x, ref, integral_omega, t=0.0, warm_start=None, workspace=None,
                variant=None):
        """(tau, f, H~, H_dot*, quantities, status) at plant state ``x`` (``workspace``: a
        ``new_workspace()``; default the balancer's own offline one; ``variant``: the law
        for this call, default the balancer's)."""
        ws = workspace or self._offline
        variant = variant or self.variant
        q = self.model.compute(x, self.feet, scratch=ws.plant)
        L, m = q.lemma1, q.mass
        x_d, xd_dot, xd_ddot = ref[0:3], ref[3:6], ref[6:9]
        H_d = np.concatenate([m * xd_dot, np.zeros(3)])
        H_d_dot = np.concatenate([m * xd_ddot, np.zeros(3)])
        H_tilde = q.H - H_d
        e_q = q.q_j - self.q_d
        I = np.concatenate([m * (q.com - x_d), integral_omega])
        if variant == "stable":
            I[3:6] = self.J_G_omega_d @ e_q  # (22), (24)-(25)
        H_star = H_d_dot - self.K_p @ H_tilde - self.K_i_of[variant] @ I  # (11a)
        J_bar = L.jacobian(q.J)
        J_bar_j = J_bar[:, 6:]
        M_j = L.M_j
        Lam = solve_spd(M_j, J_bar_j.T).T  # Lambda = J_bar_j M_j^-1 (M_j symmetric)
        Lam_pinv, N = self.task_inverse(Lam, M_j)
        # tau*(f) = a + T_f f, eqs. (14)-(15) / (17)-(18).
        M_inv = solve_spd(q.M, np.column_stack([q.h, q.J.T]))  # M^-1 [h, J^T]
        J_M_inv = q.J @ M_inv
        a = Lam_pinv @ (J_M_inv[:, 0] - q.J_dot_nu) + N @ (
            q.h_bar[6:] - self.postural_torque(N, M_j, e_q, q.q_j_dot, variant))
        T_f = -Lam_pinv @ J_M_inv[:, 1:] - N @ J_bar_j.T
        b_eq = H_star + m * GRAVITY * E3  # (10), (16c): sum_k J_bar_b,k^T f_k = b_eq
        status = 1.0
        if len(self.feet) == 1:
            # (13): J_bar_b^-T = [[1, 0], [-S(p_C - x_c), 1]] (J_bar_b closed form, Lemma 1)
            f = b_eq.copy()
            f[3:6] -= skew(q.sole_positions[0] - q.com) @ b_eq[0:3]
        else:
            warm = np.zeros(12) if warm_start is None else warm_start
            f, status = self.solve_wrenches(t, a, T_f, J_bar[:, 0:6].T, b_eq, q.sole_rotations,
                                            warm, ws)
        return a + T_f @ f, f, H_tilde, H_star, q, status

    def tick(self, x, ref, integral_omega, t=0.0, warm_start=None, workspace=None,
             variant=None):
        """(tau, f, H~, status): ``control`` through the compiled kernels
        (``compiled_balancer``); on two feet the kernel's exact optimum of (16) (previous
        tick's active set, or none active) stands when it is one, else OSQP answers
        (``_solve_with_osqp``)."""
        ws = workspace or self._offline
        p = self.model.plant_terms(x, self.feet, scratch=ws.plant)
        terms = self._terms(p, ref, integral_omega, variant or self.variant)
        if len(self.feet) == 1:
            tau, f, H_tilde = compiled_balancer.one_foot_tick(p.sole_poses, *terms)
            return tau, f, H_tilde, 1.0
        hint = self._no_active if ws.active is None else ws.active
        tau, f, H_tilde, active, exact = compiled_balancer.two_feet_tick(
            self.contact.regularisation, self._sole_rows_stacked, self.sole_bounds, hint,
            p.sole_poses, *terms)
        if exact:
            ws.active = active
            return tau, f, H_tilde, 1.0
        a, T_f, _, H, g, A_eq, b_eq, C = compiled_balancer.two_feet_qp(
            self.contact.regularisation, self._sole_rows_stacked, p.sole_poses, *terms)
        warm = np.zeros(12) if warm_start is None else warm_start
        f, status = self._solve_with_osqp(H, g, A_eq, b_eq, C, self.sole_bounds, warm, ws)
        ws.active = active_rows(C, self.sole_bounds, f) if status else None
        return a + T_f @ f, f, H_tilde, status

    def _terms(self, p, ref, integral_omega, variant):
        """The arguments of ``compiled_balancer.tick_terms``: the ``PlantTerms`` p, the
        reference, the integral and this balancer's model and gains for ``variant``."""
        m = self.model
        return (p.M, p.M_ahead, p.x, p.q_ahead, p.eps, p.h, p.J, p.J_dot_v, m.nq, m.joint_q,
                m.joint_v, m.order, ref, integral_omega, *self._gain_terms[variant])

    def qp_problem(self, x, ref, integral_omega, variant=None):
        """QP (16) as a two-feet tick poses it at state ``x``: (H, g, A_eq, b_eq, C, d)
        of min 1/2 f^T H f + g^T f s.t. A_eq f = b_eq, C f <= d (the compiled path)."""
        p = self.model.plant_terms(x, self.feet, scratch=self._offline.plant)
        _, _, _, H, g, A_eq, b_eq, C = compiled_balancer.two_feet_qp(
            self.contact.regularisation, self._sole_rows_stacked, p.sole_poses,
            *self._terms(p, ref, integral_omega, variant or self.variant))
        return H, g, A_eq, b_eq, C, self.sole_bounds

    def _update(self, context, state):
        slices = self._slices
        group = context.get_discrete_state(self._group).get_value().copy()
        integral = group[slices["integral"]]
        variant = None
        if self._law.HasValue(context):
            variant = "stable" if self._law.Eval(context)[0] >= 0.5 else "classical"
        ws = self._scratch(context)
        x = self._state.Eval(context)
        tau, f, H_tilde, status = self.tick(
            x, self._ref.Eval(context), integral, context.get_time(),
            group[slices["contact_wrench"]], ws, variant)
        group[slices["qp_failures"]] = qp_failure_policy(
            context.get_time(), status > 0.5, group[slices["qp_failures"]],
            max_ticks=self.contact.max_qp_failure_ticks, what="the contact QP (16)",
            cause=ws.failure_cause)
        group[slices["momentum_error"]] = H_tilde
        e = x[self.model.joint_q] - self.q_d
        group[slices["joint_error_norm"]] = math.sqrt(e @ e)
        group[slices["qp_status"]] = status
        group[slices["integral"]] = integral + self.period_s * H_tilde[3:6]
        group[slices["contact_wrench"]] = f
        state.set_value(self._tau, tau)
        state.set_value(self._group, group)


class ComSinusoid(LeafSystem):
    """x_c^d(t) = x_c(0) + A(t) sin(2 pi frequency t) e_axis and two derivatives, the
    amplitude A(t) rising smoothly (smoothstep) from 0 to ``amplitude_m`` over ``ramp_s``
    (0: a plain sinusoid, which starts with a velocity step).

    Output ``com_reference`` (9: m, m/s, m/s^2)."""

    def __init__(self, *, start, amplitude_m=0.05, frequency_hz=0.3, axis=1, ramp_s=0.0):
        super().__init__()
        self.start, self.a, self.w, self.axis = np.asarray(start, float), amplitude_m, \
            2 * np.pi * frequency_hz, axis
        self.ramp_s = float(ramp_s)
        self.DeclareVectorOutputPort("com_reference", 9, self._calc)

    def _amplitude(self, t):
        if self.ramp_s <= 0 or t >= self.ramp_s:
            return self.a, 0.0, 0.0
        u = t / self.ramp_s
        T = self.ramp_s
        return (self.a * (3 * u * u - 2 * u ** 3), self.a * (6 * u - 6 * u * u) / T,
                self.a * (6 - 12 * u) / T ** 2)

    def at(self, t):
        """(x_c^d, its velocity, its acceleration) at time t (9,)."""
        A, A1, A2 = self._amplitude(t)
        w = self.w
        s, c = math.sin(w * t), math.cos(w * t)
        out = self.start.tolist() + [0.0] * 6
        k = self.axis
        out[k] += A * s
        out[3 + k] = A1 * s + A * w * c
        out[6 + k] = A2 * s + 2 * A1 * w * c - A * w * w * s
        return np.array(out)

    def _calc(self, context, output):
        output.SetFromVector(self.at(context.get_time()))


class SteeredComSinusoid(LeafSystem):
    """x_c^d(t) = x_c(0) + offset e_y + A sin(phi) e_axis with phi_dot = 2 pi f, for a run
    steered live: input ``sinusoid`` (3: offset along y (m), amplitude A (m), frequency f
    (Hz)); the phase phi is discrete state (advanced every ``period_s``), so a new
    frequency continues the wave. Output ``com_reference`` (9: m, m/s, m/s^2)."""

    def __init__(self, *, start, axis=1, period_s=0.001):
        super().__init__()
        self.start, self.axis, self.period_s = np.asarray(start, float), axis, period_s
        self._input = self.DeclareVectorInputPort("sinusoid", 3)
        self._phase = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("com_reference", 9, self._calc)

    def _update(self, context, state):
        phase = context.get_discrete_state(self._phase).get_value()[0]
        state.set_value(self._phase, [phase + 2 * np.pi * self._input.Eval(context)[2]
                                      * self.period_s])

    def _calc(self, context, output):
        offset, A, f = self._input.Eval(context)
        phase = context.get_discrete_state(self._phase).get_value()[0]
        w = 2 * np.pi * f
        e = np.zeros(3)
        e[self.axis] = 1.0
        start = self.start + np.array([0.0, offset, 0.0])
        output.SetFromVector(np.concatenate([start + A * np.sin(phase) * e,
                                             A * w * np.cos(phase) * e,
                                             -A * w * w * np.sin(phase) * e]))
