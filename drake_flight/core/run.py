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
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from drake_flight.core.background import (
    IDLE_NICENESS,
    InBackgroundLater,
    in_background,
    second_core,
)
from drake_flight.core.config import scenario_tree
from drake_flight.core.errors import ConfigError, OutputError, SimulationFailure, interruption
from drake_flight.core.folders import OwnedFolder, listed_names, write_file
from drake_flight.core.interactive import (
    LivePanel,
    MeshcatControls,
    SessionButtons,
    recorded_operator,
)
from drake_flight.core.logs import load_log, load_summary, save_log, save_replay, save_summary
from drake_flight.core.registry import Paper, get_paper
from drake_flight.core.scenario import Scenario, first_violation
from drake_flight.core.simulation import SimulationResult, stopping_on_signals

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
    except RuntimeError as e:  # the port is taken, or the host cannot be bound
        raise ConfigError(
            "--meshcat-port" if port else "--meshcat-host",
            "a free port on an address of this machine",
            f"{host}:{port or 'from 7000'}: {' '.join(str(e).split())[:80]}",
        ) from e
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
    ``Paper.analyses``) runs beside the simulation in a process forked once the diagram is
    built (its kernels compiled; one that names ``on_result`` hands its result over
    before it draws its own figures), and the figures are drawn by another (it imports
    matplotlib while the simulation runs), while this one saves the log and calls
    ``finish`` (the replay);
    otherwise ``report`` does both here. ``interactive``: ``operator``,
    ``session_buttons``, ``live_panel`` of an interactive run."""
    figures = "figures" in outputs
    beside = background and second_core()
    pending = None
    built_hook = beside and takes(simulate, "on_built")

    def start_analyses(fn: Callable) -> None:
        nonlocal pending
        early = "on_result" if takes(fn, "on_result") else None
        pending = in_background(fn, scenario, out, figures, early=early)

    if analyses and beside and not built_hook:
        start_analyses(analyses)
    drawers: list[InBackgroundLater] = []

    def on_built(built: Any) -> None:
        # the analyses start once the diagram is built: its kernels are then compiled (a
        # first run compiles them once, not once here and once in the child)
        if analyses:
            start_analyses(analyses)
        if figures:  # the figures (and results) of the logs sent
            drawers.append(
                InBackgroundLater(
                    lambda logs, extra: report(
                        SimpleNamespace(logs=logs, built=built),
                        scenario,
                        out,
                        figures=True,
                        **extra,
                    ),
                    warm_up=lambda: __import__("matplotlib.pyplot"),
                    niceness=IDLE_NICENESS,  # the simulation and the analyses first
                )
            )

    try:
        result = simulate(
            scenario=scenario,
            duration_s=duration_s,
            meshcat=meshcat,
            progress=progress,
            realtime_rate=realtime_rate,
            **({"on_built": on_built} if built_hook and (figures or analyses) else {}),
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


def check_run_arguments(
    scenario: Any, out_dir: Any, duration_s: Any, realtime_rate: Any, outputs: Any, **flags: Any
) -> tuple[Path, tuple[str, ...]]:
    """``run``'s arguments checked as the command line checks its options (``ConfigError``
    naming the argument): returns (the folder, the outputs)."""
    import math

    if not isinstance(scenario, Scenario):
        raise ConfigError(
            "scenario",
            "a Scenario (drake_flight.core.config.load_scenario(name) loads one)",
            type(scenario).__name__,
        )
    if not isinstance(out_dir, (str, Path)) or not str(out_dir):
        raise ConfigError("out_dir", "a folder path (str or pathlib.Path)", out_dir)
    for name, value in (("duration_s", duration_s), ("realtime_rate", realtime_rate)):
        if value is None and name == "duration_s":
            continue
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or not value > 0
        ):
            raise ConfigError(
                name,
                "a positive, finite number" + (" of seconds" if name == "duration_s" else ""),
                value,
            )
    if isinstance(outputs, str):
        raise ConfigError(
            "outputs", f"a list of names from {', '.join(OUTPUTS)} (not one string)", outputs
        )
    for name, value in flags.items():
        if not isinstance(value, bool):
            raise ConfigError(name, "True or False", value)
    return Path(out_dir), check_outputs(outputs, "outputs")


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
    an interactive run whose controls are replayed (no Meshcat needed). ``outputs``: which
    of ``OUTPUTS`` to write (all by default; a sweep's lean points write none);
    ``report_run`` writes the figures and replay of a run that kept its log.
    ``background``: the paper's model-only analyses (``Paper.analyses``) and the figures
    may be computed in forked processes beside the simulation on a second core
    (``write_single_run``; a sweep, whose runs already share the cores, turns it off).

    ``out_dir`` is claimed as ``core.folders`` says: new, empty, or a folder drake-flight
    wrote (whose previous run's files are removed first; anything else in it is kept); a
    folder holding other files, or one another run is writing, is refused. Every argument
    and the scenario are checked first (``ConfigError``, nothing touched). SIGTERM and
    SIGHUP end the run as Ctrl-C does (status ``interrupted``, what was logged kept); a
    stop while the files are written leaves a summary of what is there; a file that cannot
    be written (a full disk) raises ``core.errors.OutputError`` after a summary is tried.
    """
    out, outputs = check_run_arguments(
        scenario,
        out_dir,
        duration_s,
        realtime_rate,
        outputs,
        progress=progress,
        interactive=interactive,
        background=background,
    )
    scenario.resolve()  # a scenario changed in code is checked before anything is touched
    paper = get_paper(scenario.paper)
    extra = operator_options(paper, scenario, out, meshcat, interactive, recorded_controls)
    with OwnedFolder(out, "run") as folder, stopping_on_signals():
        folder.clear()
        return _write_run(
            paper,
            scenario,
            out,
            extra,
            duration_s,
            meshcat,
            progress,
            log,
            realtime_rate,
            outputs,
            background,
        )


