"""Sweep control as Hydra and Snakemake users expect it (issue 13): --dry-run, --only, --set,
one table cell with fcomp run --case, fcomp clean, progress on stderr, the backend."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.cli import app
from fcomp.errors import ParameterError
from fcomp.sweep.backends import WORKER_START_S, choose_backend, effective_jobs, expected_cost

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def _sweep(*args: str):
    return runner.invoke(app, ["sweep", *args])


def test_dry_run_lists_runs_what_varies_and_what_is_done(small_config, tmp_path):
    out = tmp_path / "res"
    res = _sweep(str(small_config), "--out", str(out), "--dry-run")
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    assert lines[0] == f"small: 10 runs; 10 to run, 0 to re-measure, 0 done -> {out / 'small'}"
    header = lines[1].split()
    # the axes, then what the cases and the override change besides them
    assert header == ["state", "case", "measurement.delay", "observer.k", "friction.model",
                      "observer.compensation", "predictor.name", "predictor.N"]
    assert len(lines) == 2 + 10 and not out.exists()
    n1 = [line.split() for line in lines[2:] if line.split()[-1] == "1"]
    assert n1 == [["to", "run", "pade1", "0.2", "5", "coulomb", "true", "pade1", "1"]]
    assert _sweep(str(small_config), "--out", str(out), "-q").exit_code == 0
    again = _sweep(str(small_config), "--out", str(out), "--dry-run").stdout
    assert "0 to run, 0 to re-measure, 10 done" in again


def test_only_runs_a_subset_and_names_what_does_not_match(small_config, tmp_path):
    out = tmp_path / "res"
    res = _sweep(str(small_config), "--out", str(out), "-q", "--only", "case=pade1",
                 "--only", "measurement.delay=0.2")
    assert res.exit_code == 0, res.output
    assert "2 runs (selected from 10): 2 ran" in res.output
    df, meta = store.read_table(out / "small" / "metrics.parquet")
    assert set(df["case"]) == {"pade1"} and set(df["measurement.delay"]) == {0.2}
    assert not meta["complete"]
    either = _sweep(str(small_config), "--out", str(out), "--dry-run", "--only", "case=exact",
                    "--only", "case=pade1")
    assert "8 runs (selected from 10)" in either.stdout
    for args, needles in ((["--only", "observr.k=1"], ["observer.k"]),
                          (["--only", "case=pad1"], ["pad1", "no_friction, exact, pade1"]),
                          (["--only", "case"], ["key=value"])):
        res = _sweep(str(small_config), "--out", str(out), "--dry-run", *args)
        lines = res.output.strip().splitlines()
        assert res.exit_code == 2 and len(lines) == 1, res.output
        assert all(n in lines[0] for n in needles), lines[0]


def test_set_replaces_base_for_the_whole_sweep_and_is_recorded(small_config, tmp_path):
    out = tmp_path / "res"
    res = subprocess.run([sys.executable, "-m", "fcomp", "sweep", str(small_config), "--out",
                          str(out), "-q", "--set", "controller.Kp=5", "--only",
                          "case=no_friction"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    df, meta = store.read_table(out / "small" / "metrics.parquet")
    assert set(df["controller.Kp"]) == {5.0}
    assert '"controller.Kp": 5' in meta["config"]
    assert meta["provenance"]["command"] == (f"python -m fcomp sweep {small_config} --out {out} "
                                             "-q --set controller.Kp=5 --only case=no_friction")
    res = _sweep(str(small_config), "--out", str(out), "--set", "measurement.delay=0.3")
    assert res.exit_code == 2 and "--only measurement.delay=" in res.output


def test_run_case_reproduces_one_cell_of_the_committed_table():
    """fcomp run CONFIG --case NAME --set AXIS=VALUE is that cell of the sweep, its
    [[override]] (N = 1 for Heun, k = 5, T_d = 0.3 in Table 2) applied."""
    res = runner.invoke(app, ["run", "table2", "--case", "heun", "--set", "observer.k=5",
                              "--set", "measurement.delay=0.3", "--json"])
    assert res.exit_code == 0, res.output
    ours = json.loads(res.stdout)
    df, _ = store.read_table(ROOT / "results" / "table2" / "metrics.parquet")
    cell = df[(df["case"] == "heun") & (df["observer.k"] == 5)
              & (df["measurement.delay"] == 0.3)].iloc[0]
    assert cell["predictor.N"] == 1.0
    for metric in ("rise_time", "settling_time", "steady_state"):
        assert ours[metric] == pytest.approx(cell[metric], abs=1e-9)
    bad = runner.invoke(app, ["run", "table2", "--case", "pade3"])
    assert bad.exit_code == 2 and "pade1" in bad.output
    assert runner.invoke(app, ["run", "--case", "heun"]).exit_code == 2


def test_single_applies_overrides_only_where_they_match():
    p, _ = config.single("table2", {"observer.k": 5, "measurement.delay": 0.3}, case="heun")
    assert p.predictor.name == "heun" and p.predictor.N == 1.0
    p, _ = config.single("table2", {"observer.k": 5, "measurement.delay": 0.1}, case="heun")
    assert p.predictor.N == 100.0
    # a --set that is not an axis has the last word, over the override
    p, _ = config.single("table2", {"observer.k": 5, "measurement.delay": 0.3,
                                    "predictor.N": 7.0}, case="heun")
    assert p.predictor.N == 7.0


def test_clean_lists_then_removes_only_unreferenced_runs(small_config, tmp_path):
    out = tmp_path / "res"
    assert _sweep(str(small_config), "--out", str(out), "-q").exit_code == 0
    first = {p.stem for p in (out / "small" / "runs").glob("*.arrow")}
    assert _sweep(str(small_config), "--out", str(out), "-q", "--set", "controller.Kv=21",
                  "--only", "case=no_friction").exit_code == 0
    second = {p.stem for p in (out / "small" / "runs").glob("*.arrow")} - first
    listed = runner.invoke(app, ["clean", str(out)])
    assert listed.exit_code == 0
    files = [Path(line) for line in listed.stdout.splitlines()]
    assert {f.stem for f in files} == first  # runs and responses of the first sweep
    assert f"{len(files)} files" in listed.stderr and all(f.exists() for f in files)
    kept = runner.invoke(app, ["clean", str(out), "--keep", str(small_config)])
    assert kept.stdout == "" and "0 files" in kept.stderr
    removed = runner.invoke(app, ["clean", str(out), "--delete"])
    assert removed.exit_code == 0 and not any(f.exists() for f in files)
    assert {p.stem for p in (out / "small" / "runs").glob("*.arrow")} == second


def test_progress_is_on_stderr_plain_when_not_a_terminal(small_config, tmp_path):
    res = _sweep(str(small_config), "--out", str(tmp_path / "a"))
    assert res.exit_code == 0
    assert res.stdout == ""  # nothing on stdout: progress, summary and errors on stderr
    assert res.stderr.startswith("sweep: 0/10 runs done, 0 failed, 0s elapsed")
    assert "10 runs: 10 ran" in res.stderr
    quiet = _sweep(str(small_config), "--out", str(tmp_path / "b"), "-q")
    assert "sweep:" not in quiet.stderr and "10 runs: 10 ran" in quiet.stderr
    verbose = _sweep(str(small_config), "--out", str(tmp_path / "c"), "-v")
    per_run = [line for line in verbose.stderr.splitlines() if line.startswith("[")]
    assert len(per_run) == 10 and all(" ok: rise_time " in line for line in per_run)
    assert any(line.startswith("[observer.k=5, case=pade1, measurement.delay=0.2] ok")
               for line in per_run)
    both = _sweep(str(small_config), "--out", str(tmp_path / "d"), "-q", "-v")
    assert both.exit_code == 2


def test_plain_progress_line_estimates_the_time_left(small_config):
    from fcomp.sweep.console import SweepProgress

    shown = SweepProgress(config.load(small_config), "plain")
    assert shown.plain_line(3, 12, 30.0) == ("sweep: 3/12 runs done, 0 failed, 30s elapsed, "
                                             "about 1m30s left")
    assert shown.plain_line(0, 12, 1.0).endswith("about ? left")


@pytest.mark.slow
def test_a_first_compile_is_announced(small_config, tmp_path):
    """With an empty numba cache the sweep says once that it compiles (fcomp.sim.warm.cached
    says the cache lacks the kernel), and its plain progress goes on meanwhile."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    res = subprocess.run([sys.executable, "-m", "fcomp", "sweep", str(small_config), "--out",
                          str(tmp_path / "res"), "--only", "case=no_friction"],
                         capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stderr
    lines = res.stderr.splitlines()
    assert lines[1].startswith("fcomp: compiling the rk4 kernel for this machine, about ")
    assert sum("compiling" in line for line in lines) >= 2  # ticks while compiling (> 5 s)
    assert all(line.endswith("elapsed, compiling the kernel")
               for line in lines[2:] if "compiling" in line)
    assert "first run only" not in res.stderr  # the runner's own notice: said already
    again = subprocess.run([sys.executable, "-m", "fcomp", "sweep", str(small_config),
                            "--out", str(tmp_path / "res2"), "--only", "case=no_friction"],
                           capture_output=True, text=True, env=env, timeout=600)
    assert "compiling" not in again.stderr


