"""The zero-moment-direction controller of Michieletto et al. 2020 as Drake LeafSystems:
``ZeroMomentController`` (discrete, default 500 Hz: the compiled tick of
``multirotor.kernels``) and ``ContinuousZeroMomentController`` (continuous controller
state, the readable ``multirotor.law``: for analysis, linearisation and Fact 1).

Both have the same ports. Inputs:

- ``measured_state`` (13): Drake free-body state [q_WB (w, x, y, z), p_WB (m), w_WB
  (rad/s, world), v_WB (m/s)].
- ``reference_position`` (3): p_r (m), world.
- ``zero_moment_direction`` (3, optional): d* (unit, body frame); unconnected: the
  constructor's ``d_star``.
- ``reference_orientation`` (4, optional): q_r (w, x, y, z) of Remark 3; unconnected:
  identity.
- ``orientation_gain`` (1, optional): k_q (1/s) of (67); unconnected: ``gains.k_q``.
- ``rotor_health`` (n, optional): each rotor's thrust fraction as the controller knows it
  (0: lost); the allocation is then over the remaining rotors (a fault-aware
  controller); a set for which Assumption 1 fails stops the run.

Outputs: ``rotor_command`` (n): u of (22), (rad/s)^2, u_i = sigma_i |omega_i| omega_i;
``controller_state`` (5): x_c = [q_d (4), f (N)]; ``diagnostics`` (19): the six signals
of ``kernels.DIAGNOSTICS`` end to end, and one port per signal: ``force_error`` f_Delta
(N), ``attitude_error`` q_Delta, ``angular_velocity_error`` omega_Delta (rad/s),
``desired_angular_velocity`` omega_d (rad/s), ``nu`` (N/s),
``desired_angular_acceleration`` omega_dd (rad/s^2). In the discrete controller they are
state, held between ticks.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem, OutputPort, ValueProducer

from drake_flight.core.errors import ConfigError, SimulationFailure
from drake_flight.core.kernels import readonly
from drake_flight.core.quaternion import IDENTITY
from drake_flight.core.scratch import declare_scratch
from drake_flight.core.state import STATE_SIZE, split_free_body_state
from drake_flight.multirotor import kernels
from drake_flight.multirotor.law import ZeroMomentLaw, ZeroMomentOutput

#: The diagnostic ports, in the order of ``kernels.DIAGNOSTICS``, and the
#: ``ZeroMomentOutput`` field each one shows.
DIAGNOSTIC_FIELDS = dict(
    zip(
        kernels.DIAGNOSTICS.names,
        ("f_delta", "q_delta", "omega_delta", "omega_d", "nu", "omega_dd"),
    )
)


class _ZeroMomentPorts(LeafSystem):
    """The input ports both controllers share, their defaults and the law's checks."""

    def __init__(
        self,
        law: ZeroMomentLaw,
        d_star: np.ndarray,
        initial_force_N: float | None,
        initial_desired_quaternion: np.ndarray | None = None,
    ) -> None:
        super().__init__()
        self.law = law
        self.n = law.F.shape[1]
        self.d_star = law.allocation(d_star).d_star
        f0 = law.m * law.g / 2 if initial_force_N is None else float(initial_force_N)
        q_d0 = IDENTITY if initial_desired_quaternion is None else initial_desired_quaternion
        q_d0 = np.asarray(q_d0, float) / np.linalg.norm(q_d0)
        self.initial_controller_state = np.concatenate([q_d0, [f0]])
        self._state_in = self.DeclareVectorInputPort("measured_state", STATE_SIZE)
        self._p_r_in = self.DeclareVectorInputPort("reference_position", 3)
        self._d_in = self.DeclareVectorInputPort("zero_moment_direction", 3)
        self._q_r_in = self.DeclareVectorInputPort("reference_orientation", 4)
        self._k_q_in = self.DeclareVectorInputPort("orientation_gain", 1)
        self._health_in = self.DeclareVectorInputPort("rotor_health", self.n)

    def connected(self, context: Context) -> tuple[bool, bool, bool, bool]:
        """Which optional inputs are connected: (d*, q_r, k_q, health)."""
        return tuple(
            port.HasValue(context)
            for port in (self._d_in, self._q_r_in, self._k_q_in, self._health_in)
        )

    def _references(self, context, connected=None):
        """(d*, q_r, k_q, health) with the defaults of unconnected inputs (``connected``:
        ``connected(context)``, if known)."""
        has_d, has_q_r, has_k_q, has_health = connected or self.connected(context)
        return (
            self._d_in.Eval(context) if has_d else self.d_star,
            self._q_r_in.Eval(context) if has_q_r else IDENTITY,
            float(self._k_q_in.Eval(context)[0]) if has_k_q else self.law.gains.k_q,
            self._health_in.Eval(context) if has_health else None,
        )

    def _check_force(self, context, f):
        """``SimulationFailure`` once the thrust f is numerically 0."""
        if not abs(f) > 1e-6 * self.law.m * self.law.g:
            raise SimulationFailure(
                context.get_time(),
                f"controller state f = {f:.3g} N reached 0 (eq. (28) is singular there)",
            )

    def _allocation_failure(self, context, health, error):
        return SimulationFailure(
            context.get_time(), f"with rotor health {np.round(health, 3).tolist()}: {error}"
        )

    def get_rotor_command_output_port(self) -> OutputPort:
        return self.GetOutputPort("rotor_command")


