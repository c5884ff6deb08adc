"""The fcomp command line through typer's CliRunner: exit codes and one-line errors."""

from __future__ import annotations

import json
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from fcomp import __version__
from fcomp.cli import app
from fcomp.model.params import flatten

runner = CliRunner()


def test_version_and_help_with_examples():
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and __version__ in res.output
    for cmd in ("sweep", "report", "run", "plot", "check"):
        res = runner.invoke(app, [cmd, "--help"])
        assert res.exit_code == 0 and "Example" in res.output, cmd


def test_sweep_then_report(small_config, tmp_path):
    out = tmp_path / "res"
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(out), "--quiet"])
    assert res.exit_code == 0, res.output
    assert "10 runs: 10 ran" in res.output
    res = runner.invoke(app, ["report", str(out)])
    assert res.exit_code == 0 and "No friction exists" in res.output
    res = runner.invoke(app, ["report", str(out), "--format", "latex"])
    assert res.exit_code == 0 and "\\begin{tabular}" in res.output
    res = runner.invoke(app, ["check", str(out), "--baseline", str(out)])
    assert res.exit_code == 0 and "within tolerance" in res.output


@pytest.mark.parametrize(
    "text, needles",
    [
        ('name = "x"\n[base]\n"observr.k" = 1\n', ["observr.k", "observer.k"]),
        ('name = "x"\n[base]\n"predictor.name" = "rk4"\n', ["predictor.name", "pade1"]),
        ('name = "x"\n[base\n', ["TOML syntax error", "line 2"]),
        ('name = "x"\n[base]\n"predictor.N" = 0\n', ["predictor.N", "greater than 0"]),
        ('name = "x"\n[[sweep]]\n"observer.k" = [1, 1]\n', ["duplicate run"]),
        ('name = "x"\n[base]\n"observer.k" = "3"\n', ["observer.k", "valid number"]),
        ('name = ".."\n', ["name"]),
        ('name = "x"\nsweep = []\n', ["sweep"]),
        ('name = "x"\n[cases.a]\n"observer.kk" = 1\n', ["cases.a", "observer.kk"]),
        ('name = "x"\n[[sweep]]\ncase = [{a = 1}]\n', ["not a single value"]),
        ('name = "x"\n[table]\nrows = ["observer.kk"]\n', ["table", "observer.k"]),
        ('name = "x"\n[table]\nmetrics = ["rise"]\n', ["rise_time"]),
        ('name = "x"\n[table]\nlegend = 1\n', ["table.legend"]),
        ('name = "x"\n[[sweep]]\n"observer.k" = [1, 2]\n"predictor.N" = [1, 2]\n'
         '[table]\nrows = ["observer.k"]\n', ["same cell"]),
        ('name = "x"\n[[sweep]]\n"observer.k" = [1, 2]\n[[override]]\n'
         'where = { "predictor.N" = 1 }\nset = { "observer.g" = "abs" }\n', ["not a sweep axis"]),
        ('name = "x"\n[[sweep]]\n"observer.k" = [1, 2]\n[[override]]\n'
         'where = { "observer.k" = 3 }\nset = { "observer.g" = "abs" }\n', ["matches no run"]),
        ('name = "x"\n[[override]]\nwhere = {}\nset = { "observer.gg" = 1 }\n',
         ["override[0].set", "observer.g"]),
        ('name = "x"\n[base]\n"reference.amplitude" = inf\n', ["reference.amplitude"]),
        ('name = "x"\n[base]\n"solver.horizon" = 1e-5\n', ["solver.step"]),
        ('name = "x"\n[base]\n"solver.horizon" = 5e4\n', ["solver.log_interval"]),
        ('name = "x"\n[base]\n"solver.horizon" = 1e6\n', ["solver.horizon", "1e+10 steps"]),
        ('name = "x"\n[base]\n"solver.horizon" = 1e12\n', ["solver.step", "advance time"]),
        ('name = "x"\n[[sweep]]\n"measurement.delay" = 0.1\n', ["non-empty list"]),
    ],
)
def test_config_errors_exit_2_with_one_line(tmp_path, text, needles):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "res"
    res = runner.invoke(app, ["sweep", str(path), "--out", str(out)])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0], res.output
    assert all(n in lines[0] for n in needles), lines[0]
    assert "Traceback" not in res.output and not out.exists()


