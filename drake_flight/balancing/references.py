"""The balancer's CoM references (Nava et al. 2016, Sec. V): the paper's sinusoid about
the initial CoM, and one steered live (offset, amplitude, frequency from an operator)."""

import math
from typing import Any

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import AffineSystem, Multiplexer, Sine


class ComSinusoid(LeafSystem):
    """x_c^d(t) = x_c(0) + A(t) sin(2 pi frequency t) e_axis and two derivatives, the
    amplitude A(t) rising smoothly (smoothstep) from 0 to ``amplitude_m`` over ``ramp_s``
    (0: a plain sinusoid, which starts with a velocity step).

    Output ``com_reference`` (9: m, m/s, m/s^2)."""

    def __init__(self, *, start, amplitude_m=0.05, frequency_hz=0.3, axis=1, ramp_s=0.0):
        super().__init__()
        self.start, self.a, self.w, self.axis = (
            np.asarray(start, float),
            amplitude_m,
            2 * np.pi * frequency_hz,
            axis,
        )
        self.ramp_s = float(ramp_s)
        self.DeclareVectorOutputPort("com_reference", 9, self._calc)

    def _amplitude(self, t):
        if self.ramp_s <= 0 or t >= self.ramp_s:
            return self.a, 0.0, 0.0
        u = t / self.ramp_s
        T = self.ramp_s
        return (
            self.a * (3 * u * u - 2 * u**3),
            self.a * (6 * u - 6 * u * u) / T,
            self.a * (6 - 12 * u) / T**2,
        )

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


class CppComSinusoid(Diagram):
    """``ComSinusoid`` without a ramp from Drake's C++ blocks (``Sine``, a
    ``Multiplexer`` and an ``AffineSystem``): no Python runs when a controller or a logger
    reads it. Output ``com_reference`` (9: m, m/s, m/s^2)."""

    def __init__(self, *, start, amplitude_m=0.05, frequency_hz=0.3, axis=1):
        super().__init__()
        builder = DiagramBuilder()
        sine = builder.AddNamedSystem(
            "sine", Sine(float(amplitude_m), 2 * np.pi * frequency_hz, 0.0, 1)
        )
        mux = builder.AddNamedSystem("derivatives", Multiplexer([1, 1, 1]))
        for i in range(3):  # the sinusoid, its first and second derivatives
            builder.Connect(sine.get_output_port(i), mux.get_input_port(i))
        D, offset = np.zeros((9, 3)), np.zeros(9)
        for i in range(3):
            D[3 * i + axis, i] = 1.0
        offset[0:3] = start
        place = builder.AddNamedSystem(
            "about_the_start",
            AffineSystem(
                np.zeros((0, 0)), np.zeros((0, 3)), np.zeros(0), np.zeros((9, 0)), D, offset
            ),
        )
        builder.Connect(mux.get_output_port(), place.get_input_port())
        builder.ExportOutput(place.get_output_port(), "com_reference")
        builder.BuildInto(self)


def com_sinusoid(
    *, start: Any, amplitude_m: float, frequency_hz: float, axis: int, ramp_s: float
) -> Any:
    """The paper's CoM reference as a system with output ``com_reference``: the C++
    ``CppComSinusoid`` when there is no ramp, else ``ComSinusoid``."""
    if ramp_s > 0:
        return ComSinusoid(
            start=start,
            amplitude_m=amplitude_m,
            frequency_hz=frequency_hz,
            axis=axis,
            ramp_s=ramp_s,
        )
    return CppComSinusoid(
        start=start, amplitude_m=amplitude_m, frequency_hz=frequency_hz, axis=axis
    )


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
        state.set_value(
            self._phase, [phase + 2 * np.pi * self._input.Eval(context)[2] * self.period_s]
        )

    def _calc(self, context, output):
        offset, A, f = self._input.Eval(context)
        phase = context.get_discrete_state(self._phase).get_value()[0]
        w = 2 * np.pi * f
        e = np.zeros(3)
        e[self.axis] = 1.0
        start = self.start + np.array([0.0, offset, 0.0])
        output.SetFromVector(
            np.concatenate(
                [
                    start + A * np.sin(phase) * e,
                    A * w * np.cos(phase) * e,
                    -A * w * w * np.sin(phase) * e,
                ]
            )
        )