class ZeroMomentController(_ZeroMomentPorts):
    """The discrete controller (ports: the module docstring): every ``period_s`` one
    compiled tick (``kernels.zero_moment_tick``), q_d advanced by the exact quaternion
    exponential, f by Euler. ``initial_force_N``: f(0) (the paper uses m g / 2);
    ``initial_desired_quaternion``: q_d(0) (w, x, y, z; default identity), or set x_c
    in a context with ``set_controller_state``."""

    def __init__(
        self,
        *,
        law: ZeroMomentLaw,
        d_star: np.ndarray,
        period_s: float = 0.002,
        initial_force_N: float | None = None,
        initial_desired_quaternion: np.ndarray | None = None,
    ) -> None:
        super().__init__(law, d_star, initial_force_N, initial_desired_quaternion)
        if not period_s > 0:
            raise ValueError(
                "period_s must be positive (ContinuousZeroMomentController "
                "is the continuous-time form)"
            )
        self.period_s = float(period_s)
        x_c0 = self.initial_controller_state
        self._xc = self.DeclareDiscreteState(x_c0)
        self._u = self.DeclareDiscreteState(law.allocation(self.d_star).u_bar * x_c0[4])
        # the diagnostics in one group (one write per tick), sliced by the ports
        diagnostics0 = np.zeros(kernels.DIAGNOSTICS.size())
        diagnostics0[kernels.Q_DELTA] = 1.0  # q_delta = identity before the first tick
        self._diag = self.DeclareDiscreteState(diagnostics0)
        self._constants: dict = {}  # (d*, health) as bytes -> kernels.CONSTANTS
        self._default_constants = self.constants(self.d_star)
        self._scratch = declare_scratch(self, self._new_scratch)
        # compile (first use on this machine) or load the kernel now, not in the run
        hover = np.concatenate([IDENTITY, np.zeros(9)])
        kernels.zero_moment_tick(
            self.constants(self.d_star),
            readonly(x_c0),
            hover,
            np.zeros(3),
            IDENTITY,
            0.0,
            self._new_scratch().out,
        )
        self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
        # at initialisation the outputs (and so the t = 0 log) hold what the controller
        # computes at the initial state, its state x_c left to the first tick
        self.DeclareInitializationDiscreteUpdateEvent(
            lambda context, state: self._update(context, state, advance=False)
        )
        self.DeclareStateOutputPort("rotor_command", self._u)
        self.DeclareStateOutputPort("controller_state", self._xc)
        self.DeclareStateOutputPort("diagnostics", self._diag)  # all of them, C++
        for name, rows in kernels.DIAGNOSTICS.slices().items():
            self.DeclareVectorOutputPort(
                name,
                rows.stop - rows.start,
                lambda c, out, rows=rows: out.SetFromVector(
                    c.get_discrete_state(self._diag).get_value()[rows]
                ),
                prerequisites_of_calc={self.xd_ticket()},
            )

    def constants(self, d_star: np.ndarray, health: np.ndarray | None = None) -> np.ndarray:
        """``kernels.CONSTANTS`` for d* and ``health`` (memoised: the allocation is a
        pseudo-inverse)."""
        key = (
            np.asarray(d_star, float).tobytes(),
            None if health is None else np.asarray(health, float).tobytes(),
        )
        constants = self._constants.get(key)
        if constants is None:
            constants = self._constants[key] = kernels.pack_constants(
                self.law, self.period_s, d_star, health
            )
        return constants

    def set_controller_state(self, context: Context, *, q_d: np.ndarray, f: float) -> None:
        """Set x_c = (q_d, f) in this system's context (q_d normalised)."""
        context.SetDiscreteState(
            self._xc, np.concatenate([np.asarray(q_d, float) / np.linalg.norm(q_d), [f]])
        )

    def _new_scratch(self):
        """Per context: the kernel's ``TICK`` group, views of the fields a tick writes to
        the state, and, once known, which optional inputs are connected (fixed once a
        diagram is built)."""
        out = kernels.TICK.zeros({"n": self.n})
        return SimpleNamespace(
            out=out,
            x_c=out["x_c"][0],
            diagnostics=out["diagnostics"][0],
            u=out["u"][0],
            connected=None,
        )

    def _update(self, context, discrete_state, advance=True):
        x_c = context.get_discrete_state(self._xc).get_value()
        self._check_force(context, x_c[4])
        scratch = self._scratch(context)
        if scratch.connected is None:
            scratch.connected = self.connected(context)
        d, q_r, k_q, health = self._references(context, scratch.connected)
        has_d, _, _, has_health = scratch.connected
        if has_d or has_health:
            try:
                constants = self.constants(d, health)
            except ConfigError as e:  # the known rotor set cannot produce the allocation
                raise self._allocation_failure(context, health, e) from e
        else:  # d* and the health are the defaults: the constants never change
            constants = self._default_constants
        kernels.zero_moment_tick(
            constants,
            x_c,
            self._state_in.Eval(context),
            self._p_r_in.Eval(context),
            q_r,
            k_q,
            scratch.out,
        )
        if advance:
            discrete_state.set_value(self._xc, scratch.x_c)
        discrete_state.set_value(self._diag, scratch.diagnostics)
        discrete_state.set_value(self._u, scratch.u)


