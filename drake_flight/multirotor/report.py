"""Metrics and the paper's figures for multirotor runs (Michieletto et al. 2020, Figs. 4-5).

Thresholds used for settling times: position error 0.05 m, orientation error 2 deg.
"""

from pathlib import Path

import numpy as np

from drake_flight.core.constants import GRAVITY
from drake_flight.core.figures import save_figure
from drake_flight.core.metrics import attitude_error_angle, settling_time, window_mean
from drake_flight.core.quaternion import quat_to_rpy, rpy_to_quat
from drake_flight.core.state import tilt_deg

POSITION_TOLERANCE_M = 0.05
ATTITUDE_TOLERANCE_RAD = np.deg2rad(2.0)


def reference_quaternion(logs):
    """q_r where k_q > 0 (phase with orientation reference), else q_d (as in Fig. 4; NaN
    for a controller without a ``controller_state`` output)."""
    use_ref = logs["orientation_gain"][:, 0] > 0
    q_d = logs.get("desired_quaternion", np.full_like(logs["reference_orientation"], np.nan))
    return np.where(use_ref[:, None], logs["reference_orientation"], q_d)


#: What a panel of Fig. 4 says when the controller does not give its signal.
NOT_GIVEN = "not given by this controller\n(no optional {port} output)"


def multirotor_metrics(logs, scenario, vehicle):
    """Per-phase final errors and settling times, take-off time, rotor speed ranges."""
    t = logs["time"]
    e_p = np.linalg.norm(logs["position"] - logs["reference_position"], axis=1)
    speed_cmd = np.sqrt(np.maximum(logs["rotor_command"], 0.0))
    phases = [ph for ph in scenario.phases if ph.start_s < t[-1]]  # those that ran
    ends = [min(ph.start_s, t[-1]) for ph in scenario.phases[1 : len(phases)]] + [t[-1]]
    out = {"phases": []}
    for ph, end in zip(phases, ends):
        tail = max(ph.start_s, end - 1.0)
        m = {
            "start_s": ph.start_s,
            "end_s": float(end),
            "final_position_error_m": window_mean(t, e_p, tail, end),
            "position_settling_time_s": settling_time(
                t, e_p, POSITION_TOLERANCE_M, ph.start_s, end
            ),
            "steady_rotor_speed_min_hz": window_mean(t, logs["rotor_speed"].min(axis=1), tail, end)
            / (2 * np.pi),
            "steady_rotor_speed_max_hz": window_mean(t, logs["rotor_speed"].max(axis=1), tail, end)
            / (2 * np.pi),
        }
        if ph.k_q > 0:
            q_r = rpy_to_quat(ph.reference_rpy_rad)
            err = attitude_error_angle(logs["quaternion"], q_r[None, :])
            m["final_orientation_error_deg"] = np.rad2deg(window_mean(t, err, tail, end))
            m["orientation_settling_time_s"] = settling_time(
                t, err, ATTITUDE_TOLERANCE_RAD, ph.start_s, end
            )
        out["phases"].append(m)
    z0 = logs["position"][0, 2]
    lifted = np.nonzero(logs["position"][:, 2] > z0 + 0.01)[0]
    out["take_off_time_s"] = float(t[lifted[0]]) if len(lifted) else float("nan")
    out["max_commanded_rotor_speed_rad_s"] = float(speed_cmd.max())
    out["min_commanded_rotor_speed_rad_s"] = float(speed_cmd.min())
    out["esc_range_rad_s"] = [vehicle.min_rotor_speed_rad_s, vehicle.max_rotor_speed_rad_s]
    out["final_position_error_m"] = float(e_p[-1])
    if "f" in logs:  # a controller with the optional controller_state output
        out["final_f_over_mg"] = float(logs["f"][-1, 0] / (vehicle.mass_kg * GRAVITY))
    return out


def _not_given(ax, port):
    ax.text(
        0.5,
        0.5,
        NOT_GIVEN.format(port=port),
        transform=ax.transAxes,
        ha="center",
        va="center",
        fontsize=9,
        color="0.4",
    )


def _phase_lines(ax, scenario):
    for ph in scenario.phases[1:]:
        ax.axvline(ph.start_s, color="0.6", lw=0.8, ls=":")


