"""The habits tools enforce, run by CI through the README's test command: ruff (lint and
format), mypy on the modules of the manual's API reference with every public function
there annotated, the manual's strict build, and user docs free of tracker references,
dated notes and paths outside the repository."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest
from paths import ROOT

pytestmark = pytest.mark.lint


def tool(name, *args):
    """Run a tool of this environment (its console script beside the interpreter)."""
    return subprocess.run(
        [str(Path(sys.executable).parent / name), *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )


def api_modules():
    """The modules the manual's API reference lists (``::: module`` in docs/api)."""
    names = []
    for page in sorted((ROOT / "docs" / "api").glob("*.md")):
        names += re.findall(r"^::: ([\w.]+)", page.read_text(), flags=re.M)
    return names


def test_ruff_lint_and_format_are_clean():
    lint = tool("ruff", "check", ".")
    assert lint.returncode == 0, lint.stdout[-3000:]
    fmt = tool("ruff", "format", "--check", ".")
    assert fmt.returncode == 0, fmt.stdout[-3000:]


def test_mypy_passes_on_the_api_modules():
    configured = re.findall(r'"(drake_flight/[\w/]+\.py)"', (ROOT / "pyproject.toml").read_text())
    listed = [m.replace(".", "/") + ".py" for m in api_modules()]
    assert sorted(configured) == sorted(listed), "mypy's files are the API reference's"
    result = tool("mypy")
    assert result.returncode == 0, result.stdout[-3000:]


def test_every_public_function_of_the_api_is_annotated():
    missing = []
    for module in api_modules():
        path = ROOT / (module.replace(".", "/") + ".py")
        for node in ast.parse(path.read_text()).body:
            functions = (
                [node]
                if isinstance(node, ast.FunctionDef)
                else [n for n in node.body if isinstance(n, ast.FunctionDef)]
                if isinstance(node, ast.ClassDef) and not node.name.startswith("_")
                else []
            )
            for f in functions:
                if f.name.startswith("_") and f.name != "__init__":
                    continue
                args = f.args.posonlyargs + f.args.args + f.args.kwonlyargs
                untyped = [
                    a.arg for a in args if a.annotation is None and a.arg not in ("self", "cls")
                ]
                if untyped or (f.returns is None and f.name != "__init__"):
                    missing.append(f"{module}.{f.name}: {untyped or 'return'}")
    assert not missing, "\n".join(missing)


def test_the_manual_builds_strictly(tmp_path):
    result = tool("mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site"))
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / "site" / "api" / "balancing" / "index.html").exists()


def test_user_docs_hold_no_tracker_references_dates_or_outside_paths():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    patterns = {
        "an issue number": r"(?i)issue\s*#?\d+|#\d{1,3}\b",
        "a dated note": r"(?i)\b(before|since|as of|until)\s+(january|february|march|"
        r"april|may|june|july|august|september|october|november|"
        r"december)\s+\d{4}",
        "a path outside the repository": r"\.\./shared",
    }
    found = [
        f"{page.relative_to(ROOT)}: {what}: {m.group(0)!r}"
        for page in pages
        for what, pattern in patterns.items()
        for m in re.finditer(pattern, page.read_text())
    ]
    assert not found, "\n".join(found)


def test_the_readmes_images_and_links_are_in_the_repository():
    """The front page's figures and links to the manual point at committed files (the
    manual's own links are checked by its strict build)."""
    text = (ROOT / "README.md").read_text()
    targets = [m.group(1) for m in re.finditer(r"\]\(([^)\s]+)\)", text)]
    local = [t.split("#")[0] for t in targets if not re.match(r"[a-z]+:|#", t)]
    assert local, "the README links to nothing in the repository"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, missing
    tracked = subprocess.run(
        ["git", "ls-files", *local], cwd=ROOT, capture_output=True, text=True
    ).stdout.split()
    if tracked or (ROOT / ".git").exists():  # a checkout: the files are committed too
        assert sorted(set(tracked)) == sorted(set(local)), set(local) - set(tracked)
