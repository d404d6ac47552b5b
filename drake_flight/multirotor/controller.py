"""Zero-moment-direction controller of Michieletto et al. 2020, eqs. (22)-(38), Remark 3.

``ZeroMomentLaw`` is the control law as plain maths (no Drake): given the controller
state x_c = (q_d, f), the measured plant state and the references it returns the rotor
inputs u (22), the controller state derivative (26), (29) and the diagnostics.
``ZeroMomentController`` wraps it as a Drake LeafSystem, discrete (default 500 Hz) or
continuous (``period_s=0``, for analysis: linearisation, Fact 1).

Corrections to the printed equations (checked in tests against finite differences):
the printed (35) and (36) are identical and (35) has the sign of k_pp^2/m flipped, and
kappa of (38) has the opposite sign of the one (A.1)-(A.2) need. Here, with k1 of (34),
    kappa = +2/f d*^T R_d^T nu,
    k2    = -(k1 k_pp + kappa k_pd k_pp / m),
    k3    = k_pd k_pp / m - k1 k_pd - kappa (k_pd^2/m - k_pp),
which make omega_dd of (33) equal d(omega_d)/dt along the model (App. A) on the set
Z_a where q = q_d. Off Z_a, Fact 1 (44) gains the term (k_pd/m)(R - R_d) d* f (App. A
uses (44) in (A.7) as if q = q_d); with it the exact derivative has
    k1 = (k_pd^2/m - k_pp)/m - (k_pd/m + k_delta) k_pd/m = -(k_pp + k_delta k_pd)/m
in front of (R - R_d) d* f instead of (34)'s k1 (k2..k4 keep (34)'s k1). With
Remark 3 (k_q > 0) omega_d also holds omega_d' of (67); omega_dd then adds the two terms
that omega_d' contributes to d(omega_d)/dt (the paper's (33) covers k_q = 0 only).
"""

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from drake_flight.core.errors import ConfigError, SimulationFailure
from drake_flight.core.quaternion import IDENTITY
from drake_flight.core.compiled import readonly
from drake_flight.core.scratch import declare_scratch
from drake_flight.core.vec3 import (
    conj as _conj, cross as _cross, dot as _dot, qmul as _qmul, rotate as _rotate)
from drake_flight.core.constants import GRAVITY
from drake_flight.core.state import STATE_SIZE, split_free_body_state
from drake_flight.multirotor import compiled_law
from drake_flight.multirotor.vehicle import ZeroMomentAllocation, zero_moment_allocation


@dataclass
class ZeroMomentGains:
    """Gains of eqs. (25), (30), (32), (67); defaults are the paper's Sec. 7 values."""

    k_pp: float = 12.0  # N/m
    k_pd: float = 8.0  # N s/m
    k_ap: float = 5.0  # N m
    k_ad: float = 2.5  # N m s
    k_delta: float = 1.3  # 1/s
    k_q: float = 0.0  # 1/s, Remark 3; used when the orientation_gain port is unconnected


@dataclass
class ZeroMomentOutput:
    """One evaluation of the law (all vectors numpy arrays, SI units)."""

    u: np.ndarray  # rotor inputs (n,), (rad/s)^2
    q_d_dot: np.ndarray  # (4,)
    f_dot: float  # N/s
    omega_d: np.ndarray  # (3,) rad/s, body
    omega_dd: np.ndarray  # (3,) rad/s^2
    f_delta: np.ndarray  # (3,) N, world
    q_delta: np.ndarray  # (4,)
    omega_delta: np.ndarray  # (3,) rad/s
    nu: np.ndarray  # (3,) N/s


