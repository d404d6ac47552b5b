"""Metrics, figures and the stability report of balancing runs (Nava et al. 2016)."""

from pathlib import Path

import numpy as np

from drake_flight.balancing.stability import forced_response_report, stability_report
from drake_flight.core.constants import GRAVITY
from drake_flight.core.figures import save_figure
from drake_flight.core.state import tilt_deg
from drake_flight.humanoid.signals import (
    WRENCH_UNITS,
    com_tracking_error,
    humanoid_columns,
    limit_counts,
)


def balancing_metrics(logs):
    t = logs["time"]
    e_q = logs["joint_error_norm"][:, 0]
    e_c = com_tracking_error(logs)
    early = e_q[(t > 0.5) & (t < 2.0)]
    wrench = logs.get("contact_wrench", np.full((len(t), 6), np.nan))  # optional outputs
    normal_forces = wrench[t > 0][:, 2::6]
    momentum = logs.get("momentum_error", np.full((len(t), 6), np.nan))
    return {
        "max_momentum_error": float(np.abs(momentum).max()),
        "final_momentum_error_norm": float(np.linalg.norm(momentum[-1])),
        "joint_error_norm_final_rad": float(e_q[-1]),
        "joint_error_norm_max_rad": float(e_q.max()),
        "joint_error_norm_growth": float(e_q[-1] / max(early.mean(), 1e-12))
        if len(early)
        else float("nan"),
        "com_error_rms_m": float(np.sqrt(np.mean(e_c**2))),
        # every foot's f_z (rows 2, 8), once the balancer has ticked (the t = 0 sample
        # holds the initial zeros)
        "max_normal_force_N": float(normal_forces.max()) if normal_forces.size else 0.0,
        "min_normal_force_N": float(normal_forces.min()) if normal_forces.size else 0.0,
        "max_sole_displacement_m": float(logs["sole_motion"][:, 0::2].max()),
        "max_sole_rotation_rad": float(logs["sole_motion"][:, 1::2].max()),
        **({"qp_failures": int(logs["qp_failures"][-1, 1])} if "qp_failures" in logs else {}),
    }


def period_peaks(t: np.ndarray, e: np.ndarray, period_s: float) -> np.ndarray:
    """The peak of ``e`` over each whole reference period [k T, (k + 1) T) of the log."""
    whole = int(np.floor(t[-1] / period_s + 1e-9))
    return np.array([e[(t >= k * period_s) & (t < (k + 1) * period_s)].max() for k in range(whole)])


def swing_metrics(logs, reference) -> dict:
    """The paper's measure of the zero dynamics under the CoM sinusoid: the per-period peak
    of |q_j - q_j^d| (``joint_error_period_peaks_rad``) and its growth from the second
    period to the last (``joint_error_peak_growth``; Figs. 2-5); empty for a still CoM or
    a run shorter than three periods."""
    if reference.amplitude_m == 0:
        return {}
    peaks = period_peaks(logs["time"], logs["joint_error_norm"][:, 0], 1 / reference.frequency_hz)
    if len(peaks) < 3:
        return {}
    return {
        "joint_error_period_peaks_rad": [round(float(p), 6) for p in peaks],
        "joint_error_peak_growth": float(peaks[-1] / peaks[1]),
    }


def loop_name(feet: int) -> str:
    """What the linearised loop of a scenario on ``feet`` feet stands on."""
    return "on one foot" if feet == 1 else "on two feet (closed chain)"


def plot_balancing(logs, out_dir, title, joint_names=None, most=5, mass_kg=None):
    """``balancing.png``: momentum error, joint-error norm, the ``most`` joints that move
    most, CoM, normal forces commanded and simulated."""
    import matplotlib.pyplot as plt

    t = logs["time"]
    fig, axes = plt.subplots(5, 1, figsize=(8, 12), sharex=True)
    for i, name in enumerate(
        [
            r"$\tilde H_x$",
            r"$\tilde H_y$",
            r"$\tilde H_z$",
            r"$\tilde H_{\omega x}$",
            r"$\tilde H_{\omega y}$",
            r"$\tilde H_{\omega z}$",
        ]
    ):
        if "momentum_error" in logs:  # an optional output of the controller
            axes[0].plot(t, logs["momentum_error"][:, i], lw=1, label=name)
    axes[0].set_ylabel("momentum error\n[kg m/s, kg m^2/s] (Fig. 1)")
    if "momentum_error" in logs:
        axes[0].legend(ncol=6, fontsize=7)
    else:
        axes[0].text(
            0.5,
            0.5,
            "not given by this controller\n(no optional momentum_error output)",
            transform=axes[0].transAxes,
            ha="center",
            va="center",
            color="0.4",
        )
    axes[1].plot(t, logs["joint_error_norm"][:, 0])
    axes[1].set_ylabel(r"$|q_j - q_j^d|$ [rad]" + "\n(Figs. 2-5)")
    error = logs["joint_position"] - logs["joint_position_reference"]
    for j in np.argsort(np.abs(error).max(axis=0))[::-1][:most]:  # the joints that move most
        label = joint_names[j] if joint_names is not None else f"joint {j}"
        axes[2].plot(t, error[:, j], lw=1, label=label)
    axes[2].set_ylabel(r"$q_j - q_j^d$ [rad]" + f"\n(the {most} that move most)")
    axes[2].legend(ncol=3, fontsize=7)
    for i, name in enumerate("xyz"):
        axes[3].plot(
            t, logs["com_position"][:, i] - logs["com_position"][0, i], label=f"${name}_c$"
        )
        axes[3].plot(t, logs["com_reference"][:, i] - logs["com_position"][0, i], "--", lw=1)
    axes[3].set_ylabel("CoM - CoM(0) [m]\n(dashed: reference)")
    axes[3].legend(fontsize=7)
    plot_normal_forces(axes[4], logs, mass_kg)
    axes[4].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    save_figure(fig, out_dir / "balancing.png", left=1.3)


