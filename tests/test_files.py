"""Result files people share (issue 13): the umask's permissions, provenance in the schema
metadata, missing parameters where they do not act, no rewrite when only timing changed,
time series in the format their suffix names."""

from __future__ import annotations

import json
import os
import platform
import stat
import subprocess
from importlib import metadata
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.cli import app
from fcomp.sweep.runner import sweep

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
PROVENANCE = {"fcomp", "git_commit", "date", "host", "os", "cpu", "cpus", "python", "numba",
              "llvmlite", "numpy", "scipy", "pandas", "pyarrow", "command"}


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _meta(path: Path) -> dict:
    return json.loads(pq.read_schema(path).metadata[store.META_KEY])


def test_files_get_the_umask_permissions(small_config, tmp_path, umask_022):
    s = sweep(config.load(small_config), tmp_path, backend="sequential", timeseries=True)
    files = [s.out / "metrics.parquet", s.out / "table.parquet",
             *(s.out / "runs").glob("*"), *(s.out / "responses").glob("*"),
             *(s.out / "timeseries").glob("*")]
    assert len(files) == 2 + 3 * 10
    assert {stat.S_IMODE(f.stat().st_mode) for f in files} == {0o644}
    assert not list(s.out.rglob("*.tmp"))


def test_provenance_is_in_every_file(small_config, tmp_path):
    s = sweep(config.load(small_config), tmp_path, backend="sequential", timeseries=True)
    series = next((s.out / "timeseries").glob("*.parquet"))
    for path in (s.out / "metrics.parquet", s.out / "table.parquet", series):
        prov = _meta(path)["provenance"]
        assert PROVENANCE <= set(prov), path
        for lib in ("numba", "llvmlite", "numpy", "scipy", "pandas", "pyarrow", "fcomp"):
            assert prov[lib] == metadata.version(lib), (path, lib)
        assert prov["os"] == platform.platform() and prov["cpus"] == os.cpu_count()
        assert prov["cpu"]
    assert 'name = "small"' in _meta(s.out / "metrics.parquet")["config"]
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True)
    if head.returncode == 0:  # run from a git checkout
        assert prov["git_commit"].startswith(head.stdout.strip())


def test_tuning_and_robustness_files_carry_the_same_record(small_config, tmp_path):
    """A tuned.parquet and the tables of a sampled sweep hold the record a sweep's tables
    hold: the same keys, the same versions, host and CPU."""
    from fcomp.experiment.selection import select
    from fcomp.studies.tune import TuneSpec, tune

    exp = select(config.load(small_config), {"case": ["pade1"], "observer.k": [1],
                                             "measurement.delay": [0.1]})
    s = tune(exp, TuneSpec("predictor.N", 1.0, 100.0, log=True, grid=3, maxiter=2),
             tmp_path / "tune", jobs=1)
    sampled = tmp_path / "s.toml"
    sampled.write_text('name = "s"\n[base]\n"solver.step" = 1e-3\n"solver.horizon" = 1.0\n'
                       '[[sweep]]\n"friction.Fc" = { uniform = [3.0, 5.0] }\n'
                       'samples = 2\nseed = 7\n')
    r = sweep(config.load(sampled), tmp_path / "robust", backend="sequential")
    plain = sweep(config.load(small_config), tmp_path / "plain", backend="sequential")
    records = [_meta(p)["provenance"] for p in (s.out / "tuned.parquet",
               r.out / "metrics.parquet", r.out / "table.parquet",
               plain.out / "metrics.parquet")]
    assert _meta(r.out / "metrics.parquet")["sampled"] is True
    assert {frozenset(rec) for rec in records} == {frozenset(PROVENANCE)}
    lasting = [{k: v for k, v in rec.items() if k not in ("date", "command")} for rec in records]
    assert all(rec == lasting[0] for rec in lasting)


