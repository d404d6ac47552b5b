"""Typed config of a balancing scenario (Nava et al. 2016, Secs. III and V) and its
resolution: the robot loaded once, the postural gains filled in, the standing state."""

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_flight.balancing.law import (
    CLASSICAL_POSTURES,
    DEFAULT_PERIOD_S,
    DEFAULT_PSEUDO_INVERSE,
    ONE_FOOT_WRENCHES,
    PSEUDO_INVERSES,
    QP_FALLBACKS,
    STABLE_POSTURES,
    VARIANTS,
    BalancingGains,
    ContactLimits,
    with_posture_gains,
)
from drake_flight.core.errors import ConfigError
from drake_flight.core.scenario import RunConfig, TrackingLimits, check_period_on_plant_steps
from drake_flight.core.validation import (
    check_choice,
    check_count,
    check_non_negative,
    check_positive,
    check_vector,
)
from drake_flight.humanoid.plant import check_within_limits, posed_context
from drake_flight.humanoid.resolve import DRIVE_INERTIA, ResolvedRobot, resolve_robot
from drake_flight.humanoid.robot import check_joint_gains, check_joint_values
from drake_flight.humanoid.sensors import SensorNoise, validate_sensor_noise

#: Postural gains of a robot whose YAML gives none (one value for every joint; ours: the
#: paper gives none): K_bar_p (1/s^2), K_bar_d (1/s) of (23), or the classical law's
#: K_p^j (N m/rad), K_d^j (N m s/rad) of (15c), numerically equal as in its Sec. V.


@dataclass
class ComSinusoidConfig:
    amplitude_m: float = 0.05
    frequency_hz: float = 0.3
    axis: int = 1  # 0 x, 1 y, 2 z (world)
    ramp_s: float = 0.0  # amplitude rises smoothly over this time (0: the paper's sinusoid)


@dataclass
class BalancingScenario:
    """A balancing experiment (the ``balancing:`` section; the run block's defaults are
    ``default_run``)."""

    robot: str = "icub_balancer"
    robot_model_file: str = ""
    variant: str = "classical"  # "classical": (15) with K_i as (12); "stable": Lemma 2
    feet: list[str] = field(default_factory=lambda: ["left"])  # one: (13)-(15); two: QP (16)
    setup: str = "rigid"  # "rigid": soles welded (SAP weld constraints); "contact": ground
    # foot-ground friction coefficient of the contact setup (the ground's own is chosen so
    # that Drake's combination with the feet's gives this)
    ground_friction_coefficient: float = 0.8
    initial_joint_positions_rad: dict[str, float] = field(default_factory=dict)
    # a kick: joint velocities at t = 0 (the rigid soles' constraint absorbs the part
    # that would move them); q_j^d stays q_j(0)
    initial_joint_velocities_rad_s: dict[str, float] = field(default_factory=dict)
    gains: BalancingGains = field(default_factory=BalancingGains)
    # Lambda^+ of (14): the paper's "moore_penrose" (default), "inertia_weighted" or
    # "least_acceleration" (see BalancingLaw.task_inverse and balancing.law's docstring)
    pseudo_inverse: str = DEFAULT_PSEUDO_INVERSE
    # regularisation rho of the Moore-Penrose inverse, Lambda^T (Lambda Lambda^T + rho 1)^-1
    # (0: the exact one, the paper's; 0.01: the authors' code, pinvDamped(J_c M^-1 S, 0.01),
    # whose torques then miss (9): ~0.04 m/s^2 at the sole on the shipped model)
    pseudo_inverse_damping: float = 0.0
    contact: ContactLimits = field(default_factory=ContactLimits)
    # the wrench on one foot: "closed_form", the paper's (13); "qp", the authors' code's
    # least squares of (13) under the sole's limits (contact: friction, f_z >= min, the
    # centre-of-pressure box)
    one_foot_wrench: str = "closed_form"
    # joint torque saturation (N m) for every controlled joint, applied by the plant to the
    # balancer's torques (Drake clamps actuation at the effort limit); 0: the robot
    # model's effort limits (the shipped model: the iCub's, 34-55.5 N m). Saturated
    # samples are counted in the summary (saturated_torque_samples).
    joint_torque_limit_N_m: float = 0.0
    # the balancer's tick (s), the plant stepping with it: against 1 ms, 5 ms changes the
    # paper's runs by < 2 % (the swing's peak, the CoM error, the normal forces) and costs
    # a quarter as much; the paper's custom setup is continuous-time, the authors' iCub
    # controller ran at 10 ms
    controller_period_s: float = DEFAULT_PERIOD_S
    # where the drives' reflected inertia (rotor inertia x gear ratio^2, the robot YAML's
    # drives) is modelled: "both" (simulated robot and controller's model), "plant" (the
    # robot has it, the controller's model does not: the authors' controller computed M
    # from the URDF) or "none" (links alone, as the bare URDF)
    drive_inertia: str = "both"
    reference: ComSinusoidConfig = field(default_factory=ComSinusoidConfig)
    # measurement noise on what the balancer reads (off: the paper)
    sensor_noise: SensorNoise = field(default_factory=SensorNoise)


