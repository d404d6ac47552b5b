"""The multirotor's controller slot (``core.contract``): the ports a controller of the
experiments of Michieletto et al. 2020 has, and the paper's own controller made by the
same factory call a user's is.

Frames and orders: the measured state is Drake's free-body state [q_WB (w, x, y, z),
p_WB (m, world), w_WB (rad/s, world), v_WB (m/s, world)]; references are in the world
frame but d* (body frame); rotor commands are u_i = sigma_i |omega_i| omega_i in the
vehicle YAML's rotor order.
"""

from typing import Any

from drake_flight.core.contract import ControllerContract, ControllerSetup, Port
from drake_flight.core.state import STATE_SIZE
from drake_flight.multirotor import kernels


def contract(resolved: Any) -> ControllerContract:
    """The multirotor contract for a resolved vehicle (``MultirotorSetup``): sizes from
    its rotor count."""
    n = len(resolved.vehicle.rotors)
    return ControllerContract(
        paper="multirotor",
        inputs=(
            Port(
                "measured_state",
                STATE_SIZE,
                "1, m, rad/s, m/s",
                "free-body state [q_WB (w,x,y,z), p_WB, w_WB (world), v_WB (world)], "
                "after the scenario's noise, sampling and delay",
            ),
            Port("reference_position", 3, "m", "p_r, world frame"),
        ),
        outputs=(
            Port(
                "rotor_command",
                n,
                "(rad/s)^2",
                "u_i = sigma_i abs(omega_i) omega_i per rotor, the vehicle YAML's order",
            ),
        ),
        optional_inputs=(
            Port("zero_moment_direction", 3, "1", "d* of the phase, unit, body frame"),
            Port("reference_orientation", 4, "1", "q_r (w,x,y,z) of the phase"),
            Port("orientation_gain", 1, "1/s", "k_q of the phase (0: no orientation reference)"),
            Port(
                "rotor_health",
                n,
                "1",
                "each rotor's thrust fraction the controller is told "
                "of (faults with controller_knows)",
            ),
        ),
        optional_outputs=(
            Port(
                "diagnostics",
                kernels.DIAGNOSTICS.size(),
                "N, 1, rad/s, rad/s, N/s, rad/s^2",
                "f_Delta (1), q_Delta (4), omega_Delta (3), omega_d (3), nu (1), omega_dd (3) "
                "end to end: Fig. 4's error panels",
            ),
            Port("controller_state", 5, "1, N", "x_c = [q_d (w,x,y,z), f]: Fig. 4's f panel"),
        ),
    )


def paper_controller(setup: ControllerSetup) -> Any:
    """The paper's ``ZeroMomentController`` (discrete at ``setup.period_s``) or
    ``ContinuousZeroMomentController`` (a period of 0) of a multirotor section: f(0) =
    ``initial_force_fraction`` m g, q_d(0) and d* of the first phase from
    ``setup.initial``."""
    from drake_flight.multirotor.diagram import make_law
    from drake_flight.multirotor.systems import (
        ContinuousZeroMomentController,
        ZeroMomentController,
    )

    section = setup.scenario.section
    law = make_law(setup.resolved, section.controller)
    start = dict(
        law=law,
        d_star=setup.initial["zero_moment_direction"],
        initial_force_N=setup.initial["force_N"],
        initial_desired_quaternion=setup.initial["desired_quaternion"],
    )
    if setup.period_s > 0:
        return ZeroMomentController(period_s=setup.period_s, **start)
    return ContinuousZeroMomentController(**start)