def test_parameters_that_do_not_act_are_missing(small_config, tmp_path):
    """No compensation: the predictor and the observer do not act; Coulomb friction: no
    Stribeck velocity; exact prediction: no N (fcomp.model.relevance)."""
    s = sweep(config.load(small_config), tmp_path, backend="sequential")
    df = pd.read_parquet(s.out / "metrics.parquet")
    assert df.groupby("predictor.name").size().to_dict() == {"exact": 4, "pade1": 4}
    off = df[df["case"] == "no_friction"]
    assert off["predictor.name"].isna().all() and off["observer.k"].isna().all()
    assert off["friction.Fc"].isna().all() and df["friction.v_s"].isna().all()
    assert df.loc[df["case"] == "exact", "predictor.N"].isna().all()
    assert set(df.loc[df["case"] == "pade1", "predictor.N"]) == {100.0, 1.0}
    assert df["observer.compensation"].notna().all()
    schema = pq.read_schema(s.out / "metrics.parquet")
    assert str(schema.field("predictor.name").type).startswith("dictionary")
    assert schema.field("observer.k").type == "double"


def test_integer_parameters_are_stored_as_integers(small_config, tmp_path):
    """measurement.seed is an int (fcomp.model.params): int64 in metrics.parquet, its values as
    swept, and null (still int64) in the runs without noise, where it does not act."""
    noisy = config.load(small_config, base={"measurement.noise_x": 1e-6},
                        sweep={"measurement.seed": [1, 2]})
    s = sweep(noisy, tmp_path / "noisy", backend="sequential")
    quiet = sweep(config.load(small_config), tmp_path / "quiet", backend="sequential")
    for out in (s.out, quiet.out):
        assert pq.read_schema(out / "metrics.parquet").field("measurement.seed").type == "int64"
    df = pd.read_parquet(s.out / "metrics.parquet")
    assert sorted(set(df["measurement.seed"])) == [1, 2] and len(df) == 2 * 10
    assert pd.read_parquet(quiet.out / "metrics.parquet")["measurement.seed"].isna().all()
    assert pq.read_schema(s.out / "metrics.parquet").field("observer.k").type == "double"


def test_a_sweep_that_changes_nothing_but_timing_rewrites_no_table(small_config, tmp_path):
    exp = config.load(small_config)
    first = sweep(exp, tmp_path, backend="sequential")
    tables = [first.out / "metrics.parquet", first.out / "table.parquet"]
    before = [p.read_bytes() for p in tables]
    again = sweep(exp, tmp_path, backend="sequential", force=True)  # new wall times
    assert again.ran == 10
    assert [p.read_bytes() for p in tables] == before
    tighter = config.load(small_config, base={"metrics.settle_band": 0.005})
    sweep(tighter, tmp_path, backend="sequential")
    assert tables[0].read_bytes() != before[0]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_run_timeseries_honours_the_suffix(tmp_path, suffix):
    out = tmp_path / f"x{suffix}"
    res = runner.invoke(app, ["run", "--set", "solver.horizon=1", "--timeseries", str(out)])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out) if suffix == ".csv" else pd.read_parquet(out)
    assert list(df.columns[:4]) == ["t", "r", "r_f", "x"] and len(df) == 1001
    assert df["t"].iloc[-1] == pytest.approx(1.0)
    if suffix == ".parquet":
        meta = _meta(out)
        assert PROVENANCE <= set(meta["provenance"])
        assert meta["params"]["solver"]["horizon"] == 1.0


def test_run_timeseries_refuses_an_unknown_suffix_before_running(tmp_path):
    res = runner.invoke(app, ["run", "--timeseries", str(tmp_path / "x.xlsx")])
    assert res.exit_code == 2 and ".csv" in res.output and "status" not in res.output


