"""A paper's controller slot: the contract a controller meets, and the factory that makes it.

Each paper states its controller's ports (``ControllerContract``): the inputs its diagram
connects and the outputs it reads, each with its size (from the model: rotors, jets,
joints), units, frame and order, and the optional ones (diagnostics, controller state)
that the paper's report and metrics use when present and do without when absent.
``check_controller`` says, in one ``ConfigError``, every port a system lacks or has at
the wrong size. A scenario chooses the controller with a top-level slot::

    controller:
      factory: my_package.my_module:make_controller   # or my_controller.py:make (beside the file)
      params: {kp: 4.0}                               # keyword arguments for it

``factory(setup, **params)`` receives the paper's ``ControllerSetup`` (the plant, the
vehicle or robot, the period, the initial values, the contract) and returns a LeafSystem
or Diagram meeting the contract; without a slot the paper's own controller is built by
the same call. The slot is recorded in ``summary.json`` and ``scenario.yaml``.
"""

import importlib
import importlib.util
import inspect
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drake_flight.core.errors import ConfigError

FIELD = "controller.factory"


@dataclass(frozen=True)
class Port:
    """One port of a contract: ``name``, ``size``, ``units`` and what it holds (frame,
    order of its components)."""

    name: str
    size: int
    units: str
    meaning: str


#: Units of the diagnostic outputs the humanoid controllers share, by name.
DIAGNOSTIC_UNITS = {
    "momentum": "kg m/s, kg m^2/s",
    "momentum_reference": "kg m/s, kg m^2/s",
    "momentum_error": "kg m/s, kg m^2/s",
    "xi": "kg m, kg m^2",
    "integral_term": "kg m, kg m^2",
    "joint_error_norm": "rad",
    "qp_status": "1 (1 solved, 0 failed)",
    "qp_failures": "count (in a row, in total)",
    "qp_iterations": "count",
}


@dataclass(frozen=True)
class ControllerContract:
    """The ports of a paper's controller: ``inputs`` its diagram connects and ``outputs``
    it reads (required); ``optional_inputs`` connected and ``optional_outputs`` logged
    and reported only when the controller has them."""

    paper: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    optional_inputs: tuple[Port, ...] = ()
    optional_outputs: tuple[Port, ...] = ()

    def table(self) -> str:
        """The contract as a Markdown table (the manual's)."""
        rows = ["| port | direction | size | units | meaning |", "|---|---|---|---|---|"]
        for kind, ports in (
            ("input", self.inputs),
            ("output", self.outputs),
            ("input, optional", self.optional_inputs),
            ("output, optional", self.optional_outputs),
        ):
            rows += [f"| `{p.name}` | {kind} | {p.size} | {p.units} | {p.meaning} |" for p in ports]
        return "\n".join(rows)


def check_controller(system: Any, contract: ControllerContract, field: str = FIELD) -> None:
    """``ConfigError`` naming ``field`` and every port of ``contract`` that ``system``
    (a Drake System) lacks, or has at another size (optional ports may be absent, not
    of another size)."""
    if not (hasattr(system, "HasInputPort") and hasattr(system, "HasOutputPort")):
        raise ConfigError(
            field,
            f"a factory returning a Drake LeafSystem or Diagram ({contract.paper})",
            type(system).__name__,
        )
    problems = []
    groups = (
        (contract.inputs, system.HasInputPort, system.GetInputPort, "input", True),
        (contract.outputs, system.HasOutputPort, system.GetOutputPort, "output", True),
        (contract.optional_inputs, system.HasInputPort, system.GetInputPort, "input", False),
        (contract.optional_outputs, system.HasOutputPort, system.GetOutputPort, "output", False),
    )
    for ports, has, get, kind, required in groups:
        for port in ports:
            if not has(port.name):
                if required:
                    problems.append(f"no {kind} port '{port.name}' ({port.size}, {port.units})")
                continue
            size = get(port.name).size()
            if size != port.size:
                problems.append(f"{kind} port '{port.name}' of size {size}, not {port.size}")
    if problems:
        raise ConfigError(
            field,
            f"a controller meeting the {contract.paper} contract (docs/controllers.md); "
            f"this {type(system).__name__} has {'; '.join(problems)}",
        )


@dataclass
class ControllerSetup:
    """What a controller factory receives: the resolved ``scenario`` (its paper section
    holds the paper's settings), ``resolved`` (what the paper loaded: vehicle or robot,
    gains), the simulated ``plant`` (finalised) and the robot's ``model_instance``, the
    controller's ``period_s`` (0: continuous), ``initial`` (the paper's initial values,
    by name: e.g. the initial state) and the ``contract`` to meet."""

    scenario: Any
    resolved: Any
    plant: Any
    model_instance: Any
    period_s: float
    contract: ControllerContract
    initial: dict = field(default_factory=dict)