@dataclass
class BalancingSetup:
    """What a balancing section resolves to (``resolve_balancing``): the robot (its YAML,
    model file and the controller's plant, parsed once), the gains with the postural
    gains filled in (the section's, else the robot YAML's, else the defaults), the
    standing state x(0) (joints at ``initial_joint_positions_rad``, the first stance sole
    at the world origin, flat: the balancer's q_j^d) and the plant's initial state (the
    same with ``initial_joint_velocities_rad_s``)."""

    robot: ResolvedRobot
    gains: BalancingGains
    standing_state: np.ndarray
    initial_state: np.ndarray


def standing_state(robot: ResolvedRobot, section) -> np.ndarray:
    """The state with the joints at ``initial_joint_positions_rad`` and the base placed
    so that the first stance sole is at the world origin, flat."""
    plant, model = robot.plant, robot.instance
    context = posed_context(plant, model, section.initial_joint_positions_rad)
    foot = next(f for f in robot.config.feet if f.name == section.feet[0])
    base = plant.GetBodyByName(robot.config.base_link, model)
    X_WS = plant.GetFrameByName(foot.frame, model).CalcPoseInWorld(context)
    X_WB = plant.EvalBodyPoseInWorld(context, base)
    plant.SetFreeBodyPose(context, base, X_WS.inverse() @ X_WB)
    return plant.GetPositionsAndVelocities(context)


def kicked_state(robot: ResolvedRobot, x0, section) -> np.ndarray:
    """``x0`` with the joint velocities of ``initial_joint_velocities_rad_s`` (the plant's
    initial state; the controller's q_j^d stays q_j(0))."""
    context = posed_context(robot.plant, None, state=x0)
    for name, value in section.initial_joint_velocities_rad_s.items():
        robot.plant.GetJointByName(name, robot.instance).set_angular_rate(context, value)
    return robot.plant.GetPositionsAndVelocities(context)


def draws_random_numbers(scenario):
    """Whether the diagram has a random source (sensor noise)."""
    return scenario.section.sensor_noise.enabled()


def default_run():
    """Run-block defaults: 30 s (Sec. V); a 5 ms discrete plant (the controller's period)
    with SAP contact (the rigid setup's weld constraints need SAP) and SAP's near-rigid
    regularisation off (``sap_near_rigid_threshold`` 0: the soles' own hydroelastic
    compliance; Drake's default 1.0 doubles their roll at 2 ms); tracking limits: 10 cm of
    CoM error, 30 deg of base tilt (fallen), 1 s at a joint effort limit.
    ``run.plant.time_step: 0.001``, ``sap_near_rigid_threshold: 1.0`` and
    ``balancing.controller_period_s: 0.001`` are the 1 kHz setup these runs had before
    (within 2 % of these: the manual's performance page)."""
    return RunConfig(
        duration_s=30.0,
        plant=MultibodyPlantConfig(
            time_step=0.005, discrete_contact_approximation="sap", sap_near_rigid_threshold=0.0
        ),
        limits=TrackingLimits(max_tracking_error_m=0.1, max_tilt_deg=30.0, max_saturated_s=1.0),
    )


def check_run(run: RunConfig, section: BalancingScenario) -> None:
    """A continuous plant (``run.plant.time_step`` = 0, the paper's ode15s setup) takes the
    one-foot rigid stance (the sole welded into the kinematic tree); two feet (a loop
    closure) and ground contact need a discrete plant (Drake's SAP). A discrete plant
    steps at the controller's ticks: ``controller_period_s`` is a whole multiple of its
    step (a faster controller would read the same plant state again)."""
    check_period_on_plant_steps(run, section.controller_period_s, "balancing.controller_period_s")
    if run.plant.time_step == 0 and (len(section.feet) != 1 or section.setup != "rigid"):
        raise ConfigError(
            "run.plant.time_step",
            "a time step > 0 (s) for two feet or ground contact (a continuous plant takes "
            "balancing.feet of one foot and balancing.setup: rigid)",
            run.plant.time_step,
        )