def test_a_merge_in_the_writing_process_reads_what_a_new_process_reads(small_config, tmp_path):
    """The rows a merge takes from what this process wrote (store._WRITTEN) equal those
    parsed from the files, missing values and text columns included; a file whose bytes
    changed since is read from disk, even at the same size."""
    from fcomp.sweep.runner import execute

    exp = config.load(small_config)
    target = tmp_path / "out"
    runs = [r for r in exp.runs if r.labels["case"] in ("no_friction", "pade1")]
    assert execute(runs, target, backend="sequential").ran == len(runs)
    mine = {p for p in store._WRITTEN if p.parent == store.run_dir(target)}
    assert len(mine) == len(runs)
    cached = store.read_runs(target)
    assert not mine & set(store._WRITTEN)  # each taken once
    parsed = store.read_runs(target)
    assert cached.isna().to_numpy().any()  # parameters that do not act are missing
    pd.testing.assert_frame_equal(cached, parsed)
    first = sorted(mine)[0]
    store.write_run(target, store.read_run(target, first.stem))
    # another writer's file of the same size: another wall time
    table = pa.ipc.open_file(pa.py_buffer(first.read_bytes())).read_all()
    table = table.set_column(table.schema.get_field_index("wall_time"), "wall_time",
                             pa.array([123.0]))
    size = first.stat().st_size
    with pa.OSFile(str(first), "wb") as sink, pa.ipc.new_file(sink, table.schema) as writer:
        writer.write_table(table)
    assert first.stat().st_size == size
    assert store.read_runs(target).set_index("run_hash").loc[first.stem, "wall_time"] == 123.0


def test_a_run_file_is_an_arrow_file_of_its_row_in_the_merged_table(small_config, tmp_path):
    """Each runs/<hash>.arrow is an Arrow IPC file that pandas reads (read_feather): one
    row, equal to that run's row of metrics.parquet."""
    s = sweep(config.load(small_config), tmp_path, backend="sequential")
    merged = pd.read_parquet(s.out / "metrics.parquet").set_index("run_hash")
    files = sorted((s.out / "runs").glob("*.arrow"))
    assert len(files) == len(merged) == 10
    for f in files:
        row = pd.read_feather(f)
        assert len(row) == 1 and row["run_hash"][0] == f.stem
        got, want = row.set_index("run_hash").iloc[0], merged.loc[f.stem]
        for name in ("status", "settling_time", "rise_time", "observer.k"):
            assert got[name] == want[name] or (pd.isna(got[name]) and pd.isna(want[name]))


def test_a_row_of_the_former_parquet_format_is_computed_again_and_cleaned(small_config,
                                                                          tmp_path):
    """runs/<hash>.parquet, the row format of fcomp 0.1.1: no sweep reads it (its run is
    computed again) and `fcomp clean` lists it, whatever its hash."""
    exp = config.load(small_config)
    s = sweep(exp, tmp_path, backend="sequential")
    first = sorted((s.out / "runs").glob("*.arrow"))[0]
    former = first.with_suffix(".parquet")
    pq.write_table(pa.ipc.open_file(pa.py_buffer(first.read_bytes())).read_all(), former)
    first.unlink()
    assert sweep(exp, tmp_path, backend="sequential").ran == 1
    assert first.exists()
    assert store.unreferenced(s.out, store.referenced(s.out)) == [former]
    res = runner.invoke(app, ["clean", str(tmp_path), "--delete"])
    assert res.exit_code == 0, res.output
    assert not former.exists() and first.exists()


@pytest.mark.parametrize("name", ["table2", "table3"])
def test_a_row_kept_in_memory_equals_its_file_read_back(name, tmp_path):
    """What a merge takes from memory (store._WRITTEN) equals the file's row as Arrow reads
    it back, value for value, on a run of each paper table (their rows hold text, bools,
    missing values and NumPy floats from the metrics)."""
    from fcomp.sim.metrics import result_metrics
    from fcomp.sim.simulate import simulate
    from fcomp.sweep.task import make_row

    run = config.load(ROOT / "configs" / f"{name}.toml").runs[5]
    result = simulate(run.params)
    row = make_row(run, result_metrics(result, run.metrics), result.status, "",
                   result.t_fail, 0.0)
    store.write_run(tmp_path, row)
    path = store.run_path(tmp_path, run.run_hash)
    kept = store._WRITTEN.pop(path)[2]
    parsed = pa.ipc.open_file(pa.py_buffer(path.read_bytes())).read_all().to_pylist()[0]
    assert kept == parsed
    assert {k: type(v) for k, v in parsed.items()} == \
        {k: float if isinstance(v, float) else type(v) for k, v in kept.items()}
