"""Jet-powered humanoid flight (Pucci et al. 2017) as Drake systems: the thrust
integrator, the momentum controller, the shared model evaluation, the torque loop and the
jets' faults.

- ``ThrustRateIntegrator``: T_{k+1} = clamp(T_k + h u1_k, T_min, T_max), input u1 = T_dot
  (C++ blocks).
- ``MomentumFlightController``: ``law.FlightLaw`` (eqs. (6), (10), (14), I of (18), (20)
  or (21), QP (23)) ticking through the compiled ``kernels.flight_tick``: QP (23)'s exact
  KKT solution when that is the optimum, else OSQP (built once, updated in place,
  warm-started, status checked); ``solver="exact"`` instead satisfies (15) exactly
  (minimum norm, posture in the null space) for checking Theorem 1.
- ``ModelQuantities``: the controller model's quantities at the measured state, one
  evaluation for the controller and the torque loop whenever both tick.
- ``JointVelocityTorqueLoop``: (24)-(25), high-gain tracking of u2* = s_dot*.
- ``JetFaults``: the scenario's jet faults between the thrust state and the jets.

Units: T in N, u1 in N/s, joint velocities in rad/s, torques in N m, momenta in kg m/s
and kg m^2/s. Each system keeps its plant context and QP as per-context scratch that
every tick overwrites: nothing that matters between ticks lives outside the Drake context.
"""

from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.solvers import MathematicalProgram
from pydrake.symbolic import MakeVectorVariable
from pydrake.symbolic import max as max_
from pydrake.symbolic import min as min_
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Multiplexer, SymbolicVectorSystem

from drake_flight.core.constants import GRAVITY
from drake_flight.core.errors import qp_failure_cause
from drake_flight.core.faults import FaultKind
from drake_flight.core.kernels import argument_types, compile_side_by_side, readonly
from drake_flight.core.osqp import (
    active_rows,
    box_active,
    exact_box_qp_solution,
    exact_qp_solution,
    osqp,
    qp_failure_policy,
)
from drake_flight.core.outputs import declare_output_group
from drake_flight.core.scratch import declare_scratch
from drake_flight.flying_humanoid import kernels
from drake_flight.flying_humanoid.law import (
    INTEGRAL_FORMS,
    JOINT_LIMIT_HORIZON_S,
    FlightGains,
    FlightLaw,
    torque_loop,
)
from drake_flight.flying_humanoid.model import FlyingHumanoidModel, HumanoidQuantities


class ThrustRateIntegrator(Diagram):
    """Jet thrusts T (k, N) integrating the rate input u1 = T_dot (N/s) every ``period_s``:
    T_{j+1} = clamp(T_j + h u1_j, T_min, T_max), from ``initial_thrust_N``.

    Ports: input ``thrust_rate`` (k) and, with ``cap_input``, ``max_thrust`` (k, N: a
    lower upper limit, e.g. a jet fault the controller is told of; then it must be
    connected); output ``thrust`` (k, held state). All C++: a discrete
    ``SymbolicVectorSystem`` whose state is T - T(0) (so every new context starts at
    ``initial_thrust_N``).
    """

    def __init__(
        self,
        *,
        min_thrust_N: ArrayLike,
        max_thrust_N: ArrayLike,
        period_s: float,
        initial_thrust_N: ArrayLike,
        cap_input: bool = False,
    ) -> None:
        super().__init__()
        self.lo, self.hi = np.asarray(min_thrust_N, float), np.asarray(max_thrust_N, float)
        self.period_s = float(period_s)
        self.initial_thrust = np.clip(np.asarray(initial_thrust_N, float), self.lo, self.hi)
        k = len(self.lo)
        z, u1 = MakeVectorVariable(k, "z"), MakeVectorVariable(k, "u1")
        cap = MakeVectorVariable(k, "max_thrust")
        inputs = np.concatenate([u1, cap]) if cap_input else u1
        T = [z[i] + float(self.initial_thrust[i]) for i in range(k)]
        upper = [min_(self.hi[i], cap[i]) if cap_input else self.hi[i] for i in range(k)]
        T_next = [
            min_(max_(T[i] + self.period_s * u1[i], self.lo[i]), upper[i]) - self.initial_thrust[i]
            for i in range(k)
        ]
        builder = DiagramBuilder()
        system = builder.AddNamedSystem(
            "integrator",
            SymbolicVectorSystem(
                state=z, input=inputs, dynamics=T_next, output=T, time_period=self.period_s
            ),
        )
        if cap_input:
            stacked = builder.AddNamedSystem("inputs", Multiplexer([k, k]))
            builder.Connect(stacked.get_output_port(), system.get_input_port())
            builder.ExportInput(stacked.get_input_port(0), "thrust_rate")
            builder.ExportInput(stacked.get_input_port(1), "max_thrust")
        else:
            builder.ExportInput(system.get_input_port(), "thrust_rate")
        builder.ExportOutput(system.get_output_port(), "thrust")
        builder.BuildInto(self)
        self.set_name("thrust_integrator")

    def thrust(
        self, T: np.ndarray, u1: ArrayLike, max_thrust: ArrayLike | None = None
    ) -> np.ndarray:
        """The next thrust (numpy; the same maths)."""
        hi = self.hi if max_thrust is None else np.minimum(self.hi, max_thrust)
        return np.minimum(np.maximum(T + self.period_s * np.asarray(u1), self.lo), hi)


