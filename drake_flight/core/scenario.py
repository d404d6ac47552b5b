"""The scenario schema: a shared ``run`` block and one paper's own section.

A scenario YAML file reads::

    name: my_run                 # optional (default: the file's stem)
    description: one line
    run:                         # RunConfig, the same for every paper
      duration_s: 30.0
      random_seed: 0
      plant: {time_step: 0.001}  # Drake's MultibodyPlantConfig
      simulator: {}              # Drake's SimulatorConfig
      log_period_s: 0.01
      visualization: {publish_period: 0.04}   # Drake's VisualizationConfig
    multirotor:                  # exactly one paper section (see ``drake-flight list``)
      ...

Each paper supplies its defaults for the run block (``Paper.default_run``); the file's
``run`` entries are applied on top. Validation of the run block lives here, once.

A ``Scenario`` is resolved once: ``Scenario.resolve()`` checks it and returns what its
paper loaded and filled in (``Paper.resolve``: the vehicle or robot, the model file, the
controller's plant, the gains with their defaults), which every builder and analysis
takes. A scenario whose run block, section or faults were changed in code since is
checked again first, with the same checks as a file (``ConfigError`` naming the field).
"""

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig
from pydrake.visualization import VisualizationConfig

from drake_flight.core.errors import ConfigError
from drake_flight.core.validation import check_non_negative, check_positive

#: Meshcat replay frame period (s) unless a scenario says otherwise: 25 frames per second.
DEFAULT_PUBLISH_PERIOD_S = 0.04


@dataclass
class TrackingLimits:
    """Past these a run ends ``tracking_lost`` (checked on its logs; the first violation's
    time and cause are reported). The tracking error is the paper's (position for the
    multirotor, CoM for the humanoids); tilt is the base's z axis from the vertical;
    saturation is an actuator command held at a limit (rotor speed range, jet thrust
    limits, joint effort limits); a joint at its limit is a controlled joint within 1 mrad
    of a position limit (the humanoids). ``.inf`` switches a check off. A simulation
    stops at the first violation (checked every 0.5 s of simulated time)."""

    max_tracking_error_m: float = float("inf")
    max_tilt_deg: float = float("inf")
    max_saturated_s: float = float("inf")  # continuously saturated for longer than this
    max_at_joint_limit_s: float = 1.0  # a joint continuously at a limit longer than this


@dataclass
class RunConfig:
    """What every run has: duration, seed, plant, integrator, logging, visualisation."""

    duration_s: float = 10.0  # simulated time (s)
    random_seed: int = 0  # seeds every random source of the diagram
    plant: MultibodyPlantConfig = field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=0.001, discrete_contact_approximation="sap"
        )
    )
    # Integrator settings; they matter for continuous plants (plant.time_step = 0).
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    log_period_s: float = 0.01  # every logged signal is sampled at this period (s)
    # Meshcat (live and the replay.html recording): Drake's own visualisation config.
    visualization: VisualizationConfig = field(
        default_factory=lambda: VisualizationConfig(publish_period=DEFAULT_PUBLISH_PERIOD_S)
    )
    limits: TrackingLimits = field(default_factory=TrackingLimits)
    # A run whose log (in memory) or replay.html would be larger is refused before it
    # starts, naming the estimate (MB; .inf, or the command line's --force, lifts it).
    max_log_mb: float = 1000.0
    max_replay_mb: float = 100.0


