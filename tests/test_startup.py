"""First contact with the command line (issue 13): cheap imports, help, version, the
configs shipped as package data, and the packaging that ships them."""

from __future__ import annotations

import fnmatch
import json
import os
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fcomp.cli import app
from fcomp.model.registry import BACKENDS, REPORT_FORMATS

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
COMMANDS = ("sweep", "run", "report", "check", "plot", "configs", "clean", "info", "show")


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", f"{code}\nimport sys, json\n"
                          "print(json.dumps(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    return set(json.loads(out.stdout))


@pytest.mark.parametrize("code", ["import fcomp.cli", "import fcomp",
                                  "from fcomp.cli import app"])
def test_the_command_line_imports_no_heavy_module(code):
    """--help must not pay for numba, pandas, pyarrow or matplotlib: each command imports
    them itself (bench/cli_startup.py measures the CPU time)."""
    heavy = {"numba", "pandas", "pyarrow", "matplotlib"}
    assert not heavy & _modules_after(code)


def test_a_worker_runs_a_task_without_pandas_or_pyarrow():
    """What a worker imports to run a task (the task's function, the Run it unpickles, its
    start-up hook) leaves out the driver's table and file libraries (issue 15: a worker's
    start is part of every sweep on workers)."""
    code = ("import fcomp.sweep.task, fcomp.sweep.workers, fcomp.experiment.config\n"
            "from fcomp.sweep.task import run_one\nfrom fcomp.experiment import config\n"
            "run_one(config.Run({}, fcomp.model.params.make_params({'solver.horizon': 0.01}), 'x'))")
    assert not {"pandas", "pyarrow", "matplotlib"} & _modules_after(code)


def test_the_package_keeps_simulate_a_function_whatever_is_imported_first():
    """Importing the module fcomp.sim.simulate leaves ``fcomp.simulate`` the function."""
    code = ("import fcomp.sweep.runner\nfrom fcomp import simulate, SimResult, __version__\n"
            "assert callable(simulate) and simulate.__name__ == 'simulate', simulate\n"
            "assert SimResult.__name__ == 'SimResult'\nprint(__version__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_version_is_written_once_in_pyproject():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert metadata.version("fcomp") == declared
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"fcomp {declared}"
    res = subprocess.run([sys.executable, "-m", "fcomp", "--version"], capture_output=True,
                         text=True)
    assert res.returncode == 0 and res.stdout.strip() == f"fcomp {declared}"


def test_license_file_is_the_one_pyproject_names():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license-files"] == ["LICENSE"]
    assert "MIT License" in (ROOT / "LICENSE").read_text()


@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_every_command_has_short_help_with_an_example(command):
    args = ([command] if command else []) + ["-h"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "Usage:" in res.output and ("Example" in res.output or command is None)


def test_help_lists_the_choices_and_keeps_brackets():
    sweep = runner.invoke(app, ["sweep", "--help"]).output
    assert "|".join(BACKENDS) in sweep
    report = runner.invoke(app, ["report", "--help"]).output
    assert "|".join(REPORT_FORMATS) in report
    assert "[base]" in runner.invoke(app, ["run", "--help"]).output
    res = runner.invoke(app, ["report", ".", "--format", "html"])
    assert res.exit_code == 2 and "html" in res.output


def test_shell_completion_can_be_shown_and_installed():
    # the console script in a process of its own, as a shell runs it. With shellingham
    # installed, typer makes --show-completion a flag and looks for the shell among the
    # process's ancestors ("bash" is then an ignored argument), so that the test depended
    # on what started pytest ("Shell  not supported", exit 1, under a parent that is no
    # shell); typer's own test switch makes the option take the shell's name instead
    fcomp = Path(sys.executable).with_name("fcomp")
    env = {**os.environ, "_TYPER_COMPLETE_TEST_DISABLE_SHELL_DETECTION": "1"}
    res = subprocess.run([str(fcomp), "--show-completion", "bash"], capture_output=True,
                         text=True, timeout=60, env=env)
    assert res.returncode == 0 and "complete -o default -F _fcomp_completion fcomp" in res.stdout, \
        res.stderr
    assert "--install-completion" in runner.invoke(app, ["--help"]).output


def test_configs_lists_every_shipped_config():
    on_disk = sorted(p.relative_to(ROOT / "configs").with_suffix("").as_posix()
                     for p in (ROOT / "configs").rglob("*.toml"))
    res = runner.invoke(app, ["configs"])
    assert res.exit_code == 0
    listed = [line.split()[0] for line in res.output.splitlines()]
    assert listed == on_disk
    assert "Table 3: velocity predictors under LuGre friction" in res.output


def test_a_shipped_config_is_found_by_name_outside_the_checkout(tmp_path):
    res = subprocess.run([sys.executable, "-m", "fcomp", "sweep", "table3", "--dry-run",
                          "--out", "res"], capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("table3: 42 runs; 42 to run")
    assert not (tmp_path / "res").exists()  # a dry run writes nothing
    res = runner.invoke(app, ["sweep", "table9", "--dry-run"])
    assert res.exit_code == 2 and "table3" in res.output and "fcomp configs" in res.output


def test_every_config_file_is_package_data():
    """pyproject ships configs/ as fcomp.configs: each .toml below it matches a glob."""
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert tool["package-dir"]["fcomp.configs"] == "configs"
    for path in (ROOT / "configs").rglob("*.toml"):
        rel = path.relative_to(ROOT / "configs")
        package = ".".join(["fcomp.configs", *rel.parent.parts])
        assert package in tool["packages"], package
        globs = tool["package-data"].get(package, [])
        assert any(fnmatch.fnmatch(rel.name, g) for g in globs), rel


def test_no_module_imports_fcntl_at_module_level():
    """fcntl exists on POSIX only: a module-level import would stop fcomp from importing on
    Windows (the locks of fcomp.sweep.outdir import it where they take a lock)."""
    import ast

    for path in sorted((ROOT / "fcomp").rglob("*.py")):
        tree = ast.parse(path.read_text())
        names = {a.name for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))
                 for a in (node.names if isinstance(node, ast.Import) else [ast.alias(node.module or "")])}
        assert "fcntl" not in names, path