def _write_run(
    paper: Paper,
    scenario: Scenario,
    out: Path,
    extra: dict,
    duration_s: float | None,
    meshcat: Any,
    progress: bool,
    log: Callable[..., None],
    realtime_rate: float,
    outputs: tuple[str, ...],
    background: bool,
) -> dict:
    """``run``'s work in its claimed folder: the simulation, the files, the summary."""
    live = meshcat is not None
    if not live and "replay" in outputs:
        meshcat = new_meshcat()
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "description": scenario.description,
        "paper": paper.key,
        "configuration": scenario_tree(scenario),
    }
    start = time.perf_counter()

    def finish(entries: dict) -> dict:
        summary.update(entries)
        summary["outputs"] = list(outputs)
        summary["wall_time_s"] = time.perf_counter() - start
        summary["files"] = written_files(out)
        save_summary(out / "summary.json", summary)
        return summary

    try:
        save_scenario(out / "scenario.yaml", summary["configuration"])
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
                **{k: v for k, v in optional.items() if takes(paper.write_run, k)},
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
    except KeyboardInterrupt as e:  # outside the simulation loop: building, writing files
        return finish(
            stopped_entries(
                f"interrupted ({interruption(e)}) before its files "
                "were all written (files lists those complete)"
            )
        )
    except OutputError as e:
        with contextlib.suppress(OutputError):
            finish(stopped_entries(str(e), status="failed"))
        raise
    return finish(entries)


def stopped_entries(cause: str, status: str = "interrupted") -> dict:
    """The summary entries of a run stopped outside its simulation loop."""
    return {"status": status, "failure": {"time_s": None, "cause": cause}}


def written_files(folder: Path) -> list[str]:
    """The files of ``folder`` the project wrote (its marker's list, those present), and
    ``summary.json``."""
    names = {n for n in listed_names(folder) if (folder / n).exists()}
    return sorted(names - {"summary.json"}) + ["summary.json"]


def save_scenario(path: Path, tree: dict) -> None:
    """``scenario.yaml``: the resolved configuration a run ran (loadable as a scenario:
    ``drake-flight run RUN_DIR/scenario.yaml`` runs it again)."""
    import yaml

    write_file(
        path,
        "# the resolved configuration of this run (drake-flight run this file runs it again)\n"
        + yaml.safe_dump(tree, sort_keys=False),
    )


