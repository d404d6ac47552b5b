"""Metrics and the paper's figures for flying-humanoid runs (Pucci et al. 2017, Figs. 2-5).

CoM settling threshold: 5 cm. Orientation error: the angle between R_B and R_d.
"""

from pathlib import Path

import numpy as np

from drake_flight.core.constants import GRAVITY
from drake_flight.core.figures import save_figure, show_zero_to_rounding
from drake_flight.core.metrics import settling_time, window_mean
from drake_flight.core.quaternion import rotation
from drake_flight.humanoid.signals import (
    MOMENTUM_UNITS,
    WRENCH_UNITS,
    com_tracking_error,
    humanoid_columns,
    limit_counts,
)

COM_TOLERANCE_M = 0.05


def orientation_error_angle(logs, R_d_quaternion):
    """Angle (rad) between the base orientation and R_d, per sample."""
    R_d = rotation(R_d_quaternion)
    R_B = rotation(logs["base_quaternion"])
    cos = (np.trace(R_d.T @ R_B, axis1=1, axis2=2) - 1) / 2
    return np.arccos(np.clip(cos, -1, 1))


def flying_humanoid_metrics(logs, scenario, robot, mass_kg, R_d_quaternion):
    t = logs["time"]
    e_c = com_tracking_error(logs)
    e_s = np.linalg.norm(logs["joint_velocity_reference"] - logs["joint_velocity"], axis=1)
    nan = np.full(len(t), np.nan)  # a controller without the optional momentum_error
    h_w = (
        np.linalg.norm(logs["momentum_error"][:, 3:6], axis=1) if "momentum_error" in logs else nan
    )
    starts = (
        [0.0] + [s for s in scenario.reference.switch_times_s if s < t[-1]]
        if scenario.reference.kind == "velocity_steps"
        else [0.0]
    )
    ends = starts[1:] + [t[-1]]
    segments = []
    for start, end in zip(starts, ends):
        segments.append(
            {
                "start_s": start,
                "end_s": float(end),
                "com_settling_time_s": settling_time(t, e_c, COM_TOLERANCE_M, start, end),
                "final_com_error_m": window_mean(t, e_c, max(start, end - 1.0), end),
            }
        )
    thrust = logs["thrust"]
    angle = orientation_error_angle(logs, R_d_quaternion)
    late = t >= min(5.0, t[-1])
    return {
        "segments": segments,
        "final_com_error_m": float(e_c[-1]),
        "max_com_error_after_5s_m": float(e_c[late].max()),
        "final_angular_momentum_error": float(h_w[-1]),
        "final_joint_velocity_error_rad_s": float(e_s[-1]),
        "max_joint_velocity_error_after_1s_rad_s": float(e_s[t >= min(1.0, t[-1])].max()),
        "thrust_min_N": float(thrust.min()),
        "thrust_max_N": float(thrust.max()),
        "thrust_limits_N": [[th.min_thrust_N, th.max_thrust_N] for th in robot.thrusters],
        "thrust_to_weight_max": float((thrust.sum(axis=1) / (mass_kg * GRAVITY)).max()),
        "final_orientation_error_deg": float(np.rad2deg(angle[-1])),
        "max_orientation_error_after_5s_deg": float(np.rad2deg(angle[late].max())),
        **({"qp_failures": int(logs["qp_failures"][-1, 1])} if "qp_failures" in logs else {}),
    }


