"""A finished run's log as CSV files with units in the headers (``export_csv``) and the
files a person looks at (``viewable_files``, what ``drake-flight show`` opens).

Each logged signal becomes ``<signal>.csv``: a ``time [s]`` column, then one column per
component named ``<signal>.<component> [<unit>]`` (``1``: dimensionless; ``count``:
a number of ticks or clicks). The columns of the signals every paper logs come from the
plant and the diagram (``plant_state``, ``base_force``, ``fault_active``,
``operator_controls``); the rest from the paper's ``Paper.signal_columns(built)``.
"""

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drake_flight.core.errors import ConfigError, OutputError

XYZ = ("x", "y", "z")
WXYZ = ("w", "x", "y", "z")
#: A spatial quantity of six components, linear part first.
LINEAR_ANGULAR = ("linear_x", "linear_y", "linear_z", "angular_x", "angular_y", "angular_z")

#: (position units, velocity units) of a joint's coordinates, by Drake's joint type.
JOINT_UNITS = {
    "revolute": (("rad",), ("rad/s",)),
    "continuous": (("rad",), ("rad/s",)),
    "prismatic": (("m",), ("m/s",)),
    "quaternion_floating": (("1",) * 4 + ("m",) * 3, ("rad/s",) * 3 + ("m/s",) * 3),
    "rpy_floating": (("rad",) * 3 + ("m",) * 3, ("rad/s",) * 3 + ("m/s",) * 3),
    "planar": (("m", "m", "rad"), ("m/s", "m/s", "rad/s")),
    "ball_rpy": (("rad",) * 3, ("rad/s",) * 3),
    "universal": (("rad",) * 2, ("rad/s",) * 2),
    "screw": (("rad",), ("rad/s",)),
    "weld": ((), ()),
}
#: The generalized force that does work on a velocity of each unit.
FORCE_OF_VELOCITY = {"rad/s": "N m", "m/s": "N"}


def columns(name: str, components: Sequence[str], units: str | Sequence[str]) -> list[str]:
    """Headers ``name.component [unit]``; ``units`` one for all or one per component."""
    each = [units] * len(components) if isinstance(units, str) else list(units)
    if len(each) != len(components):
        raise ValueError(f"{name}: {len(components)} components but {len(each)} units")
    return [f"{name}.{c} [{u}]" for c, u in zip(components, each)]


def numbered(count: int, label: str = "") -> list[str]:
    """Component names ``label0 .. label{count-1}`` (rotors, jets, feet)."""
    return [f"{label}{i}" for i in range(count)]


def per_foot(feet: Sequence[str], parts: Sequence[str]) -> list[str]:
    """Component names ``foot.part`` for each foot, ``parts`` per foot."""
    return [f"{foot}.{part}" for foot in feet for part in parts]


def plant_units(plant: Any) -> tuple[list[str], list[str]]:
    """(unit per position, unit per velocity) of a finalised ``MultibodyPlant``, from its
    joints' types (a free body's quaternion 1 and translation m; angular velocity rad/s,
    translational m/s)."""
    from pydrake.multibody.tree import JointIndex

    q_units, v_units = ["?"] * plant.num_positions(), ["?"] * plant.num_velocities()
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.type_name() not in JOINT_UNITS:
            continue
        q, v = JOINT_UNITS[joint.type_name()]
        q_units[joint.position_start() : joint.position_start() + len(q)] = q
        v_units[joint.velocity_start() : joint.velocity_start() + len(v)] = v
    return q_units, v_units


def plant_state_columns(plant: Any) -> list[str]:
    """Headers of the logged ``plant_state`` (positions then velocities, Drake's names)."""
    q_units, v_units = plant_units(plant)
    return columns("plant_state", state_names(plant), q_units + v_units)


def state_names(plant: Any) -> list[str]:
    """Drake's names of the plant's positions then velocities (``joint_q``, ``base_qw``,
    ``base_vx``...), with the model instance's prefix only where names would repeat."""
    names = plant.GetPositionNames(False) + plant.GetVelocityNames(False)
    if len(set(names)) < len(names):
        names = plant.GetPositionNames() + plant.GetVelocityNames()
    return names


