"""The package layout: imports point one way (paper -> humanoid -> core), and no paper
package imports another; checked on every import statement, function-local ones too."""

import ast

from paths import ROOT

PACKAGE = ROOT / "drake_flight"
PAPERS = ("multirotor", "flying_humanoid", "balancing")
LEVEL = {"core": 0, "humanoid": 1, **{p: 2 for p in PAPERS}, "baselines": 3}


def imported_modules(path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def subpackage(module):
    """'drake_flight.core.x' -> 'core'; None outside drake_flight or at its top level."""
    parts = module.split(".")
    return parts[1] if parts[0] == "drake_flight" and len(parts) > 2 else None


def test_imports_point_from_papers_to_humanoid_to_core():
    violations = []
    for path in PACKAGE.rglob("*.py"):
        own = path.relative_to(PACKAGE).parts[0]
        if own not in LEVEL:
            continue  # cli.py and the package's __init__ sit above everything
        for module in imported_modules(path):
            other = subpackage(module) or (
                module.split(".")[1] if module.startswith("drake_flight.") else None
            )
            if other is None or other == own or other == "shipped":
                continue
            if other not in LEVEL or LEVEL[other] >= LEVEL[own]:
                violations.append(f"{path.relative_to(PACKAGE)} imports {module}")
    assert not violations, "\n".join(violations)


def test_every_paper_package_registers_itself_once():
    for paper in PAPERS:
        text = (PACKAGE / paper / "__init__.py").read_text()
        assert text.count("PAPER = Paper(") == 1, paper


def test_the_checker_sees_a_violation(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from drake_flight.balancing.model import BalancingModel\n")
    assert "drake_flight.balancing.model" in set(imported_modules(bad))
    assert subpackage("drake_flight.balancing.model") == "balancing"


DOCUMENTS = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").rglob("*.md"))]
#: Dotted names in the manual that are not Python names: a file, the entry-point group.
NOT_PYTHON = {"drake_flight.lock", "drake_flight.papers"}


def resolves(dotted):
    """Whether ``dotted`` (drake_flight.a.b.C) imports: its longest module prefix, then
    attributes."""
    import importlib

    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for name in parts[i:]:
                obj = getattr(obj, name)
        except AttributeError:
            return False
        return True
    return False


def is_module(dotted):
    import importlib.util

    try:
        return importlib.util.find_spec(dotted) is not None
    except ModuleNotFoundError:
        return False


def test_every_name_the_manual_gives_resolves():
    """``drake_flight.x.y`` anywhere, and the short ``core.x.y`` forms whose first two
    parts are a module (``balancing.gains`` is a scenario key, not a module)."""
    import re

    broken = []
    for path in DOCUMENTS:
        text = path.read_text()
        for name in re.findall(r"(?<![.\w])drake_flight(?:\.\w+)+", text):
            if name not in NOT_PYTHON and not resolves(name):
                broken.append(f"{path.name}: {name}")
        for name in re.findall(
            r"`((?:core|humanoid|multirotor|flying_humanoid|balancing|"
            r"baselines)(?:\.\w+)+)",
            text,
        ):
            full = "drake_flight." + name
            module = ".".join(full.split(".")[:3])
            if is_module(module) and not resolves(full):
                broken.append(f"{path.name}: {name}")
    assert not broken, broken


def test_the_development_page_lists_the_modules_that_exist():
    """The layout block names each package's modules, those and no others (notes in
    brackets aside)."""
    import re

    page = (ROOT / "docs" / "development.md").read_text()
    block = re.sub(r"\([^)]*\)", "", page.split("## Layout", 1)[1].split("```")[1])
    listed, current = {}, None
    for line in block.splitlines():
        match = re.match(r"  (\w+)/", line)
        if match:
            current = match.group(1)
            listed[current] = set(re.findall(r"[a-z_]+", line[match.end() :]))
        elif current and line.startswith("    "):
            listed[current] |= set(re.findall(r"[a-z_]+", line))
        else:
            current = None
    assert set(listed) == {"core", "humanoid", *PAPERS, "baselines"}, sorted(listed)
    for package, names in listed.items():
        modules = {p.stem for p in (PACKAGE / package).glob("*.py") if p.stem != "__init__"}
        missing, extra = sorted(modules - names), sorted(names - modules)
        assert names == modules, f"{package}/: not listed {missing}, not modules {extra}"
