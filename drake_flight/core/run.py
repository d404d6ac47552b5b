"""``run``: simulate a scenario and write its folder (logs, summary, figures, replay);
``report_run``: a finished run's figures and replay, later, from its folder.

A run folder holds ``log.npz``, ``summary.json`` (resolved configuration, scalar results,
failure if any, timing), the paper's figures as PNG and ``replay.html`` (Drake Meshcat's
self-contained recording); ``outputs`` selects the log, the figures and the replay
(``summary.json`` is always written). A failed run still writes everything it logged.
The paper's entry in the registry supplies the simulation and the report.
"""

import contextlib
import inspect
import json
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from drake_flight.core.background import InBackgroundLater, in_background, second_core
from drake_flight.core.config import scenario_tree
from drake_flight.core.errors import ConfigError, SimulationFailure
from drake_flight.core.interactive import (
    LivePanel,
    MeshcatControls,
    SessionButtons,
    recorded_operator,
)
from drake_flight.core.logs import load_log, save_log, save_replay, save_summary
from drake_flight.core.registry import Paper, get_paper
from drake_flight.core.scenario import Scenario, first_violation
from drake_flight.core.simulation import SimulationResult

#: What a run can write besides ``summary.json`` (``run``'s ``outputs``).
OUTPUTS = ("figures", "replay", "log")


def check_outputs(outputs: Any, field: str = "--outputs") -> tuple[str, ...]:
    """``outputs`` as a tuple of ``OUTPUTS`` entries (``ConfigError`` for anything else)."""
    outputs = tuple(outputs)
    unknown = [o for o in outputs if o not in OUTPUTS]
    if unknown:
        raise ConfigError(field, f"a subset of {', '.join(OUTPUTS)}", ",".join(unknown))
    return outputs


def new_meshcat(host: str = "localhost", port: int | None = None, quiet: bool = True) -> Any:
    """A Meshcat server bound to ``host`` (default ``localhost``: nobody else on the network
    can watch or steer the run; ``0.0.0.0`` or ``*`` serve every interface) on ``port``
    (None: the first free one from 7000). ``quiet``: without Drake's "listening at" line
    (a private Meshcat that only records the replay)."""
    import logging

    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.host, params.port = host, port
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    if quiet:
        drake_log.setLevel(logging.WARNING)
    try:
        return Meshcat(params)
    finally:
        drake_log.setLevel(level)


def run_status(
    result: SimulationResult, tracking: Callable | None = None, scenario: Scenario | None = None
) -> dict:
    """Summary entries of a ``SimulationResult``: status (``core.errors``), failure (time,
    cause), simulated time, RTF. ``tracking(result, scenario)`` (a ``Paper.tracking``)
    gives the signals checked against ``scenario.run.limits`` (``tracking_lost``)."""
    failure = result.failure
    if failure is None and result.stopped_at_s is not None:
        failure = SimulationFailure(
            result.stopped_at_s, "stopped and saved by the operator", status="interrupted"
        )
    if (
        tracking is not None
        and scenario is not None
        and (failure is None or failure.status == "interrupted")
    ):
        violation = first_violation(
            result.logs["time"], tracking(result, scenario), scenario.run.limits
        )
        if violation is not None:
            failure = SimulationFailure(*violation, status="tracking_lost")
    return {
        "status": "ok" if failure is None else failure.status,
        "failure": None if failure is None else {"time_s": failure.time, "cause": failure.cause},
        "simulated_s": result.sim_time_s,
        "realtime_factor": result.realtime_factor,
    }


