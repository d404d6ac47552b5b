"""Loading scenario files: YAML -> a typed ``Scenario`` (Drake's ``yaml_load_typed``).

A scenario file has an optional ``name``, a one-line ``description``, the shared ``run``
block (``core.scenario.RunConfig``) and exactly one paper section, keyed by a registered
paper (``core.registry``), e.g. ``multirotor:`` (Michieletto 2020). Overrides
``a.b.c=VALUE`` (VALUE parsed as YAML, list items addressed by index) are applied to the
YAML tree before typing, so they get the same checks as the file. Unknown keys are errors
naming their dotted path.
"""

import dataclasses
import difflib
import re
import types
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_flight.core.errors import ConfigError
from drake_flight.core.faults import Fault
from drake_flight.core.registry import papers
from drake_flight.core.resources import DIAGRAMS_DIR
from drake_flight.core.scenario import RunConfig, Scenario

#: The most nodes a scenario document may stand for once its aliases are expanded (the
#: shipped scenarios have a few hundred; a "billion laughs" document, billions).
MAX_YAML_NODES = 100_000


class _ScenarioLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading 1e6 and 1.5E-3 as numbers (YAML 1.2), not strings,
    refusing a key written twice in one mapping and a document whose aliases expand to
    more than ``MAX_YAML_NODES`` nodes."""

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen: dict = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, (str, int, float, bool)) and key in seen:
                raise ConfigError(
                    f"line {key_node.start_mark.line + 1}",
                    f"each key once in a mapping ({key!r} is also on line {seen[key]})",
                    key,
                )
            if isinstance(key, (str, int, float, bool)):
                seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


_ScenarioLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$"),
    list("-+0123456789."),
)


def expanded_nodes(node: Any, memo: dict | None = None) -> int:
    """How many nodes a composed YAML node stands for with its aliases expanded (a node
    used twice counts twice), without expanding them."""
    memo = {} if memo is None else memo
    if id(node) in memo:
        return memo[id(node)]
    memo[id(node)] = 1  # a recursive alias counts once
    if isinstance(node, yaml.MappingNode):
        size = 1 + sum(expanded_nodes(k, memo) + expanded_nodes(v, memo) for k, v in node.value)
    elif isinstance(node, yaml.SequenceNode):
        size = 1 + sum(expanded_nodes(v, memo) for v in node.value)
    else:
        size = 1
    memo[id(node)] = size
    return size


def read_yaml(text: str, where: str = "YAML") -> Any:
    """A YAML document as Python data (1e6 is a number); ``ConfigError`` naming ``where``
    for a key written twice or aliases expanding past ``MAX_YAML_NODES`` nodes."""
    loader = _ScenarioLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size = expanded_nodes(node)
        if size > MAX_YAML_NODES:
            raise ConfigError(
                where,
                f"a document of at most {MAX_YAML_NODES} values once its aliases (*name) "
                "are expanded",
                f"{size:.3g} values",
            )
        return loader.construct_document(node)
    except ConfigError as e:  # a key written twice: the file (or --set) and its line
        if e.field.startswith("line "):
            raise ConfigError(f"{where}, {e.field}", e.expected, e.got) from e
        raise
    finally:
        loader.dispose()


#: Keys a scenario file may have besides its one paper section.
TOP_LEVEL_KEYS = ("name", "description", "run", "faults", "controller")


@dataclass
class _FaultList:
    faults: list[Fault] = field(default_factory=list)


def fault_list_schema() -> type:
    """The schema of a scenario's ``faults:`` list (a mapping with that one key)."""
    return _FaultList


#: A scenario's name: it names the default run folder ``runs/<name>``.
SCENARIO_NAME = re.compile(r"^[A-Za-z0-9_+-][A-Za-z0-9._+-]{0,99}$")


def plain_name(text: str) -> str:
    """``text`` (a file's stem) as a scenario name: other characters become ``_``."""
    name = re.sub(r"[^A-Za-z0-9._+-]", "_", text)[:100].lstrip(".")
    return name or "scenario"


def builtin_scenarios() -> dict[str, Path]:
    """{name: path} of the scenarios shipped in ``diagrams/``."""
    return {p.stem: p for p in sorted(DIAGRAMS_DIR.glob("*.yaml"))}


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """Path of a built-in scenario name or of a YAML file."""
    builtins = builtin_scenarios()
    if str(name_or_path) in builtins:
        return builtins[str(name_or_path)]
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.suffix in (".yaml", ".yml") or len(path.parts) > 1:
        raise ConfigError("SCENARIO", "an existing scenario file (file not found)", str(path))
    raise ConfigError(
        "SCENARIO",
        f"a built-in scenario{did_you_mean(str(name_or_path), builtins)} (drake-flight list "
        "names them all) or a YAML file path",
        str(name_or_path),
    )


