"""The balancer of Nava et al. 2016 as a Drake LeafSystem: ``MomentumBalancer`` ticks the
law (``law.BalancingLaw``) through its compiled kernels (``balancing.kernels``) on the
measured state, one foot in closed form (13)-(15), two feet through QP (16)-(19).

On two feet (and on one foot with ``one_foot_wrench="qp"``, the authors' wrench) each
tick first tries the contact QP's exact KKT solution (the previous tick's active set, or
none active; ``core.osqp``), else OSQP on the program built once per context and updated
in place (warm-started, status checked); if a solve fails, ``qp_status`` reads 0 and the
tick takes the previous wrenches, or with ``contact.qp_fallback: unconstrained`` the
QP's minimiser without its inequalities (the authors').
"""

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.solvers import MathematicalProgram
from pydrake.systems.framework import Context, LeafSystem, ValueProducer

from drake_flight.balancing import kernels
from drake_flight.balancing.law import (
    CLASSICAL_POSTURES,
    DEFAULT_PERIOD_S,
    DEFAULT_PSEUDO_INVERSE,
    PSEUDO_INVERSES,
    QP_FALLBACKS,
    STABLE_POSTURES,
    VARIANTS,
    BalancingGains,
    BalancingLaw,
    ContactLimits,
    sole_rows,
    with_posture_gains,
)
from drake_flight.balancing.model import BalancingModel
from drake_flight.core.constants import GRAVITY
from drake_flight.core.errors import qp_failure_cause
from drake_flight.core.kernels import argument_types, compile_side_by_side
from drake_flight.core.osqp import (
    active_rows,
    compiled_exact_qp_solution,
    equality_constrained_minimum,
    exact_qp_solution,
    osqp,
    qp_failure_policy,
)
from drake_flight.core.outputs import declare_output_group
from drake_flight.core.scratch import declare_scratch


