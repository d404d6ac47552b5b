"""Running a built diagram: seeding, progress, failure capture, log extraction.

Shared by every scenario kind: a failure during a run (controller singularity, QP
failure, divergence) stops it with a ``SimulationFailure`` naming the time and cause,
and the logs recorded so far are kept.
"""

import contextlib
import re
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Context, Diagram

from drake_flight.core.errors import ConfigError, Interrupted, SimulationFailure, interruption
from drake_flight.core.scenario import Scenario, first_violation


@dataclass
class SimulationResult:
    """Logs (``time`` (N,) and one (N, k) array per signal), timing and failure."""

    logs: dict = field(default_factory=dict)
    failure: SimulationFailure | None = None
    stopped_at_s: float | None = None  # set when the operator stopped an interactive run
    wall_time_s: float = 0.0
    sim_time_s: float = 0.0
    built: Any = None  # the built diagram's handles (``simulate_scenario``)
    scenario: Any = None  # the Scenario simulated (``simulate_scenario``)

    @property
    def signals(self) -> dict:
        """{name: ``core.export.Signal``}: each logged signal with its component names
        and units (``.columns``, ``.units``, ``.to_dataframe()`` with pandas)."""
        from drake_flight.core.export import result_signals

        if self.built is None or self.scenario is None:
            raise ValueError("signals need the result of a paper's simulate (its diagram)")
        return result_signals(self, self.scenario)

    @property
    def realtime_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def _hold_or_stop(buttons, simulator, poll_s=0.05):
    """Wait while the session is paused; True once "Stop and save" was clicked."""
    if buttons.paused():
        while buttons.paused() and not buttons.stopped():
            time.sleep(poll_s)
        simulator.ResetStatistics()  # real-time pacing restarts from here
    return buttons.stopped()


def extract_logs(loggers: dict, root_context: Context) -> dict:
    """{'time': (N,), name: (N, k)} from ``VectorLogSink``s sharing one publish period."""
    logs = {}
    times: Any = None
    for name, sink in loggers.items():
        log = sink.FindLog(root_context)
        if times is None or len(log.sample_times()) < len(times):
            times = log.sample_times().copy()
        logs[name] = log.data().T.copy()
    n = len(times)
    logs = {k: v[:n] for k, v in logs.items()}
    logs["time"] = times
    return logs


class PlainProgress:
    """Progress as plain lines on stderr, one per tenth of the run (for a log file or a
    pipe, where a bar's carriage returns would pile up); tqdm's ``update``/``close``."""

    def __init__(self, total: float) -> None:
        self.total, self.n, self.next = total, 0.0, 0.1 * total

    def update(self, step: float) -> None:
        import sys

        self.n += step
        while self.n >= self.next - 1e-9 and self.next <= self.total + 1e-9:
            print(f"  {self.n:.1f} / {self.total:.1f} simulated s", file=sys.stderr, flush=True)
            self.next += 0.1 * self.total

    def close(self) -> None:
        pass


def progress_bar(total: float) -> Any:
    """A tqdm bar over ``total`` simulated seconds on a terminal, else ``PlainProgress``."""
    import sys

    if not sys.stderr.isatty():
        return PlainProgress(total)
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="sim s",
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
    )


#: What Drake's and numpy's messages say when a value of the loop is NaN or infinite.
NON_FINITE = re.compile(r"\bnan\b|non-?finite|not finite|\binf(inite|inity)?\b", re.IGNORECASE)