def test_check_refuses_a_missing_baseline(small_config, tmp_path):
    out = tmp_path / "res"
    runner.invoke(app, ["sweep", str(small_config), "--out", str(out), "--quiet"])
    res = runner.invoke(app, ["check", str(out), "--baseline", str(tmp_path / "none")])
    assert res.exit_code == 2 and "baseline" in res.output


KEYS = ["observer.k", "plant.M", "predictor.N", "measurement.delay", "friction.model",
        "predictor.name", "solver.step", "observer.kk", "nonsense", "controller.Kv"]
BAD_VALUES = ['-1', '0', '"abc"', 'true', '[1, 2]', '{ a = 1 }', 'nan', '-inf', '"pade9"']


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(KEYS), value=st.sampled_from(BAD_VALUES),
       where=st.sampled_from(["base", "sweep", "cases"]))
def test_random_invalid_configs_exit_2_without_traceback(tmp_path, key, value, where):
    import fcomp.experiment.config as cfg

    text = {"base": f'name = "p"\n[base]\n"{key}" = {value}\n',
            "sweep": f'name = "p"\n[[sweep]]\n"{key}" = [{value}]\n',
            "cases": f'name = "p"\n[cases.c]\n"{key}" = {value}\n[[sweep]]\ncase = ["c"]\n'}[where]
    path = tmp_path / "p.toml"
    path.write_text(text)
    try:
        exp = cfg.load(path)
    except cfg.ParameterError:
        exp = None
    if exp is not None:  # a valid combination (k = 0, say): the value reached every run
        parsed = tomllib.loads(f"v = {value}")["v"]
        assert all(flatten(r.params)[key] == parsed for r in exp.runs), (key, value)
        return
    res = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and len(res.output.strip().splitlines()) == 1


def test_unwritable_results_dir_fails_before_any_run(small_config, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(blocker / "res")])
    assert res.exit_code == 2 and "not writable" in res.output


def test_unknown_backend_and_format(small_config, tmp_path):
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(tmp_path),
                              "--backend", "mpi"])
    assert res.exit_code == 2 and "loky" in res.output
    res = runner.invoke(app, ["report", str(tmp_path), "--format", "html"])
    assert res.exit_code == 2 and "markdown" in res.output


def test_run_prints_json_metrics_and_rejects_bad_sets(tmp_path):
    res = runner.invoke(app, ["run", "--set", "friction.model=none",
                              "--set", "observer.compensation=false",
                              "--set", "controller.Kp=4", "--set", "controller.Kv=20",
                              "--set", "reference.filter=false", "--set", "solver.horizon=4",
                              "--json", "--plot", str(tmp_path / "run.png")])
    assert res.exit_code == 0, res.output
    m = json.loads(res.output)
    assert m["status"] == "ok" and m["rise_time"] == pytest.approx(0.568, abs=2e-3)
    assert (tmp_path / "run.png").stat().st_size > 1000
    res = runner.invoke(app, ["run", "--set", "observer.kk=3"])
    assert res.exit_code == 2 and "observer.k" in res.output


def test_failed_runs_exit_1_with_summary(tmp_path):
    path = tmp_path / "div.toml"
    path.write_text('name = "div"\n[base]\n"solver.step" = 1e-3\n"solver.horizon" = 1.0\n'
                    '[[sweep]]\n"solver.bound" = [0.1, 1e6]\n[table]\nrows = ["solver.bound"]\n')
    res = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "r"), "--quiet"])
    assert res.exit_code == 1 and "1 failed" in res.output and "diverged" in res.output


