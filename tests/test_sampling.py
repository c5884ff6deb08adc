"""Sampled sweep axes (fcomp.experiment.sampling) and their robustness summary (fcomp.experiment.robust), issue 14."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from typer.testing import CliRunner

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.cli import app
from fcomp.errors import ParameterError
from fcomp.experiment.robust import quantiles, summary
from fcomp.sweep.runner import sweep
from fcomp.experiment.layout import SAMPLE, TableLayout


def _sampled(axes: dict, samples: int, seed: int = 1, table: dict | None = None, **extra):
    raw = {"name": "s", "base": {"solver.step": 1e-3, "solver.horizon": 2.0},
           "sweep": [{**axes, "samples": samples, "seed": seed}],
           "table": table or {"columns": "controller.Kp"}, **extra}  # the delay may be sampled
    return config.from_dict(raw)


def _draws(exp, axis: str) -> np.ndarray:
    section, name = axis.split(".")
    return np.array([getattr(getattr(r.params, section), name) for r in exp.runs])


@pytest.mark.parametrize("axis, spec, dist", [
    ("friction.Fc", {"uniform": [3.0, 5.0]}, stats.uniform(3.0, 2.0)),
    ("measurement.delay", {"normal": [0.2, 0.02]}, stats.norm(0.2, 0.02)),
    ("predictor.N", {"loguniform": [1.0, 100.0]}, stats.loguniform(1.0, 100.0)),
])
def test_samples_follow_their_distribution(axis, spec, dist):
    """Mean and variance within four standard errors of the distribution's (scipy.stats),
    and a Kolmogorov-Smirnov test that does not reject it at the 0.1 % level."""
    n = 4000
    x = _draws(_sampled({axis: spec}, n), axis)
    assert len(x) == n
    assert abs(x.mean() - dist.mean()) < 4 * dist.std() / math.sqrt(n)
    var_se = math.sqrt((dist.moment(4) - 4 * dist.mean() * dist.moment(3)
                        + 6 * dist.mean() ** 2 * dist.moment(2) - 3 * dist.mean() ** 4
                        - dist.var() ** 2) / n)  # the standard error of a sample variance
    assert abs(x.var(ddof=1) - dist.var()) < 4 * var_se
    assert stats.kstest(x, dist.cdf).pvalue > 1e-3


def test_draws_are_fixed_by_the_seed_and_independent_per_axis():
    axes = {"friction.Fc": {"uniform": [3.0, 5.0]}, "observer.k": [1, 3]}
    a, b = _sampled(axes, 50), _sampled(axes, 50)
    assert [r.run_hash for r in a.runs] == [r.run_hash for r in b.runs]
    assert not np.array_equal(_draws(a, "friction.Fc"), _draws(_sampled(axes, 50, seed=2),
                                                               "friction.Fc"))
    # every k meets the same draws: the listed axis varies slowest, the sample fastest
    fc = _draws(a, "friction.Fc")
    assert np.array_equal(fc[:50], fc[50:]) and [r.labels[SAMPLE] for r in a.runs[:3]] == [0, 1, 2]
    # another sampled axis leaves the draws of Fc alone; more samples keep the first ones
    more = _sampled({**axes, "measurement.delay": {"normal": [0.2, 0.01]}}, 80)
    assert np.array_equal(_draws(more, "friction.Fc")[:50], fc[:50])


def test_sampled_sweep_is_identical_on_one_and_two_workers(tmp_path):
    exp = _sampled({"friction.Fc": {"uniform": [3.0, 5.0]},
                    "measurement.delay": {"normal": [0.2, 0.02]}, "observer.k": [1, 3]}, 3,
                   table={"rows": ["observer.k"], "columns": "controller.Kp"})
    one = sweep(exp, tmp_path / "one", jobs=1)
    two = sweep(exp, tmp_path / "two", jobs=2)
    a, meta = store.read_table(one.out / "metrics.parquet")
    b, _ = store.read_table(two.out / "metrics.parquet")
    cols = [c for c in a.columns if c != "wall_time"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert meta["sampled"] and list(a[SAMPLE]) == [0, 1, 2, 0, 1, 2]
    np.testing.assert_array_equal(a["friction.Fc"], _draws(exp, "friction.Fc"))
    table, _ = store.read_table(one.out / "table.parquet")
    assert list(table["runs"]) == [3, 3] and "settling_time:median" in table


@pytest.mark.parametrize("axes, extra, needle", [
    ({"friction.Fc": {"uniform": [3.0, 5.0]}}, {}, "needs samples"),
    ({"friction.Fc": [3.0]}, {"samples": 3, "seed": 1}, "without a sampled axis"),
    ({"friction.Fc": {"gauss": [3.0, 1.0]}}, {"samples": 3, "seed": 1}, "allowed: uniform"),
    ({"friction.Fc": {"normal": [3.0, -1.0]}}, {"samples": 3, "seed": 1}, "std >= 0"),
    ({"friction.Fc": {"uniform": [5.0, 3.0]}}, {"samples": 3, "seed": 1}, "low < high"),
    ({"friction.Fc": {"uniform": [3.0]}}, {"samples": 3, "seed": 1}, "two finite numbers"),
    ({"friction.Fc": {"uniform": [3.0, 5.0]}}, {"samples": 0, "seed": 1}, "positive integer"),
    ({"friction.Fcc": {"uniform": [3.0, 5.0]}}, {"samples": 3, "seed": 1}, "friction.Fc"),
    ({"measurement.seed": {"uniform": [0, 5]}}, {"samples": 3, "seed": 1}, "measurement.seed"),
])
def test_bad_sampled_blocks_are_one_line_errors(axes, extra, needle):
    with pytest.raises(ParameterError, match=needle) as info:
        config.from_dict({"name": "s", "sweep": [{**axes, **extra}]}, where="c.toml")
    assert str(info.value).startswith("c.toml") and "\n" not in str(info.value)


def test_sampled_axes_cannot_be_table_axes_or_override_conditions():
    fc = {"friction.Fc": {"uniform": [3.0, 5.0]}, "observer.k": [1, 3]}
    with pytest.raises(ParameterError, match="is a sampled axis"):
        _sampled(fc, 3, table={"columns": "friction.Fc"})
    with pytest.raises(ParameterError, match="is a sampled axis"):
        _sampled(fc, 3, override=[{"where": {"friction.Fc": 4.0}, "set": {"observer.g": "abs"}}])
    ok = _sampled(fc, 3, override=[{"where": {"observer.k": 3}, "set": {"predictor.N": 10.0}}])
    assert [r.params.predictor.N for r in ok.runs] == [100.0] * 3 + [10.0] * 3


def test_quantiles_are_order_statistics_with_unsettled_times_as_inf():
    values = np.arange(1.0, 21.0)  # 20 runs: 1 .. 20
    assert quantiles(values, "iae") == {"q05": 1.0, "median": 10.0, "q95": 19.0}
    times = values.copy()
    times[-2:] = np.nan  # two runs of 20 never settled: the 95 % quantile is beyond them
    assert quantiles(times, "settling_time") == {"q05": 1.0, "median": 10.0, "q95": math.inf}
    assert quantiles(times, "steady_state")["q95"] == 18.0  # others: over the runs that have it


def test_summary_counts_diverged_and_unsettled_runs_per_cell():
    df = pd.DataFrame({
        "case": [None] * 6, "observer.k": [1.0] * 3 + [3.0] * 3,
        "measurement.delay": [0.1] * 6,
        "status": ["ok", "ok", "diverged", "ok", "ok", "ok"],
        "rise_time": [0.5, 0.6, np.nan, 0.7, 0.8, 0.9],
        "settling_time": [1.0, np.nan, np.nan, 2.0, 3.0, 4.0],
        "steady_state": [1.0, 0.9, np.nan, 1.0, 1.0, 1.0], SAMPLE: [0, 1, 2] * 2})
    s = summary(df, TableLayout(rows=("observer.k",)))
    assert list(s["runs"]) == [3, 3]
    assert s.loc[0, "diverged"] == pytest.approx(1 / 3)
    assert s.loc[0, "unsettled"] == pytest.approx(1 / 3) and s.loc[1, "unsettled"] == 0.0
    assert s.loc[0, "settling_time:median"] == math.inf  # 1 settled run of 3
    assert s.loc[1, "settling_time:median"] == 3.0 and s.loc[0, "steady_state:median"] == 0.9


def test_report_of_a_sampled_sweep(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\n[base]\n"solver.step" = 1e-3\n"solver.horizon" = 3.0\n'
                    '[[sweep]]\n"observer.k" = [1, 3]\n"friction.Fc" = { uniform = [3.0, 5.0] }\n'
                    'samples = 4\nseed = 7\n')
    runner = CliRunner()
    res = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["report", str(tmp_path / "o"), "--format", "markdown"])
    assert res.exit_code == 0 and "median [5 %, 95 %]" in res.output
    # 4 runs per cell, marked as too few for the 5 % / 95 % quantiles to be estimates
    assert "| k=1 | 0.1 | 4° |" in res.output, res.output
    assert "° fewer than 20 runs (2 of 2 cells)" in res.output


def test_the_example_of_docs_configs_loads():
    """The sampled config of docs/configs.md (a whole config, with the cases it names)
    expands as described."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "configs.md").read_text()
    block = text.split("## Sampled axes", 1)[1].split("```toml", 1)[1].split("```", 1)[0]
    raw = config.tomllib.loads(block)
    exp = config.from_dict(raw)
    assert len(exp.runs) == 2 * 200
    assert _draws(exp, "measurement.delay")[:200].tolist() == \
        _draws(exp, "measurement.delay")[200:].tolist()


def test_a_sweep_without_responses_keeps_none(tmp_path):
    exp = _sampled({"friction.Fc": {"uniform": [3.0, 5.0]}}, 2)
    s = sweep(exp, tmp_path, jobs=1, responses=False)
    assert s.ran == 2 and not (s.out / "responses").exists()
    assert len(list((s.out / "runs").glob("*.arrow"))) == 2