def plot_fig4(logs, scenario, vehicle, path=None, title="zero-moment-direction control"):
    """The eight panels of Fig. 4; written to ``path`` (PNG) if given, else returned."""
    import matplotlib.pyplot as plt

    t = logs["time"]
    fig, axes = plt.subplots(8, 1, figsize=(8, 17), sharex=True)
    xyz = ["x", "y", "z"]
    colors = ["tab:red", "tab:green", "tab:blue", "tab:purple"]
    ax = axes[0]
    for i in range(3):
        ax.plot(t, logs["position"][:, i], color=colors[i], label=f"$p_{xyz[i]}$")
        ax.plot(t, logs["reference_position"][:, i], color=colors[i], ls="--", lw=1)
    ax.set_ylabel("position [m]")
    ax.legend(ncol=3, fontsize=8, loc="lower right")
    ax = axes[1]
    rpy = np.rad2deg(quat_to_rpy(logs["quaternion"]))
    rpy_ref = np.rad2deg(quat_to_rpy(reference_quaternion(logs)))
    for i, name in enumerate([r"\phi", r"\theta", r"\psi"]):
        ax.plot(t, rpy[:, i], color=colors[i], label=f"${name}$")
        ax.plot(t, rpy_ref[:, i], color=colors[i], ls="--", lw=1)
    ax.set_ylabel("RPY [deg]\n(dashed: $q_r$ / $q_d$)")
    ax.legend(ncol=3, fontsize=8)
    panels = [
        (
            logs.get("attitude_error"),
            [
                r"\eta_\Delta",
                r"\epsilon_{\Delta,x}",
                r"\epsilon_{\Delta,y}",
                r"\epsilon_{\Delta,z}",
            ],
            r"$q_\Delta$",
        ),
        (logs.get("angular_velocity_error"), ["x", "y", "z"], r"$\omega_\Delta$ [rad/s]"),
        (logs["position"] - logs["reference_position"], ["x", "y", "z"], r"$e_p$ [m]"),
        (logs["velocity"], ["x", "y", "z"], r"$e_v$ [m/s]"),
    ]
    for ax, (data, names, ylabel) in zip(axes[2:6], panels):
        ax.set_ylabel(ylabel)
        if data is None:
            _not_given(ax, "diagnostics")
            continue
        for i in range(data.shape[1]):
            ax.plot(t, data[:, i], color=colors[i], label=f"${names[i]}$")
        ax.legend(ncol=4, fontsize=8)
    ax = axes[6]
    ax.set_ylabel("f [N]")
    if "f" in logs:
        ax.plot(t, logs["f"][:, 0], color="k", label="$f$")
        ax.axhline(vehicle.mass_kg * GRAVITY, color="k", ls="--", lw=1, label="$mg$")
        ax.legend(fontsize=8)
    else:
        _not_given(ax, "controller_state")
    ax = axes[7]
    speeds = logs["rotor_speed"] / (2 * np.pi)
    for i in range(speeds.shape[1]):
        ax.plot(t, speeds[:, i], lw=1, label=f"$\\omega_{i + 1}$")
    ax.set_ylabel("rotor speed [Hz]\n($\\omega$/2$\\pi$)")
    ax.set_xlabel("time [s]")
    ax.legend(ncol=6, fontsize=7)
    for ax in axes:
        _phase_lines(ax, scenario)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{title} (as Fig. 4 of Michieletto et al. 2020)")
    return _save_or_return(fig, path, dpi=110)


def _save_or_return(fig, path, dpi, **margins):
    """``core.figures.save_figure`` to ``path``; None: lay it out and return it."""
    if path is None:
        fig.tight_layout()
        return fig
    save_figure(fig, path, dpi=dpi, **margins)
    return None