def generalized_force_columns(name: str, plant: Any) -> list[str]:
    """Headers of a generalized force on ``plant`` (one per velocity: N m on a rotation,
    N on a translation)."""
    _, v_units = plant_units(plant)
    units = [FORCE_OF_VELOCITY.get(u, "?") for u in v_units]
    velocities = state_names(plant)[plant.num_positions() :]
    return columns(name, [n.removesuffix("_v") for n in velocities], units)


def operator_columns(controls: Sequence[Any]) -> list[str]:
    """Headers of ``operator_controls``: a slider's value (its label carries the unit),
    a button's click count and last click time."""
    from drake_flight.core.interactive import Button

    out = []
    for control in controls:
        if isinstance(control, Button):
            out += [f"operator_controls.{control.name} clicks [count]"]
            out += [f"operator_controls.{control.name} last click [s]"]
        else:
            label, _, unit = control.name.partition(" [")
            out.append(f"operator_controls.{label} [{unit.rstrip(']') or '1'}]")
    return out


def shared_columns(built: Any, scenario: Any) -> dict[str, list[str]]:
    """Headers of the signals ``core.wiring`` logs for every paper."""
    out = {"plant_state": plant_state_columns(built.plant)}
    out["base_force"] = generalized_force_columns("base_force", built.plant)
    out["fault_active"] = columns(
        "fault_active", [f"{i}.{f.kind}" for i, f in enumerate(scenario.faults)], "1"
    )
    operator = subsystem(built.diagram, "operator")
    if operator is not None:
        out["operator_controls"] = operator_columns(operator.controls)
    return out


def subsystem(diagram: Any, name: str) -> Any:
    """The subsystem ``name`` of ``diagram``, or None."""
    return next((s for s in diagram.GetSystems() if s.get_name() == name), None)


def signal_columns(paper: Any, built: Any, scenario: Any) -> dict[str, list[str]]:
    """{signal: its headers} of a run's diagram: the shared signals and the paper's."""
    return {**shared_columns(built, scenario), **paper.signal_columns(built)}


@dataclass
class Signal:
    """One logged signal with its names and units: ``values`` (N, k) sampled at ``time``
    (N,, s), ``columns`` (the k component names) and ``units`` (one per component: ``1``
    dimensionless, ``count`` a number of ticks)."""

    name: str
    time: np.ndarray
    values: np.ndarray
    columns: list[str]
    units: list[str]

    def to_dataframe(self) -> Any:
        """A pandas DataFrame indexed by time, one column ``component [unit]`` each
        (needs pandas: ``pip install "drake_flight[pandas]"``)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError(
                'Signal.to_dataframe needs pandas: pip install "drake_flight[pandas]"'
            ) from e
        index = pd.Index(self.time, name="time [s]")
        names = [f"{c} [{u}]" for c, u in zip(self.columns, self.units)]
        return pd.DataFrame(self.values, index=index, columns=names)


def parse_header(header: str) -> tuple[str, str, str]:
    """``'position.x [m]'`` -> ``('position', 'x', 'm')``."""
    label, _, unit = header.rpartition(" [")
    name, _, component = label.partition(".")
    return name, component, unit.rstrip("]")


def signals_of(logs: dict, headers: dict[str, list[str]]) -> dict[str, Signal]:
    """{name: ``Signal``} of a run's logs (``time`` and (N, k) arrays) with their CSV
    headers (``signal_columns``); signals without declared headers are left out."""
    out = {}
    for name, values in logs.items():
        if name == "time" or name not in headers:
            continue
        parts = [parse_header(h) for h in headers[name]]
        array = np.asarray(values).reshape(len(logs["time"]), -1)
        out[name] = Signal(name, logs["time"], array, [p[1] for p in parts], [p[2] for p in parts])
    return out


def result_signals(result: Any, scenario: Any) -> dict[str, Signal]:
    """The ``Signal``s of a ``SimulationResult`` of ``scenario`` (its ``built`` diagram
    names the components)."""
    from drake_flight.core.registry import get_paper

    paper = get_paper(scenario.paper)
    return signals_of(result.logs, signal_columns(paper, result.built, scenario))


def logs_and_columns(run_dir: Path | str) -> tuple[dict, dict[str, list[str]], Any]:
    """(logs, {signal: its headers}, paper) of a finished run's folder: its diagram built
    again from its ``scenario.yaml`` (with its recorded operator, if any) names the
    components and units."""
    from drake_flight.core.interactive import recorded_operator
    from drake_flight.core.run import load_run

    scenario, _, logs, paper = load_run(run_dir)
    extra = {"operator": recorded_operator(logs)} if "operator_controls" in logs else {}
    built = paper.build(scenario, **extra)
    return logs, signal_columns(paper, built, scenario), paper


def run_signals(run_dir: Path | str) -> dict[str, Signal]:
    """The ``Signal``s of a finished run's folder (``logs_and_columns``)."""
    logs, headers, _ = logs_and_columns(run_dir)
    return signals_of(logs, headers)