class ZeroMomentLaw:
    """The control law; ``F``, ``M`` from ``control_matrices``, mass (kg), J (3x3 kg m^2)."""

    #: Readings of omega_dd (33)-(38): "exact" (the derivative, see the module docstring),
    #: "printed" (the coefficients as printed: k1 of (34), k2 = k3 of (35)-(36), k4 of
    #: (37), kappa of (38)) and "printed_k1" (the typos of (35), (36), (38) fixed, k1 of (34)).
    OMEGA_DD_FORMS = ("exact", "printed", "printed_k1")

    def __init__(self, *, F, M, mass_kg, inertia, gains, gravity=GRAVITY,
                 omega_dd_form="exact"):
        if omega_dd_form not in self.OMEGA_DD_FORMS:
            raise ValueError(f"omega_dd_form must be one of {self.OMEGA_DD_FORMS}")
        self.omega_dd_form = omega_dd_form
        self.F, self.M = np.asarray(F, float), np.asarray(M, float)
        self.m, self.J, self.g = float(mass_kg), np.asarray(inertia, float), float(gravity)
        self.J_list = self.J.tolist()
        self.gains = gains
        self._allocations = {}
        self._constants = {}  # (params, d*, health) as bytes -> ``tick``'s kernel constants

    def allocation(self, d_star, health=None):
        """``ZeroMomentAllocation`` for d* (memoised: it depends on d* only), or, with
        ``health`` (n: each rotor's thrust fraction, 0 for a lost one), the allocation of
        the commands over the remaining rotors (F, M with columns scaled by ``health``;
        ``ConfigError`` if Assumption 1 or d* fails for them)."""
        d = tuple(np.asarray(d_star, dtype=float).tolist())
        h = None if health is None or all(x == 1.0 for x in health) else tuple(
            float(x) for x in health)
        alloc = self._allocations.get((d, h))
        if alloc is None:
            if h is None:
                alloc = zero_moment_allocation(self.F, self.M, d)
            else:
                alive = np.nonzero(np.asarray(h) > 0)[0]
                scale = np.asarray(h)[alive]
                reduced = zero_moment_allocation(self.F[:, alive] * scale,
                                                 self.M[:, alive] * scale, d)
                u_bar, M_K_pinv = np.zeros(len(h)), np.zeros((len(h), 3))
                u_bar[alive], M_K_pinv[alive] = reduced.u_bar, reduced.M_K_pinv
                alloc = ZeroMomentAllocation(d_star=reduced.d_star, u_bar=u_bar,
                                             M_K_pinv=M_K_pinv)
            self._allocations[(d, h)] = alloc
        return alloc

    def evaluate(self, *, q_d, f, p, q, v, omega, p_r, d_star, q_r=IDENTITY, k_q=0.0,
                 health=None):
        """u (22), dx_c/dt (26), (29) and diagnostics, for omega in the body frame.

        Quaternions are (w, x, y, z) and taken as unit. Scalar float arithmetic on
        3-vectors (numpy costs ~1 us per small op; this runs at 500 Hz in a simulation);
        ``tests/reference_zero_moment_law.py`` holds the plain numpy transcription it is
        tested against.
        """
        G, m, g = self.gains, self.m, self.g
        kpp, kpd, kD, f = G.k_pp, G.k_pd, G.k_delta, float(f)
        alloc = self.allocation(d_star, health)
        d = alloc.d_star.tolist()
        q, q_d = q.tolist(), q_d.tolist()
        e_p = [a - b for a, b in zip(p.tolist(), p_r.tolist())]
        e_v = v.tolist()
        f_r = [-kpp * a - kpd * b for a, b in zip(e_p, e_v)]  # (25)
        f_r[2] += m * g
        Rd_d = _rotate(q_d, d)
        f_delta = [a * f - b for a, b in zip(Rd_d, f_r)]  # (27)
        c_p, c_v, c_f = kpd * kpp / m, kpd * kpd / m - kpp, kpd / m + kD
        nu = [c_p * a + c_v * b - c_f * c for a, b, c in zip(e_p, e_v, f_delta)]  # (30)
        a = _rotate(_conj(q_d), nu)  # R_d^T nu
        omega_d0 = [x / f for x in _cross(d, a)]  # (28)
        f_dot = _dot(Rd_d, nu)  # (29)
        # Remark 3, (65)-(67): restricted orientation stabilisation.
        q_dr = _qmul(_conj(q_r.tolist()), q_d)
        c_q = -k_q * _dot(d, q_dr[1:])
        omega_dp = [c_q * x for x in d]
        omega_d = [x + y for x, y in zip(omega_d0, omega_dp)]  # (66)
        # (33)-(38), corrected as in the module docstring (or as printed).
        k1_paper = c_v / m  # (34)
        if self.omega_dd_form == "printed":
            kappa = -2.0 * _dot(d, a) / f  # (38)
            k1 = k1_paper
            k2 = k3 = -(kpd * kpd * kpp / m ** 2 + kpp * kpp / m + kappa * c_p)  # (35)-(36)
            k4 = k1_paper + kpd * kD / m + kD * kD + kappa * c_f  # (37)
        else:
            k1 = c_v / m - c_f * kpd / m if self.omega_dd_form == "exact" else k1_paper
            kappa = 2.0 * _dot(d, a) / f
            k2 = -(k1_paper * kpp + kappa * c_p)
            k3 = c_p - k1_paper * kpd - kappa * c_v
            k4 = k1_paper + c_f * kD + kappa * c_f
        R_d_vec = _rotate(q, d)
        bracket = [k1 * (r - rd) * f + k2 * x + k3 * y + k4 * z
                   for r, rd, x, y, z in zip(R_d_vec, Rd_d, e_p, e_v, f_delta)]
        omega_dd = [x / f for x in _cross(d, _rotate(_conj(q_d), bracket))]
        if k_q != 0.0:
            w = q_dr[0]
            eps_dot = [0.5 * (w * x + y) for x, y in zip(omega_d, _cross(q_dr[1:], omega_d))]
            c = k_q * _dot(d, eps_dot)
            extra = _cross(d, _cross(omega_dp, a))
            omega_dd = [x - y / f - c * z for x, y, z in zip(omega_dd, extra, d)]
        # (31)-(32): attitude tracking.
        q_delta = _qmul(_conj(q_d), q)
        w_body = omega.tolist()
        omega_delta = [x - y for x, y in zip(w_body, omega_d)]
        J = self.J_list
        Jw = [J[0][0] * w_body[0] + J[0][1] * w_body[1] + J[0][2] * w_body[2],
              J[1][0] * w_body[0] + J[1][1] * w_body[1] + J[1][2] * w_body[2],
              J[2][0] * w_body[0] + J[2][1] * w_body[1] + J[2][2] * w_body[2]]
        gyro = _cross(w_body, Jw)
        Jdd = [J[i][0] * omega_dd[0] + J[i][1] * omega_dd[1] + J[i][2] * omega_dd[2]
               for i in range(3)]
        tau_r = np.array([-G.k_ap * e - G.k_ad * wd + gy + jd for e, wd, gy, jd in
                          zip(q_delta[1:], omega_delta, gyro, Jdd)])
        u = alloc.M_K_pinv @ tau_r + alloc.u_bar * f  # (22)
        q_d_dot = [0.5 * x for x in _qmul(q_d, [0.0] + omega_d)]  # (26)
        return ZeroMomentOutput(
            u=u, q_d_dot=np.array(q_d_dot), f_dot=f_dot, omega_d=np.array(omega_d),
            omega_dd=np.array(omega_dd), f_delta=np.array(f_delta),
            q_delta=np.array(q_delta), omega_delta=np.array(omega_delta), nu=np.array(nu))

    def kernel_params(self, period_s):
        """The ``params`` array of ``compiled_law.zero_moment_tick``."""
        G = self.gains
        return np.array([self.m, self.g, G.k_pp, G.k_pd, G.k_delta, G.k_ap, G.k_ad,
                         float(self.OMEGA_DD_FORMS.index(self.omega_dd_form)), period_s])

    def tick(self, params, x_c, state, p_r, d_star, q_r, k_q, health, out):
        """The compiled law (``compiled_law.zero_moment_tick``, the same maths as
        ``evaluate`` plus the discrete step of x_c over ``params``' period) into ``out``
        at the Drake free-body ``state``; ``health`` None: every rotor whole."""
        compiled_law.zero_moment_tick(self.kernel_constants(params, d_star, health), x_c,
                                      state, p_r, q_r, k_q, out)
        return out

    def kernel_constants(self, params, d_star, health=None):
        """The kernel's ``constants`` (``compiled_law.pack_constants``) for ``params``
        (``kernel_params``), d* and ``health``, memoised."""
        key = (params.tobytes(), d_star.tobytes(),
               None if health is None else health.tobytes())
        constants = self._constants.get(key)
        if constants is None:
            alloc = self.allocation(d_star, health)
            constants = self._constants[key] = compiled_law.pack_constants(
                params, self.J, alloc.d_star, alloc.u_bar, alloc.M_K_pinv)
        return constants


