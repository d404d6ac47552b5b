"""Rotor actuation non-idealities of Michieletto et al. 2020, Sec. 7, as C++ Drake blocks.

The chain, each stage switchable: u (22) -> ESC (speed command, quantised) -> motor
G(s) = 1/(1 + tau s) -> speed-dependent noise -> u = s^2 -> Drake ``Propeller``.
Speeds s are rotor speed magnitudes in rad/s; the rotors spin one way (their sigma), so
the thrust command u_i = sigma_i |omega_i| omega_i = s_i^2 >= 0 and a negative u from the
controller saturates at the ESC's minimum speed.
The stages are ``SymbolicVectorSystem`` and ``LinearSystem`` blocks: no Python runs
during simulation.
"""

import numpy as np
from pydrake.symbolic import MakeVectorVariable, floor, max as sym_max, min as sym_min, sqrt
from pydrake.systems.primitives import LinearSystem, SymbolicVectorSystem


def make_esc(*, n, min_speed, max_speed, bits):
    """ESC: input u (n) in (rad/s)^2, output speed command (n) in rad/s.

    s = clamp(sqrt(max(u, 0)), min_speed, max_speed), rounded to a grid of 2^bits levels
    over [min_speed, max_speed] when ``bits`` > 0 (``bits`` = 0: no quantisation).
    """
    u = MakeVectorVariable(n, "u")
    out = []
    step = (max_speed - min_speed) / (2 ** bits - 1) if bits > 0 else 0.0
    for ui in u:
        s = sym_min(sym_max(sqrt(sym_max(ui, 0.0)), min_speed), max_speed)
        if bits > 0:
            s = min_speed + step * floor((s - min_speed) / step + 0.5)
        out.append(s)
    system = SymbolicVectorSystem(input=u, output=out)
    system.set_name("esc")
    return system


def quantisation_step(*, min_speed, max_speed, bits):
    """Speed step (rad/s) of a ``bits``-bit ESC over [min_speed, max_speed]."""
    return (max_speed - min_speed) / (2 ** bits - 1)


def make_motor(*, n, time_constant_s, period_s):
    """First-order motor G(s) = 1/(1 + tau s) per rotor, exactly discretised (ZOH) at
    ``period_s`` (s), or continuous when ``period_s`` is 0.

    Input: speed command (n, rad/s). Output/state: rotor speed (n, rad/s).
    """
    eye = np.eye(n)
    if period_s > 0:
        a = float(np.exp(-period_s / time_constant_s))
        system = LinearSystem(A=a * eye, B=(1 - a) * eye, C=eye, D=0 * eye,
                              time_period=period_s)
    else:
        system = LinearSystem(A=-eye / time_constant_s, B=eye / time_constant_s, C=eye,
                              D=0 * eye)
    system.set_name("motor")
    return system


def make_thrust_command(*, n, relative_noise_std):
    """Rotor speed to Propeller command u = (s (1 + std * w))^2.

    Inputs: ``u0`` rotor speed s (n, rad/s) and, when ``relative_noise_std`` > 0, ``u1``
    a standard normal sample w (n). Output: u (n), (rad/s)^2.
    """
    s = MakeVectorVariable(n, "s")
    if relative_noise_std > 0:
        w = MakeVectorVariable(n, "w")
        inputs = np.concatenate([s, w])
        out = [(si * (1 + relative_noise_std * wi)) ** 2 for si, wi in zip(s, w)]
    else:
        inputs = s
        out = [si ** 2 for si in s]
    system = SymbolicVectorSystem(input=inputs, output=out)
    system.set_name("rotor_thrust_command")
    return system