def write_single_run(
    simulate: Callable,
    report: Callable,
    scenario: Scenario,
    out: Path,
    *,
    duration_s: float | None,
    meshcat: Any,
    progress: bool,
    realtime_rate: float = 0.0,
    tracking: Callable | None = None,
    outputs: tuple[str, ...] = OUTPUTS,
    analyses: Callable | None = None,
    background: bool = True,
    finish: Callable[[], None] | None = None,
    **interactive: Any,
) -> dict:
    """The generic run: ``simulate`` (a ``Paper.simulate``), save ``log.npz``, ``report``
    (a ``Paper.report``: figures and scalar results) and the status (``tracking``: a
    ``Paper.tracking``, checked against ``scenario.run.limits``); ``outputs`` as ``run``'s.
    When ``background`` and a second core allow (``core.background``), ``analyses`` (a
    ``Paper.analyses``) runs beside the simulation in a forked process (one that names
    ``on_result`` hands its result over before it draws its own figures), and the figures
    are drawn by a process forked once the diagram is built (it imports matplotlib while
    the simulation runs), while this one saves the log and calls ``finish`` (the replay);
    otherwise ``report`` does both here. ``interactive``: ``operator``,
    ``session_buttons``, ``live_panel`` of an interactive run."""
    figures = "figures" in outputs
    beside = background and second_core()
    pending = None
    if analyses and beside:
        early = "on_result" if takes(analyses, "on_result") else None
        pending = in_background(analyses, scenario, out, figures, early=early)
    drawers: list[InBackgroundLater] = []

    def draw_beside(built: Any) -> None:  # the figures (and results) of the logs sent
        drawers.append(
            InBackgroundLater(
                lambda logs, extra: report(
                    SimpleNamespace(logs=logs, built=built), scenario, out, figures=True, **extra
                ),
                warm_up=lambda: __import__("matplotlib.pyplot"),
            )
        )

    try:
        result = simulate(
            scenario=scenario,
            duration_s=duration_s,
            meshcat=meshcat,
            progress=progress,
            realtime_rate=realtime_rate,
            **(
                {"on_built": draw_beside}
                if figures and beside and takes(simulate, "on_built")
                else {}
            ),
            **interactive,
        )
        extra = {} if pending is None else {"analysed": pending()}
    except BaseException:  # collect the children (no process left behind), then raise
        for drawer in drawers:
            drawer.cancel()
        if pending is not None:
            with contextlib.suppress(Exception):
                pending.join()
        raise
    if drawers:
        drawers[0].send(result.logs, extra)
    try:
        if "log" in outputs:
            save_log(Path(out) / "log.npz", result.logs)
        if finish is not None:
            finish()
    finally:  # the children are collected, whatever happened here
        try:
            drawn = [drawer.wait() for drawer in drawers]
        finally:
            if pending is not None:
                pending.join()  # the analyses' own figures
    results = drawn[0] if drawn else report(result, scenario, out, figures=figures, **extra)
    return {"results": results, **run_status(result, tracking, scenario)}


def takes(fn: Callable, name: str) -> bool:
    """Whether a paper's hook (``simulate``, ``write_run``) names the keyword ``name``
    (optional keywords of the registry: a fourth paper's hook without them still runs)."""
    return name in inspect.signature(fn).parameters


def operator_options(
    paper: Paper,
    scenario: Scenario,
    out: Path,
    meshcat: Any,
    interactive: bool,
    recorded_controls: Path | str | None,
) -> dict:
    """The ``operator``/``session_buttons``/``live_panel`` options of ``Paper.simulate``
    for an interactive or replayed run ({} otherwise); ``ConfigError`` when the paper or
    the inputs do not allow it."""
    if not interactive and recorded_controls is None:
        return {}
    if not paper.live_panels:
        raise ConfigError(
            "--interactive", f"a paper with Meshcat controls (not {paper.key})", scenario.name
        )
    if recorded_controls is not None:
        try:
            operator = recorded_operator(load_log(recorded_controls))
        except (OSError, KeyError, ValueError) as e:
            raise ConfigError(
                "--replay-controls",
                "the log.npz of an interactive run (with operator_controls)",
                str(recorded_controls),
            ) from e
        return {"operator": operator}
    if meshcat is None:
        raise ConfigError(
            "--interactive", "--meshcat (the sliders live in the browser)", "no Meshcat"
        )
    return {
        "operator": lambda controls: MeshcatControls(meshcat, controls),
        "session_buttons": SessionButtons(meshcat),
        "live_panel": LivePanel(out / "live.png", paper.live_panels),
    }


#: What a run folder written before runs listed their files may hold.
RUN_FILES = ("log.npz", "summary.json", "scenario.yaml", "replay.html", "*.png", "runs")