class ZeroMomentController(LeafSystem):
    """Zero-moment-direction multirotor controller (Michieletto et al. 2020).

    Input ports:
      - ``measured_state`` (13): Drake free-body state [q_WB (w,x,y,z), p_WB (m),
        w_WB (rad/s, world), v_WB (m/s)].
      - ``reference_position`` (3): p_r (m), world.
      - ``zero_moment_direction`` (3, optional): d* (unit, body frame); unconnected: the
        constructor's ``d_star``.
      - ``reference_orientation`` (4, optional): q_r (w,x,y,z) of Remark 3; unconnected:
        identity.
      - ``orientation_gain`` (1, optional): k_q (1/s) of (67); unconnected: gains.k_q.
      - ``rotor_health`` (n, optional): each rotor's thrust fraction as the controller
        knows it (0: lost); the allocation is then over the remaining rotors (a fault-
        aware controller); a set for which Assumption 1 fails stops the run.
    Output ports (in discrete mode all are discrete-state outputs, held between ticks):
      - ``rotor_command`` (n): u of (22), (rad/s)^2, u_i = sigma_i |omega_i| omega_i.
      - ``controller_state`` (5): x_c = [q_d (4), f (N)].
      - ``force_error`` (3) f_Delta (N), ``attitude_error`` (4) q_Delta,
        ``angular_velocity_error`` (3) omega_Delta (rad/s), ``desired_angular_velocity``
        (3) omega_d (rad/s), ``nu`` (3) (N/s), ``desired_angular_acceleration`` (3)
        omega_dd (rad/s^2); ``diagnostics`` (19): these six stacked in this order (one
        port for a logger).

    ``period_s`` > 0: discrete update at 1/period_s Hz (q_d advanced by the exact
    quaternion exponential, f by Euler); ``period_s`` = 0: continuous state (q_d, f).
    ``initial_force_N``: f(0) (the paper uses m g / 2). Set q_d(0) with
    ``set_controller_state``.
    """

    DIAGNOSTICS = (("force_error", 3, "f_delta"), ("attitude_error", 4, "q_delta"),
                   ("angular_velocity_error", 3, "omega_delta"),
                   ("desired_angular_velocity", 3, "omega_d"), ("nu", 3, "nu"),
                   ("desired_angular_acceleration", 3, "omega_dd"))

    def __init__(self, *, law, d_star, period_s=0.002, initial_force_N=None):
        super().__init__()
        self.law = law
        self.n = law.F.shape[1]
        self.period_s = float(period_s)
        self.d_star = law.allocation(d_star).d_star
        f0 = law.m * law.g / 2 if initial_force_N is None else float(initial_force_N)
        x_c0 = np.concatenate([IDENTITY, [f0]])
        self._state_in = self.DeclareVectorInputPort("measured_state", STATE_SIZE)
        self._p_r_in = self.DeclareVectorInputPort("reference_position", 3)
        self._d_in = self.DeclareVectorInputPort("zero_moment_direction", 3)
        self._q_r_in = self.DeclareVectorInputPort("reference_orientation", 4)
        self._k_q_in = self.DeclareVectorInputPort("orientation_gain", 1)
        self._health_in = self.DeclareVectorInputPort("rotor_health", self.n)
        if self.period_s > 0:
            self._xc = self.DeclareDiscreteState(x_c0)
            u0 = law.allocation(self.d_star).u_bar * f0
            self._u = self.DeclareDiscreteState(u0)
            # the diagnostics in one group (one write per tick), read by the loggers
            diagnostics0 = np.zeros(compiled_law.U - compiled_law.DIAGNOSTICS)
            diagnostics0[3] = 1.0  # q_delta = identity
            self._diag = self.DeclareDiscreteState(diagnostics0)
            self._params = law.kernel_params(self.period_s)
            self._scratch = declare_scratch(self, self._new_scratch)
            # compile (first use on this machine) or load the kernel now, not in the run
            hover = np.concatenate([IDENTITY, np.zeros(9)])
            law.tick(self._params, readonly(x_c0), hover, np.zeros(3), self.d_star, IDENTITY,
                     0.0, None, self._new_scratch().out)
            self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
            self._u_out = self.DeclareStateOutputPort("rotor_command", self._u)
            self._xc_out = self.DeclareStateOutputPort("controller_state", self._xc)
            self.DeclareStateOutputPort("diagnostics", self._diag)  # all of them, C++
            start = 0
            for name, size, _ in self.DIAGNOSTICS:
                self.DeclareVectorOutputPort(
                    name, size, lambda c, out, rows=slice(start, start + size): out.SetFromVector(
                        c.get_discrete_state(self._diag).get_value()[rows]),
                    prerequisites_of_calc={self.xd_ticket()})
                start += size
        else:
            self._xc = self.DeclareContinuousState(BasicVector(x_c0))
            # One evaluation of the law per context change, shared by the derivatives
            # and every output port (a cache entry on the inputs and x_c).
            self._law_output = self.DeclareCacheEntry(
                description="zero-moment law", value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(None),
                    calc=lambda c, value: value.set_value(self._law(c))),
                prerequisites_of_calc={self.all_input_ports_ticket(), self.xc_ticket()})
            law_ticket = {self._law_output.ticket()}
            self._u_out = self.DeclareVectorOutputPort(
                "rotor_command", self.n,
                lambda c, out: out.SetFromVector(self._law_output.Eval(c).u),
                prerequisites_of_calc=law_ticket)
            self._xc_out = self.DeclareVectorOutputPort(
                "controller_state", 5,
                lambda c, out: out.SetFromVector(c.get_continuous_state_vector().value()),
                prerequisites_of_calc={self.xc_ticket()})
            for name, size, attr in self.DIAGNOSTICS:
                self.DeclareVectorOutputPort(
                    name, size, lambda c, out, attr=attr: out.SetFromVector(
                        getattr(self._law_output.Eval(c), attr)),
                    prerequisites_of_calc=law_ticket)
            self.DeclareVectorOutputPort(
                "diagnostics", sum(size for _, size, _ in self.DIAGNOSTICS),
                lambda c, out: out.SetFromVector(np.concatenate([
                    getattr(self._law_output.Eval(c), attr)
                    for _, _, attr in self.DIAGNOSTICS])), prerequisites_of_calc=law_ticket)

    # -- helpers -------------------------------------------------------------------------
    def _controller_state(self, context):
        if self.period_s > 0:
            return context.get_discrete_state(self._xc).get_value()
        return context.get_continuous_state_vector().CopyToVector()

    def set_controller_state(self, context, *, q_d, f):
        """Set x_c = (q_d, f) in this system's context (q_d normalised)."""
        x = np.concatenate([np.asarray(q_d, float) / np.linalg.norm(q_d), [f]])
        if self.period_s > 0:
            context.SetDiscreteState(self._xc, x)
        else:
            context.SetContinuousState(x)

    def _check_force(self, context, f):
        """``SimulationFailure`` once the thrust f is numerically 0."""
        if not abs(f) > 1e-6 * self.law.m * self.law.g:
            raise SimulationFailure(context.get_time(),
                                    f"controller state f = {f:.3g} N reached 0 (eq. (28) "
                                    "is singular there)")

    def _law(self, context):
        x_c = self._controller_state(context)
        p, q, v, omega = split_free_body_state(self._state_in.Eval(context))
        d = self._d_in.Eval(context) if self._d_in.HasValue(context) else self.d_star
        q_r = self._q_r_in.Eval(context) if self._q_r_in.HasValue(context) else IDENTITY
        k_q = (float(self._k_q_in.Eval(context)[0]) if self._k_q_in.HasValue(context)
               else self.law.gains.k_q)
        f = x_c[4]
        self._check_force(context, f)
        # q_d is normalised (continuous mode lets its norm drift); q_r is taken as unit.
        q_d = x_c[:4] / float(x_c[:4] @ x_c[:4]) ** 0.5
        health = self._health_in.Eval(context) if self._health_in.HasValue(context) else None
        try:
            return self.law.evaluate(q_d=q_d, f=f, p=p, q=q, v=v, omega=omega,
                                     p_r=self._p_r_in.Eval(context), d_star=d, q_r=q_r,
                                     k_q=k_q, health=health)
        except ConfigError as e:  # the known rotor set cannot produce the allocation
            raise SimulationFailure(context.get_time(), f"with rotor health "
                                    f"{np.round(health, 3).tolist()}: {e}") from e

    def _new_scratch(self):
        """Per-context: the kernel's output buffer and, once known, which optional
        inputs are connected (fixed once a diagram is built)."""
        return SimpleNamespace(out=np.zeros(compiled_law.U + self.n), connected=None)

    def _update(self, context, discrete_state):
        """One tick through the compiled law (``compiled_law.zero_moment_tick``)."""
        x_c = context.get_discrete_state(self._xc).get_value()
        self._check_force(context, x_c[4])
        scratch = self._scratch(context)
        if scratch.connected is None:
            scratch.connected = tuple(port.HasValue(context) for port in (
                self._d_in, self._q_r_in, self._k_q_in, self._health_in))
        has_d, has_q_r, has_k_q, has_health = scratch.connected
        d = self._d_in.Eval(context) if has_d else self.d_star
        health = self._health_in.Eval(context) if has_health else None
        try:  # memoised per (d*, health) by the law
            constants = self.law.kernel_constants(self._params, d, health)
        except ConfigError as e:  # the known rotor set cannot produce the allocation
            raise SimulationFailure(context.get_time(), f"with rotor health "
                                    f"{np.round(health, 3).tolist()}: {e}") from e
        out = scratch.out
        compiled_law.zero_moment_tick(
            constants, x_c, self._state_in.Eval(context), self._p_r_in.Eval(context),
            self._q_r_in.Eval(context) if has_q_r else IDENTITY,
            self._k_q_in.Eval(context)[0] if has_k_q else self.law.gains.k_q, out)
        U = compiled_law.U
        discrete_state.set_value(self._xc, out[0:5])
        discrete_state.set_value(self._diag, out[compiled_law.DIAGNOSTICS:U])
        discrete_state.set_value(self._u, out[U:])

    def DoCalcTimeDerivatives(self, context, derivatives):
        out = self._law_output.Eval(context)
        derivatives.get_mutable_vector().SetFromVector(
            np.concatenate([out.q_d_dot, [out.f_dot]]))

    def get_rotor_command_output_port(self):
        return self._u_out
