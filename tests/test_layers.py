"""The package's shape (issue 20): its sub-packages import one way, down (the import-linter
contract of pyproject.toml), no two modules import each other through any chain, and
README's layout names every module."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import grimp

ROOT = Path(__file__).resolve().parents[1]
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
        "sys.exit(lint_imports_command())"]


def _lint(where: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*LINT, "--no-cache"], cwd=where, capture_output=True, text=True,
                          env={"PYTHONPATH": str(where), "PATH": "/usr/bin:/bin"}, timeout=300)


def test_the_layers_contract_is_kept():
    res = _lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "1 kept, 0 broken" in res.stdout


def test_the_contract_breaks_on_an_upward_import(tmp_path):
    """The contract can fail: the model importing the command line is reported."""
    shutil.copytree(ROOT / "fcomp", tmp_path / "fcomp",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    paper = tmp_path / "fcomp" / "model" / "paper.py"
    paper.write_text(paper.read_text() + "\nimport fcomp.cli  # an upward edge\n")
    res = _lint(tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "fcomp.model.paper -> fcomp.cli" in res.stdout


def _circles(graph: grimp.ImportGraph) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[set[str]] = []

    def visit(m: str) -> None:
        index[m] = low[m] = len(index)
        stack.append(m)
        on.add(m)
        for n in graph.find_modules_directly_imported_by(m):
            if n not in index:
                visit(n)
                low[m] = min(low[m], low[n])
            elif n in on:
                low[m] = min(low[m], index[n])
        if low[m] == index[m]:
            comp = set()
            while True:
                n = stack.pop()
                on.discard(n)
                comp.add(n)
                if n == m:
                    break
            if len(comp) > 1:
                out.append(comp)

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for m in sorted(graph.modules):
        if m not in index:
            visit(m)
    return out


def test_no_module_imports_itself_through_others():
    """No circle of imports, not even inside a sub-package (function-level and type-only
    imports count: they are edges a reader follows)."""
    graph = grimp.build_graph("fcomp", include_external_packages=False)
    # the package's __init__ names its lazy exports as strings, never as imports
    assert _circles(graph) == []


def test_circles_are_found():
    """The circle finder finds a circle of three modules."""

    class Graph:
        modules = {"a", "b", "c", "d"}
        edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}

        def find_modules_directly_imported_by(self, m):
            return self.edges.get(m, set())

    assert _circles(Graph()) == [{"a", "b", "c"}]


def test_readme_layout_names_every_module():
    """Every module of the package is named in README's layout, under its sub-package."""
    text = (ROOT / "README.md").read_text()
    layout = text[text.index("## Layout"):]
    layout = layout[:layout.index("```\n", layout.index("```text") + 7)]
    entries = re.split(r"\n(?=fcomp/)", layout[layout.index("fcomp/"):])
    named = {}
    for entry in entries:
        head = entry.split()[0]
        named[head] = set(re.findall(r"\b(\w+)(?:\.py|/)", entry[len(head):]))
    missing = []
    for path in sorted((ROOT / "fcomp").rglob("*.py")):
        rel = path.relative_to(ROOT)
        if rel.name in ("__init__.py", "__main__.py"):
            continue
        if len(rel.parts) == 2:
            ok = f"{rel.as_posix()}" in named
        else:  # a module of a sub-package, or a folder in it (blocks/, friction/)
            ok = rel.parts[2].removesuffix(".py") in named.get(f"fcomp/{rel.parts[1]}/", set())
        if not ok:
            missing.append(rel.as_posix())
    assert missing == []


def test_an_installed_copy_holds_every_package():
    """pyproject.toml lists the packages setuptools installs (a plain ``pip install .``,
    not the editable install of make): every folder of fcomp/ with an __init__.py is
    among them, or an installed fcomp fails at its first import of that package."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts)
               for p in (ROOT / "fcomp").rglob("__init__.py") if "__pycache__" not in p.parts}
    assert on_disk <= listed, sorted(on_disk - listed)