def write_signal_csv(path: Path, time: np.ndarray, values: np.ndarray, headers: list[str]) -> None:
    """One signal as CSV: ``time [s]`` and ``headers`` (one per column of ``values``)."""
    import io

    from drake_flight.core.folders import write_file

    values = np.asarray(values, float).reshape(len(time), -1)
    if values.shape[1] != len(headers):
        raise ValueError(f"{path.stem}: {values.shape[1]} columns but {len(headers)} headers")
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(["time [s]", *headers])
    writer.writerows(np.column_stack([time, values]).tolist())
    write_file(path, text.getvalue())


def export_csv(run_dir: Path | str, out_dir: Path | str | None = None) -> list[Path]:
    """Write a finished run's ``log.npz`` as CSV files, one per signal (module docstring),
    into ``out_dir`` (default ``RUN_DIR/csv``); returns the files written. The run's
    diagram is built again from its ``scenario.yaml`` for the signals' components and
    units. The output folder is claimed as ``core.folders`` says (new, empty, or an
    export drake-flight wrote; ``RUN_DIR/csv`` is listed in the run's folder).
    ``ConfigError`` for a folder without a single run's log, a damaged one, or an output
    folder that cannot be written."""
    from drake_flight.core.folders import OwnedFolder, owned_subfolder

    logs, headers, paper = logs_and_columns(run_dir)
    try:
        if out_dir is None:
            with OwnedFolder(run_dir, "run", "RUN_DIR"):
                out = owned_subfolder(Path(run_dir), "csv", "export")
        else:
            out = Path(out_dir)
        with OwnedFolder(out, "export", "--out") as folder:
            folder.clear()
            return [
                _export_signal(out, name, logs, headers, paper.key)
                for name in logs
                if name != "time"
            ]
    except OutputError as e:
        raise ConfigError("--out", f"a folder that can be written ({e.reason})", str(e.path)) from e


def _export_signal(out: Path, name: str, logs: dict, headers: dict, paper: str) -> Path:
    if name not in headers:
        raise ConfigError(
            "log.npz",
            f"signals the {paper} paper declares CSV columns for (Paper.signal_columns)",
            name,
        )
    path = out / f"{name}.csv"
    try:
        write_signal_csv(path, logs["time"], logs[name], headers[name])
    except ValueError as e:
        raise ConfigError("log.npz", f"signals of the {paper} paper's shapes", str(e)) from e
    return path


def viewable_files(run_dir: Path | str) -> list[Path]:
    """A run folder's replay and figures (``replay.html`` first, then the PNGs by name);
    ``ConfigError`` if it has none (a lean run: ``drake-flight report`` draws them)."""
    out = Path(run_dir)
    if not out.is_dir():
        raise ConfigError("RUN_DIR", "a run's folder", str(run_dir))
    files = [p for p in [out / "replay.html"] if p.is_file()] + sorted(out.glob("*.png"))
    if not files:
        raise ConfigError(
            "RUN_DIR",
            "a run folder with a replay or figures (for a run that kept only its log, "
            f"drake-flight report {run_dir} writes them)",
            str(run_dir),
        )
    return files