def prepare_folder(out: Path) -> None:
    """Make ``out`` ready for a run: a new or empty folder, or a previous run's folder
    (it has ``summary.json``), whose files -- those its summary lists -- are removed first,
    so no other run's files stay beside the new ones (anything else in it is kept). A
    non-empty folder that is not a run's is refused."""
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", "a folder (new, empty, or a previous run's)", str(out))
    if not out.exists() or not any(out.iterdir()):
        return
    summary_path = out / "summary.json"
    if not summary_path.is_file():
        raise ConfigError(
            "--out",
            "a new or empty folder, or a previous run's folder (this one holds other files)",
            str(out),
        )
    try:
        files = json.loads(summary_path.read_text()).get("files")
    except (OSError, ValueError):
        files = None
    paths = (
        [out / name for name in files]
        if files
        else [p for pattern in RUN_FILES for p in out.glob(pattern)]
    )
    for path in paths + [summary_path]:
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()


def run(
    *,
    scenario: Scenario,
    out_dir: Path | str,
    duration_s: float | None = None,
    meshcat: Any = None,
    progress: bool = True,
    log: Callable[..., None] = print,
    interactive: bool = False,
    realtime_rate: float = 1.0,
    recorded_controls: Path | str | None = None,
    outputs: Any = OUTPUTS,
    background: bool = True,
) -> dict:
    """Simulate a ``Scenario`` and write its run folder; returns the summary dict.

    ``meshcat``: a Meshcat to draw into live at ``realtime_rate`` (its URL is the
    caller's to print); by default a private one records the replay. ``duration_s``
    replaces ``scenario.run.duration_s``. ``interactive`` (needs ``meshcat``): the
    paper's sliders and buttons steer the run through the diagram's input ports, with
    pause/resume and stop-and-save buttons and ``live.png`` redrawn every second; the log
    keeps the controls as ``operator_controls``. ``recorded_controls``: a ``log.npz`` of
    an interactive run whose controls are replayed (no Meshcat needed). A previous run
    in ``out_dir`` is replaced (``prepare_folder``). ``outputs``: which of ``OUTPUTS``
    to write (all by default; a sweep's lean points write none); ``report_run`` writes
    the figures and replay of a run that kept its log. ``background``: the paper's
    model-only analyses (``Paper.analyses``) and the figures may be computed in forked
    processes beside the simulation on a second core (``write_single_run``; a sweep,
    whose runs already share the cores, turns it off).
    """
    out = Path(out_dir)
    outputs = check_outputs(outputs, "outputs")
    paper = get_paper(scenario.paper)
    extra = operator_options(paper, scenario, out, meshcat, interactive, recorded_controls)
    try:
        prepare_folder(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / ".drake_flight_write_test").touch()
        (out / ".drake_flight_write_test").unlink()
    except OSError as e:
        raise ConfigError(
            "--out", f"a folder that can be created and written ({e.strerror})", str(out)
        ) from e
    others = {p.name for p in out.iterdir()}  # not this run's: kept, not listed
    live = meshcat is not None
    if not live and "replay" in outputs:
        meshcat = new_meshcat()
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "description": scenario.description,
        "paper": paper.key,
        "configuration": scenario_tree(scenario),
    }
    save_scenario(out / "scenario.yaml", summary["configuration"])
    start = time.perf_counter()
    rate = realtime_rate if live else 0.0
    # the replay is saved by the paper's writer (``finish``), while the figures are drawn
    save_the_replay = (
        (lambda: save_replay(out / "replay.html", meshcat)) if "replay" in outputs else None
    )
    if paper.write_run is not None:
        optional = {"background": background, "finish": save_the_replay}
        entries = paper.write_run(
            scenario,
            out,
            duration_s=duration_s,
            meshcat=meshcat,
            progress=progress,
            log=log,
            realtime_rate=rate,
            outputs=outputs,
            **{name: value for name, value in optional.items() if takes(paper.write_run, name)},
            **extra,
        )
        if save_the_replay is not None and not takes(paper.write_run, "finish"):
            save_the_replay()  # a writer that does not save it
    else:
        entries = write_single_run(
            paper.simulate,
            paper.report,
            scenario,
            out,
            duration_s=duration_s,
            meshcat=meshcat,
            progress=progress,
            realtime_rate=rate,
            tracking=paper.tracking,
            outputs=outputs,
            analyses=paper.analyses,
            background=background,
            finish=save_the_replay,
            **extra,
        )
    summary.update(entries)
    summary["outputs"] = list(outputs)
    summary["wall_time_s"] = time.perf_counter() - start
    summary["files"] = sorted({p.name for p in out.iterdir()} - others) + ["summary.json"]
    save_summary(out / "summary.json", summary)
    return summary


