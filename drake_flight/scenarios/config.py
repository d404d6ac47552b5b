"""Loading scenario files: YAML -> typed dataclasses (Drake's ``yaml_load_typed``).

A scenario file has a ``name``, a one-line ``description`` and exactly one paper section,
e.g. ``multirotor:`` (Michieletto 2020). Overrides ``a.b.c=VALUE`` (VALUE parsed as
YAML, list items addressed by index) are applied to the YAML tree before typing, so they
get the same checks as the file. Unknown keys are errors.
"""

import dataclasses
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_flight.errors import ConfigError
from drake_flight.scenarios.balancing_config import BalancingScenario, validate_balancing
from drake_flight.scenarios.flying_humanoid_config import (
    FlyingHumanoidScenario, validate_flying_humanoid)
from drake_flight.scenarios.multirotor_config import MultirotorScenario, validate_multirotor

#: Folder of the built-in scenarios (``<project>/diagrams``).
DIAGRAMS_DIR = Path(__file__).resolve().parents[2] / "diagrams"


@dataclass
class ScenarioFile:
    """The top level of a scenario YAML file."""

    name: str = ""
    description: str = ""
    multirotor: Optional[MultirotorScenario] = None  # Michieletto et al. 2020
    flying_humanoid: Optional[FlyingHumanoidScenario] = None  # Pucci et al. 2017
    balancing: Optional[BalancingScenario] = None  # Nava et al. 2016

    SECTIONS = ("multirotor", "flying_humanoid", "balancing")

    def section(self):
        """The one paper section that is set (``ConfigError`` if none or several)."""
        sections = {k: getattr(self, k) for k in self.SECTIONS if getattr(self, k)}
        if len(sections) != 1:
            raise ConfigError("<top level>", f"exactly one of: {', '.join(self.SECTIONS)}",
                              sorted(sections))
        return next(iter(sections.items()))


def builtin_scenarios():
    """{name: path} of the scenarios shipped in ``diagrams/``."""
    return {p.stem: p for p in sorted(DIAGRAMS_DIR.glob("*.yaml"))}


def resolve_scenario_path(name_or_path):
    """Path of a built-in scenario name or of a YAML file."""
    builtins = builtin_scenarios()
    if str(name_or_path) in builtins:
        return builtins[str(name_or_path)]
    path = Path(name_or_path)
    if path.is_file():
        return path
    raise ConfigError("SCENARIO", f"a built-in scenario ({', '.join(builtins)}) or a YAML "
                      "file path", str(name_or_path))


def parse_override(text):
    """'a.b.c=VALUE' -> (['a', 'b', 'c'], parsed VALUE)."""
    if "=" not in text:
        raise ConfigError("--set", "KEY=VALUE (e.g. multirotor.controller.gains.k_pp=10)", text)
    key, value = text.split("=", 1)
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError as e:
        raise ConfigError(f"--set {key}", "a YAML value", value) from e
    return key.strip().split("."), parsed


def _apply_override(tree, keys, value, full_key):
    node = tree
    for i, k in enumerate(keys):
        last = i == len(keys) - 1
        if isinstance(node, list):
            if not k.isdigit() or int(k) >= len(node):
                raise ConfigError(full_key, f"a list index below {len(node)}", k)
            k = int(k)
        elif not isinstance(node, dict):
            raise ConfigError(full_key, "a path into mappings and lists", ".".join(keys[:i]))
        if last:
            node[k] = value
        else:
            if isinstance(node, dict) and k not in node:
                node[k] = {}
            node = node[k]
    return tree


def load_scenario(name_or_path, overrides=()):
    """Load, override, type and validate a scenario; returns a ``ScenarioFile``."""
    path = resolve_scenario_path(name_or_path)
    try:
        tree = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ConfigError(str(path), "valid YAML", " ".join(str(e).split())) from e
    for text in overrides:
        keys, value = parse_override(text)
        tree = _apply_override(tree, keys, value, ".".join(keys))
    return scenario_from_tree(tree, default_name=path.stem)


def _schema_fields(schema):
    """{field name: type or None} of a dataclass or a Drake config struct."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints.get(f.name) for f in dataclasses.fields(schema)}
    if hasattr(schema, "__fields__"):
        return {f.name: None for f in schema.__fields__}
    return None


def check_known_keys(tree, schema, path=""):
    """``ConfigError`` naming the dotted path of the first key the schema does not have."""
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(schema):
            if arg is not type(None):
                return check_known_keys(tree, arg, path)
    if origin is list and isinstance(tree, list):
        (item,) = typing.get_args(schema) or (None,)
        for i, value in enumerate(tree):
            check_known_keys(value, item, f"{path}[{i}]")
        return
    fields = _schema_fields(schema) if isinstance(schema, type) else None
    if fields is None or not isinstance(tree, dict):
        return
    for key, value in tree.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise ConfigError(where, f"one of the keys of {path or 'the top level'}: "
                              f"{', '.join(fields)}", "an unknown key")
        check_known_keys(value, fields[key], where)


def scenario_from_tree(tree, default_name="scenario"):
    """Type and validate a YAML tree (dict) as a ``ScenarioFile``."""
    if not isinstance(tree, dict):
        raise ConfigError("<top level>", "a mapping with name, description and a paper section",
                          type(tree).__name__)
    check_known_keys(tree, ScenarioFile)
    try:
        scenario = yaml_load_typed(schema=ScenarioFile, data=yaml.safe_dump(tree))
    except (RuntimeError, ValueError, TypeError) as e:
        raise ConfigError("scenario", "keys and types of the scenario schema "
                          "(see diagrams/*.yaml)", str(e)) from e
    if not scenario.name:
        scenario.name = default_name
    kind, section = scenario.section()
    {"multirotor": validate_multirotor, "flying_humanoid": validate_flying_humanoid,
     "balancing": validate_balancing}[kind](section)
    return scenario
