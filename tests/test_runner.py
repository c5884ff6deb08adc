"""The sweep runner and its tables, through the library API (issue 3, 6)."""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pyarrow.feather as feather
import pyarrow.parquet as pq
import pytest
from scipy import signal

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.errors import ParameterError
from fcomp.sim.metrics import settling_time
from fcomp.report.tables import report
from fcomp.report.reproduce import check
from fcomp.sweep.runner import sweep


def test_sweep_writes_typed_rows_and_paper_layout(small_config, tmp_path):
    exp = config.load(small_config)
    assert len(exp.runs) == 10
    s = sweep(exp, tmp_path / "out", jobs=2)
    assert (s.total, s.ran, s.skipped, s.failed) == (10, 10, 0, ())
    table = pq.read_table(s.out / "metrics.parquet")
    schema = table.schema
    assert str(schema.field("case").type).startswith("dictionary")
    assert str(schema.field("predictor.name").type).startswith("dictionary")
    assert schema.field("observer.k").type == "double"
    assert schema.field("rise_time").type == "double"
    df, meta = store.read_table(s.out / "metrics.parquet")
    assert 'name = "small"' in meta["config"] and meta["complete"]
    assert set(df["status"]) == {"ok"}
    assert df["run_hash"].is_unique
    # the override reached exactly its cell
    n1 = df[(df["case"] == "pade1") & (df["observer.k"] == 5) & (df["measurement.delay"] == 0.2)]
    assert list(n1["predictor.N"]) == [1.0]
    assert (df["predictor.N"] == 1.0).sum() == 1
    wide, _ = store.read_table(s.out / "table.parquet")
    assert list(wide["row"]) == ["No friction exists", "Cancellation with exactly known v(t), k=1",
                                 "1st order Pade inverse, k=1",
                                 "Cancellation with exactly known v(t), k=5",
                                 "1st order Pade inverse, k=5"]
    assert list(wide.columns[-6:]) == ["rise_time@0.1", "rise_time@0.2", "settling_time@0.1",
                                       "settling_time@0.2", "steady_state@0.1",
                                       "steady_state@0.2"]
    # Kp = 4, Kv = 20 without the filter: 10-90 % rise time of 80/((s+4)(s+20)) is 0.568 s
    assert wide.loc[0, "rise_time@0.1"] == pytest.approx(0.568, abs=2e-3)


def test_rerun_skips_done_runs_and_force_reruns(small_config, tmp_path):
    exp = config.load(small_config)
    first = sweep(exp, tmp_path, jobs=2)
    again = sweep(exp, tmp_path, jobs=2)
    assert (again.ran, again.skipped) == (0, 10)
    forced = sweep(exp, tmp_path, jobs=1, force=True)
    assert forced.ran == 10
    a, _ = store.read_table(first.out / "metrics.parquet")
    b, _ = store.read_table(forced.out / "metrics.parquet")
    cols = [c for c in a.columns if c != "wall_time"]
    pd.testing.assert_frame_equal(a[cols], b[cols])