def as_tree(value: Any) -> Any:
    """A dataclass or Drake config struct (and what it holds) as plain data: what a
    scenario's parts are compared and type-checked by."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: as_tree(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if hasattr(type(value), "__fields__"):  # a Drake config struct
        return {f.name: as_tree(getattr(value, f.name)) for f in type(value).__fields__}
    if isinstance(value, dict):
        return {k: as_tree(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [as_tree(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass
class Scenario:
    """A loaded, validated scenario: its run block and its paper's section.

    ``paper`` is the key of the paper section (e.g. ``"multirotor"``) and ``section`` the
    typed dataclass of that section; ``resolve()`` gives what the paper loaded for it."""

    name: str
    description: str
    paper: str
    run: RunConfig
    section: Any
    faults: list = field(default_factory=list)  # core.faults.Fault, in time order
    controller: Any = None  # core.contract.ControllerSlot, or None: the paper's controller
    _resolved: Any = field(default=None, repr=False, compare=False)
    _checked: Any = field(default=None, repr=False, compare=False)

    def __deepcopy__(self, memo):
        """A copy whose parts are copied and whose resolved setup is shared (it holds
        plants; a changed copy is resolved anew by ``resolve``)."""
        twin = copy.copy(self)
        for name in ("run", "section", "faults"):
            setattr(twin, name, copy.deepcopy(getattr(self, name), memo))
        return twin

    def resolve(self) -> Any:
        """The paper's setup of this scenario (``Paper.resolve``), made once; after a
        change in code to ``run``, ``section`` or ``faults`` the scenario is checked
        again (types, values, names: ``ConfigError``) and resolved anew."""
        tree = (as_tree(self.run), as_tree(self.section), as_tree(self.faults))
        if self._checked is None or tree != self._checked:
            self._resolved = check_and_resolve(self)
            self._checked = copy.deepcopy(tree)
        return self._resolved


def check_and_resolve(scenario: Scenario) -> Any:
    """Every check of a scenario (types as the YAML schema, the run block, the paper's
    section, the faults) and the paper's setup of it; ``ConfigError`` naming the field."""
    from drake_flight.core.config import check_known_keys, fault_list_schema
    from drake_flight.core.faults import validate_faults
    from drake_flight.core.registry import get_paper

    paper = get_paper(scenario.paper)
    check_known_keys(as_tree(scenario.run), RunConfig, "run")
    check_known_keys(as_tree(scenario.section), paper.schema, scenario.paper)
    check_known_keys({"faults": as_tree(scenario.faults)}, fault_list_schema())
    validate_run(scenario.run)
    paper.check_run(scenario.run, scenario.section)
    resolved = paper.resolve(scenario.section, scenario.paper)
    if scenario.faults:
        validate_faults(scenario.faults, paper.fault_kinds, paper.fault_targets(resolved))
    return resolved


def refuse_continuous_plant(run: RunConfig, why: str) -> None:
    """``ConfigError`` on ``run.plant.time_step`` if it is 0 (a continuous plant), saying
    ``why`` the paper's diagram needs a discrete one."""
    if run.plant.time_step == 0:
        raise ConfigError("run.plant.time_step", f"a time step > 0 (s): {why}", run.plant.time_step)


def check_period_on_plant_steps(run: RunConfig, period_s: float, field: str) -> None:
    """``ConfigError`` on ``field`` unless ``period_s`` (a discrete controller's or loop's
    period, s) is a whole multiple of a discrete plant's step (a faster one would read
    the same plant state again); nothing for a continuous plant."""
    step = run.plant.time_step
    if (
        step > 0
        and period_s > 0
        and abs(period_s / step - round(period_s / step)) > 1e-9 * (period_s / step)
    ):
        raise ConfigError(
            field,
            f"a whole multiple of run.plant.time_step = {step:g} s (for a faster one, set "
            "run.plant.time_step to its period or a divisor of it)",
            period_s,
        )