def plot_stability(report, path):
    """``stability.png``: the eigenvalues of both laws' linearised loop on the scenario's
    feet (``report``: ``stability_report``'s)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for variant, marker in (("classical", "x"), ("stable", "o")):
        summary = report[variant].get("two_feet", report[variant])
        eig = np.array(summary["eigenvalues"])
        ax.plot(
            eig[:, 0],
            eig[:, 1],
            marker,
            label=f"{variant}: max Re {summary['max_real_part']:.3g} 1/s",
            mfc="none",
        )
    ax.axvline(0, color="k", lw=0.8)
    feet = 2 if "two_feet" in report["stable"] else 1
    ax.set(
        xlabel="Re [1/s]",
        ylabel="Im [rad/s]",
        title=f"Linearised loop {loop_name(feet)} about (21)",
    )
    ax.set_xscale("symlog", linthresh=1.0)
    ax.legend()
    ax.grid(alpha=0.3)
    save_figure(fig, path, left=0.8, top=0.4)


def plot_normal_forces(ax, logs, mass_kg=None):
    """Each foot's normal force as the balancer commanded it (solid) and as simulated
    (dashed): the ground's on each foot (contact setup), else the total the CoM's motion
    implies, m (g + z_c'') (rigid setup: the welds' own forces are not reported)."""
    t = logs["time"]
    commanded = (
        logs["contact_wrench"][:, 2::6] if "contact_wrench" in logs else np.zeros((len(t), 0))
    )
    for k in range(commanded.shape[1]):
        line = ax.plot(t[1:], commanded[1:, k], label=f"foot {k + 1} commanded")[0]
        if "sole_normal_force" in logs:
            ax.plot(
                t[1:],
                logs["sole_normal_force"][1:, k],
                "--",
                color=line.get_color(),
                label=f"foot {k + 1} simulated",
            )
    if "sole_normal_force" not in logs and mass_kg is not None and len(t) > 2:
        z_ddot = np.gradient(np.gradient(logs["com_position"][:, 2], t), t)
        if commanded.shape[1] > 1:
            ax.plot(t[1:], commanded[1:].sum(axis=1), color="0.5", label="sum commanded")
        ax.plot(
            t[1:], mass_kg * (GRAVITY + z_ddot[1:]), "k--", lw=1, label="m (g + z_c'') simulated"
        )
    ax.set_ylabel("normal force [N]")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=2)


def plot_forced_response(forced, path, feet=1):
    """``forced_response.png``: per joint the predicted amplitude of q_j - q_j^d at the
    reference frequency, and the joint-error norm's amplitude against frequency with the
    least norm any law can have (linear and nonlinear bounds), for both laws and every
    pseudo-inverse of the linearised loop on the scenario's feet (log scales: one case
    can be radians where another is hundredths)."""
    import matplotlib.pyplot as plt

    fig, (bars, curve) = plt.subplots(2, 1, figsize=(10, 7))
    cases = forced["cases"]
    names = list(next(iter(cases.values()))["joint_amplitude_rad"])
    width = 0.8 / len(cases)
    title = (
        f"Linearised loop {loop_name(feet)}, CoM sinusoid {forced['amplitude_m'] * 100:.1f}"
        f" cm at {forced['frequency_hz']:g} Hz (axis {forced['axis']})"
    )
    if forced["amplitude_m"] <= 0:
        bars.set_title(title + ": no sinusoid, no forced response")
        curve.set_axis_off()
        save_figure(fig, path, left=1.0, top=0.4)
        return
    for k, (label, case) in enumerate(cases.items()):
        amplitudes = [case["joint_amplitude_rad"][n] for n in names]
        bars.bar(np.arange(len(names)) + k * width, amplitudes, width, label=label)
        curve.loglog(forced["frequencies_hz"], case["joint_error_norm_curve_rad"], label=label)
    bounds = forced["lower_bound_joint_error_norm_rad"][f"{forced['amplitude_m']:g} m"]
    for kind, style in (("linear", ":"), ("nonlinear", "-")):
        value = bounds[kind]["stable"]
        curve.axhline(value, color="k", ls=style, lw=1, label=f"least norm, {kind}: {value:.3f}")
    bars.set_yscale("log")
    top = max(max(c["joint_amplitude_rad"].values()) for c in cases.values())
    bars.set_ylim(top * 1e-4, top * 2)  # joints moving < 1e-4 of the most are left off
    bars.set_xticks(np.arange(len(names)) + 0.4 - width / 2, names, rotation=60, fontsize=7)
    bars.set_ylabel("amplitude of q_j - q_j^d [rad]")
    bars.set_title(title)
    bars.legend(fontsize=6, ncol=2)
    curve.axvline(forced["frequency_hz"], color="k", lw=0.8, ls="--")
    curve.set(xlabel="frequency [Hz]", ylabel=r"amplitude of $|q_j - q_j^d|$ [rad]")
    curve.legend(fontsize=6, ncol=2)
    for ax in (bars, curve):
        ax.grid(alpha=0.3)
    # room for the longest joint name, rotated, under the bars (7 pt: ~0.05 in a letter)
    save_figure(fig, path, left=1.0, top=0.4, row_gap=0.25 + 0.05 * max(map(len, names)))