@pytest.mark.parametrize(
    "text, needles",
    [
        (b'name = "x"\n\xff\xfe = 1\n', ["not UTF-8", "0xff"]),
        (b'name = "x"\n[[sweep]]\n"observer.k" = [1, 2]\n[[override]]\n'
         b'wher = { "observer.k" = 1 }\nset = { "predictor.N" = 3 }\n',
         ["override[0].wher", "where"]),
        (b'name = "x"\n[cases.a]\n"observer.k" = 2\n[[sweep]]\ncas = ["a"]\n',
         ["sweep[0]", "'cas'", "did you mean: case"]),
        (b'name = "x"\n[base]\n"solver.horizon" = 1e-5\n', ["shorter than one step"]),
    ],
)
def test_config_errors_name_the_typo(tmp_path, text, needles):
    """Bytes that are not UTF-8, a misspelled section key (reported as the unknown key,
    not as the missing one), the `case` axis among the suggestions."""
    path = tmp_path / "bad.toml"
    path.write_bytes(text)
    res = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "res")])
    lines = res.output.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1, res.output
    assert all(n in lines[0] for n in needles), lines[0]


def test_unreadable_results_exit_2_with_one_line(tmp_path):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "metrics.parquet").write_text("not parquet")
    for cmd in ("report", "check"):
        res = runner.invoke(app, [cmd, str(tmp_path)])
        lines = res.output.strip().splitlines()
        assert res.exit_code == 2 and len(lines) == 1, res.output
        assert "metrics.parquet" in lines[0] and "Traceback" not in res.output


def test_truncated_run_file_is_redone_and_timeseries_fill_in(small_config, tmp_path):
    """A run file cut short (a crash of the machine between write and rename reaching the
    disk) is not a finished run: the next sweep redoes it. A rerun with --timeseries
    redoes the runs whose series are missing."""
    out = tmp_path / "res"
    assert runner.invoke(app, ["sweep", str(small_config), "--out", str(out), "--quiet"]).exit_code == 0
    run_files = sorted((out / "small" / "runs").glob("*.arrow"))
    run_files[0].write_bytes(b"")
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(out), "--quiet"])
    assert res.exit_code == 0 and "1 ran, 9 already done" in res.output, res.output
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(out), "--quiet",
                              "--timeseries"])
    assert res.exit_code == 0 and "10 ran" in res.output, res.output
    assert len(list((out / "small" / "timeseries").glob("*.parquet"))) == 10


def test_run_refuses_an_unwritable_plot_path_before_simulating(tmp_path):
    res = runner.invoke(app, ["run", "--plot", str(tmp_path / "missing" / "x.png")])
    assert res.exit_code == 2
    assert "--plot" in res.output and "status" not in res.output


def test_check_all_lists_every_cell(small_config, tmp_path):
    out = tmp_path / "res"
    assert runner.invoke(app, ["sweep", str(small_config), "--out", str(out), "--quiet"]).exit_code == 0
    some = runner.invoke(app, ["check", str(out)]).output.splitlines()
    every = runner.invoke(app, ["check", str(out), "--all"]).output.splitlines()
    counted = next(line for line in every if "cells within tolerance" in line)
    n_in, n_all = (int(x) for x in counted.split(": ")[1].split()[0].split("/"))
    listed = [line for line in every if line.startswith(("  within", "  outside"))]
    assert len(listed) == n_all
    assert sum(line.startswith("  outside") for line in some) == n_all - n_in


def test_a_parquet_file_that_is_not_an_fcomp_result_exits_2(tmp_path):
    import pandas as pd

    (tmp_path / "x").mkdir()
    pd.DataFrame({"a": [1]}).to_parquet(tmp_path / "x" / "metrics.parquet")
    res = runner.invoke(app, ["report", str(tmp_path)])
    assert res.exit_code == 2 and "not an fcomp result" in res.output


def test_sweep_restores_the_sigterm_handler(small_config, tmp_path):
    import signal

    before = signal.getsignal(signal.SIGTERM)
    res = runner.invoke(app, ["sweep", str(small_config), "--out", str(tmp_path / "r"),
                              "--quiet", "--backend", "sequential"])
    assert res.exit_code == 0
    assert signal.getsignal(signal.SIGTERM) is before