def report_run(run_dir: Path | str, outputs: Any = ("figures", "replay")) -> list[str]:
    """Write a finished run's figures and replay (``outputs``: a subset of ``figures``,
    ``replay``) from its folder's ``scenario.yaml`` (the resolved configuration),
    ``summary.json`` and ``log.npz``: the diagram is built again and the logged plant
    states are drawn, frame by frame, into a fresh Meshcat recording. Returns the files
    written (listed in ``summary.json`` as well). The folder is locked meanwhile (a run
    writing it is refused). A folder without them, or with a damaged one, raises
    ``ConfigError`` naming the file and what is wrong."""
    out = Path(run_dir)
    outputs = check_outputs(outputs, "outputs")
    if "log" in outputs:
        raise ConfigError("outputs", "figures and/or replay (the log is the run's)", "log")
    if not out.is_dir():
        raise ConfigError("RUN_DIR", "a run's folder", str(run_dir))
    with OwnedFolder(out, "run", "RUN_DIR"), stopping_on_signals():
        scenario, summary, logs, paper = load_run(out)
        meshcat = new_meshcat() if "replay" in outputs else None
        built = paper.build(scenario, meshcat=meshcat)
        recorded = len(listed_names(out))  # the names written from here on are ours
        if "figures" in outputs:
            with damaged_log(out, paper):
                paper.report(SimpleNamespace(logs=logs, built=built), scenario, out, figures=True)
        if meshcat is not None:
            with damaged_log(out, paper):
                record_logged_states(
                    built, logs, meshcat, scenario.run.visualization.publish_period
                )
            save_replay(out / "replay.html", meshcat)
        written = list(dict.fromkeys(listed_names(out)[recorded:]))
        summary["files"] = written_files(out)
        summary["outputs"] = sorted(set(summary.get("outputs", [])) | set(outputs))
        save_summary(out / "summary.json", summary)
    return written


@contextlib.contextmanager
def damaged_log(out: Path, paper: Paper) -> Any:
    """Within: a log whose signals are missing or of the wrong shape for ``paper``'s
    figures raises ``ConfigError`` naming ``log.npz``, not a traceback."""
    try:
        yield
    except (KeyError, IndexError, ValueError) as e:
        raise ConfigError(
            str(out / "log.npz"),
            f"the signals a {paper.key} run logs",
            f"{type(e).__name__}: {' '.join(str(e).split())[:80]}",
        ) from e


def load_run(run_dir: Path | str) -> tuple[Scenario, dict, dict, Paper]:
    """(scenario, summary, logs, paper) of a finished single run's folder, from its
    ``scenario.yaml`` (the resolved configuration), ``summary.json`` and ``log.npz``;
    ``ConfigError`` naming the file for a folder without them, a damaged one (not JSON,
    not an npz archive, truncated, short signals), a summary of another paper than its
    scenario, or a folder holding a grid of runs. A run that ended before it wrote its
    summary (killed) is loaded with ``status`` ``incomplete``."""
    from drake_flight.core.config import load_scenario

    out = Path(run_dir)
    if not out.is_dir():
        raise ConfigError("RUN_DIR", "a run's folder", str(run_dir))
    missing = [n for n in ("scenario.yaml", "log.npz") if not (out / n).is_file()]
    if missing:
        raise ConfigError(
            "RUN_DIR",
            "a run folder with its scenario.yaml and log.npz (a run stopped before its "
            "log was written has none: run it again)",
            f"{out}: no {' and no '.join(missing)}",
        )
    try:
        scenario = load_scenario(out / "scenario.yaml")
    except ConfigError as e:
        raise ConfigError(str(out / "scenario.yaml"), "a run's resolved scenario", str(e)) from e
    if (out / "summary.json").exists():
        try:
            summary = load_summary(out / "summary.json")
        except ValueError as e:
            raise ConfigError(str(out / "summary.json"), "a run's summary", str(e)) from e
    else:
        summary = {
            "scenario": scenario.name,
            "paper": scenario.paper,
            "status": "incomplete",
            "failure": {"time_s": None, "cause": "the run ended before it wrote its summary"},
        }
    if summary.get("paper", scenario.paper) != scenario.paper:
        raise ConfigError(
            str(out / "summary.json"),
            f"the summary of a {scenario.paper} run (as its scenario.yaml)",
            summary.get("paper"),
        )
    paper = get_paper(scenario.paper)
    if paper.write_run is not None and "runs" in (summary.get("results") or {}):
        raise ConfigError(
            "RUN_DIR",
            f"a single run's folder (this one holds a grid: use {out / 'runs'}/<run>)",
            str(out),
        )
    try:
        logs = load_log(out / "log.npz")
    except ValueError as e:
        raise ConfigError(str(out / "log.npz"), "a run's log", str(e)) from e
    return scenario, summary, logs, paper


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