def analyses(scenario, out_dir, figures=True, on_result=None):
    """Registry hook, what depends on the model and gains alone (a run starts it beside
    the simulation): the eigenvalues of both laws and the predicted forced response of
    the joints to the CoM sinusoid, and (``figures``) ``stability.png`` and
    ``forced_response.png``. ``on_result``: called with the result before the figures
    are drawn. Computed on one BLAS thread (``threadpoolctl``), as in the child a run
    forks for them (``core.background``): the same digits beside the simulation, in line
    and on any number of cores."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        stability = stability_report(scenario)
        stability["forced_response"] = forced_response_report(scenario)
    if on_result is not None:
        on_result(stability)
    if figures:
        plot_stability(stability, Path(out_dir) / "stability.png")
        plot_forced_response(
            stability["forced_response"],
            Path(out_dir) / "forced_response.png",
            len(scenario.section.feet),
        )
    return stability


def report(result, scenario, out_dir, figures=True, analysed=None):
    """Registry hook: ``balancing.png`` (``figures``) and, unless ``analysed`` holds them
    already, ``analyses``; returns the metrics and, as ``stability``, the analyses."""
    section = scenario.section
    stability = analyses(scenario, out_dir, figures) if analysed is None else analysed
    if figures:
        plot_balancing(
            result.logs,
            Path(out_dir),
            f"{scenario.name} ({section.variant} law)",
            result.built.robot.joint_names(),
            mass_kg=result.built.model.mass,
        )
    counts, _, _ = limit_counts(
        result.logs, result.built.plant, result.built.model_instance, result.built.robot
    )
    return {
        **balancing_metrics(result.logs),
        **swing_metrics(result.logs, section.reference),
        **counts,
        "stability": stability,
    }


#: The interactive run's live.png: joint-error norm, momentum error, CoM error.
LIVE_PANELS = (
    ("|q_j - q_j^d| [rad]", lambda logs: logs["joint_error_norm"][:, 0]),
    ("|H~| [kg m/s, kg m^2/s]", lambda logs: np.linalg.norm(logs["momentum_error"], axis=1)),
    ("|CoM error| [m]", com_tracking_error),
)


def tracking(result, scenario):
    """Registry hook: CoM error, base tilt, joint-torque saturation (at a finite
    actuator effort limit) and joints at a position limit for ``run.limits``."""
    logs, built = result.logs, result.built
    _, saturated, at_limit = limit_counts(logs, built.plant, built.model_instance, built.robot)
    return {
        "tracking_error_m": com_tracking_error(logs),
        "tilt_deg": tilt_deg(logs["base_quaternion"]),
        "saturated": saturated,
        "at_joint_limit": at_limit,
    }


def signal_columns(built) -> dict:
    """CSV headers (``core.export``) of the signals a balancing run logs."""
    from drake_flight.core.export import XYZ, columns, per_foot

    feet, joints = list(built.feet), built.robot.joint_names()
    return {
        **humanoid_columns(built),
        "contact_wrench": columns(
            "contact_wrench",
            per_foot(feet, ("fx", "fy", "fz", "tx", "ty", "tz")),
            WRENCH_UNITS * len(feet),
        ),
        "sole_normal_force": columns("sole_normal_force", feet, "N"),
        "sole_motion": columns(
            "sole_motion", per_foot(feet, ("displacement", "rotation")), ("m", "rad") * len(feet)
        ),
        "joint_error_norm": columns("joint_error_norm", ["norm"], "rad"),
        "joint_position_reference": columns("joint_position_reference", joints, "rad"),
        "push_force": columns("push_force", XYZ, "N"),
        "law": columns("law", ["stable"], "1"),
    }