def test_changed_metric_conventions_remeasure_without_simulating(small_config, tmp_path):
    """metrics.* is not part of a run's identity: a new settling band re-measures the stored
    responses (no run simulated) and gives what a fresh sweep at that band gives."""
    exp = config.load(small_config)
    first = sweep(exp, tmp_path / "a", jobs=1)
    assert first.remeasured == 0
    base, _ = store.read_table(first.out / "metrics.parquet")  # at the config's 2 % band
    tighter = config.load(small_config, base={"metrics.settle_band": 0.005})
    assert [r.run_hash for r in tighter.runs] == [r.run_hash for r in exp.runs]
    again = sweep(tighter, tmp_path / "a", jobs=1)
    assert (again.ran, again.remeasured, again.skipped) == (0, 10, 0)
    fresh = sweep(tighter, tmp_path / "b", jobs=1)
    assert (fresh.ran, fresh.remeasured) == (10, 0)
    a, _ = store.read_table(again.out / "metrics.parquet")
    b, _ = store.read_table(fresh.out / "metrics.parquet")
    cols = [c for c in a.columns if c != "wall_time"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert set(a["metrics.settle_band"]) == {0.005}
    settled = base["settling_time"].notna() & a["settling_time"].notna()
    assert settled.sum() >= 6
    assert (a["settling_time"][settled] > base["settling_time"][settled]).all()


def test_one_and_two_workers_give_identical_tables(small_config, tmp_path):
    exp = config.load(small_config)
    one = sweep(exp, tmp_path / "one", jobs=1)
    two = sweep(exp, tmp_path / "two", jobs=2, backend="loky")  # auto would run it in-process
    assert (one.backend, two.backend, two.workers) == ("sequential", "loky", 2)
    a, _ = store.read_table(one.out / "table.parquet")
    b, _ = store.read_table(two.out / "table.parquet")
    pd.testing.assert_frame_equal(a, b)


def test_diverged_and_unsettled_runs_are_rows_not_crashes(tmp_path):
    exp = config.from_dict({
        "name": "bad",
        "base": {"solver.step": 1e-3, "friction.model": "none",
                 "observer.compensation": False},
        "sweep": [{"solver.bound": [0.5, 1e6], "solver.horizon": [0.3, 3.0]}],
        "table": {"rows": ["solver.bound", "solver.horizon"]},
    })
    s = sweep(exp, tmp_path, jobs=1)
    df, _ = store.read_table(s.out / "metrics.parquet")
    diverged = df[df["solver.bound"] == 0.5]
    assert set(diverged["status"]) == {"diverged"} and len(s.failed) == 2
    assert diverged["rise_time"].isna().all() and (diverged["t_fail"] > 0).all()
    ok = df[df["solver.bound"] == 1e6].set_index("solver.horizon")
    assert math.isnan(ok.loc[0.3, "settling_time"])  # still rising at 0.3 s: no made-up time
    # 2 % settling of eq. (63) times H_p(s) (Kp = 5, Kv = 15, w_pc = 3), by scipy
    t = np.linspace(0, 3.0, 30001)
    y = signal.step(signal.lti([225.0], np.polymul(np.polymul([1, 5], [1, 15]), [1, 3])), T=t)[1]
    assert ok.loc[3.0, "settling_time"] == pytest.approx(settling_time(t, y, y[-1]), abs=2e-3)


def test_bad_configs_name_file_and_key(tmp_path):
    cases = {
        'name = "x"\n[base]\n"observer.kk" = 1\n': "observer.kk",
        'name = "x"\n[base]\n"friction.model" = "lugr"\n': "lugre",
        'name = "x"\n[[sweep]]\n"measurement.delay" = []\n': "non-empty",
        'name = "x"\n[[sweep]]\n"observer.k" = [1, 1]\n': "duplicate run",
        'name = "x"\n[[sweep]]\ncase = ["exact"]\n': "unknown case",
        'name = "x"\nsweeep = 1\n': "sweep",
        'name = "x"\n[base]\n"plant.M" = -5\n': "plant.M",
        'name = "x"\n[base\n': "line 2",
    }
    for text, needle in cases.items():
        path = tmp_path / "c.toml"
        path.write_text(text)
        with pytest.raises(ParameterError) as info:
            config.load(path)
        msg = str(info.value)
        assert str(path) in msg and needle in msg and "\n" not in msg, msg


def test_report_and_check_against_the_paper(small_config, tmp_path):
    sweep(config.load(small_config), tmp_path, jobs=2)
    text = report(tmp_path, "markdown")
    assert "No friction exists" in text and "0.57 (0.57" in text
    lines, regressions = check(tmp_path, baseline=tmp_path)
    assert regressions == 0 and any("cells within tolerance" in ln for ln in lines)
    long = pd.read_csv(io.StringIO(report(tmp_path, "csv")))  # one line per cell
    assert len(long) == 5 * 2 * 3 and long.loc[0, "row"] == "No friction exists"
    assert {"result", "row", "column", "metric", "ours", "paper", "diff", "within"} <= set(long)
    cell = long.set_index(["row", "column", "metric"])
    # the published Table 2 values beside ours: no friction, T_d = 0.1 and 0.2
    first = cell.loc[("No friction exists", 0.1, "rise_time")]
    assert first["paper"] == 0.57 and first["diff"] == pytest.approx(first["ours"] - 0.57)
    assert cell.loc[("No friction exists", 0.2, "steady_state"), "paper"] == 1.0
    assert (long["within"] == ((long["diff"].abs() <= 0.05) & long["metric"].str.endswith("time")
                               | (long["diff"].abs() <= 0.01) & (long["metric"] == "steady_state"))
            ).all()


def test_error_runs_are_not_redone_by_a_timeseries_rerun(small_config, tmp_path, monkeypatch):
    """A run that fails with an error has no time series; a rerun with --timeseries redoes
    the runs whose series are missing, but not that one (it would fail again)."""
    import fcomp.sweep.task as task  # what a worker runs: simulate, measure, the row

    exp = config.load(small_config)
    bad = exp.runs[3].params
    real = task.simulate

    def simulate(params, **options):
        if params == bad:
            raise RuntimeError("injected")
        return real(params, **options)

    monkeypatch.setattr(task, "simulate", simulate)
    out = tmp_path / "out"
    first = sweep(exp, out, backend="sequential")
    assert first.ran == 10 and len(first.failed) == 1
    second = sweep(exp, out, backend="sequential", timeseries=True)
    assert second.ran == 9
    third = sweep(exp, out, backend="sequential", timeseries=True)
    assert third.ran == 0


def test_unreachable_scheduler_leaves_no_new_directories(small_config, tmp_path, monkeypatch):
    import fcomp.sweep.runner as runner

    def no_scheduler(jobs, backend, scheduler):
        raise ParameterError("--scheduler tcp://nowhere:1: cannot connect")

    monkeypatch.setattr(runner, "_backend", no_scheduler)
    with pytest.raises(ParameterError):
        sweep(config.load(small_config), tmp_path / "a" / "b", backend="dask")
    assert not (tmp_path / "a").exists()


def test_run_files_store_missing_metrics_as_null(small_config, tmp_path):
    """NaN metrics are nulls in the per-run files, as pandas writes them, so that any
    Arrow reader sees a missing value."""
    exp = config.load(small_config)
    s = sweep(exp, tmp_path / "out", backend="sequential")
    t_fail_nulls = [feather.read_table(f).column("t_fail").null_count
                    for f in sorted((s.out / "runs").glob("*.arrow"))]
    assert t_fail_nulls == [1] * 10  # no run failed, so no failure time


def test_load_with_base_changes_every_run_and_checks_the_names(small_config):
    plain = config.load(small_config)
    finer = config.load(small_config, base={"solver.step": 5e-5})
    assert {r.params.solver.step for r in finer.runs} == {5e-5}
    assert {r.run_hash for r in plain.runs}.isdisjoint(r.run_hash for r in finer.runs)
    assert "config.load(base=...)" in finer.source
    with pytest.raises(ParameterError, match="solver.stepp"):
        config.load(small_config, base={"solver.stepp": 5e-5})
