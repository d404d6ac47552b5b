"""The paper registry: each paper package registers one ``Paper``; ``run``, ``sweep``
and the CLI dispatch through it.

Papers are found through the ``drake_flight.papers`` entry-point group (the three shipped
papers are registered there in ``pyproject.toml``; another distribution can add its own),
through the environment variable ``DRAKE_FLIGHT_PAPERS`` (comma-separated module names,
each defining ``PAPER``; handy for a paper that is not installed as a distribution), or by
calling ``register`` directly.
"""

import importlib
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import entry_points

from drake_flight.core.errors import ConfigError
from drake_flight.core.scenario import RunConfig


@dataclass(frozen=True)
class Paper:
    """One paper as the tools see it.

    - ``key``: its scenario section (``multirotor:``) and its name in messages.
    - ``title``: one line, e.g. "Michieletto et al. 2020 -- zero-moment direction".
    - ``schema``: dataclass of the section; ``resolve(section, prefix)`` checks it
      (``ConfigError`` for bad input; the run block is checked by the core) and returns
      what the paper loaded for it (vehicle or robot, model file, plant, filled-in
      defaults), which ``Scenario.resolve()`` hands to the builders.
    - ``build(scenario, *, meshcat=None)``: the built diagram's handles (``.diagram``).
    - ``simulate(*, scenario, duration_s=None, meshcat=None, progress=False,
      realtime_rate=0.0)``: a ``SimulationResult`` (logs, failure, timing, ``.built``).
      A ``simulate`` that also names ``on_built`` and hands it to
      ``core.simulation.simulate_scenario`` gets its figures drawn beside the simulation.
    - ``report(result, scenario, out_dir, figures=True)``: writes the figures (if
      ``figures``), returns the scalar results.
    - ``analyses(scenario, out_dir, figures=True)``: optional, what depends on the model
      and gains alone (e.g. a stability report) and its figures; a run starts it before
      the simulation, beside it on a second core, and hands its result to ``report`` as
      ``analysed=`` (``report`` computes it itself without one). One that also names
      ``on_result`` calls it with the result before drawing its figures, so that the
      run's own figures need not wait for them.
    - ``default_run()``: the paper's defaults for the shared run block.
    - ``check_run(run, section)``: the run block's checks that depend on the paper (e.g.
      which setups run on a continuous plant, ``run.plant.time_step`` = 0); raises
      ``ConfigError``.
    - ``write_run(scenario, out_dir, *, duration_s, meshcat, progress, log, outputs)``:
      optional (``outputs``: what to write, ``core.run.OUTPUTS``; if it names them,
      ``background``: whether work may run in forked processes, and ``finish``: None or
      a call that saves the replay, to be made once the Meshcat recording is complete),
      replaces the generic simulate + log + report of ``core.run`` (e.g. a grid of runs);
      returns the summary entries (``results``, ``status``, ...).
    - ``random_sources(scenario)``: whether its diagram draws random numbers (then seeds
      matter; ``sweep --seeds`` is refused otherwise).
    - ``tracking(result, scenario)``: the signals ``run.limits`` bounds (any of
      ``tracking_error_m``, ``tilt_deg``, ``saturated``, sampled at ``logs["time"]``).
    - ``fault_kinds``: {kind: ``core.faults.FaultKind``} the paper's blocks inject (every
      paper also has ``sensor_dropout``); ``fault_targets(resolved)``: {"rotor": n} or
      {"jet": k}, how many targets there are (from ``resolve``'s result).
    - ``key_results``: names of the scalar results the command line prints when a run
      ends (e.g. ``final_position_error_m``).
    - ``signal_columns(built)``: {logged signal: its CSV headers, ``name.component
      [unit]``} for ``drake-flight export`` (``core.export``; the signals every paper
      logs, such as ``plant_state``, are the core's).
    - ``path_fields``: the section's keys that name files (a vehicle or robot YAML, a
      model file): relative ones are taken from the scenario file's folder when the file
      is there, so a scenario and its files travel as one folder.
    - ``contract``: ``fn(scenario) -> core.contract.ControllerContract``, the ports a
      controller in the ``controller:`` slot must have (None: the paper has no slot).
    - ``live_panels``: the key signals of an interactive run's ``live.png``, a list of
      (y label, fn(logs) -> array); empty if the paper has no Meshcat controls (its
      ``build``/``simulate`` then take no ``operator``).
    """

    key: str
    title: str
    schema: type
    resolve: Callable
    build: Callable
    simulate: Callable
    report: Callable
    default_run: Callable = RunConfig
    check_run: Callable = lambda run, section: None
    write_run: Callable | None = None
    analyses: Callable | None = None
    random_sources: Callable = lambda scenario: True
    tracking: Callable | None = None
    key_results: tuple = ()
    live_panels: tuple = ()
    signal_columns: Callable = lambda built: {}
    path_fields: tuple = ()
    contract: Callable | None = None
    fault_kinds: dict = field(default_factory=dict)
    fault_targets: Callable = lambda resolved: {}


_PAPERS: dict[str, Paper] = {}
_LOADED = False
_LOADING = threading.RLock()  # the registry loads once, whichever thread asks first


def register(paper: Paper) -> Paper:
    """Add ``paper`` to the registry (a key registered twice must be the same paper)."""
    known = _PAPERS.get(paper.key)
    if known is not None and known is not paper:
        raise ValueError(f"a paper with key {paper.key!r} is already registered")
    _PAPERS[paper.key] = paper
    return paper


def _load():
    global _LOADED
    if _LOADED:
        return
    with _LOADING:
        if _LOADED:  # another thread loaded it meanwhile
            return
        for entry in entry_points(group="drake_flight.papers"):
            register(entry.load())
        for name in filter(None, os.environ.get("DRAKE_FLIGHT_PAPERS", "").split(",")):
            register(importlib.import_module(name.strip()).PAPER)
        _LOADED = True


def papers() -> dict[str, Paper]:
    """{key: Paper} of every registered paper."""
    _load()
    return dict(_PAPERS)


def get_paper(key: str, field: str = "paper") -> Paper:
    """The ``Paper`` registered under ``key`` (``ConfigError`` naming ``field`` if none)."""
    known = papers()
    if key not in known:
        raise ConfigError(field, f"one of the registered papers ({', '.join(known)})", key)
    return known[key]