@contextlib.contextmanager
def stopping_on_signals() -> Iterator[None]:
    """Within: SIGTERM (a job scheduler, ``docker stop``) and SIGHUP (a closed terminal)
    raise ``core.errors.Interrupted``, a ``KeyboardInterrupt``, so they end a run as
    Ctrl-C does (its logs and summary kept); the previous handlers are restored after.
    Outside the main thread (where Python takes no signals) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: Any) -> None:
        raise Interrupted(signum)

    previous = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


#: Bytes of ``replay.html`` per frame and body (Meshcat's recording), and its fixed part:
#: measured on the hexarotor (0.73 kB a frame for its 2 bodies, 2.3 MB of viewer).
REPLAY_BYTES_PER_BODY_FRAME, REPLAY_BASE_BYTES = 400, 2.5e6
#: Copies of the log a run holds in memory at once (the loggers' and the extracted one).
LOG_COPIES = 2


def check_output_size(built: Any, run: Any, duration_s: float, replay: bool) -> None:
    """``ConfigError`` when ``duration_s`` of ``built``'s loggers at ``run.log_period_s``
    would hold more than ``run.max_log_mb`` in memory, or its replay (one frame per
    ``run.visualization.publish_period``) more than ``run.max_replay_mb``, naming the
    estimate (``--force`` lifts both)."""
    samples = duration_s / run.log_period_s + 1
    width = sum(sink.get_input_port().size() for sink in built.loggers.values())
    log_mb = LOG_COPIES * samples * (width + 1) * 8 / 1e6
    if log_mb > run.max_log_mb:
        raise ConfigError(
            "run.log_period_s",
            f"a log of at most run.max_log_mb = {run.max_log_mb:g} MB ({samples:.3g} samples "
            f"of {width} values are about {log_mb:.4g} MB; a longer period, or --force)",
            run.log_period_s,
        )
    if replay:
        frames = duration_s / run.visualization.publish_period + 1
        bodies = built.plant.num_bodies()
        replay_mb = (REPLAY_BASE_BYTES + frames * bodies * REPLAY_BYTES_PER_BODY_FRAME) / 1e6
        if replay_mb > run.max_replay_mb:
            raise ConfigError(
                "run.visualization.publish_period",
                f"a replay of at most run.max_replay_mb = {run.max_replay_mb:g} MB "
                f"({frames:.3g} frames of {bodies} bodies are about {replay_mb:.4g} MB; a "
                "longer period, --outputs without replay, or --force)",
                run.visualization.publish_period,
            )


def run_simulator(
    *,
    diagram: Diagram,
    loggers: dict,
    set_initial_conditions: Callable[[Context], None],
    duration_s: float,
    random_seed: int = 0,
    progress: bool = False,
    divergence_check: Callable[[Context], str | None] | None = None,
    chunk_s: float = 0.5,
    realtime_rate: float = 0.0,
    meshcat: Any = None,
    frame_period_s: float | None = None,
    simulator_config: SimulatorConfig | None = None,
    session_buttons: Any = None,
    on_progress: Callable[[Context], None] | None = None,
) -> SimulationResult:
    """Simulate ``diagram`` for ``duration_s`` s and return a ``SimulationResult``.

    ``set_initial_conditions(root_context)`` fills the initial state.
    ``divergence_check(root_context)`` returns a cause string when the run has diverged.
    ``meshcat``: the Meshcat the diagram draws into; its recording (the replay, one
    frame per ``frame_period_s``) is started here and published at the end.
    ``simulator_config``: Drake ``SimulatorConfig`` (integrator, accuracy).
    ``session_buttons``: ``core.interactive.SessionButtons`` of an interactive run:
    polled every 0.05 s of simulated time; "Pause / resume" holds the simulation, "Stop
    and save" ends it (``result.stopped_at_s``). ``on_progress(root_context)`` is called
    after every chunk (e.g. a live plot).
    """
    simulator = Simulator(diagram)
    if simulator_config is not None:
        ApplySimulatorConfig(simulator_config, simulator)
    context = simulator.get_mutable_context()
    diagram.SetRandomContext(context, RandomGenerator(int(random_seed)))
    set_initial_conditions(context)
    if realtime_rate:
        simulator.set_target_realtime_rate(realtime_rate)
    if meshcat is not None:  # a live run (real-time) also draws while it records
        meshcat.StartRecording(1.0 / (frame_period_s or 0.04), realtime_rate > 0)
    bar = None
    if progress and duration_s > 3.0:
        bar = progress_bar(duration_s)
    result = SimulationResult()
    if session_buttons is not None:
        chunk_s = min(chunk_s, 0.05)
    start = time.perf_counter()
    try:
        simulator.Initialize()
        t = 0.0
        while t < duration_s - 1e-12:
            if session_buttons is not None and _hold_or_stop(session_buttons, simulator):
                result.stopped_at_s = context.get_time()
                break
            t = min(t + chunk_s, duration_s)
            simulator.AdvanceTo(t)
            if on_progress is not None:
                on_progress(context)
            if divergence_check is not None:
                cause = divergence_check(context)
                if cause:
                    raise SimulationFailure(context.get_time(), cause, status="diverged")
            if bar is not None:
                bar.update(t - bar.n)
    except SimulationFailure as e:
        result.failure = e
    except KeyboardInterrupt as e:  # Ctrl-C, SIGTERM, SIGHUP: stop here, keep the logs
        result.failure = SimulationFailure(
            context.get_time(), f"interrupted ({interruption(e)})", status="interrupted"
        )
    except Exception as e:  # noqa: BLE001 -- Drake wraps Python errors raised in callbacks
        message = " ".join(str(e).split())
        if len(message) > 400:
            message = message[:400] + " ..."
        cause = divergence_check(context) if divergence_check is not None else None
        if cause is None and NON_FINITE.search(message):  # a NaN or inf met in the loop
            cause = "a value in the loop became non-finite"
        result.failure = (
            SimulationFailure(context.get_time(), f"{cause} ({message[:200]})", status="diverged")
            if cause
            else SimulationFailure(context.get_time(), f"{type(e).__name__}: {message}")
        )
    finally:
        result.wall_time_s = time.perf_counter() - start
        if bar is not None:
            bar.close()
    result.sim_time_s = context.get_time()
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    result.logs = extract_logs(loggers, context)
    return result


def simulate_built_robot(
    built: Any,
    *,
    duration_s: float,
    random_seed: int = 0,
    progress: bool = False,
    realtime_rate: float = 0.0,
    max_distance_m: float = 1e3,
    set_initial_conditions: Callable[[Context], None] | None = None,
    simulator_config: SimulatorConfig | None = None,
    frame_period_s: float | None = None,
    what: str = "robot",
    session_buttons: Any = None,
    on_progress: Callable[[Context], None] | None = None,
) -> SimulationResult:
    """Run a built robot's diagram (``built.plant``, ``built.model_instance``,
    ``built.initial_state``, ``built.loggers``, ``built.meshcat``); stops when the state
    is not finite or a free base is ``max_distance_m`` from the origin.

    ``set_initial_conditions(root_context)`` replaces the default (the plant at
    ``built.initial_state``); ``what`` names the body in the failure message."""

    def at_initial_state(root_context):
        built.plant.SetPositionsAndVelocities(
            built.plant.GetMyMutableContextFromRoot(root_context),
            built.model_instance,
            built.initial_state,
        )

    free_base = built.plant.HasUniqueFloatingBaseBody(built.model_instance)

    def divergence(root_context):
        x = built.plant.GetPositionsAndVelocities(
            built.plant.GetMyContextFromRoot(root_context), built.model_instance
        )
        if not np.isfinite(x).all():
            return "the plant state is not finite"
        if free_base and np.linalg.norm(x[4:7]) > max_distance_m:  # the base's position
            return f"the {what} is more than {max_distance_m:g} m from the origin"
        return None

    return run_simulator(
        diagram=built.diagram,
        loggers=built.loggers,
        set_initial_conditions=set_initial_conditions or at_initial_state,
        duration_s=duration_s,
        random_seed=random_seed,
        progress=progress,
        divergence_check=divergence,
        realtime_rate=realtime_rate,
        meshcat=built.meshcat,
        frame_period_s=frame_period_s,
        simulator_config=simulator_config,
        session_buttons=session_buttons,
        on_progress=on_progress,
    )


def tracking_monitor(
    built: Any, scenario: Scenario, signals: Callable[[dict], dict], tracking: Callable
) -> Callable[[Context], None]:
    """A check for ``run_simulator``'s ``on_progress``: raises ``SimulationFailure``
    (``tracking_lost``) at the first violation of ``scenario.run.limits`` by the paper's
    ``tracking(result, scenario)`` signals. Each check reads the logs since the previous
    one and, before it, as long as the longest finite streak limit (a streak that ends in
    a violation after the previous check started within that window)."""
    limits = scenario.run.limits
    streaks = [s for s in (limits.max_saturated_s, limits.max_at_joint_limit_s) if s < np.inf]
    lookback_s = max(streaks, default=0.0) + scenario.run.log_period_s
    checked_to = [0.0]

    def check(context):
        raw = extract_logs(built.loggers, context)
        keep = raw["time"] >= checked_to[0] - lookback_s
        logs = signals({k: v[keep] for k, v in raw.items()})
        checked_to[0] = context.get_time()
        found = tracking(SimpleNamespace(logs=logs, built=built), scenario)
        violation = first_violation(logs["time"], found, limits)
        if violation is not None:
            raise SimulationFailure(*violation, status="tracking_lost")

    return check


def simulate_scenario(
    built: Any,
    scenario: Scenario,
    signals: Callable[[dict], dict],
    *,
    duration_s: float | None = None,
    live_panel: Any = None,
    stop_on_tracking_loss: bool = True,
    on_built: Callable[[Any], None] | None = None,
    monitor_signals: Callable[[dict], dict] | None = None,
    **options: Any,
) -> SimulationResult:
    """``simulate_built_robot`` for a built ``Scenario``: ``scenario.run``'s duration
    (unless ``duration_s`` is given), seed, simulator config and replay frame period;
    ``signals(logs)`` names the logged signals; the ``SimulationResult`` keeps ``built``.
    ``live_panel(logs)``: called with the signals so far about once a second of wall time
    (``core.interactive.LivePanel``). ``stop_on_tracking_loss``: end the run at the first
    violation of ``run.limits`` (``tracking_monitor``; ``result.failure`` says when and
    why, status ``tracking_lost``); ``monitor_signals(logs)``: the signals those checks
    give the paper's ``tracking`` (default ``signals``; a paper whose ``signals`` compute
    more than its ``tracking`` reads passes that subset, since the checks run inside the
    simulation loop). ``on_built(built)``: called before the simulator
    starts (a run forks its figure drawer there). ``options``: those of ``simulate_built_robot``
    (progress, realtime_rate, initial conditions, session buttons, ...)."""
    run = scenario.run
    checks = []
    if live_panel is not None:
        checks.append(
            lambda context: live_panel.maybe_draw(
                lambda: signals(extract_logs(built.loggers, context))
            )
        )
    if stop_on_tracking_loss:
        from drake_flight.core.registry import get_paper  # the papers import this module

        tracking = get_paper(scenario.paper).tracking
        if tracking is not None:
            checks.append(tracking_monitor(built, scenario, monitor_signals or signals, tracking))
    if checks:
        options["on_progress"] = lambda context: [check(context) for check in checks]
    duration_s = run.duration_s if duration_s is None else duration_s
    check_output_size(built, run, duration_s, replay=built.meshcat is not None)
    if on_built is not None:
        on_built(built)
    result = simulate_built_robot(
        built,
        duration_s=duration_s,
        random_seed=run.random_seed,
        simulator_config=run.simulator,
        frame_period_s=run.visualization.publish_period,
        **options,
    )
    result.logs = signals(result.logs)
    result.built, result.scenario = built, scenario
    if live_panel is not None:
        live_panel.draw(result.logs)  # the whole run, once it has ended
    return result