def plot_flying_humanoid(logs, robot, mass_kg, R_d_quaternion, out_dir, orientation=False):
    """Figs. 2-4 (and Fig. 5 when ``orientation``) as PNGs in ``out_dir``."""
    import matplotlib.pyplot as plt

    t = logs["time"]
    e_c = logs["com_position"] - logs["com_reference"]
    e_s = np.linalg.norm(logs["joint_velocity_reference"] - logs["joint_velocity"], axis=1)
    nan = np.full(len(t), np.nan)  # a controller without the optional momentum_error
    h_w = (
        np.linalg.norm(logs["momentum_error"][:, 3:6], axis=1) if "momentum_error" in logs else nan
    )
    second = (
        (
            np.rad2deg(orientation_error_angle(logs, R_d_quaternion)),
            "orientation error |R_B vs R_d| [deg]",
        )
        if orientation
        else (h_w, r"$|\tilde h^\omega|$ [kg m$^2$/s]")
    )
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for i, name in enumerate("xyz"):
        axes[0].plot(t, e_c[:, i], label=f"${name} - r_{name}$")
    axes[0].set_ylabel("CoM error [m]")
    axes[0].legend(fontsize=8)
    axes[1].plot(t, second[0])
    axes[1].set_ylabel(second[1])
    if not orientation and "momentum_error" in logs:  # held at zero to rounding, undisturbed
        show_zero_to_rounding(axes[1], second[0], 1e-9)
    axes[2].plot(t, e_s)
    axes[2].set_ylabel(r"$|u_2^* - \dot s|$ [rad/s]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 5 of Pucci et al. 2017" if orientation else "Fig. 2 of Pucci et al. 2017")
    save_figure(fig, out_dir / ("fig5.png" if orientation else "fig2.png"), row_gap=0.4)
    groups = robot.joint_groups
    fig, axes = plt.subplots(
        len(groups), 1, figsize=(8, 2.2 * len(groups)), sharex=True, squeeze=False
    )
    start = 0
    for ax, group in zip(axes[:, 0], groups):
        torques = logs["joint_torque"][:, start : start + len(group.joints)]
        start += len(group.joints)
        for j, name in enumerate(group.joints):
            ax.plot(t, torques[:, j], lw=1, label=name)
        ax.set_ylabel(f"{group.name}\n[N m]")
        show_zero_to_rounding(ax, torques, 1e-6)
        ax.legend(fontsize=6, ncol=3)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Fig. 3 of Pucci et al. 2017: joint torques")
    save_figure(fig, out_dir / "fig3.png", top=0.65, row_gap=0.4)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for i, name in enumerate("xyz"):
        axes[0].plot(t, logs["com_reference"][:, i], label=f"$r_{name}$")
    axes[0].set_ylabel("desired CoM r [m]")
    axes[0].legend(fontsize=8)
    for i, th in enumerate(robot.thrusters):
        axes[1].plot(t, logs["thrust_rate"][:, i], label=th.frame)
    axes[1].set_ylabel(r"$u_1^* = \dot T$ [N/s]")
    axes[1].legend(fontsize=7)
    axes[2].plot(t, logs["thrust"].sum(axis=1) / (mass_kg * GRAVITY))
    axes[2].set_ylabel("thrust-to-weight")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 4 of Pucci et al. 2017")
    save_figure(fig, out_dir / "fig4.png")


def report(result, scenario, out_dir, figures=True):
    """Registry hook: Figs. 2-4 (and 5 with orientation control) of one run
    (``figures``); returns ``flying_humanoid_metrics`` and the joint-limit and
    saturated-torque sample counts."""
    built, section = result.built, scenario.section
    if figures:
        plot_flying_humanoid(
            result.logs,
            built.robot,
            built.model.mass,
            built.orientation_reference,
            Path(out_dir),
            orientation=section.controller.integral_form != "18",
        )
    counts, _, _ = limit_counts(result.logs, built.plant, built.model_instance, built.robot)
    return {
        **flying_humanoid_metrics(
            result.logs, section, built.robot, built.model.mass, built.orientation_reference
        ),
        **counts,
    }


#: The interactive run's live.png: CoM error and the jet thrusts.
LIVE_PANELS = (("|CoM error| [m]", com_tracking_error), ("thrust [N]", lambda logs: logs["thrust"]))


def tracking(result, scenario):
    """Registry hook: CoM error, jet saturation (any jet at a thrust limit) and joints at
    a position limit for ``run.limits``."""
    logs, built = result.logs, result.built
    robot = built.robot
    _, _, at_limit = limit_counts(logs, built.plant, built.model_instance, robot)
    T = logs["thrust"]
    lo = np.array([t.min_thrust_N for t in robot.thrusters])
    hi = np.array([t.max_thrust_N for t in robot.thrusters])
    return {
        "tracking_error_m": com_tracking_error(logs),
        "saturated": np.any((T <= lo + 1e-6) | (T >= hi - 1e-6), axis=1),
        "at_joint_limit": at_limit,
    }


def signal_columns(built) -> dict:
    """CSV headers (``core.export``) of the signals a flying-humanoid run logs."""
    from drake_flight.core.export import LINEAR_ANGULAR, WXYZ, columns

    jets = [t.frame for t in built.robot.thrusters]
    joints = built.robot.joint_names()
    # I of (18), (20), (21): the momentum error's integral (kg m, kg m^2)
    integral = ("kg m",) * 3 + ("kg m^2",) * 3
    return {
        **humanoid_columns(built),
        **{name: columns(name, jets, "N") for name in ("thrust", "applied_thrust", "max_thrust")},
        "thrust_rate": columns("thrust_rate", jets, "N/s"),
        "jet_mask": columns("jet_mask", jets, "1"),
        "joint_velocity": columns("joint_velocity", joints, "rad/s"),
        "joint_velocity_reference": columns("joint_velocity_reference", joints, "rad/s"),
        **{
            name: columns(name, LINEAR_ANGULAR, MOMENTUM_UNITS)
            for name in ("momentum", "momentum_reference")
        },
        "xi": columns("xi", LINEAR_ANGULAR, WRENCH_UNITS),
        "integral_term": columns("integral_term", LINEAR_ANGULAR, integral),
        "qp_iterations": columns("qp_iterations", ["osqp"], "count"),
        "orientation_reference": columns("orientation_reference", WXYZ, "1"),
    }