def test_auto_backend_keeps_small_sweeps_in_one_process(small_config):
    import joblib

    runs = config.load(small_config).runs
    assert sum(expected_cost(r) for r in runs) < WORKER_START_S
    assert choose_backend("auto", 2, runs) == ("sequential", 1)
    assert choose_backend("loky", 2, runs) == ("loky", min(2, joblib.cpu_count()))
    table3 = config.load("table3").runs  # 42 LuGre runs of 160k event-located steps: 13 s
    assert choose_backend("auto", 2, table3) == ("loky", 2)
    long = config.load("table3", base={"solver.horizon": 400.0}).runs[:3]  # 2.9 s each
    # no idle workers, and no more than the cores
    assert choose_backend("auto", 8, long) == ("loky", min(3, joblib.cpu_count()))
    assert choose_backend("auto", 1, table3) == ("sequential", 1)


def test_jobs_read_as_joblib_reads_n_jobs():
    import joblib

    assert effective_jobs(3) == 3
    assert effective_jobs(-1) == joblib.cpu_count()
    assert effective_jobs(-2) == max(1, joblib.cpu_count() - 1)
    with pytest.raises(ParameterError, match="--jobs"):
        effective_jobs(0)
    # a dry run needs no workers, but says that the sweep it lists would refuse --jobs 0
    res = runner.invoke(app, ["sweep", "table3", "--jobs", "0", "--dry-run"])
    assert res.exit_code == 2 and "--jobs: 0 is not a number of workers" in res.output