def plot_fig5(runs, scenario, vehicle, path=None):
    """Fig. 5: RPY of q_Delta, e_p, f and rotor speeds for each initial attitude.

    ``runs``: list of (label, logs). Written to ``path`` (PNG) if given, else returned.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 3, figsize=(13, 11), sharex=True)
    cmap = plt.get_cmap("tab10")
    for k, (label, logs) in enumerate(runs):
        t = logs["time"]
        c = cmap(k % 10)
        rpy = np.rad2deg(quat_to_rpy(logs["attitude_error"]))
        e_p = logs["position"] - logs["reference_position"]
        for i in range(3):
            axes[0, i].plot(t, rpy[:, i], color=c, lw=1, label=label if i == 0 else None)
            axes[1, i].plot(t, e_p[:, i], color=c, lw=1)
        axes[2, 0].plot(t, logs["f"][:, 0], color=c, lw=1)
        speeds = logs["rotor_speed"] / (2 * np.pi)
        axes[2, 1].plot(t, speeds.min(axis=1), color=c, lw=1)
        axes[2, 2].plot(t, speeds.max(axis=1), color=c, lw=1)
        axes[3, 0].plot(t, np.linalg.norm(e_p, axis=1), color=c, lw=1)
        axes[3, 1].plot(
            t,
            np.rad2deg(2 * np.arccos(np.clip(np.abs(logs["attitude_error"][:, 0]), 0, 1))),
            color=c,
            lw=1,
        )
        for j in range(speeds.shape[1]):
            axes[3, 2].plot(t, speeds[:, j], color=c, lw=0.5)
    titles = [
        [r"roll of $q_\Delta$ [deg]", r"pitch of $q_\Delta$ [deg]", r"yaw of $q_\Delta$ [deg]"],
        [r"$e_{p,x}$ [m]", r"$e_{p,y}$ [m]", r"$e_{p,z}$ [m]"],
        ["f [N]", "min rotor speed [Hz]", "max rotor speed [Hz]"],
        [r"$|e_p|$ [m]", r"angle of $q_\Delta$ [deg]", "rotor speeds [Hz]"],
    ]
    for i in range(4):
        for j in range(3):
            axes[i, j].set_title(titles[i][j], fontsize=9)
            axes[i, j].grid(alpha=0.3)
    axes[2, 0].axhline(vehicle.mass_kg * GRAVITY, color="k", ls="--", lw=1)
    for j in range(3):
        axes[3, j].set_xlabel("time [s]")
    axes[3, 0].legend(
        *axes[0, 0].get_legend_handles_labels(),
        fontsize=7,
        title=r"($\phi_0$, $\theta_0$) [deg]",
        title_fontsize=7,
        loc="upper right",
    )
    fig.suptitle("Fig. 5 of Michieletto et al. 2020: phase 2 from nine initial attitudes")
    return _save_or_return(fig, path, dpi=100, left=0.7, top=0.7, row_gap=0.45)


def report(result, scenario, out_dir, figures=True):
    """Registry hook: ``fig4.png`` of one run (``figures``); returns
    ``multirotor_metrics``."""
    vehicle = result.built.vehicle
    if figures:
        plot_fig4(
            result.logs, scenario.section, vehicle, Path(out_dir) / "fig4.png", title=scenario.name
        )
    return multirotor_metrics(result.logs, scenario.section, vehicle)


def position_error(logs):
    return np.linalg.norm(logs["position"] - logs["reference_position"], axis=1)


#: The interactive run's live.png: position error and rotor speeds.
LIVE_PANELS = (
    ("|e_p| [m]", position_error),
    ("rotor speed [Hz]", lambda logs: logs["rotor_speed"] / (2 * np.pi)),
)


def tracking(result, scenario):
    """Registry hook: position error, tilt and ESC saturation (a command outside the
    vehicle's speed range) for ``run.limits``."""
    logs, vehicle = result.logs, result.built.vehicle
    u = logs["rotor_command"]
    saturated = np.any(
        (u < vehicle.min_rotor_speed_rad_s**2 - 1e-9)
        | (u > vehicle.max_rotor_speed_rad_s**2 + 1e-9),
        axis=1,
    )
    return {
        "tracking_error_m": position_error(logs),
        "tilt_deg": tilt_deg(logs["quaternion"]),
        "saturated": saturated,
    }


def signal_columns(built) -> dict:
    """CSV headers (``core.export``) of the signals a multirotor run logs."""
    from drake_flight.core.export import WXYZ, XYZ, columns, numbered

    rotors = numbered(len(built.vehicle.rotors), "rotor")
    vectors = {
        "reference_position": "m",
        "zero_moment_direction": "1",
        "force_error": "N",
        "angular_velocity_error": "rad/s",
        "desired_angular_velocity": "rad/s",
        "nu": "N/s",
        "desired_angular_acceleration": "rad/s^2",
        "position": "m",
        "velocity": "m/s",
        "angular_velocity": "rad/s",
    }
    per_rotor = {
        "rotor_command": "(rad/s)^2",
        "applied_rotor_command": "(rad/s)^2",
        "rotor_speed": "rad/s",
        "rotor_mask": "1",
        "rotor_health": "1",
    }
    quaternions = ("reference_orientation", "attitude_error", "quaternion", "desired_quaternion")
    return {
        **{name: columns(name, XYZ, unit) for name, unit in vectors.items()},
        **{name: columns(name, rotors, unit) for name, unit in per_rotor.items()},
        **{name: columns(name, WXYZ, "1") for name in quaternions},
        "orientation_gain": columns("orientation_gain", ["k_q"], "1/s"),
        "f": columns("f", ["f"], "N"),
    }