class MomentumBalancer(LeafSystem):
    """Momentum-based balancer: one foot (closed form (13)-(15)) or two feet (QP (16)-(19)).

    Input ports: ``state`` (Drake plant state), ``com_reference`` (9: x_c^d, its first
    and second derivatives), ``law`` (optional, 1: 0 classical, 1 stable, read every
    tick; unconnected: ``variant``). Output ports (held discrete state): ``joint_torque``
    (n, N m), ``momentum_error`` (6), ``joint_error_norm`` (1, rad), ``contact_wrench``
    (6 per foot, force then torque, world axes at the sole), ``qp_status`` (1; 1 =
    closed form or QP solved, 0 failed) and ``qp_failures`` (2: failed ticks in a row, in
    total; a failed QP keeps the previous wrenches at most
    ``contact.max_qp_failure_ticks`` ticks in a row, one more stops the run with a
    ``QpFailure``). (No wall-clock values: tick times are the benchmarks' to measure.)

    ``model``: the ``BalancingModel`` of the controller's plant; ``gains``:
    ``BalancingGains`` (postural gains filled in); ``variant``: "classical" or "stable";
    ``feet``: names of the contact feet (1 or 2); ``initial_state``: the plant state at
    q_j^d (for J_bar_G^omega(q_j^d) of (22)); ``period_s``: the tick (s); ``contact``:
    ``ContactLimits`` of the contact QP; ``pseudo_inverse``, ``pseudo_inverse_damping``:
    Lambda^+ of (14) (``law``); ``one_foot_wrench``: (13)'s "closed_form" (the paper's)
    or the authors' "qp" (``law.ONE_FOOT_WRENCHES``).
    """

    OUTPUTS = (("momentum_error", 6), ("joint_error_norm", 1), ("qp_status", 1), ("qp_failures", 2))

    def __init__(
        self,
        *,
        model: BalancingModel,
        gains: BalancingGains,
        variant: str,
        feet: list[str],
        initial_state: ArrayLike,
        period_s: float = DEFAULT_PERIOD_S,
        contact: ContactLimits | None = None,
        pseudo_inverse: str = DEFAULT_PSEUDO_INVERSE,
        pseudo_inverse_damping: float = 0.0,
        one_foot_wrench: str = "closed_form",
    ) -> None:
        super().__init__()
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}")
        if len(feet) not in (1, 2):
            raise ValueError("one foot (closed form) or two feet (QP (16)-(19))")
        known = {f.name: f.frame for f in model.robot.feet}
        for foot in feet:
            if foot not in known:
                frames = {frame: name for name, frame in known.items()}
                hint = f" ({foot!r} is foot {frames[foot]!r}'s frame)" if foot in frames else ""
                raise ValueError(
                    f"feet: {foot!r} is not a foot of the robot YAML{hint}; its feet are "
                    + ", ".join(f"{name!r} (frame {frame!r})" for name, frame in known.items())
                )
        self.contact = contact or ContactLimits()
        if self.contact.qp_fallback not in QP_FALLBACKS:
            raise ValueError(f"contact.qp_fallback must be one of {QP_FALLBACKS}")
        gains = with_posture_gains(gains, model.robot)
        self.model, self.gains, self.variant, self.feet = model, gains, variant, list(feet)
        self.period_s = float(period_s)
        self.n = len(model.joint_v)
        self.dims = {"n": self.n, "nv": model.nv}
        x0 = np.asarray(initial_state, float)
        self.uses_qp = len(self.feet) == 2 or one_foot_wrench == "qp"
        sizes = [
            (f.length_m, f.width_m)
            for name in self.feet
            for f in model.robot.feet
            if f.name == name
        ]
        self.sole_rows = [sole_rows(self.contact, *size) for size in sizes]
        if self.uses_qp:
            rows = np.vstack([C_k for C_k, _ in self.sole_rows])
            self.sole_bounds = np.concatenate([d for _, d in self.sole_rows])
            self.contact_constants = kernels.CONTACT.pack(
                {"c": len(rows)},
                regularisation=self.contact.regularisation,
                sole_rows=rows,
                sole_bounds=self.sole_bounds,
            )
            self.no_lower_bounds = np.full(len(self.sole_bounds), -np.inf)
            # 1e-6: the wrenches to ~1e-4 N; the active CoP limits make ADMM slow to
            # settle, re-tuning rho every 5 iterations halves the iterations (~450 -> ~125)
            self.osqp, self.options = osqp(eps=1e-6, adaptive_rho_interval=5)
            self._no_active = np.zeros(len(self.sole_bounds), bool)  # the first hint
        # compile (first use on this machine) or load the kernels now, before the model
        # is first evaluated, for a simulation's argument types
        self.compile_kernels()
        q0 = model.compute(x0, self.feet)
        J_bar = q0.lemma1.jacobian(q0.J)
        J_G = -q0.lemma1.M_b @ np.linalg.solve(J_bar[0:6, 0:6], J_bar[0:6, 6:])  # (20)
        self.law = law = BalancingLaw(
            gains=gains,
            n=self.n,
            q_d=x0[model.joint_q],
            M_j_d=q0.lemma1.M_j,
            J_G_omega_d=J_G[3:6],
            pseudo_inverse=pseudo_inverse,
            pseudo_inverse_damping=pseudo_inverse_damping,
            one_foot_wrench=one_foot_wrench,
        )
        self.q_d = law.q_d
        self._law_constants = {
            variant: kernels.LAW.pack(
                self.dims,
                nq=model.nq,
                joint_q=model.joint_q,
                joint_v=model.joint_v,
                order=model.order,
                mass=model.mass,
                gravity=GRAVITY,
                k_p=gains.k_p,
                k_i=np.diag(law.K_i[variant]),
                posture_kp=law.posture_kp,
                posture_kd=law.posture_kd,
                q_d=law.q_d,
                M_j_d=law.M_j_d,
                J_G_omega_d=law.J_G_omega_d,
                law=VARIANTS.index(variant),
                posture=CLASSICAL_POSTURES.index(gains.classical_posture),
                stable_posture=STABLE_POSTURES.index(gains.stable_posture),
                inverse=PSEUDO_INVERSES.index(pseudo_inverse),
                damping=law.damping,
            )
            for variant in VARIANTS
        }
        self._state = self.DeclareVectorInputPort("state", model.nq + model.nv)
        self._ref = self.DeclareVectorInputPort("com_reference", 9)
        # optional: the law per tick (0 classical, 1 stable; unconnected: ``variant``)
        self._law = self.DeclareVectorInputPort("law", 1)
        self._tau = self.DeclareDiscreteState(self.n)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
        # at initialisation the outputs (and so the t = 0 log) hold what the balancer
        # computes at the initial state; the integral and failure counts wait for a tick
        self.DeclareInitializationDiscreteUpdateEvent(
            lambda context, state: self._update(context, state, advance=False)
        )
        self.DeclareStateOutputPort("joint_torque", self._tau)
        # the wrenches, the diagnostics and int H~^omega (classical) in one state group:
        # one read and one write per tick
        self._group, self._slices = declare_output_group(
            self,
            (("contact_wrench", 6 * len(self.feet)), *self.OUTPUTS),
            internal=(("integral", 3),),
        )
        self._scratch = declare_scratch(self, self.new_workspace)
        self._offline = self.new_workspace()  # for calls outside a simulation
        # one tick now (its kernels compiled or loaded), for the argument types of a
        # simulation (the integral: a slice of the state group's writeable copy)
        self.tick(x0, np.concatenate([q0.com, np.zeros(6)]), np.zeros(3))

    def compile_kernels(self) -> None:
        """Compile (or load) the tick's kernels for a simulation's argument types:
        ``kernels.momentum_terms`` here, the tick's other half and the rest side by side
        (``core.kernels.compile_side_by_side``)."""
        m, k = self.model, 6 * len(self.feet)
        plant = kernels.PLANT_TERMS.zeros(m.plant_terms_dims)
        law = kernels.LAW.zeros(self.dims)
        n, row, square = self.n, np.zeros(self.n), np.zeros((self.n, self.n))
        here = [(kernels.momentum_terms, argument_types(plant, law, np.zeros(9), np.zeros(3)))]
        halves = (law, np.zeros((k, n)), square, np.zeros((k, 1 + k)), np.zeros((k, n)))
        there = [
            (kernels.torque_map, argument_types(*halves, row, row, row, np.zeros(k))),
        ]
        if len(self.feet) == 2:
            rows = len(self.sole_bounds)
            there += [
                (
                    kernels.contact_qp,
                    argument_types(
                        plant, self.contact_constants, np.zeros(self.n), np.zeros((self.n, k))
                    ),
                ),
                (
                    compiled_exact_qp_solution,
                    argument_types(
                        np.zeros((k, k)),
                        np.zeros(k),
                        np.zeros((6, k)),
                        np.zeros(6),
                        np.zeros((rows, k)),
                        self.sole_bounds,
                        self._no_active,
                    ),
                ),
            ]
        compile_side_by_side(here, there)

    def new_workspace(self) -> SimpleNamespace:
        """Scratch of one context: the model's plant scratch and, when the wrenches come
        from a QP, its program over the 6 per foot contact-wrench components (built once,
        updated in place; two feet: with (16c) as its equality)."""
        ws = SimpleNamespace(
            plant=self.model.new_scratch(), prog=None, failure_cause="", active=None
        )
        if self.uses_qp:
            k = 6 * len(self.feet)
            ws.prog = MathematicalProgram()
            ws.f = ws.prog.NewContinuousVariables(k, "f")
            ws.cost = ws.prog.AddQuadraticCost(np.eye(k), np.zeros(k), ws.f, is_convex=True)
            ws.equality = None
            if len(self.feet) == 2:
                ws.equality = ws.prog.AddLinearEqualityConstraint(
                    np.zeros((6, k)), np.zeros(6), ws.f
                )
            rows = len(self.sole_bounds)
            ws.inequality = ws.prog.AddLinearConstraint(
                np.zeros((rows, k)), self.no_lower_bounds, np.zeros(rows), ws.f
            )
        return ws

    # -- the readable path -----------------------------------------------------------
    def control(
        self,
        x: np.ndarray,
        ref: np.ndarray,
        integral_omega: np.ndarray,
        t: float = 0.0,
        warm_start: np.ndarray | None = None,
        workspace: SimpleNamespace | None = None,
        variant: str | None = None,
    ) -> tuple:
        """(tau, f, H~, H_dot*, quantities, status) at plant state ``x`` by the readable
        ``law.BalancingLaw.control`` (``workspace``: a ``new_workspace()``; default the
        balancer's own offline one; ``variant``: the law for this call, default the
        balancer's)."""
        ws = workspace or self._offline
        q = self.model.compute(x, self.feet, scratch=ws.plant)
        warm = np.zeros(6 * len(self.feet)) if warm_start is None else warm_start

        def solve_qp(terms):
            H, g, A_eq, b_eq, C, d = self.law.qp(
                terms, self.sole_rows, q.sole_rotations, self.contact.regularisation
            )
            return self.qp_wrenches(H, g, A_eq, b_eq, C, d, warm, ws)

        tau, f, H_tilde, H_star, status = self.law.control(
            q, ref, integral_omega, variant or self.variant, solve_qp
        )
        return tau, f, H_tilde, H_star, q, status

    def qp_wrenches(
        self,
        H: np.ndarray,
        g: np.ndarray,
        A_eq: np.ndarray,
        b_eq: np.ndarray,
        C: np.ndarray,
        d: np.ndarray,
        warm_start: np.ndarray,
        workspace: SimpleNamespace | None = None,
    ) -> tuple[np.ndarray, float]:
        """(f, status) of the contact QP in the form min 1/2 f^T H f + g^T f, A_eq f =
        b_eq, C f <= d: exactly by its KKT system when no inequality is active, or when the
        previous tick's active set (kept in the workspace) is still the active set
        (``core.osqp.exact_qp_solution``); else OSQP, whose active rows are kept for the
        next tick."""
        ws = workspace or self._offline
        exact = exact_qp_solution(H, g, A_eq, b_eq, C, d, ws.active)
        if exact is not None:
            f, ws.active = exact
            return f, 1.0
        f, status = self._solve_with_osqp(H, g, A_eq, b_eq, C, d, warm_start, ws)
        ws.active = active_rows(C, d, f) if status else None
        return f, status

    def _solve_with_osqp(self, H, g, A_eq, b_eq, C, d, warm_start, ws):
        """(f, status) by OSQP on the workspace's program (updated in place,
        warm-started); a failure (status 0, cause in ``ws.failure_cause``) gives
        ``warm_start`` (the previous wrenches) or, with ``contact.qp_fallback:
        unconstrained``, the minimiser without the inequalities."""
        ws.cost.evaluator().UpdateCoefficients(H, g, 0.0, True)
        if ws.equality is not None:
            ws.equality.evaluator().UpdateCoefficients(A_eq, b_eq)
        ws.inequality.evaluator().UpdateCoefficients(C, self.no_lower_bounds, d)
        result = self.osqp.Solve(ws.prog, warm_start, self.options)
        if not result.is_success():
            ws.failure_cause = qp_failure_cause(result.get_solution_result())
            if self.contact.qp_fallback == "unconstrained":
                return equality_constrained_minimum(H, g, A_eq, b_eq), 0.0
            return warm_start, 0.0
        return result.GetSolution(ws.f), 1.0

    # -- the compiled path -----------------------------------------------------------
    def tick(
        self,
        x: np.ndarray,
        ref: np.ndarray,
        integral_omega: np.ndarray,
        t: float = 0.0,
        warm_start: np.ndarray | None = None,
        workspace: SimpleNamespace | None = None,
        variant: str | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(tau, f, H~, status): ``control`` through the compiled kernels; on two feet
        the kernel's exact optimum of (16) (previous tick's active set, or none active)
        stands when it is one, else OSQP answers."""
        ws = workspace or self._offline
        plant = self.model.plant_terms(x, self.feet, scratch=ws.plant)
        law = self._law_constants[variant or self.variant]
        a, T_f, H_tilde, b_eq, A_eq, com = kernels.tick_terms(plant, law, ref, integral_omega)
        if not self.uses_qp:  # (13)
            f = self.law.closed_form_wrench(plant[0]["sole_poses"][0, :, 3], com, b_eq)
            return a + T_f @ f, f, H_tilde, 1.0
        warm = np.zeros(6 * len(self.feet)) if warm_start is None else warm_start
        if len(self.feet) == 1:  # the authors' QP: small, posed in numpy (law.qp)
            terms = {"a": a, "T_f": T_f, "A_eq": A_eq, "b_eq": b_eq}
            rotation = plant[0]["sole_poses"][0, :, 0:3]
            H, g, A, b, C, d = self.law.qp(
                terms, self.sole_rows, [rotation], self.contact.regularisation
            )
            f, status = self.qp_wrenches(H, g, A, b, C, d, warm, ws)
            return a + T_f @ f, f, H_tilde, status
        H, g, C = kernels.contact_qp(plant, self.contact_constants, a, T_f)
        hint = self._no_active if ws.active is None else ws.active
        f, active, exact = compiled_exact_qp_solution(H, g, A_eq, b_eq, C, self.sole_bounds, hint)
        if exact:
            ws.active = active
            return a + T_f @ f, f, H_tilde, 1.0
        f, status = self._solve_with_osqp(H, g, A_eq, b_eq, C, self.sole_bounds, warm, ws)
        ws.active = active_rows(C, self.sole_bounds, f) if status else None
        return a + T_f @ f, f, H_tilde, status

    def qp_problem(
        self, x: np.ndarray, ref: np.ndarray, integral_omega: np.ndarray, variant: str | None = None
    ) -> tuple[np.ndarray, ...]:
        """QP (16) as a two-feet tick poses it at state ``x``: (H, g, A_eq, b_eq, C, d)
        of min 1/2 f^T H f + g^T f s.t. A_eq f = b_eq, C f <= d (the compiled path)."""
        plant = self.model.plant_terms(x, self.feet, scratch=self._offline.plant)
        law = self._law_constants[variant or self.variant]
        a, T_f, _, b_eq, A_eq, _ = kernels.tick_terms(plant, law, ref, integral_omega)
        H, g, C = kernels.contact_qp(plant, self.contact_constants, a, T_f)
        return H, g, A_eq, b_eq, C, self.sole_bounds

    def _update(self, context, state, advance=True):
        slices = self._slices
        group = context.get_discrete_state(self._group).get_value().copy()
        integral = group[slices["integral"]]
        variant = None
        if self._law.HasValue(context):
            variant = "stable" if self._law.Eval(context)[0] >= 0.5 else "classical"
        ws = self._scratch(context)
        x = self._state.Eval(context)
        tau, f, H_tilde, status = self.tick(
            x,
            self._ref.Eval(context),
            integral,
            context.get_time(),
            group[slices["contact_wrench"]],
            ws,
            variant,
        )
        if advance:
            group[slices["qp_failures"]] = qp_failure_policy(
                context.get_time(),
                status > 0.5,
                group[slices["qp_failures"]],
                max_ticks=self.contact.max_qp_failure_ticks,
                what="the contact QP (16)",
                cause=ws.failure_cause,
            )
        group[slices["momentum_error"]] = H_tilde
        e = x[self.model.joint_q] - self.q_d
        group[slices["joint_error_norm"]] = math.sqrt(e @ e)
        group[slices["qp_status"]] = status
        if advance:
            group[slices["integral"]] = integral + self.period_s * H_tilde[3:6]
        group[slices["contact_wrench"]] = f
        state.set_value(self._tau, tau)
        state.set_value(self._group, group)


class ContinuousMomentumBalancer(LeafSystem):
    """A one-foot ``MomentumBalancer`` evaluated continuously (the paper's ode15s setup):
    the torques are a function of the inputs (direct feedthrough; a cache entry on the
    inputs and the state, shared by the derivatives and every output) and the classical
    law's integral of H~^omega is a continuous state.

    Ports: ``MomentumBalancer``'s (``qp_status`` reads 1, ``qp_failures`` 0: no QP on one
    foot). ``balancer``: the discrete balancer whose law and model it evaluates (its
    period is not used)."""

    OUTPUTS = MomentumBalancer.OUTPUTS
    period_s = 0.0

    def __init__(self, balancer: MomentumBalancer) -> None:
        super().__init__()
        if len(balancer.feet) != 1:
            raise ValueError("the continuous balancer stands on one foot (no QP (16))")
        self.balancer = b = balancer
        self.model, self.law, self.feet, self.q_d, self.n = b.model, b.law, b.feet, b.q_d, b.n
        self.variant = b.variant
        self._state = self.DeclareVectorInputPort("state", b.model.nq + b.model.nv)
        self._ref = self.DeclareVectorInputPort("com_reference", 9)
        self._law = self.DeclareVectorInputPort("law", 1)
        self.DeclareContinuousState(3)  # int H~^omega (the classical law's)
        self._tick = self.DeclareCacheEntry(
            description="balancer tick",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(None),
                calc=lambda c, value: value.set_value(self._evaluate(c)),
            ),
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xc_ticket()},
        )
        ticket = {self._tick.ticket()}
        outputs = {
            "joint_torque": (self.n, lambda t: t[0]),
            "contact_wrench": (6, lambda t: t[1]),
            "momentum_error": (6, lambda t: t[2]),
            "joint_error_norm": (1, lambda t: t[3]),
            "qp_status": (1, lambda t: np.ones(1)),
            "qp_failures": (2, lambda t: np.zeros(2)),
        }
        for name, (size, part) in outputs.items():
            self.DeclareVectorOutputPort(
                name,
                size,
                lambda c, out, part=part: out.SetFromVector(part(self._tick.Eval(c))),
                prerequisites_of_calc=ticket,
            )
        self._scratch = declare_scratch(self, b.new_workspace)

    def _evaluate(self, context):
        variant = None
        if self._law.HasValue(context):
            variant = "stable" if self._law.Eval(context)[0] >= 0.5 else "classical"
        x = self._state.Eval(context)
        integral = context.get_continuous_state_vector().CopyToVector()
        tau, f, H_tilde, _ = self.balancer.tick(
            x, self._ref.Eval(context), integral, workspace=self._scratch(context), variant=variant
        )
        e = x[self.model.joint_q] - self.q_d
        return tau, f, H_tilde, np.array([math.sqrt(e @ e)])

    def DoCalcTimeDerivatives(self, context: Context, derivatives: Any) -> None:
        derivatives.get_mutable_vector().SetFromVector(self._tick.Eval(context)[2][3:6])