class MomentumFlightController(LeafSystem):
    """Momentum control of a jet-powered humanoid, Pucci et al. 2017, Theorem 1 and QP (23).

    Input ports: ``state`` (plant state, nq + nv), ``thrust`` (k, N),
    ``com_reference`` (12: r, r_dot, r_ddot, r_dddot), ``orientation_reference`` (4,
    quaternion of R_d; used by I of (20), (21)), ``max_thrust`` (k, N, optional: the
    jets' upper limits when a fault is known; unconnected: ``max_thrust_N``),
    ``quantities`` (optional: ``ModelQuantities``' output at the same state and thrust,
    shared with the torque loop; unconnected: the controller evaluates its model).
    Output ports (held discrete state): ``thrust_rate`` u1* (k, N/s),
    ``joint_velocity_reference`` u2* (n, rad/s), ``momentum`` h and
    ``momentum_reference`` h_d (6, linear first), ``momentum_error`` h_tilde (6),
    ``xi`` xi_tilde (6), ``integral_term`` I (6), ``qp_status`` (1: 1 solved, 0 failed),
    ``qp_failures`` (2: failed ticks in a row, in total) and ``qp_iterations`` (1, OSQP
    iterations; 0: answered by the exact short-cut). A failed solve keeps the last good
    (u1, u2) for at most ``max_qp_failure_ticks`` ticks in a row; one more stops the run
    with a ``QpFailure`` naming the likely cause. (No wall-clock values: solve times are
    the benchmarks'.)

    ``model``: a ``FlyingHumanoidModel`` of the controller's own plant;
    ``model_error_factor`` scales its mass, M, C v + G and J_h (1.1 in Sec. IV-C);
    ``integral_form``: "18", "20" or "21"; ``posture_reference``: s_r (n, rad);
    ``joint_limits``: (lower, upper) joint positions (rad): u2 is bounded so that the
    joints would reach them no sooner than ``law.JOINT_LIMIT_HORIZON_S`` (an addition to
    (23c)).
    """

    OUTPUTS = (
        *((name, 6) for name in kernels.DIAGNOSTICS.names),
        ("qp_status", 1),
        ("qp_failures", 2),
        ("qp_iterations", 1),
    )

    def __init__(
        self,
        *,
        model: FlyingHumanoidModel,
        gains: FlightGains,
        period_s: float = 0.001,
        integral_form: str = "18",
        model_error_factor: float = 1.0,
        posture_reference: ArrayLike,
        min_thrust_N: ArrayLike,
        max_thrust_N: ArrayLike,
        joint_limits: tuple[ArrayLike, ArrayLike] | None = None,
        solver: str = "qp",
        max_qp_failure_ticks: int = 100,
    ) -> None:
        super().__init__()
        if integral_form not in INTEGRAL_FORMS:
            raise ValueError(f"integral_form must be one of {INTEGRAL_FORMS}")
        self.model, self.gains, self.period_s = model, gains, float(period_s)
        self.solver = solver
        self.max_qp_failure_ticks = int(max_qp_failure_ticks)
        self.law = law = FlightLaw(
            gains=gains,
            joint_q=model.joint_q,
            joint_v=model.joint_v,
            nq=model.nq,
            period_s=period_s,
            integral_form=integral_form,
            model_error_factor=model_error_factor,
            posture_reference=posture_reference,
            min_thrust_N=min_thrust_N,
            max_thrust_N=max_thrust_N,
            joint_limits=joint_limits,
        )
        self.k, self.n = law.k, law.n
        self.dims = {"k": self.k, "n": self.n, "u": self.k + self.n}
        self.constants = kernels.FLIGHT.pack(
            self.dims,
            factor=law.factor,
            form=INTEGRAL_FORMS.index(integral_form),
            gravity=GRAVITY,
            K_P=law.K_P,
            K_D=law.K_D,
            K_tilde=law.K_tilde,
            posture_gains=law.posture_gains,
            s_r=law.s_r,
            Q=law.Q,
            lambda_m=gains.lambda_m,
            lambda_p=gains.lambda_p,
            T_lo=law.T_lo,
            max_thrust_rate=gains.max_thrust_rate_N_s,
            max_joint_velocity=gains.max_joint_velocity_rad_s,
            s_lo=law.s_lo,
            s_hi=law.s_hi,
            horizon_s=JOINT_LIMIT_HORIZON_S,
            period_s=period_s,
            nq=model.nq,
            joint_q=model.joint_q,
            joint_v=model.joint_v,
        )
        k = self.k
        self._state = self.DeclareVectorInputPort("state", model.nq + model.nv)
        self._thrust = self.DeclareVectorInputPort("thrust", k)
        self._ref = self.DeclareVectorInputPort("com_reference", 12)
        self._R_d = self.DeclareVectorInputPort("orientation_reference", 4)
        # optional: the jets' upper thrust limits as the controller knows them (faults)
        self._max_thrust = self.DeclareVectorInputPort("max_thrust", k)
        self._quantities = self.DeclareAbstractInputPort(
            "quantities", AbstractValue.Make(HumanoidQuantities(None))
        )
        self._u1 = self.DeclareDiscreteState(k)
        self._u2 = self.DeclareDiscreteState(self.n)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
        # at initialisation the outputs (and so the t = 0 log) hold what the controller
        # computes at the initial state; the integral and failure count wait for the tick.
        # An unrestricted update: the Simulator runs those before the discrete ones, so
        # the torque loop's initialisation reads these u2
        self.DeclareInitializationUnrestrictedUpdateEvent(
            lambda context, state: self._update(
                context, state.get_mutable_discrete_state(), advance=False
            )
        )
        self.DeclareStateOutputPort("thrust_rate", self._u1)
        self.DeclareStateOutputPort("joint_velocity_reference", self._u2)
        # the diagnostics and the integral of h_tilde in one state group (one read and
        # one write per tick)
        self._diagnostics, self._slices = declare_output_group(
            self, self.OUTPUTS, internal=(("integral", 6),)
        )
        # QP (23), built once per context (scratch); costs and bounds are updated in place
        # every tick. The solver and its options are read-only, shared.
        self.osqp, self.options = osqp(eps=1e-5)
        self._scratch = declare_scratch(self, self.new_workspace)
        self._offline = self.new_workspace()  # for calls outside a simulation
        # compile or load the tick now, with a simulation's argument types (port values
        # and the integral, a slice of the state group's copy, are writeable)
        x0 = model.plant.GetPositionsAndVelocities(model.context)
        T0 = np.clip(np.zeros(k), law.T_lo, law.T_hi)
        self.tick(
            model.compute(x0, T0, dynamics=False),
            x0,
            T0,
            np.zeros(12),
            np.array([1.0, 0, 0, 0]),
            np.zeros(6),
            self.new_workspace(),
        )

    def new_workspace(self) -> SimpleNamespace:
        """Scratch of one context: the model's plant scratch, the QP (23) (program,
        decision variables u = (u1, u2), cost and bounds), the tick's
        ``kernels.FLIGHT_WORKSPACE`` and the last good u."""
        n = self.k + self.n
        prog = MathematicalProgram()
        u = prog.NewContinuousVariables(n, "u")
        cost = prog.AddQuadraticCost(np.eye(n), np.zeros(n), u, is_convex=True)
        bounds = prog.AddBoundingBoxConstraint(-np.ones(n), np.ones(n), u)
        tick = kernels.FLIGHT_WORKSPACE.zeros(self.dims)
        return SimpleNamespace(
            plant=self.model.new_scratch(),
            prog=prog,
            u=u,
            cost=cost,
            bounds=bounds,
            active=None,
            last_u=np.zeros(n),
            tick=tick,
            fields={name: tick[name][0] for name in kernels.FLIGHT_WORKSPACE.names},
        )

    def terms(
        self,
        x: np.ndarray,
        T: np.ndarray,
        ref: np.ndarray,
        q_Rd: np.ndarray,
        integral: np.ndarray,
        workspace: SimpleNamespace | None = None,
        quantities: Any = None,
    ) -> dict:
        """``law.FlightLaw.terms`` at one state (readable numpy; ``tick`` is the compiled
        path). ``quantities``: the model's at (x, T) if already evaluated."""
        ws = workspace or self._offline
        mq = quantities or self.model.compute(x, T, dynamics=False, scratch=ws.plant)
        return self.law.terms(mq, x, T, ref, q_Rd, integral)

    def solve(
        self,
        t: float,
        terms: dict,
        T: np.ndarray,
        warm_start: np.ndarray | None,
        s: np.ndarray | None = None,
        workspace: SimpleNamespace | None = None,
        T_max: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, int, str]:
        """(u1, u2, iterations, failure cause): QP (23) (``law.FlightLaw.qp``), or (15)
        exactly (0 iterations); a failed solve returns the ``warm_start`` and its cause
        ("" if solved). The QP first tries its exact KKT solution with no bound or the
        previous tick's bounds active (``core.osqp.exact_qp_solution``; 0 iterations),
        else OSQP."""
        k = self.k
        ws = workspace or self._offline
        warm_start = np.zeros(k + self.n) if warm_start is None else warm_start
        if self.solver == "exact":
            u = self.law.exact(terms)
            return u[:k], u[k:], 0, ""
        H, c, lo, hi = self.law.qp(terms, T, s, T_max)
        ws.cost.evaluator().UpdateCoefficients(H, c, 0.0, True)  # convex by construction
        size = len(c)  # the box as rows [1; -1] u <= [hi; -lo] for the short-cut
        rows, bounds = np.vstack([np.eye(size), -np.eye(size)]), np.concatenate([hi, -lo])
        exact = exact_qp_solution(H, c, np.zeros((0, size)), np.zeros(0), rows, bounds, ws.active)
        if exact is not None:
            u, ws.active = exact
            return u[:k], u[k:], 0, ""
        ws.bounds.evaluator().set_bounds(lo, hi)
        result = self.osqp.Solve(ws.prog, warm_start, self.options)
        iterations = result.get_solver_details().iter
        if not result.is_success():
            ws.active = None
            return (
                warm_start[:k],
                warm_start[k:],
                iterations,
                qp_failure_cause(result.get_solution_result()),
            )
        u = result.GetSolution(ws.u)
        ws.active = active_rows(rows, bounds, u)
        return u[:k], u[k:], iterations, ""

    def tick(
        self,
        quantities: Any,
        x: np.ndarray,
        T: np.ndarray,
        ref: np.ndarray,
        q_Rd: np.ndarray,
        integral: np.ndarray,
        workspace: SimpleNamespace,
        T_max: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, int, str, dict]:
        """(u1, u2, iterations, failure cause, diagnostics) of one tick, QP form: the
        compiled ``kernels.flight_tick``, OSQP only when its exact short-cut is not the
        optimum (``iterations`` 0 otherwise); a failed solve returns the workspace's last
        good (u1, u2). ``diagnostics``: {name of ``kernels.DIAGNOSTICS``: value}."""
        ws, k = workspace, self.k
        f = ws.fields
        kernels.flight_tick(
            self.constants,
            quantities.record,
            x,
            T,
            self.law.T_hi if T_max is None else T_max,
            ref,
            q_Rd,
            integral,
            ws.tick,
        )
        u, active, exact = exact_box_qp_solution(f["H"], f["c"], f["lo"], f["hi"], f["hint"])
        d = f["diagnostics"].copy()
        diagnostics = {name: d[rows] for name, rows in kernels.DIAGNOSTICS.slices().items()}
        if exact:
            f["u"][:], f["hint"][:] = u, active
            return u[:k].copy(), u[k:].copy(), 0, "", diagnostics
        ws.cost.evaluator().UpdateCoefficients(f["H"], f["c"], 0.0, True)  # convex
        ws.bounds.evaluator().set_bounds(f["lo"], f["hi"])
        result = self.osqp.Solve(ws.prog, ws.last_u, self.options)
        iterations = result.get_solver_details().iter
        if not result.is_success():
            f["hint"][:] = 0
            return (
                ws.last_u[:k],
                ws.last_u[k:],
                iterations,
                qp_failure_cause(result.get_solution_result()),
                diagnostics,
            )
        u = result.GetSolution(ws.u)
        f["hint"][:] = box_active(f["lo"], f["hi"], u)
        return u[:k], u[k:], iterations, "", diagnostics

    def _update(self, context, state, advance=True):
        x, T = self._state.Eval(context), self._thrust.Eval(context)
        ws = self._scratch(context)
        slices = self._slices
        diagnostics = context.get_discrete_state(self._diagnostics).get_value().copy()
        integral = diagnostics[slices["integral"]].copy()
        mq = (
            self._quantities.Eval(context)
            if self._quantities.HasValue(context)
            else self.model.compute(x, T, dynamics=False, scratch=ws.plant)
        )
        ref, q_Rd = self._ref.Eval(context), self._R_d.Eval(context)
        ws.last_u = np.concatenate(
            [
                context.get_discrete_state(self._u1).get_value(),
                context.get_discrete_state(self._u2).get_value(),
            ]
        )
        T_max = (
            np.minimum(self.law.T_hi, self._max_thrust.Eval(context))
            if self._max_thrust.HasValue(context)
            else None
        )
        if self.solver == "qp":
            u1, u2, iterations, cause, out = self.tick(mq, x, T, ref, q_Rd, integral, ws, T_max)
        else:  # (15) exactly, readable
            terms = self.law.terms(mq, x, T, ref, q_Rd, integral)
            u1, u2, iterations, cause = self.solve(
                context.get_time(), terms, T, ws.last_u, x[self.model.joint_q], ws, T_max
            )
            out = dict(
                momentum=terms["h"],
                momentum_reference=terms["h_d"],
                momentum_error=terms["h_tilde"],
                xi=terms["xi"],
                integral_term=terms["I"],
            )
        if advance:
            diagnostics[slices["qp_failures"]] = qp_failure_policy(
                context.get_time(),
                not cause,
                diagnostics[slices["qp_failures"]],
                max_ticks=self.max_qp_failure_ticks,
                what="the momentum QP (23)",
                cause=cause,
            )
            diagnostics[slices["integral"]] = integral + self.period_s * out["momentum_error"]
        for name in kernels.DIAGNOSTICS.names:
            diagnostics[slices[name]] = out[name]
        diagnostics[slices["qp_status"]] = 0.0 if cause else 1.0
        diagnostics[slices["qp_iterations"]] = iterations
        state.set_value(self._u1, u1)
        state.set_value(self._u2, u2)
        state.set_value(self._diagnostics, diagnostics)


