"""The flying humanoid's controller slot (``core.contract``): the ports a flight controller
of Pucci et al. 2017's experiments has, and the paper's ``MomentumFlightController`` made by
the same factory call a user's is.

The controller replaces the momentum controller of (23) alone: the thrust-rate integrator
(T from its u1 = T_dot) and the joint-velocity torque loop (24)-(25) (tau from its u2)
stay the experiment's. Orders: ``state`` is the robot's plant state (positions, then
velocities, in Drake's order for its model instance: the floating base first, quaternion
w, x, y, z, then the controlled joints); jets in the robot YAML's ``thrusters`` order;
joints in its ``joints`` order.
"""

from typing import Any

from drake_flight.core.contract import DIAGNOSTIC_UNITS, ControllerContract, ControllerSetup, Port


def contract(resolved: Any, nq_nv: int | None = None) -> ControllerContract:
    """The flying-humanoid contract for a resolved robot (sizes from its model: jets k,
    joints n, plant state nq + nv)."""
    robot = resolved.robot
    k, n = len(robot.config.thrusters), len(robot.config.joint_names())
    plant = robot.plant
    size = nq_nv if nq_nv is not None else plant.num_positions() + plant.num_velocities()
    from drake_flight.flying_humanoid.systems import MomentumFlightController

    return ControllerContract(
        paper="flying_humanoid",
        inputs=(
            Port(
                "state",
                size,
                "1, m, rad, rad/s, m/s",
                "the robot's plant state: base quaternion (w,x,y,z), base position (world), "
                "joints; base angular velocity (world), base velocity (world), joints",
            ),
            Port("com_reference", 12, "m, m/s, m/s^2, m/s^3", "r, r_dot, r_ddot, r_dddot (world)"),
        ),
        outputs=(
            Port("thrust_rate", k, "N/s", "u1 = T_dot per jet (the integrator clamps T)"),
            Port("joint_velocity_reference", n, "rad/s", "u2 = s_dot* per joint (the torque loop)"),
        ),
        optional_inputs=(
            Port("thrust", k, "N", "the jets' thrusts T (the integrator's state)"),
            Port("orientation_reference", 4, "1", "R_d as a quaternion (w,x,y,z)"),
            Port("max_thrust", k, "N", "the jets' upper limits when a fault is known"),
        ),
        optional_outputs=tuple(
            Port(name, size_, DIAGNOSTIC_UNITS[name], "the momentum controller's (Figs. 2-5)")
            for name, size_ in MomentumFlightController.OUTPUTS
        ),
    )


def paper_controller(setup: ControllerSetup) -> Any:
    """The paper's ``MomentumFlightController`` of a flying-humanoid section (QP (23) at
    ``setup.period_s``, on the controller's own plant)."""
    from drake_flight.flying_humanoid.model import FlyingHumanoidModel
    from drake_flight.flying_humanoid.systems import MomentumFlightController
    from drake_flight.humanoid.plant import joint_limits

    robot, c = setup.resolved.robot, setup.scenario.section.controller
    return MomentumFlightController(
        model=FlyingHumanoidModel(robot.plant, robot.instance, robot.config),
        gains=setup.resolved.gains,
        period_s=setup.period_s,
        integral_form=c.integral_form,
        model_error_factor=c.model_error_factor,
        posture_reference=setup.initial["joint_positions"],
        min_thrust_N=[t.min_thrust_N for t in robot.config.thrusters],
        max_thrust_N=[t.max_thrust_N for t in robot.config.thrusters],
        joint_limits=joint_limits(setup.plant, robot.config),
        solver=c.solver,
        max_qp_failure_ticks=c.max_qp_failure_ticks,
    )
