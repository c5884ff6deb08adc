"""``fcomp sweep --check-step`` (fcomp.experiment.stepcheck): each run again at half its step, the
difference per metric in metrics.parquet, the cells that move marked in the report.

The expected differences come from two independent sweeps of the same config, one at h and
one with ``--set solver.step=h/2``; the frictionless loop is linear and smooth, so RK4's
error there is O(h^4) and its metrics must not move; plain rk4 with sign friction and the
sgn(v_o) compensation of the no-prediction row is the run the step-halving study
(bench/step_halving.py) found not converged.
"""

from __future__ import annotations

import math

import pandas as pd
import pytest
from typer.testing import CliRunner

from fcomp.cli import app
from fcomp.experiment.config import load
from fcomp.errors import ParameterError
from fcomp.model.params import MAX_STEPS
from fcomp.report.textgrid import STEP_MARK
from fcomp.sweep.runner import step_checks, sweep
from fcomp.experiment.stepcheck import STEP_TOLERANCE, SUFFIX, halved, step_diff

runner = CliRunner()

H = 1e-3
CONFIG = f"""
name = "halving"
paper_table = 2
[base]
"friction.model" = "coulomb"
"controller.Kp" = 4.0
"controller.Kv" = 20.0
"reference.filter" = false
"solver.step" = {H}
"solver.horizon" = 10.0
[cases.no_friction]
"friction.model" = "none"
"observer.compensation" = false
[cases.none]
"observer.compensation" = true
"predictor.name" = "none"
[[sweep]]
case = ["no_friction"]
"measurement.delay" = [0.1, 0.3]
[[sweep]]
case = ["none"]
"observer.k" = [1]
"measurement.delay" = [0.1, 0.3]
[table]
rows = ["case", "observer.k"]
"""
METRICS = ("rise_time", "settling_time", "steady_state")


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    """(metrics at h with the step differences, metrics of a separate sweep at h/2)."""
    root = tmp_path_factory.mktemp("stepcheck")
    path = root / "halving.toml"
    path.write_text(CONFIG)
    result = runner.invoke(app, ["sweep", str(path), "--out", str(root / "out"),
                                 "--check-step", "--quiet", "--jobs", "1"])
    assert result.exit_code == 0, result.output
    assert "4 runs and 4 at half the step: 8 ran" in result.output
    ours = pd.read_parquet(root / "out" / "halving" / "metrics.parquet")
    half = sweep(load(path, base={"solver.step": H / 2}), root / "alone", jobs=1)
    alone = pd.read_parquet(half.out / "metrics.parquet")
    return root, ours, alone


def test_differences_are_those_of_a_separate_half_step_sweep(checked):
    _, ours, alone = checked
    key = ["case", "measurement.delay"]
    both = ours.merge(alone, on=key, suffixes=("", "_half"))
    assert len(both) == 4
    for m in METRICS:
        expected = both[m + "_half"] - both[m]
        assert (both[m + SUFFIX] - expected).abs().max() == 0.0, m


def test_smooth_loop_does_not_move_and_the_sign_switched_one_does(checked):
    _, ours, _ = checked
    smooth = ours[ours["case"] == "no_friction"]
    for m in METRICS:  # O(h^4): far below the tolerance
        assert smooth[m + SUFFIX].abs().max() < 1e-6, m
    switched = ours[(ours["case"] == "none") & (ours["measurement.delay"] == 0.3)].iloc[0]
    assert abs(switched["settling_time" + SUFFIX]) > STEP_TOLERANCE["settling_time"]


def test_report_marks_exactly_the_cells_that_move(checked):
    root, ours, _ = checked
    result = runner.invoke(app, ["report", str(root / "out"), "--format", "csv"])
    assert result.exit_code == 0, result.output
    cells = pd.read_csv(pd.io.common.StringIO(result.output))
    moved = {(r.case, r["measurement.delay"], m) for _, r in ours.iterrows() for m in METRICS
             if abs(r[m + SUFFIX]) > STEP_TOLERANCE[m]}
    assert moved  # the fixture's sign-switched run
    flagged = {(c.case, c.column, c.metric) for c in cells.itertuples()
               if abs(c.step_diff) > STEP_TOLERANCE[c.metric]}
    assert flagged == moved
    text = runner.invoke(app, ["report", str(root / "out")]).output
    assert text.count(STEP_MARK) == len(moved) + 1  # the cells and the note under them
    assert f"{len(moved)} of 12 checked cells are not converged" in text


def test_a_later_sweep_without_the_check_keeps_the_differences(checked):
    root, ours, _ = checked
    result = runner.invoke(app, ["sweep", str(root / "halving.toml"), "--out",
                                 str(root / "out"), "--quiet"])
    assert result.exit_code == 0, result.output
    again = pd.read_parquet(root / "out" / "halving" / "metrics.parquet")
    pd.testing.assert_series_equal(again["steady_state" + SUFFIX], ours["steady_state" + SUFFIX])


def test_step_diff_of_missing_values():
    assert step_diff(1.0, 1.25) == 0.25
    assert math.isnan(step_diff(math.nan, math.nan))  # never settles at either step
    assert step_diff(1.0, math.nan) == math.inf == step_diff(math.nan, 2.0)


def test_halved_run_is_a_run_of_its_own(tmp_path):
    path = tmp_path / "halving.toml"
    path.write_text(CONFIG)
    run = load(path).runs[0]
    half = halved(run)
    assert half.params.solver.step == H / 2 and half.labels == run.labels
    assert half.run_hash != run.run_hash and half.metrics == run.metrics
    assert halved(run).run_hash == half.run_hash  # the same check is found again


def test_a_step_that_cannot_be_halved_is_a_config_error(tmp_path):
    path = tmp_path / "halving.toml"
    h = 10.0 / MAX_STEPS  # the limit exactly: half of it is twice the limit's steps
    path.write_text(CONFIG.replace(f'"solver.step" = {H}', f'"solver.step" = {h}')
                    .replace('"measurement.delay" = [0.1, 0.3]', '"measurement.delay" = [0.0]'))
    with pytest.raises(ParameterError, match=r"--check-step: run \[case=no_friction.*solver"):
        step_checks(load(path).runs)
    result = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "out"),
                                 "--check-step"])
    assert result.exit_code == 2
    assert result.output.count("\n") == 1 and "--check-step" in result.output


def test_clean_keeps_the_half_step_runs(checked):
    root, ours, _ = checked
    result = runner.invoke(app, ["clean", str(root / "out")])
    assert result.exit_code == 0, result.output
    assert result.output.startswith("0 files"), result.output
    assert ours["step_check_hash"].notna().all()
