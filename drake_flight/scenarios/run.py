"""``run``: simulate a scenario and write its folder (logs, summary, figures, replay).

A run folder holds ``log.npz``, ``summary.json`` (resolved configuration, scalar results,
failure if any, timing), the paper's figures as PNG and ``replay.html`` (Drake Meshcat's
self-contained recording). A failed run still writes everything it logged.
"""

import time
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed

from drake_flight.analysis.logs import save_log, save_replay, save_summary
from drake_flight.analysis.multirotor_report import multirotor_metrics, plot_fig4, plot_fig5
from drake_flight.scenarios.multirotor import simulate_multirotor


def _new_meshcat():
    from pydrake.geometry import Meshcat

    return Meshcat()


def run(*, scenario, out_dir, duration_s=None, meshcat=None, progress=True, log=print):
    """Simulate a ``ScenarioFile`` and write its run folder; returns the summary dict.

    ``meshcat``: a Meshcat to draw into live (its URL is the caller's to print); by
    default a private one records the replay. ``duration_s`` shortens (or lengthens)
    the scenario.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    kind, section = scenario.section()
    live = meshcat is not None
    meshcat = meshcat if live else _new_meshcat()
    summary = {"scenario": scenario.name, "description": scenario.description,
               "configuration": yaml.safe_load(yaml_dump_typed(scenario))}
    start = time.perf_counter()
    if kind == "flying_humanoid":
        summary.update(_run_flying_humanoid(section, out, duration_s, meshcat, progress, live))
    elif kind == "balancing":
        summary.update(_run_balancing(scenario, out, duration_s, meshcat, progress, live))
    elif section.initial_attitude_grid_rpy_rad:
        summary.update(_run_grid(section, out, duration_s, meshcat, progress, log))
    else:
        result = simulate_multirotor(scenario=section, duration_s=duration_s, meshcat=meshcat,
                                     progress=progress, realtime_rate=1.0 if live else 0.0)
        vehicle = result.built.vehicle
        save_log(out / "log.npz", result.logs)
        plot_fig4(result.logs, section, vehicle, out / "fig4.png", title=scenario.name)
        summary["results"] = multirotor_metrics(result.logs, section, vehicle)
        summary.update(_status(result))
    save_replay(out / "replay.html", meshcat)
    summary["wall_time_s"] = time.perf_counter() - start
    save_summary(out / "summary.json", summary)
    return summary


def _status(result):
    return {"status": "failed" if result.failure else "ok",
            "failure": None if result.failure is None else {
                "time_s": result.failure.time, "cause": result.failure.cause},
            "simulated_s": result.sim_time_s, "realtime_factor": result.realtime_factor}


def _run_flying_humanoid(section, out, duration_s, meshcat, progress, live):
    from drake_flight.analysis.flying_humanoid_report import (
        flying_humanoid_metrics, plot_flying_humanoid)
    from drake_flight.scenarios.flying_humanoid import simulate_flying_humanoid

    result = simulate_flying_humanoid(scenario=section, duration_s=duration_s,
                                      meshcat=meshcat, progress=progress,
                                      realtime_rate=1.0 if live else 0.0)
    built = result.built
    save_log(out / "log.npz", result.logs)
    R_d = built.orientation_reference
    plot_flying_humanoid(result.logs, built.robot, built.model.mass, R_d, out,
                         orientation=section.controller.integral_form != "18")
    return {"results": flying_humanoid_metrics(result.logs, section, built.robot,
                                               built.model.mass, R_d), **_status(result)}


def _run_balancing(scenario, out, duration_s, meshcat, progress, live):
    from drake_flight.analysis.balancing_report import (
        balancing_metrics, plot_balancing, stability_report)
    from drake_flight.scenarios.balancing import simulate_balancing

    section = scenario.balancing
    result = simulate_balancing(scenario=section, duration_s=duration_s, meshcat=meshcat,
                                progress=progress, realtime_rate=1.0 if live else 0.0)
    save_log(out / "log.npz", result.logs)
    report = stability_report(section)
    plot_balancing(result.logs, report, out, f"{scenario.name} ({section.variant} law)")
    return {"results": balancing_metrics(result.logs), "stability": report, **_status(result)}


def grid_label(rpy):
    return f"({np.rad2deg(rpy[0]):+.0f}, {np.rad2deg(rpy[1]):+.0f})"


def _run_grid(section, out, duration_s, meshcat, progress, log):
    """One run per initial attitude (Fig. 5); per-run folders under ``runs/``."""
    runs, results = [], []
    for i, rpy in enumerate(section.initial_attitude_grid_rpy_rad):
        label = grid_label(rpy)
        result = simulate_multirotor(scenario=section, duration_s=duration_s,
                                     initial_rpy_rad=rpy,
                                     meshcat=meshcat if i == 0 else None, progress=False)
        run_dir = out / "runs" / f"run_{i:02d}"
        run_dir.mkdir(parents=True, exist_ok=True)
        save_log(run_dir / "log.npz", result.logs)
        metrics = multirotor_metrics(result.logs, section, result.built.vehicle)
        entry = {"initial_rpy_rad": rpy, "label": label, **metrics, **_status(result)}
        save_summary(run_dir / "summary.json", entry)
        results.append(entry)
        runs.append((label, result.logs))
        if progress:
            log(f"  grid run {i + 1}/{len(section.initial_attitude_grid_rpy_rad)} "
                f"{label}: {entry['status']}, position settles in "
                f"{metrics['phases'][0]['position_settling_time_s']:.2f} s")
    n = min(len(logs["time"]) for _, logs in runs)
    stacked = {k: np.stack([logs[k][:n] for _, logs in runs]) for k in runs[0][1] if k != "time"}
    stacked["time"] = runs[0][1]["time"][:n]
    save_log(out / "log.npz", stacked)
    plot_fig5(runs, section, result.built.vehicle, out / "fig5.png")
    settle = [r["phases"][0]["position_settling_time_s"] for r in results]
    return {"results": {"runs": results, "max_position_settling_time_s": float(np.max(settle)),
                        "all_ok": all(r["status"] == "ok" for r in results)},
            "status": "ok" if all(r["status"] == "ok" for r in results) else "failed"}