def resolve_balancing(s: BalancingScenario, prefix: str = "balancing") -> BalancingSetup:
    """Every check that can fail before simulating (``ConfigError`` naming the field);
    returns the ``BalancingSetup``."""
    check_choice(s.drive_inertia, DRIVE_INERTIA, f"{prefix}.drive_inertia")
    resolved = resolve_robot(
        s.robot, s.robot_model_file, f"{prefix}.robot", drive_inertia=s.drive_inertia
    )
    robot, plant = resolved.config, resolved.plant
    for key in ("initial_joint_positions_rad", "initial_joint_velocities_rad_s"):
        check_joint_values(getattr(s, key), robot, f"{prefix}.{key}")
    check_within_limits(
        plant, s.initial_joint_positions_rad, f"{prefix}.initial_joint_positions_rad"
    )
    validate_sensor_noise(s.sensor_noise, f"{prefix}.sensor_noise")
    check_choice(s.variant, VARIANTS, f"{prefix}.variant")
    check_choice(s.pseudo_inverse, PSEUDO_INVERSES, f"{prefix}.pseudo_inverse")
    check_choice(s.setup, ("rigid", "contact"), f"{prefix}.setup")
    check_choice(s.one_foot_wrench, ONE_FOOT_WRENCHES, f"{prefix}.one_foot_wrench")
    check_choice(s.contact.qp_fallback, QP_FALLBACKS, f"{prefix}.contact.qp_fallback")
    if not 0 < s.ground_friction_coefficient <= 2:
        raise ConfigError(
            f"{prefix}.ground_friction_coefficient",
            "a friction coefficient in (0, 2]",
            s.ground_friction_coefficient,
        )
    names = [f.name for f in robot.feet]
    if (
        len(s.feet) not in (1, 2)
        or len(set(s.feet)) != len(s.feet)
        or any(f not in names for f in s.feet)
    ):
        raise ConfigError(f"{prefix}.feet", f"one or two distinct feet of {names}", s.feet)
    c = s.contact
    if not 0 < c.friction_coefficient <= 2:
        raise ConfigError(
            f"{prefix}.contact.friction_coefficient",
            "a friction coefficient in (0, 2]",
            c.friction_coefficient,
        )
    if c.center_of_pressure_box_m:
        box = check_vector(
            c.center_of_pressure_box_m,
            2,
            f"{prefix}.contact.center_of_pressure_box_m",
            "entries (half length, half width, m), or []",
        )
        if (box <= 0).any():
            raise ConfigError(
                f"{prefix}.contact.center_of_pressure_box_m",
                "positive half extents (m)",
                c.center_of_pressure_box_m,
            )
    if not 0 < c.center_of_pressure_fraction <= 1:
        raise ConfigError(
            f"{prefix}.contact.center_of_pressure_fraction",
            "a fraction of the sole in (0, 1]",
            c.center_of_pressure_fraction,
        )
    for name in ("min_normal_force_N", "torsional_friction_m", "regularisation"):
        if not getattr(c, name) >= 0:
            raise ConfigError(f"{prefix}.contact.{name}", "a number >= 0", getattr(c, name))
    k_p = check_vector(s.gains.k_p, 6, f"{prefix}.gains.k_p", "diagonal entries")
    if (k_p < 0).any():
        raise ConfigError(f"{prefix}.gains.k_p", "diagonal entries >= 0", s.gains.k_p)
    k_i = check_vector(s.gains.k_i, 6, f"{prefix}.gains.k_i", "diagonal entries")
    if (k_i <= 0).any():
        raise ConfigError(
            f"{prefix}.gains.k_i",
            "positive diagonal entries (K_i of the classical law has its angular block set "
            "to 0 by (12))",
            s.gains.k_i,
        )
    n = len(robot.joint_names())
    check_joint_gains(s.gains.posture_kp, n, f"{prefix}.gains.posture_kp")
    # Lemma 2 needs K_bar_d positive definite; the classical law and the authors' form
    # (their dampings are 0) may have no damping
    undamped = s.variant == "classical" or s.gains.stable_posture == "authors"
    check_joint_gains(s.gains.posture_kd, n, f"{prefix}.gains.posture_kd", allow_zero=undamped)
    check_choice(s.gains.classical_posture, CLASSICAL_POSTURES, f"{prefix}.gains.classical_posture")
    check_choice(s.gains.stable_posture, STABLE_POSTURES, f"{prefix}.gains.stable_posture")
    check_non_negative(
        s.joint_torque_limit_N_m,
        f"{prefix}.joint_torque_limit_N_m",
        "a torque limit > 0 (N m), or 0 for the model's effort limits",
    )
    check_non_negative(
        s.pseudo_inverse_damping, f"{prefix}.pseudo_inverse_damping", "a damping >= 0"
    )
    check_positive(s.controller_period_s, f"{prefix}.controller_period_s", "a positive period")
    check_positive(
        s.reference.frequency_hz, f"{prefix}.reference.frequency_hz", "a positive frequency (Hz)"
    )
    check_non_negative(
        s.reference.amplitude_m, f"{prefix}.reference.amplitude_m", "an amplitude >= 0 (m)"
    )
    check_non_negative(s.reference.ramp_s, f"{prefix}.reference.ramp_s", "a ramp time >= 0 (s)")
    c = s.contact
    check_count(c.max_qp_failure_ticks, f"{prefix}.contact.max_qp_failure_ticks")
    if s.reference.axis not in (0, 1, 2):
        raise ConfigError(f"{prefix}.reference.axis", "0, 1 or 2", s.reference.axis)
    gains = with_posture_gains(s.gains, robot)
    x0 = standing_state(resolved, s)
    return BalancingSetup(
        robot=resolved, gains=gains, standing_state=x0, initial_state=kicked_state(resolved, x0, s)
    )