def did_you_mean(word: str, choices: Any) -> str:
    """' (did you mean X?)' for the closest of ``choices`` to ``word`` (difflib), else
    for up to three that begin like it (a shortened name: 'hexarotr'), or ''."""
    names = [str(c) for c in choices]
    close = (
        difflib.get_close_matches(word, names, n=1, cutoff=0.6)
        or [
            name
            for name in names
            if len(name) > len(word)
            and difflib.SequenceMatcher(None, word, name[: len(word)]).ratio() >= 0.8
        ][:3]
    )
    return f" (did you mean {' or '.join(close)}?)" if close else ""


def parse_override(text: str) -> tuple[list[str], Any]:
    """'a.b.c=VALUE' -> (['a', 'b', 'c'], parsed VALUE)."""
    if "=" not in text:
        raise ConfigError("--set", "KEY=VALUE (e.g. multirotor.controller.gains.k_pp=10)", text)
    key, value = text.split("=", 1)
    try:
        parsed = read_yaml(value, f"--set {key}")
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


def load_scenario(name_or_path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Load, override, type and validate a scenario; returns a ``Scenario``."""
    path = resolve_scenario_path(name_or_path)
    try:
        tree = read_yaml(path.read_text(), str(path)) or {}
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = getattr(e, "problem", None) or " ".join(str(e).split())
        raise ConfigError(where, "valid YAML", problem) from e
    except UnicodeDecodeError as e:
        raise ConfigError(str(path), "a UTF-8 scenario YAML file", str(e)) from e
    relative_to_file(tree, path.parent)
    for text in overrides:
        keys, value = parse_override(text)
        tree = _apply_override(tree, keys, value, ".".join(keys))
    return scenario_from_tree(tree, default_name=path.stem, base_dir=path.parent)


def relative_to_file(tree: Any, folder: Path) -> None:
    """The file paths of a scenario tree (its paper's ``path_fields``) taken from the
    scenario file's ``folder`` where they are relative and the file is there (in place;
    ``--set`` values stay relative to the working directory; a controller slot's
    ``file.py`` is resolved by ``core.contract.parse_slot``)."""
    if not isinstance(tree, dict):
        return
    for key, paper in papers().items():
        section = tree.get(key)
        if not isinstance(section, dict):
            continue
        for name in paper.path_fields:
            value = section.get(name)
            if isinstance(value, str) and value and not Path(value).is_absolute():
                beside = folder / value
                if Path(value).suffix and beside.is_file():
                    section[name] = str(beside.resolve())


def _schema_fields(schema):
    """{field name: type or None} of a dataclass or a Drake config struct."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints.get(f.name) for f in dataclasses.fields(schema)}
    if hasattr(schema, "__fields__"):  # a Drake config struct: types from its defaults
        default = schema()
        return {
            f.name: type(getattr(default, f.name))
            if type(getattr(default, f.name)) in _SCALARS
            else None
            for f in schema.__fields__
        }
    return None


_SCALARS = {
    float: ("a number", (int, float)),
    int: ("an integer", (int,)),
    bool: ("true or false", (bool,)),
    str: ("a string", (str,)),
}


def _check_scalar(value, schema, where):
    """``ConfigError`` when a YAML scalar cannot be the schema's float/int/bool/str."""
    expected, kinds = _SCALARS[schema]
    is_bool = isinstance(value, bool)
    if (
        not isinstance(value, kinds)
        or (is_bool and schema is not bool)
        or (schema is bool and not is_bool)
    ):
        raise ConfigError(where, expected, value)


def check_known_keys(tree: Any, schema: Any, path: str = "") -> None:
    """``ConfigError`` naming the dotted path of the first key the schema does not have,
    or of the first scalar of the wrong type (a string for a number, a list for a
    mapping, ...)."""
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(schema):
            if arg is not type(None):
                return check_known_keys(tree, arg, path)
    if schema in _SCALARS:
        return _check_scalar(tree, schema, path)
    if origin is list or schema is list:
        if not isinstance(tree, list):
            raise ConfigError(path, "a list", tree)
        (item,) = typing.get_args(schema) or (None,)
        for i, value in enumerate(tree):
            check_known_keys(value, item, f"{path}[{i}]")
        return
    if origin is dict:
        if not isinstance(tree, dict):
            raise ConfigError(path, "a mapping", tree)
        _, item = typing.get_args(schema)
        for key, value in tree.items():
            check_known_keys(value, item, f"{path}.{key}")
        return
    fields = _schema_fields(schema) if isinstance(schema, type) else None
    if fields is None:
        return
    if not isinstance(tree, dict):
        raise ConfigError(path, f"a mapping with keys of {schema.__name__}", tree)
    for key, value in tree.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in fields:
            raise ConfigError(
                where,
                f"one of the keys of {path or 'the top level'}{did_you_mean(str(key), fields)}: "
                f"{', '.join(fields)}",
                "an unknown key",
            )
        check_known_keys(value, fields[key], where)


def _typed(schema, tree, field, defaults=None):
    """``yaml_load_typed`` of a (key-checked) YAML tree; type errors name ``field``."""
    try:
        return yaml_load_typed(schema=schema, data=yaml.safe_dump(tree), defaults=defaults)
    except (RuntimeError, ValueError, TypeError, yaml.YAMLError) as e:
        raise ConfigError(
            field,
            f"the keys and types of {schema.__name__} (see diagrams/*.yaml)",
            " ".join(str(e).split()),
        ) from e


def scenario_from_tree(
    tree: Any, default_name: str = "scenario", base_dir: Path | None = None
) -> Scenario:
    """Type and validate a YAML tree (dict) as a ``Scenario`` (``base_dir``: the folder a
    controller slot's ``file.py`` is relative to)."""
    from drake_flight.core.contract import parse_slot

    known = papers()
    if not isinstance(tree, dict):
        raise ConfigError(
            "<top level>",
            "a mapping with name, description, run and a paper section",
            type(tree).__name__,
        )
    sections = [k for k in tree if k not in TOP_LEVEL_KEYS]
    for key in sections:
        if key not in known:
            raise ConfigError(
                str(key),
                f"one of the top-level keys: {', '.join(TOP_LEVEL_KEYS)}"
                f", or a paper section ({', '.join(known)})",
                "an unknown key",
            )
    if len(sections) != 1:
        raise ConfigError(
            "<top level>", f"exactly one paper section of: {', '.join(known)}", sections
        )
    key = sections[0]
    paper = known[key]
    for text_key in ("name", "description"):
        if not isinstance(tree.get(text_key, ""), str):
            raise ConfigError(text_key, "a string", tree[text_key])
    if tree.get("name") and not SCENARIO_NAME.match(tree["name"]):
        raise ConfigError(
            "name",
            "a plain name (letters, digits, '.', '_', '+', '-'; not starting with '.'; at most "
            "100 characters): it names the run's folder under runs/",
            tree["name"],
        )
    run_tree, section_tree = tree.get("run") or {}, tree[key] or {}
    check_known_keys(run_tree, RunConfig, "run")
    check_known_keys(section_tree, paper.schema, key)
    run = _typed(RunConfig, run_tree, "run", defaults=paper.default_run())
    section = _typed(paper.schema, section_tree, key)
    fault_tree = {"faults": tree.get("faults") or []}
    check_known_keys(fault_tree, _FaultList)
    faults = _typed(_FaultList, fault_tree, "faults").faults
    scenario = Scenario(
        name=tree.get("name") or plain_name(default_name),
        description=tree.get("description", ""),
        paper=key,
        run=run,
        section=section,
        faults=sorted(faults, key=lambda f: f.time_s),
        controller=parse_slot(tree.get("controller"), base_dir),
    )
    if scenario.controller is not None and paper.contract is None:
        raise ConfigError("controller", f"no controller slot: the {key} paper has none", "set")
    scenario.resolve()  # every check, and the paper's setup, once
    return scenario


def scenario_tree(scenario: Scenario) -> dict:
    """The resolved configuration of a ``Scenario`` as a plain YAML tree (the inverse of
    ``scenario_from_tree``; written into ``summary.json``)."""
    tree = {
        "name": scenario.name,
        "description": scenario.description,
        "run": yaml.safe_load(yaml_dump_typed(scenario.run)),
        scenario.paper: yaml.safe_load(yaml_dump_typed(scenario.section)),
    }
    if scenario.faults:
        tree["faults"] = yaml.safe_load(yaml_dump_typed(_FaultList(scenario.faults)))["faults"]
    if scenario.controller is not None:
        tree["controller"] = scenario.controller.tree()
    return tree