def validate_run(run: RunConfig, prefix: str = "run") -> None:
    """``ConfigError`` for the first bad entry of a ``RunConfig``."""
    check_positive(run.duration_s, f"{prefix}.duration_s", "a positive, finite duration (s)")
    if (
        isinstance(run.random_seed, bool)
        or not isinstance(run.random_seed, int)
        or not 0 <= run.random_seed < 2**32
    ):
        raise ConfigError(f"{prefix}.random_seed", "an integer in [0, 2^32)", run.random_seed)
    check_non_negative(
        run.plant.time_step,
        f"{prefix}.plant.time_step",
        "a time step (s) > 0, or 0 for a continuous plant",
    )
    check_positive(run.log_period_s, f"{prefix}.log_period_s", "a positive period (s)")
    if run.log_period_s > run.duration_s:
        raise ConfigError(
            f"{prefix}.log_period_s",
            f"at most run.duration_s = {run.duration_s} s",
            run.log_period_s,
        )
    check_positive(
        run.visualization.publish_period,
        f"{prefix}.visualization.publish_period",
        "a positive period (s)",
    )
    schemes = GetIntegrationSchemes()
    if run.simulator.integration_scheme not in schemes:
        raise ConfigError(
            f"{prefix}.simulator.integration_scheme",
            f"one of {', '.join(schemes)}",
            run.simulator.integration_scheme,
        )
    for name in ("max_tracking_error_m", "max_tilt_deg", "max_saturated_s", "max_at_joint_limit_s"):
        value = getattr(run.limits, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise ConfigError(f"{prefix}.limits.{name}", "a positive number, or .inf (off)", value)
    for name in ("max_log_mb", "max_replay_mb"):
        value = getattr(run, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise ConfigError(f"{prefix}.{name}", "a positive size (MB), or .inf (no limit)", value)
    validate_plant_config(run.plant, f"{prefix}.plant")
    for name in ("max_step_size", "accuracy"):
        check_positive(
            getattr(run.simulator, name), f"{prefix}.simulator.{name}", "a positive number"
        )
    if (
        not math.isfinite(run.simulator.target_realtime_rate)
        or run.simulator.target_realtime_rate < 0
    ):
        raise ConfigError(
            f"{prefix}.simulator.target_realtime_rate",
            "a number >= 0",
            run.simulator.target_realtime_rate,
        )


#: The values Drake accepts for ``MultibodyPlantConfig``'s named choices (checked here so a
#: bad one is refused before the build, not by an assertion inside Drake).
PLANT_CHOICES = {
    "contact_model": ("point", "hydroelastic", "hydroelastic_with_fallback"),
    "discrete_contact_approximation": ("", "tamsi", "sap", "similar", "lagged"),
    "contact_surface_representation": ("triangle", "polygon"),
}


def validate_plant_config(plant: MultibodyPlantConfig, prefix: str = "run.plant") -> None:
    """``ConfigError`` for a ``MultibodyPlantConfig`` entry Drake would reject when the
    plant is built: its named choices, a penetration allowance and stiction tolerance
    > 0, a near-rigid threshold >= 0 (the time step is checked by ``validate_run``)."""
    for name, choices in PLANT_CHOICES.items():
        if getattr(plant, name) not in choices:
            shown = ", ".join(repr(c) for c in choices)
            raise ConfigError(f"{prefix}.{name}", f"one of {shown}", getattr(plant, name))
    check_positive(
        plant.penetration_allowance, f"{prefix}.penetration_allowance", "a positive length (m)"
    )
    check_positive(
        plant.stiction_tolerance, f"{prefix}.stiction_tolerance", "a positive speed (m/s)"
    )
    check_non_negative(
        plant.sap_near_rigid_threshold, f"{prefix}.sap_near_rigid_threshold", "a number >= 0"
    )


def first_violation(
    time: np.ndarray, signals: dict, limits: TrackingLimits
) -> tuple[float, str] | None:
    """(time s, cause) of the first sample past ``limits`` (a ``TrackingLimits``), or None.

    ``signals``: any of ``tracking_error_m`` (N,), ``tilt_deg`` (N,), ``saturated`` and
    ``at_joint_limit`` (N, bool) sampled at ``time`` (N,)."""
    found = []
    checks = (
        ("tracking_error_m", limits.max_tracking_error_m, "tracking error", "m"),
        ("tilt_deg", limits.max_tilt_deg, "tilt", "deg"),
    )
    for key, bound, what, unit in checks:
        if key in signals and np.isfinite(bound):
            over = np.nonzero(np.asarray(signals[key]) > bound)[0]
            if len(over):
                i = over[0]
                found.append(
                    (
                        time[i],
                        f"{what} {signals[key][i]:.3g} {unit} above the limit "
                        f"run.limits.max_{key} = {bound:g} {unit}",
                    )
                )
    streaks = (
        ("saturated", limits.max_saturated_s, "actuators saturated"),
        ("at_joint_limit", limits.max_at_joint_limit_s, "a joint at its position limit"),
    )
    for key, bound, what in streaks:
        if key in signals and np.isfinite(bound):
            start = None
            for i, s in enumerate(np.asarray(signals[key], bool)):
                start = (time[i] if start is None else start) if s else None
                if start is not None and time[i] - start > bound:
                    found.append(
                        (
                            time[i],
                            f"{what} for more than run.limits.max_{key}_s = {bound:g} s "
                            f"(since t = {start:.2f} s)",
                        )
                    )
                    break
    return min(found, key=lambda f: f[0]) if found else None