def save_scenario(path: Path, tree: dict) -> None:
    """``scenario.yaml``: the resolved configuration a run ran (loadable as a scenario:
    ``drake-flight run RUN_DIR/scenario.yaml`` runs it again)."""
    import yaml

    path.write_text(
        "# the resolved configuration of this run (drake-flight run this file runs it again)\n"
        + yaml.safe_dump(tree, sort_keys=False)
    )


def report_run(run_dir: Path | str, outputs: Any = ("figures", "replay")) -> list[str]:
    """Write a finished run's figures and replay (``outputs``: a subset of ``figures``,
    ``replay``) from its folder's ``scenario.yaml`` (the resolved configuration),
    ``summary.json`` and ``log.npz``: the diagram is built again and the logged plant
    states are drawn, frame by frame, into a fresh Meshcat recording. Returns the files
    written (listed in ``summary.json`` as well). A folder without them raises
    ``ConfigError``."""
    out = Path(run_dir)
    outputs = check_outputs(outputs, "outputs")
    if "log" in outputs:
        raise ConfigError("outputs", "figures and/or replay (the log is the run's)", "log")
    scenario, summary, logs, paper = load_run(out)
    before = {p.name for p in out.iterdir()}
    meshcat = new_meshcat() if "replay" in outputs else None
    built = paper.build(scenario, meshcat=meshcat)
    if "figures" in outputs:
        paper.report(SimpleNamespace(logs=logs, built=built), scenario, out, figures=True)
    if meshcat is not None:
        record_logged_states(built, logs, meshcat, scenario.run.visualization.publish_period)
        save_replay(out / "replay.html", meshcat)
    written = sorted(p.name for p in out.iterdir() if p.name not in before) or [
        p.name for p in out.iterdir() if p.suffix in (".png", ".html")
    ]
    summary["files"] = sorted(set(summary.get("files", [])) | set(written))
    summary["outputs"] = sorted(set(summary.get("outputs", [])) | set(outputs))
    save_summary(out / "summary.json", summary)
    return written


def load_run(run_dir: Path | str) -> tuple[Scenario, dict, dict, Paper]:
    """(scenario, summary, logs, paper) of a finished single run's folder, from its
    ``scenario.yaml`` (the resolved configuration), ``summary.json`` and ``log.npz``;
    ``ConfigError`` for a folder without them or holding a grid of runs."""
    from drake_flight.core.config import load_scenario

    out = Path(run_dir)
    if not all((out / name).is_file() for name in ("scenario.yaml", "summary.json", "log.npz")):
        raise ConfigError(
            "RUN_DIR",
            "a run folder with its scenario.yaml, summary.json and log.npz",
            str(run_dir),
        )
    summary = json.loads((out / "summary.json").read_text())
    scenario = load_scenario(out / "scenario.yaml")
    paper = get_paper(scenario.paper)
    if paper.write_run is not None and "runs" in (summary.get("results") or {}):
        raise ConfigError(
            "RUN_DIR",
            f"a single run's folder (this one holds a grid: use {out / 'runs'}/<run>)",
            str(out),
        )
    return scenario, summary, load_log(out / "log.npz"), paper


def record_logged_states(built: Any, logs: dict, meshcat: Any, frame_period_s: float) -> None:
    """Draw the logged ``plant_state`` samples into ``meshcat``'s recording, one frame per
    ``frame_period_s`` (the replay a run records, rebuilt from its log)."""
    import numpy as np

    diagram, plant = built.diagram, built.plant
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    meshcat.StartRecording(1.0 / frame_period_s, False)
    times, states = logs["time"], logs["plant_state"]
    next_frame = 0.0
    for t, x in zip(times, states):
        if t + 1e-9 < next_frame:
            continue
        context.SetTime(float(t))
        plant.SetPositionsAndVelocities(plant_context, np.asarray(x))
        diagram.ForcedPublish(context)
        next_frame += frame_period_s
    meshcat.StopRecording()
    meshcat.PublishRecording()
