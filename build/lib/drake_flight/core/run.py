"""``run``: simulate a scenario and write its folder (logs, summary, figures, replay).

A run folder holds ``log.npz``, ``summary.json`` (resolved configuration, scalar results,
failure if any, timing), the paper's figures as PNG and ``replay.html`` (Drake Meshcat's
self-contained recording). A failed run still writes everything it logged. The paper's
entry in the registry supplies the simulation and the report.
"""

import time
from pathlib import Path

from drake_flight.core.config import scenario_tree
from drake_flight.core.logs import save_log, save_replay, save_summary
from drake_flight.core.registry import get_paper


def new_meshcat():
    """A private Meshcat (for a replay recorded without a browser)."""
    from pydrake.geometry import Meshcat

    return Meshcat()


def run_status(result):
    """Summary entries of a ``SimulationResult``: status, failure, simulated time, RTF."""
    return {"status": "failed" if result.failure else "ok",
            "failure": None if result.failure is None else {
                "time_s": result.failure.time, "cause": result.failure.cause},
            "simulated_s": result.sim_time_s, "realtime_factor": result.realtime_factor}


def write_single_run(simulate, report, scenario, out, *, duration_s, meshcat, progress,
                     live):
    """The generic run: ``simulate`` (a ``Paper.simulate``), save ``log.npz``, ``report``
    (a ``Paper.report``: figures and scalar results) and the status."""
    result = simulate(scenario=scenario, duration_s=duration_s, meshcat=meshcat,
                      progress=progress, realtime_rate=1.0 if live else 0.0)
    save_log(Path(out) / "log.npz", result.logs)
    results = report(result, scenario, out)
    return {"results": results, **run_status(result)}


def run(*, scenario, out_dir, duration_s=None, meshcat=None, progress=True, log=print):
    """Simulate a ``Scenario`` and write its run folder; returns the summary dict.

    ``meshcat``: a Meshcat to draw into live at real time (its URL is the caller's to
    print); by default a private one records the replay. ``duration_s`` replaces
    ``scenario.run.duration_s``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paper = get_paper(scenario.paper)
    live = meshcat is not None
    meshcat = meshcat if live else new_meshcat()
    summary = {"scenario": scenario.name, "description": scenario.description,
               "paper": paper.key, "configuration": scenario_tree(scenario)}
    start = time.perf_counter()
    if paper.write_run is not None:
        entries = paper.write_run(scenario, out, duration_s=duration_s, meshcat=meshcat,
                                  progress=progress, log=log, live=live)
    else:
        entries = write_single_run(paper.simulate, paper.report, scenario, out,
                                   duration_s=duration_s, meshcat=meshcat, progress=progress,
                                   live=live)
    summary.update(entries)
    save_replay(out / "replay.html", meshcat)
    summary["wall_time_s"] = time.perf_counter() - start
    save_summary(out / "summary.json", summary)
    return summary
