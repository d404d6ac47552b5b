"""The attitude grid of Michieletto et al. 2020, Fig. 5: one run per initial attitude of
a scenario's ``initial_attitude_grid_rpy_rad``, written as one run folder (per-run
folders under ``runs/``, ``fig5.png``, the stacked ``log.npz``, the first run in the
replay)."""

from __future__ import annotations

import numpy as np

from drake_flight.core.errors import ConfigError
from drake_flight.core.folders import owned_subfolder
from drake_flight.core.logs import save_log, save_summary
from drake_flight.core.run import run_status, write_single_run
from drake_flight.multirotor.diagram import simulate_multirotor
from drake_flight.multirotor.report import multirotor_metrics, plot_fig5, report, tracking


def grid_label(rpy):
    return f"({np.rad2deg(rpy[0]):+.0f}, {np.rad2deg(rpy[1]):+.0f})"


def write_run(
    scenario,
    out,
    *,
    duration_s,
    meshcat,
    progress,
    log,
    realtime_rate=0.0,
    outputs=("figures", "replay", "log"),
    background=True,
    finish=None,
    **interactive,
) -> dict:
    """Registry hook: a scenario with ``initial_attitude_grid_rpy_rad`` runs once per
    initial attitude (the module docstring); any other is one run
    (``core.run.write_single_run``: ``background``, ``finish``)."""
    section = scenario.section
    if not section.initial_attitude_grid_rpy_rad:
        return write_single_run(
            simulate_multirotor,
            report,
            scenario,
            out,
            duration_s=duration_s,
            meshcat=meshcat,
            progress=progress,
            realtime_rate=realtime_rate,
            tracking=tracking,
            outputs=outputs,
            background=background,
            finish=finish,
            **interactive,
        )
    if interactive:
        raise ConfigError(
            "--interactive",
            "a single run (this scenario is a grid of initial attitudes)",
            scenario.name,
        )
    runs, results = [], []
    for i, rpy in enumerate(section.initial_attitude_grid_rpy_rad):
        label = grid_label(rpy)
        result = simulate_multirotor(
            scenario=scenario,
            duration_s=duration_s,
            initial_rpy_rad=rpy,
            meshcat=meshcat if i == 0 else None,
            progress=False,
        )
        run_dir = owned_subfolder(owned_subfolder(out, "runs", "runs"), f"run_{i:02d}", "run")
        if "log" in outputs:
            save_log(run_dir / "log.npz", result.logs)
        metrics = multirotor_metrics(result.logs, section, result.built.vehicle)
        entry = {
            "initial_rpy_rad": rpy,
            "label": label,
            **metrics,
            **run_status(result, tracking, scenario),
        }
        save_summary(run_dir / "summary.json", entry)
        results.append(entry)
        runs.append((label, result.logs))
        if progress:
            log(
                f"  grid run {i + 1}/{len(section.initial_attitude_grid_rpy_rad)} "
                f"{label}: {entry['status']}, position settles in "
                f"{metrics['phases'][0]['position_settling_time_s']:.2f} s"
            )
    n = min(len(logs["time"]) for _, logs in runs)
    stacked = {k: np.stack([logs[k][:n] for _, logs in runs]) for k in runs[0][1] if k != "time"}
    stacked["time"] = runs[0][1]["time"][:n]
    if "log" in outputs:
        save_log(out / "log.npz", stacked)
    if "figures" in outputs:
        plot_fig5(runs, section, result.built.vehicle, out / "fig5.png")
    if finish is not None:
        finish()
    settle = [r["phases"][0]["position_settling_time_s"] for r in results]
    all_ok = all(r["status"] == "ok" for r in results)
    worst = next((r for r in results if r["status"] != "ok"), None)
    return {
        "results": {
            "runs": results,
            "max_position_settling_time_s": float(np.max(settle)),
            "all_ok": all_ok,
        },
        "status": "ok" if worst is None else worst["status"],
        "failure": None
        if worst is None
        else {
            "time_s": worst["failure"]["time_s"],
            "cause": f"grid run {worst['label']}: {worst['failure']['cause']}",
        },
    }
