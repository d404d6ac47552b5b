"""Typed config of a flying-humanoid scenario (Pucci et al. 2017, Sec. IV)."""

from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_flight.core.errors import ConfigError
from drake_flight.core.scenario import (
    RunConfig,
    TrackingLimits,
    check_period_on_plant_steps,
    refuse_continuous_plant,
)
from drake_flight.core.validation import (
    check_choice,
    check_count,
    check_finite,
    check_non_negative,
    check_positive,
    check_vector,
)
from drake_flight.flying_humanoid.law import INTEGRAL_FORMS, FlightGains
from drake_flight.humanoid.plant import check_within_limits
from drake_flight.humanoid.resolve import DRIVE_INERTIA, ResolvedRobot, resolve_robot
from drake_flight.humanoid.robot import check_joint_values
from drake_flight.humanoid.sensors import SensorNoise, validate_sensor_noise


@dataclass
class ComReferenceConfig:
    """r(t): ``velocity_steps`` (26) from r(0) = CoM(0), or ``helix`` (27)-(28)."""

    kind: str = "velocity_steps"
    velocities_m_s: list[list[float]] = field(
        default_factory=lambda: [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
    )
    switch_times_s: list[float] = field(default_factory=lambda: [10.0])
    radius_m: float = 2.0
    ramp_s: float = 10.0
    angular_rate_rad_s: float = 0.3 * np.pi
    climb_m_s: float = 1.0


@dataclass
class FlightControllerConfig:
    # 10 ms: the authors' Config.tStep (ami-iit/ironcub-mk1-software,
    # initMomentumBasedFlight.m); the paper gives none.
    period_s: float = 0.01
    integral_form: str = "18"  # "18", "20" or "21"
    model_error_factor: float = 1.0  # 1.1: Sec. IV-C's over-estimated model
    solver: str = "qp"  # "qp": (23) with OSQP; "exact": (15) exactly, no bounds
    # a failed QP keeps the last (u1, u2), at most this many ticks in a row; one more
    # stops the run (qp_failed); 0.1 s at 100 Hz
    max_qp_failure_ticks: int = 10
    gains: FlightGains = field(default_factory=FlightGains)


@dataclass
class TorqueLoopConfig:
    # 2 ms, with the plant: the paper's loop (25) is continuous (ode15s), the authors'
    # simulator steps it with everything else every 10 ms (tStep); against 1 ms the
    # runs move by at most 1.4 mm (the manual's performance page)
    period_s: float = 0.002
    k_i: float = 1000.0  # K_I^s; K_P^s = 2 sqrt(K_I^s)


@dataclass
class FlyingHumanoidScenario:
    """A flying-humanoid experiment (the ``flying_humanoid:`` section; the run block's
    defaults are ``default_run``)."""

    robot: str = "icub_flyer"  # shipped robot name or path to a robot YAML
    robot_model_file: str = ""  # replaces the robot YAML's model_file if set
    initial_joint_positions_rad: dict[str, float] = field(default_factory=dict)
    # "given": start at initial_joint_positions_rad; "hover": the nearest posture whose
    # jets can balance the weight within their limits (flying_humanoid.model.hover_posture)
    initial_posture: str = "given"
    controller: FlightControllerConfig = field(default_factory=FlightControllerConfig)
    torque_loop: TorqueLoopConfig = field(default_factory=TorqueLoopConfig)
    reference: ComReferenceConfig = field(default_factory=ComReferenceConfig)
    orientation_yaw_offset_deg: float = 0.0  # R_d = Rz(offset) R_B(0)
    # where the drives' reflected inertia (rotor inertia x gear ratio^2, the robot YAML's
    # drives) is modelled: "both", "plant" (not in the controller's model) or "none"
    drive_inertia: str = "both"
    # measurement noise on what the controller and the torque loop read (off: the paper)
    sensor_noise: SensorNoise = field(default_factory=SensorNoise)


@dataclass
class FlyingHumanoidSetup:
    """What a flying-humanoid section resolves to (``resolve_flying_humanoid``): the robot
    (its YAML, model file and the controller's plant, parsed once) and the controller's
    gains with the robot's posture gains filled in."""

    robot: ResolvedRobot
    gains: FlightGains


def fault_targets(setup: FlyingHumanoidSetup) -> dict:
    """How many jets a fault may name."""
    return {"jet": len(setup.robot.config.thrusters)}


def draws_random_numbers(scenario):
    """Whether the diagram has a random source (sensor noise)."""
    return scenario.section.sensor_noise.enabled()


def default_run():
    """Run-block defaults: 20 s (Sec. IV), a 2 ms discrete plant (no contact), stepping
    with the torque loop; tracking limits: 3 m of CoM error (simulation 2's model error
    alone leaves ~1 m), 2 s with a jet at a thrust limit."""
    return RunConfig(
        duration_s=20.0,
        plant=MultibodyPlantConfig(time_step=0.002),
        limits=TrackingLimits(max_tracking_error_m=3.0, max_saturated_s=2.0),
    )


def check_run(run: RunConfig, section: "FlyingHumanoidScenario") -> None:
    """A discrete plant only: the jets' thrust integrator (a discrete Drake
    ``SymbolicVectorSystem``) aborts in a continuous diagram (Drake 1.51). The controller
    and the torque loop tick on plant steps (their periods whole multiples of it)."""
    refuse_continuous_plant(
        run,
        "the jets' thrust integrator (a discrete Drake SymbolicVectorSystem) cannot run "
        "in a continuous diagram",
    )
    check_period_on_plant_steps(
        run, section.controller.period_s, "flying_humanoid.controller.period_s"
    )
    check_period_on_plant_steps(
        run, section.torque_loop.period_s, "flying_humanoid.torque_loop.period_s"
    )


def resolve_flying_humanoid(
    s: FlyingHumanoidScenario, prefix: str = "flying_humanoid"
) -> FlyingHumanoidSetup:
    """Every check that can fail before simulating (``ConfigError`` naming the field);
    returns the ``FlyingHumanoidSetup``."""
    check_choice(s.drive_inertia, DRIVE_INERTIA, f"{prefix}.drive_inertia")
    resolved = resolve_robot(
        s.robot, s.robot_model_file, f"{prefix}.robot", drive_inertia=s.drive_inertia
    )
    robot, plant = resolved.config, resolved.plant
    check_joint_values(
        s.initial_joint_positions_rad, robot, f"{prefix}.initial_joint_positions_rad"
    )
    check_within_limits(
        plant, s.initial_joint_positions_rad, f"{prefix}.initial_joint_positions_rad"
    )
    if not robot.thrusters:
        raise ConfigError(f"{prefix}.robot.thrusters", "at least one thruster (a flying robot)")
    c = s.controller
    check_positive(c.period_s, f"{prefix}.controller.period_s", "a positive period (s)")
    check_positive(
        s.torque_loop.period_s, f"{prefix}.torque_loop.period_s", "a positive period (s)"
    )
    check_positive(s.torque_loop.k_i, f"{prefix}.torque_loop.k_i", "a positive gain")
    if c.integral_form not in INTEGRAL_FORMS:
        raise ConfigError(
            f"{prefix}.controller.integral_form", "'18', '20' or '21'", c.integral_form
        )
    if c.solver not in ("qp", "exact"):
        raise ConfigError(f"{prefix}.controller.solver", "'qp' or 'exact'", c.solver)
    check_positive(
        c.model_error_factor, f"{prefix}.controller.model_error_factor", "a positive factor"
    )
    check_count(c.max_qp_failure_ticks, f"{prefix}.controller.max_qp_failure_ticks")
    g, p = c.gains, f"{prefix}.controller.gains"
    for name in ("k_p", "k_o") + (("k_d",) if g.k_d else ()):
        values = check_vector(getattr(g, name), 6, f"{p}.{name}", "diagonal entries")
        if np.any(values <= 0):
            raise ConfigError(
                f"{p}.{name}", "positive diagonal entries (positive definite)", getattr(g, name)
            )
    n = len(robot.joint_names())
    if (
        len(g.posture) not in (0, 1, n)
        or not np.all(np.isfinite(g.posture))
        or np.any(np.asarray(g.posture, float) <= 0)
    ):
        raise ConfigError(
            f"{p}.posture",
            f"1 or {n} positive entries (K_P^p diagonal), or "
            "none for the robot YAML's posture_gains",
            g.posture,
        )
    for name in (
        "lambda_m",
        "lambda_p",
        "lambda_s",
        "max_thrust_rate_N_s",
        "max_joint_velocity_rad_s",
    ):
        check_positive(getattr(g, name), f"{p}.{name}", "a positive number")
    check_non_negative(g.w_s_norm, f"{p}.w_s_norm", "a norm >= 0")
    check_finite(
        s.orientation_yaw_offset_deg, f"{prefix}.orientation_yaw_offset_deg", "a finite angle (deg)"
    )
    if s.initial_posture not in ("given", "hover"):
        raise ConfigError(f"{prefix}.initial_posture", "'given' or 'hover'", s.initial_posture)
    validate_sensor_noise(s.sensor_noise, f"{prefix}.sensor_noise")
    r = s.reference
    if r.kind == "velocity_steps":
        for i, v in enumerate(r.velocities_m_s):
            check_vector(v, 3, f"{prefix}.reference.velocities_m_s[{i}]", "components (m/s)")
        times = np.asarray(r.switch_times_s, float)
        if (
            len(times) != len(r.velocities_m_s) - 1
            or not np.isfinite(times).all()
            or (len(times) and (times[0] <= 0 or np.any(np.diff(times) <= 0)))
        ):
            raise ConfigError(
                f"{prefix}.reference.switch_times_s",
                "positive increasing times (s), one fewer than velocities_m_s",
                r.switch_times_s,
            )
    elif r.kind == "helix":
        check_positive(r.radius_m, f"{prefix}.reference.radius_m", "a positive radius (m)")
        check_positive(r.ramp_s, f"{prefix}.reference.ramp_s", "a positive time (s)")
        check_finite(
            r.angular_rate_rad_s, f"{prefix}.reference.angular_rate_rad_s", "a finite rate (rad/s)"
        )
        check_finite(r.climb_m_s, f"{prefix}.reference.climb_m_s", "a finite speed (m/s)")
    else:
        raise ConfigError(f"{prefix}.reference.kind", "'velocity_steps' or 'helix'", r.kind)
    return FlyingHumanoidSetup(
        robot=resolved, gains=replace(g, posture=g.posture or robot.posture_gains or [1.0])
    )