def test_summary_says_where_the_runs_ran(small_config, tmp_path):
    res = _sweep(str(small_config), "--out", str(tmp_path), "-q", "--jobs", "-1")
    assert res.exit_code == 0 and "in this process" in res.stderr
    res = _sweep(str(small_config), "--out", str(tmp_path / "l"), "-q", "--backend", "loky")
    assert "on 2 loky workers" in res.stderr


def test_expected_cost_counts_steps():
    fast = config.from_dict({"name": "x", "base": {"solver.step": 1e-3, "solver.horizon": 1.0}})
    slow = config.from_dict({"name": "x", "base": {"solver.step": 1e-5, "solver.horizon": 1.0}})
    a, b = expected_cost(fast.runs[0]), expected_cost(slow.runs[0])
    assert b - a == pytest.approx((1e5 - 1e3) * 2.1e-7)  # only the steps differ
    assert not math.isnan(a)


def test_only_keys_may_be_parameters_that_are_not_axes(small_config):
    from fcomp.experiment.selection import select

    exp = config.load(small_config)
    sub = select(exp, {"predictor.name": ["exact"]})
    assert {r.labels["case"] for r in sub.runs} == {"exact"}
    assert len({r.run_hash for r in sub.runs}) == 4


@pytest.mark.slow
def test_the_install_step_compiles_both_kernels(small_config, tmp_path):
    """`python -m fcomp.sim.warm` (make's install step) on an empty numba cache compiles the
    rk4 and the rk4_events kernels, so that sweeps of either method compile nothing."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    probe = [sys.executable, "-c", "from fcomp.sim.warm import cached\n"
             "print(cached('rk4'), cached('rk4_events'))"]
    before = subprocess.run(probe, capture_output=True, text=True, env=env, check=True)
    assert before.stdout.split() == ["False", "False"]  # an empty cache holds no kernel
    warm = subprocess.run([sys.executable, "-m", "fcomp.sim.warm"], capture_output=True, text=True,
                          env=env, timeout=900)
    assert warm.returncode == 0, warm.stderr
    after = subprocess.run(probe, capture_output=True, text=True, env=env, check=True)
    assert after.stdout.split() == ["True", "True"]
    assert warm.stdout.startswith("fcomp: compiling the rk4_events and rk4 kernels once for "
                                  "this machine")
    again = subprocess.run([sys.executable, "-m", "fcomp.sim.warm"], capture_output=True,
                           text=True, env=env, timeout=900)
    assert again.stdout == "fcomp: kernels already compiled for this machine (numba's cache)\n"
    for method in ("rk4", "rk4_events"):
        res = subprocess.run([sys.executable, "-m", "fcomp", "sweep", str(small_config), "--out",
                              str(tmp_path / method), "--only", "case=no_friction", "--set",
                              f"solver.method={method}"],
                             capture_output=True, text=True, env=env, timeout=600)
        assert res.returncode == 0, res.stderr
        assert "compiling" not in res.stderr, method


@pytest.mark.parametrize("backend, loaded", [("loky", 0), ("sequential", 1)])
def test_a_sweep_on_workers_leaves_a_cached_kernel_to_them(small_config, tmp_path, backend,
                                                           loaded):
    """With the kernel in numba's cache (make's install step), a sweep on workers does not
    load it in the driver, which would only delay the workers' start; one in this process
    loads it once."""
    subprocess.run([sys.executable, "-m", "fcomp.sim.warm"], check=True, capture_output=True,
                   timeout=900)  # the precondition: a few seconds when the cache holds both
    code = (f"from fcomp.experiment import config\nfrom fcomp.sweep.runner import sweep\n"
            f"exp = config.load({str(small_config)!r})\n"
            f"s = sweep(exp, {str(tmp_path)!r}, jobs=2, backend={backend!r}, "
            f"only={{'case': ['no_friction']}})\nassert s.ran > 1, s\n"
            f"from fcomp.sim.kernel import simulate_kernel\nprint(len(simulate_kernel.signatures))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.split()[-1]) == loaded