class ModelQuantities(LeafSystem):
    """The controller model's ``HumanoidQuantities`` (``FlyingHumanoidModel.compute``,
    b included) at the measured state and thrust, for the momentum controller and the
    torque loop: Drake caches the output, so when both tick at one time they read one
    evaluation.

    Ports: inputs ``state`` (nq + nv), ``thrust`` (k, N); output ``quantities``
    (abstract ``HumanoidQuantities``; recomputed only when an input changes)."""

    def __init__(self, *, model: FlyingHumanoidModel) -> None:
        super().__init__()
        self.model = model
        self._state = self.DeclareVectorInputPort("state", model.nq + model.nv)
        self._thrust = self.DeclareVectorInputPort("thrust", len(model.jets))
        self._scratch = declare_scratch(self, model.new_scratch)
        self.DeclareAbstractOutputPort(
            "quantities",
            lambda: AbstractValue.Make(HumanoidQuantities(None)),
            self._calc,
            prerequisites_of_calc={self._state.ticket(), self._thrust.ticket()},
        )

    def _calc(self, context, output):
        output.set_value(
            self.model.compute(
                self._state.Eval(context),
                self._thrust.Eval(context),
                scratch=self._scratch(context),
            )
        )


class JointVelocityTorqueLoop(LeafSystem):
    """High-gain joint-velocity loop (24)-(25) of Pucci et al. 2017.

    tau = b_bar + M_bar (K_P^s (u2* - s_dot) + K_I^s int (u2* - s_dot)), with M_bar, b_bar
    of (24b) from the controller's model (scaled by ``model_error_factor``).
    Ports: inputs ``state``, ``thrust`` (k), ``joint_velocity_reference`` (n), optional
    ``quantities`` (``ModelQuantities``' output; unconnected: the loop evaluates its
    model); output ``joint_torque`` (n, N m, held). Defaults K_I^s = 1e3,
    K_P^s = 2 sqrt(K_I^s). ``quantities_period_s`` > 0: read ``quantities`` only on the
    ticks at whole multiples of it (those where the momentum controller, ticking at that
    period, has them evaluated anyway) and evaluate M, b, f alone on the others; 0
    (default): on every tick.
    """

    def __init__(
        self,
        *,
        model: Any,
        period_s: float = 0.001,
        k_i: float = 1e3,
        k_p: float | None = None,
        model_error_factor: float = 1.0,
        quantities_period_s: float = 0.0,
    ) -> None:
        super().__init__()
        self.model, self.period_s, self.factor = model, float(period_s), float(model_error_factor)
        self.quantities_period_s = float(quantities_period_s)
        self.k_i, self.k_p = float(k_i), 2 * np.sqrt(k_i) if k_p is None else float(k_p)
        self.constants = kernels.TORQUE_LOOP.pack(
            {"n": len(model.joint_v)},
            factor=self.factor,
            k_p=self.k_p,
            k_i=self.k_i,
            joint_v=model.joint_v,
        )
        n, k = len(model.joint_v), len(model.jets)
        self._state = self.DeclareVectorInputPort("state", model.nq + model.nv)
        self._thrust = self.DeclareVectorInputPort("thrust", k)
        self._u2 = self.DeclareVectorInputPort("joint_velocity_reference", n)
        self._quantities = self.DeclareAbstractInputPort(
            "quantities", AbstractValue.Make(HumanoidQuantities(None))
        )
        self._integral = self.DeclareDiscreteState(n)
        self._tau = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
        # at initialisation: the torque the t = 0 tick computes (from the controller's
        # initial u2), the integral left for the tick
        self.DeclareInitializationDiscreteUpdateEvent(
            lambda context, state: self._update(context, state, advance=False)
        )
        self.DeclareStateOutputPort("joint_torque", self._tau)
        self._scratch = declare_scratch(self, model.new_scratch)
        # compile or load the kernel now, with a simulation's argument types (the
        # integral comes read-only from Drake)
        x0 = model.plant.GetPositionsAndVelocities(model.context)
        self.torque(x0, np.zeros(k), np.zeros(n), readonly(np.zeros(n)))

    def torque(
        self,
        x: np.ndarray,
        T: np.ndarray,
        u2: np.ndarray,
        integral: np.ndarray,
        scratch: Any = None,
        quantities: Any = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(tau, u2 - s_dot) of (24)-(25) at plant state ``x``, through the compiled
        ``kernels.torque_loop_kernel`` (``torque_reference``: the readable
        ``law.torque_loop``); ``quantities``: the model's at (x, T) if already evaluated,
        else M, b, f come from ``FlyingHumanoidModel.torque_loop_terms``."""
        M, b, f = (
            (quantities.M, quantities.b, quantities.f)
            if quantities is not None
            else self.model.torque_loop_terms(x, T, scratch=scratch)
        )
        return kernels.torque_loop_kernel(self.constants, M, b, f, x[self.model.nq :], u2, integral)

    def torque_reference(
        self,
        x: np.ndarray,
        T: np.ndarray,
        u2: np.ndarray,
        integral: np.ndarray,
        scratch: Any = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``torque`` in readable numpy (``law.torque_loop`` on ``compute``'s M, b, f)."""
        mq = self.model.compute(x, T, scratch=scratch)
        return torque_loop(
            mq.M,
            mq.b,
            mq.f,
            self.model.joint_v,
            self.factor,
            self.k_p,
            self.k_i,
            x[self.model.nq :],
            u2,
            integral,
        )

    def reads_quantities(self, t: float) -> bool:
        """Whether the tick at time ``t`` (s) reads the ``quantities`` input (when
        connected): every tick, or those at multiples of ``quantities_period_s``."""
        period = self.quantities_period_s
        return period <= 0 or abs(t - round(t / period) * period) <= 1e-9 * max(1.0, t)

    def _update(self, context, state, advance=True):
        integral = context.get_discrete_state(self._integral).get_value()
        shared = None  # (HasValue evaluates a connected port: asked only when it is read)
        if self.reads_quantities(context.get_time()) and self._quantities.HasValue(context):
            shared = self._quantities.Eval(context)
        tau, error = self.torque(
            self._state.Eval(context),
            self._thrust.Eval(context),
            self._u2.Eval(context),
            integral,
            self._scratch(context),
            shared,
        )
        if advance:
            state.set_value(self._integral, integral + self.period_s * error)
        state.set_value(self._tau, tau)


def compile_flight_kernels(model: FlyingHumanoidModel) -> None:
    """Compile (or load) the flyer's kernels for a simulation's argument types before
    their first use: the model's ``model_terms`` and the torque loop's kernel (on its own
    terms and on the shared quantities) here, the momentum controller's ``flight_tick``
    and its box QP side by side (``core.kernels.compile_side_by_side``; about 9 s of
    compiling each on this project's 2-core machine)."""
    k, n, nv, plant = len(model.jets), len(model.joint_v), model.nv, model.plant
    x = plant.GetPositionsAndVelocities(model.context)
    T, dims = np.zeros(k), {"k": k, "n": n, "u": k + n}
    record = kernels.QUANTITIES.zeros(model.dims)
    shared = HumanoidQuantities(record)
    own = (plant.CalcMassMatrix(model.context), np.zeros(nv), np.zeros(nv))
    loop = kernels.TORQUE_LOOP.zeros({"n": n})
    integral = readonly(np.zeros(n))
    here = [
        (
            kernels.model_terms,
            argument_types(
                record, x, np.zeros((k, 6, nv)), np.zeros((k, 3, 4)), model.jet_constants, T
            ),
        )
    ]
    tick = argument_types(
        kernels.FLIGHT.zeros(dims),
        record,
        x,
        T,
        T,
        np.zeros(12),
        np.zeros(4),
        np.zeros(6),
        kernels.FLIGHT_WORKSPACE.zeros(dims),
    )
    workspace = kernels.FLIGHT_WORKSPACE.zeros(dims)
    box = [workspace[name][0] for name in ("H", "c", "lo", "hi", "hint")]
    here += [
        (
            kernels.torque_loop_kernel,
            argument_types(loop, M, b, f, x[model.nq :], np.zeros(n), integral),
        )
        for M, b, f in (own, (shared.M, shared.b, shared.f))
    ]
    there = [(kernels.flight_tick, tick), (exact_box_qp_solution, argument_types(*box))]
    compile_side_by_side(here, there)


#: The flying humanoid's jet fault kinds (targets are jet numbers, in the robot YAML's order).
JET_FAULTS = {
    "jet_off": FaultKind("the jet gives no thrust", "jet", can_be_known=True),
    "jet_cap": FaultKind(
        "the jet's thrust is capped at this fraction of its maximum",
        "jet",
        1,
        "the fraction, in [0, 1]",
        can_be_known=True,
    ),
}


class JetFaults(LeafSystem):
    """The scenario's jet faults between the thrust state and the jets: inputs ``thrust``
    (k, N) and, optional, ``operator_mask`` (k: 0 for a jet an operator failed, 1
    otherwise), outputs ``applied`` (k: min(T, cap) times the mask, 0 when off) and
    ``max_thrust`` (k: the caps the controller is told of, else ``max_thrust_N``)."""

    def __init__(self, *, max_thrust_N: ArrayLike, faults: list) -> None:
        super().__init__()
        self.max_thrust = np.asarray(max_thrust_N, float)
        self.faults = tuple(f for f in faults if f.kind in JET_FAULTS)
        k = len(self.max_thrust)
        self._T = self.DeclareVectorInputPort("thrust", k)
        self._mask = self.DeclareVectorInputPort("operator_mask", k)
        self.DeclareVectorOutputPort("applied", k, self._applied)
        self.DeclareVectorOutputPort(
            "max_thrust",
            k,
            lambda c, out: out.SetFromVector(self.caps(c.get_time(), known_only=True)),
        )

    def _applied(self, context, output):
        applied = np.minimum(self._T.Eval(context), self.caps(context.get_time()))
        if self._mask.HasValue(context):
            applied = applied * self._mask.Eval(context)
        output.SetFromVector(applied)

    def caps(self, t: float, known_only: bool = False) -> np.ndarray:
        caps = self.max_thrust.copy()
        for f in self.faults:
            if f.active(t) and (f.controller_knows or not known_only):
                fraction = 0.0 if f.kind == "jet_off" else f.value[0]
                caps[f.target - 1] = min(
                    caps[f.target - 1], fraction * self.max_thrust[f.target - 1]
                )
        return caps