@dataclass
class ControllerSlot:
    """A scenario's ``controller:`` block: ``factory`` (``module:function``, or
    ``file.py:function`` relative to the scenario file) and its ``params``."""

    factory: str
    params: dict = field(default_factory=dict)

    def tree(self) -> dict:
        return {"factory": self.factory, "params": dict(self.params)}


def parse_slot(tree: Any, base_dir: Path | None = None) -> ControllerSlot | None:
    """The ``controller:`` block of a scenario tree (None when absent), its factory
    checked importable and callable; a file path is made absolute from ``base_dir`` (the
    scenario file's folder). ``ConfigError`` naming ``controller.…`` otherwise."""
    if tree is None:
        return None
    if not isinstance(tree, dict):
        raise ConfigError("controller", "a mapping with factory and params", tree)
    unknown = [k for k in tree if k not in ("factory", "params")]
    if unknown:
        raise ConfigError(f"controller.{unknown[0]}", "one of the keys factory, params", "unknown")
    spec, params = tree.get("factory"), tree.get("params") or {}
    if not isinstance(spec, str) or ":" not in spec:
        raise ConfigError(
            FIELD,
            "a Python import path module:function (or file.py:function beside the scenario)",
            spec,
        )
    if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
        raise ConfigError("controller.params", "a mapping of keyword arguments", params)
    where, _, name = spec.rpartition(":")
    if where.endswith(".py"):
        path = Path(where)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        spec = f"{path.resolve()}:{name}"
    slot = ControllerSlot(spec, dict(params))
    load_factory(slot)  # importable and callable, now
    return slot


def load_factory(slot: ControllerSlot) -> Callable[..., Any]:
    """The function a slot names (its module imported; a ``.py`` path loaded as a
    module); ``ConfigError`` naming ``controller.factory`` when it cannot be."""
    where, _, name = slot.factory.rpartition(":")
    module_name = f"drake_flight_controller_{abs(hash(where))}"
    try:
        if where.endswith(".py"):
            path = Path(where)
            if not path.is_file():
                raise ConfigError(FIELD, "an existing Python file", str(path))
            module = sys.modules.get(module_name)
            if module is None:
                spec = importlib.util.spec_from_file_location(module_name, path)
                assert spec is not None and spec.loader is not None
                module = importlib.util.module_from_spec(spec)
                sys.modules[module_name] = module
                spec.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
    except ConfigError:
        raise
    except Exception as e:  # noqa: BLE001 -- whatever the user's module raised
        sys.modules.pop(module_name, None)
        raise ConfigError(
            FIELD, "an importable module", f"{where}: {type(e).__name__}: {str(e)[:80]}"
        ) from e
    factory = getattr(module, name, None)
    if not callable(factory):
        raise ConfigError(FIELD, f"a callable named {name} in {where}", slot.factory)
    return factory


def make_controller(
    slot: ControllerSlot | Callable[..., Any] | None,
    default: Callable[[ControllerSetup], Any],
    setup: ControllerSetup,
) -> Any:
    """The controller of a build: the slot's factory (or a factory given in Python), else
    the paper's ``default``, called with ``setup`` (and the slot's params), checked
    against ``setup.contract``."""
    if slot is None:
        factory, params = default, {}
    elif isinstance(slot, ControllerSlot):
        factory, params = load_factory(slot), slot.params
    else:
        factory, params = slot, {}
    name = getattr(factory, "__name__", str(factory))
    try:
        inspect.signature(factory).bind(setup, **params)
    except TypeError as e:  # params the factory does not take, or one it needs missing
        raise ConfigError("controller.params", f"the keyword arguments of {name}", str(e)) from e
    except ValueError:  # a callable without a signature to check
        pass
    try:
        system = factory(setup, **params)
    except ConfigError:
        raise
    except Exception as e:  # noqa: BLE001 -- whatever the user's factory raised, in one line
        raise ConfigError(
            FIELD, f"a factory that builds a controller ({name} raised)", f"{type(e).__name__}: {e}"
        ) from e
    check_controller(system, setup.contract)
    return system


def connect_present(
    builder: Any, system: Any, sources: dict[str, Any], required: Sequence[str] = ()
) -> None:
    """Connect each ``{input name: output port}`` of ``sources`` to ``system``'s input of
    that name where it has one (every name of ``required`` it has, by the contract)."""
    for name, port in sources.items():
        if name in required or system.HasInputPort(name):
            builder.Connect(port, system.GetInputPort(name))
