"""The balancer's controller slot (``core.contract``): the ports a balancing controller of
Nava et al. 2016's experiments has, and the paper's ``MomentumBalancer`` made by the same
factory call a user's is.

Orders: ``state`` is the robot's state as a floating-base model holds it (base
quaternion w, x, y, z, base position (world), the controlled joints; base angular
velocity (world), base velocity (world), the joints), even where a sole is welded;
joints in the robot YAML's ``joints`` order (the torque output too); feet as the
section's ``feet``.
"""

from typing import Any

from drake_flight.core.contract import ControllerContract, ControllerSetup, Port


def contract(resolved: Any, feet: int) -> ControllerContract:
    """The balancing contract for a resolved robot (``BalancingSetup``) on ``feet`` stance
    feet: sizes from its model (n joints, the floating-base state)."""
    robot = resolved.robot
    plant, n = robot.plant, len(robot.config.joint_names())
    from drake_flight.balancing.systems import MomentumBalancer

    return ControllerContract(
        paper="balancing",
        inputs=(
            Port(
                "state",
                plant.num_positions() + plant.num_velocities(),
                "1, m, rad, rad/s, m/s",
                "floating-base state: base quaternion (w,x,y,z), base position, joints; base "
                "angular velocity, base velocity (world), joint velocities",
            ),
            Port("com_reference", 9, "m, m/s, m/s^2", "x_G^d, its velocity and acceleration"),
        ),
        outputs=(Port("joint_torque", n, "N m", "tau per controlled joint (the YAML's order)"),),
        optional_inputs=(Port("law", 1, "1", "an operator's law switch (0 classical, 1 Lemma 2)"),),
        optional_outputs=(
            Port(
                "contact_wrench",
                6 * feet,
                "N, N m",
                "each stance foot's wrench (f, tau about the sole, world axes)",
            ),
            *(
                Port(name, size, "SI", "diagnostics (Figs. 1-5)")
                for name, size in MomentumBalancer.OUTPUTS
            ),
        ),
    )


def paper_controller(setup: ControllerSetup) -> Any:
    """The paper's ``MomentumBalancer`` of a balancing section (its variant, feet, Λ⁺ form,
    contact limits, at ``setup.period_s``), wrapped as ``ContinuousMomentumBalancer`` on a
    continuous plant."""
    from drake_flight.balancing.diagram import make_balancer
    from drake_flight.balancing.systems import ContinuousMomentumBalancer

    balancer = make_balancer(setup.resolved, setup.scenario.section)
    return ContinuousMomentumBalancer(balancer) if setup.plant.time_step() == 0 else balancer
