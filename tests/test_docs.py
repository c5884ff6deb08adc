"""Every example in README.md and docs/*.md runs as written and shows what it claims.

An example is a fenced block:

- ```pycon: a doctest (``>>>`` lines and the output they print), run with doctest's checker
  (``...`` matches anything);
- ```console: ``$ command`` lines, each followed by the output it prints (stdout and
  stderr as a terminal shows them, the progress lines that a terminal draws as a transient
  bar left out); a command with no output shown must only succeed.

The blocks of one kind in one file run in order, in a fresh directory that holds the
checkout's configs/ and docs/ and a copy of the committed results' tables, so that a later block may read what an earlier one wrote
(a Python example does not rely on a console one). Set-up instructions that a test cannot
run (``make``, ``pip install``, a Dask scheduler on other machines) are fenced as ```sh and
not run. The console examples run whole sweeps: slow.
"""

from __future__ import annotations

import doctest
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w+)\n(.*?)^```$", re.S | re.M)
PROGRESS = re.compile(r"^sweep: \d+/\d+ runs done")
CHECKER = doctest.OutputChecker()
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def blocks(path: Path) -> list[tuple[str, str]]:
    """(language, text) of every fenced block of a Markdown file."""
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(path.read_text())]


def commands(text: str) -> list[tuple[str, str]]:
    """(command, expected output) of each ``$`` line of a console block."""
    out: list[tuple[str, list[str]]] = []
    for line in text.splitlines():
        if line.startswith("$ "):
            out.append((line[2:], []))
        elif out:
            out[-1][1].append(line)
    return [(cmd, "\n".join(lines).strip() + "\n" if any(lines) else "") for cmd, lines in out]


@pytest.fixture
def sandbox(tmp_path: Path) -> Path:
    """A directory with the checkout's configs/ and docs/ and a copy of the committed
    results' tables (examples may write there)."""
    for name in ("configs", "docs"):
        (tmp_path / name).symlink_to(ROOT / name)
    for table in (ROOT / "results").glob("*/*.parquet"):
        target = tmp_path / "results" / table.parent.name / table.name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(table, target)
    return tmp_path


def _run_console(text: str, cwd: Path) -> None:
    for cmd, expected in commands(text):
        argv = shlex.split(cmd, comments=True)
        assert argv[0] in ("fcomp", "python"), f"not an fcomp example: {cmd}"
        argv = [sys.executable, "-m", "fcomp", *argv[1:]] if argv[0] == "fcomp" else \
            [sys.executable, *argv[1:]]
        res = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=900,
                             env={**os.environ, "COLUMNS": "100"})
        shown = "".join(line + "\n" for line in (res.stdout + res.stderr).splitlines()
                        if not PROGRESS.match(line))
        assert res.returncode == 0, f"$ {cmd}\n{shown}"
        if expected:
            assert CHECKER.check_output(expected, shown, FLAGS), \
                f"$ {cmd}\nexpected:\n{expected}\ngot:\n{shown}"


def _run_pycon(text: str, cwd: Path, name: str) -> None:
    test = doctest.DocTestParser().get_doctest(text, {}, name, name, 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    old = Path.cwd()
    os.chdir(cwd)
    try:
        runner.run(test)
    finally:
        os.chdir(old)
    assert runner.failures == 0, f"{name}: {runner.failures} doctest failures (see above)"


def _ids(paths: list[Path]) -> list[str]:
    return [p.relative_to(ROOT).as_posix() for p in paths]


def test_examples_are_fenced_as_runnable_or_as_instructions():
    """No example hides in an indented block or an unknown fence: it would never run."""
    for path in DOCS:
        langs = {lang for lang, _ in blocks(path)}
        assert langs <= {"pycon", "console", "sh", "toml", "text"}, (path, langs)
        for lang, text in blocks(path):
            if lang == "console":
                assert commands(text), (path, text[:60])
            if lang == "sh":
                assert all(line.split()[0] in {"make", "pip", "dask", "export", "#", "git",
                                               "python"}
                           for line in text.splitlines() if line.strip()), (path, text)


PYCON = [p for p in DOCS if any(lang == "pycon" for lang, _ in blocks(p))]
CONSOLE = [p for p in DOCS if any(lang == "console" for lang, _ in blocks(p))]


@pytest.mark.parametrize("path", PYCON, ids=_ids(PYCON))
def test_python_examples(path, sandbox):
    for lang, text in blocks(path):
        if lang == "pycon":
            _run_pycon(text, sandbox, path.name)


@pytest.mark.slow
@pytest.mark.parametrize("path", CONSOLE, ids=_ids(CONSOLE))
def test_command_line_examples(path, sandbox):
    for lang, text in blocks(path):
        if lang == "console":
            _run_console(text, sandbox)