class ContinuousZeroMomentController(_ZeroMomentPorts):
    """The controller with continuous state x_c = (q_d, f) (ports: the module docstring),
    evaluating the readable ``ZeroMomentLaw`` once per context change (a cache entry on
    the inputs and x_c, shared by the derivatives and every output)."""

    period_s = 0.0

    def __init__(
        self,
        *,
        law: ZeroMomentLaw,
        d_star: np.ndarray,
        initial_force_N: float | None = None,
        initial_desired_quaternion: np.ndarray | None = None,
    ) -> None:
        super().__init__(law, d_star, initial_force_N, initial_desired_quaternion)
        self._xc = self.DeclareContinuousState(BasicVector(self.initial_controller_state))
        self._law_output = self.DeclareCacheEntry(
            description="zero-moment law",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(None),
                calc=lambda c, value: value.set_value(self.evaluate(c)),
            ),
            prerequisites_of_calc={self.all_input_ports_ticket(), self.xc_ticket()},
        )
        law_ticket = {self._law_output.ticket()}
        self.DeclareVectorOutputPort(
            "rotor_command",
            self.n,
            lambda c, out: out.SetFromVector(self._law_output.Eval(c).u),
            prerequisites_of_calc=law_ticket,
        )
        self.DeclareVectorOutputPort(
            "controller_state",
            5,
            lambda c, out: out.SetFromVector(c.get_continuous_state_vector().value()),
            prerequisites_of_calc={self.xc_ticket()},
        )
        self.DeclareVectorOutputPort(
            "diagnostics",
            kernels.DIAGNOSTICS.size(),
            lambda c, out: out.SetFromVector(
                np.concatenate(
                    [
                        getattr(self._law_output.Eval(c), field)
                        for field in DIAGNOSTIC_FIELDS.values()
                    ]
                )
            ),
            prerequisites_of_calc=law_ticket,
        )
        for name, field in DIAGNOSTIC_FIELDS.items():
            self.DeclareVectorOutputPort(
                name,
                kernels.DIAGNOSTICS.slices()[name].stop - kernels.DIAGNOSTICS.slices()[name].start,
                lambda c, out, field=field: out.SetFromVector(
                    getattr(self._law_output.Eval(c), field)
                ),
                prerequisites_of_calc=law_ticket,
            )

    def set_controller_state(self, context: Context, *, q_d: np.ndarray, f: float) -> None:
        """Set x_c = (q_d, f) in this system's context (q_d normalised)."""
        context.SetContinuousState(
            np.concatenate([np.asarray(q_d, float) / np.linalg.norm(q_d), [f]])
        )

    def evaluate(self, context: Context) -> ZeroMomentOutput:
        """The law at the context's inputs and controller state."""
        x_c = context.get_continuous_state_vector().CopyToVector()
        p, q, v, omega = split_free_body_state(self._state_in.Eval(context))
        d, q_r, k_q, health = self._references(context)
        self._check_force(context, x_c[4])
        q_d = x_c[:4] / np.linalg.norm(x_c[:4])  # its norm drifts in continuous time
        try:
            return self.law.evaluate(
                q_d=q_d,
                f=x_c[4],
                p=p,
                q=q,
                v=v,
                omega=omega,
                p_r=self._p_r_in.Eval(context),
                d_star=d,
                q_r=q_r,
                k_q=k_q,
                health=health,
            )
        except ConfigError as e:  # the known rotor set cannot produce the allocation
            raise self._allocation_failure(context, health, e) from e

    def DoCalcTimeDerivatives(self, context: Context, derivatives: Any) -> None:
        out = self._law_output.Eval(context)
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([out.q_d_dot, [out.f_dot]]))
