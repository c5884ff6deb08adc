"""Faults of the third pass (issue 22): commands that must never lose or falsify results,
hostile or broken surroundings, and promised limits.

As in tests/test_faults.py, each fault is made as a user meets it (a real link, a real
concurrent ``fcomp clean``, a real truncated cache file, a real server on a local port)
and each test asserts what the user sees (exit code, one line, no traceback) and what is
left on disk. Most run in this process (typer's CliRunner) or in one short subprocess;
those that need seconds of simulation are marked slow.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.cli import app
from fcomp.sweep.runner import sweep

from test_faults import FCOMP  # the console script, as a user starts it
from test_faults import SHORT as _FOUR_RUNS
from test_faults import one_line, popen, wait_for  # the same helpers, one copy

#: tests/test_faults.py's four Coulomb runs of a few ms each, as a paper-table result.
SHORT = "paper_table = 2\n" + _FOUR_RUNS


#: SHORT's four runs and eight LuGre runs of about a second each (4e6 RK4 steps).
LONGER = SHORT + """
[[sweep]]
"observer.k" = [5, 6, 7, 8, 9, 10, 11, 12]
"friction.model" = ["lugre"]
"observer.a_max" = [0.94]
"solver.step" = [1e-5]
"solver.horizon" = [40.0]
"""


def _write(tmp_path: Path, text: str, name: str = "cfg.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def invoke(*args) -> "CliRunner.Result":
    return CliRunner().invoke(app, [str(a) for a in args])


def rows(out: Path, name: str = "short") -> pd.DataFrame:
    df, _ = store.read_table(out / name / "metrics.parquet")
    return df


# -- fcomp clean ---------------------------------------------------------------------------


@pytest.mark.parametrize("folder", ["runs", "responses"])
def test_clean_refuses_a_run_folder_that_links_out_of_the_results(tmp_path, folder):
    """runs/ (or responses/) moved elsewhere and replaced by a link to it, beside files that
    no sweep refers to: clean --delete refuses in one line, exit 2, and deletes nothing
    there (before, it deleted every file of the linked folder that the table does not
    name, and said so with exit 0)."""
    out = tmp_path / "out"
    sweep(config.load(_write(tmp_path, SHORT)), out)
    elsewhere = tmp_path / "elsewhere"
    shutil.move(out / "short" / folder, elsewhere)
    (elsewhere / f"{'0' * 40}.parquet").write_bytes(b"someone else's file")
    (elsewhere / f"{'1' * 40}.arrow").write_bytes(b"someone else's file")
    before = sorted(p.name for p in elsewhere.iterdir())
    (out / "short" / folder).symlink_to(elsewhere)
    res = invoke("clean", out, "--delete")
    line = one_line(res.stderr)
    assert res.exit_code == 2 and f"short/{folder}" in line and "link" in line, line
    assert sorted(p.name for p in elsewhere.iterdir()) == before


def test_remove_refuses_files_outside_the_results_directory(tmp_path):
    """store.remove itself: a file whose folder leads out of the directory is refused before
    anything is deleted."""
    from fcomp.errors import OutputError

    inside = tmp_path / "out" / "runs"
    inside.mkdir(parents=True)
    (inside / "a.arrow").write_text("a")
    outside = tmp_path / "other"
    outside.mkdir()
    (outside / "b.arrow").write_text("b")
    (tmp_path / "out" / "responses").symlink_to(outside)
    with pytest.raises(OutputError, match="outside"):
        store.remove([inside / "a.arrow", tmp_path / "out" / "responses" / "b.arrow"],
                     tmp_path / "out")
    assert (inside / "a.arrow").exists() and (outside / "b.arrow").exists()


@pytest.mark.slow
def test_clean_during_a_sweep_keeps_its_unmerged_runs(tmp_path):
    """A table of four runs on disk; the config grows by eight runs of about a second and a
    sweep computes them; while it does, fcomp clean --delete runs (the finished new runs are
    not yet in metrics.parquet). The clean says it leaves the directory alone, and the
    sweep's table has all twelve runs (before: the clean deleted the finished ones and the
    sweep merged 8 of 12 rows, exit 0)."""
    out = tmp_path / "out"
    sweep(config.load(_write(tmp_path, SHORT)), out)
    old = {p.stem for p in (out / "short" / "runs").glob("*.arrow")}
    proc = popen("sweep", _write(tmp_path, LONGER), "--out", out, "--jobs", "1", "--quiet")
    try:
        new_runs = lambda: {p.stem for p in (out / "short" / "runs").glob("*.arrow")} - old
        assert wait_for(lambda: new_runs() or proc.poll() is not None, 120)
        assert proc.poll() is None, "the sweep ended before the clean"
        res = invoke("clean", out, "--delete")
        assert res.exit_code == 0 and "a sweep is writing into it" in res.stderr, res.stderr
        assert proc.poll() is None, "the sweep ended during the clean: no proof"
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "8 ran, 4 already done, 0 failed" in err
    df = rows(out)
    assert len(df) == 12 and set(df["status"]) == {"ok"}
    assert invoke("clean", out, "--delete").exit_code == 0  # once it has ended: as before
    assert len(rows(out)) == 12


def test_clean_during_a_tuning_keeps_its_evaluations(tmp_path, monkeypatch):
    """fcomp clean --delete (a real process) between a tuning's rounds: its evaluations are
    in no metrics.parquet, so a clean would delete them before the tuning reads them back.
    The clean leaves the directory alone and the tuning ends with every evaluation read
    (before: the clean deleted them and the tuning stopped on 'was not persisted')."""
    from fcomp.sweep import runner
    from fcomp.studies import tune

    out = tmp_path / "out"
    exp = config.load(_write(tmp_path, SHORT))
    sweep(exp, out)
    real, said = runner.execute, []

    def execute_then_clean(*args, **kw):
        done = real(*args, **kw)
        res = subprocess.run([str(FCOMP), "clean", str(out), "--delete"], text=True,
                             capture_output=True, timeout=120)
        said.append((res.returncode, res.stderr))
        return done

    monkeypatch.setattr(runner, "execute", execute_then_clean)
    spec = tune.TuneSpec("observer.k", 1.0, 5.0, grid=3, maxiter=2, xtol=0.5)
    summary = tune.tune(exp, spec, out, jobs=1, backend="sequential")
    assert said and all(code == 0 and "a sweep is writing into it" in err
                        for code, err in said), said
    assert len(summary.table) == 4
    assert len(list((out / "short" / "runs").glob("*.arrow"))) == 4 + summary.ran


# -- run and response files lost or swapped while or after a sweep runs -------------------


@pytest.mark.slow
def test_run_files_removed_or_damaged_during_a_sweep_are_computed_again(tmp_path):
    """A table of four runs on disk; a sweep computes eight more. While it does, one of the
    four old run files is deleted and the first new one is cut short. The sweep says so in
    one warning line, computes both again and ends with all twelve rows, exit 0 (before: a
    warning that the damaged run would be computed again, then exit 0 with 10 of 12 rows)."""
    out = tmp_path / "out"
    sweep(config.load(_write(tmp_path, SHORT)), out)
    runs_dir = out / "short" / "runs"
    old = sorted(runs_dir.glob("*.arrow"))
    proc = popen("sweep", _write(tmp_path, LONGER), "--out", out, "--jobs", "1", "--quiet")
    try:
        new = lambda: sorted(set(runs_dir.glob("*.arrow")) - set(old))
        assert wait_for(lambda: new() or proc.poll() is not None, 120)
        assert proc.poll() is None, "the sweep ended before the damage"
        old[0].unlink()
        first = new()[0]
        first.write_bytes(first.read_bytes()[:100])
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "removed or damaged while the sweep ran; computing them again" in err, err
    assert "8 ran, 2 again" in err and "Traceback" not in err, err
    df = rows(out)
    assert len(df) == 12 and set(df["status"]) == {"ok"}
    assert store.is_complete(out / "short" / "metrics.parquet")


def test_a_run_lost_twice_fails_naming_it(tmp_path, monkeypatch):
    """A run file deleted after every computation (a hostile cleaner): the sweep computes it
    once more, then lists it as lost and exits 1; report and check say the table lacks a
    run (before: exit 0 with 3 of 4 rows, and a report as if whole)."""
    from fcomp.sweep import runner

    out = tmp_path / "out"
    cfg = _write(tmp_path, SHORT)
    victim = config.load(cfg).runs[1]  # observer.k = 2
    real = runner.execute

    def execute_then_delete(*args, **kw):
        done = real(*args, **kw)
        store.run_path(out / "short", victim.run_hash).unlink(missing_ok=True)
        return done

    monkeypatch.setattr(runner, "execute", execute_then_delete)
    res = invoke("sweep", cfg, "--out", out, "--quiet")
    assert res.exit_code == 1, res.stderr
    assert "failed [observer.k=2] lost: its run file was removed or damaged" in res.stderr
    assert "Traceback" not in res.stderr
    assert len(rows(out)) == 3
    monkeypatch.undo()
    report = invoke("report", out)
    assert report.exit_code == 0
    assert "short/metrics.parquet: not every run of its config is in it" in report.stderr
    checked = invoke("check", out)
    assert checked.exit_code == 1
    assert "not every run of its config is in it" in checked.stderr
    # the same sweep again completes the table, and the warnings go
    assert invoke("sweep", cfg, "--out", out, "--quiet").exit_code == 0
    assert len(rows(out)) == 4
    assert "not every run" not in invoke("report", out).stderr


def test_an_only_sweep_is_reported_as_partial(tmp_path):
    """A sweep with --only leaves a table with some of its config's runs: report says so."""
    out = tmp_path / "out"
    res = invoke("sweep", _write(tmp_path, SHORT), "--out", out, "--only", "observer.k=1",
                 "--quiet")
    assert res.exit_code == 0, res.stderr
    assert "not every run of its config is in it" in invoke("report", out).stderr


def test_swapped_response_files_are_not_measured(tmp_path):
    """The response files of two runs swapped, then a changed settling band: each of the
    two names its run in one warning line and is simulated again; the table equals a
    fresh sweep at that band (before: both were re-measured from the other run's response,
    without a word, and their settling times were the other run's)."""
    from fcomp.errors import RunFileWarning

    cfg = _write(tmp_path, SHORT)
    exp = config.load(cfg)
    out = tmp_path / "out"
    sweep(exp, out)
    a, b = (out / "short" / "responses" / f"{exp.runs[i].run_hash}.parquet" for i in (0, 3))
    data_a, data_b = a.read_bytes(), b.read_bytes()
    a.write_bytes(data_b)
    b.write_bytes(data_a)
    wider = config.load(cfg, base={"metrics.settle_band": 0.05})
    with pytest.warns(RunFileWarning, match="the response of run") as caught:
        again = sweep(wider, out)
    assert len([w for w in caught if "the response of run" in str(w.message)]) == 2
    assert (again.ran, again.remeasured) == (2, 2)
    fresh = sweep(wider, tmp_path / "fresh")
    got, want = rows(out), rows(tmp_path / "fresh")
    assert want["settling_time"][0] != want["settling_time"][3]  # the swap would show
    cols = [c for c in want.columns if c != "wall_time"]
    pd.testing.assert_frame_equal(got[cols], want[cols])
    assert fresh.ran == 4


def test_a_response_of_the_former_format_is_simulated_again(tmp_path):
    """A response without its run's name (written before files named their run) is not
    measured: its run is simulated again."""
    import pyarrow.parquet as pq

    cfg = _write(tmp_path, SHORT)
    exp = config.load(cfg)
    out = tmp_path / "out"
    sweep(exp, out)
    path = out / "short" / "responses" / f"{exp.runs[0].run_hash}.parquet"
    pq.write_table(pq.read_table(path).replace_schema_metadata(None), path)
    again = sweep(config.load(cfg, base={"metrics.settle_band": 0.05}), out)
    assert (again.ran, again.remeasured) == (1, 3)


# -- numba's cache damaged, or nowhere to write it ----------------------------------------

#: A short Coulomb run of the rk4 kernel, as a user runs one.
RUN_ARGS = ("run", "--set", "friction.model=coulomb", "--set", "solver.horizon=1", "--json")


def _package_copy(tmp_path: Path) -> Path:
    """A copy of the fcomp package with its numba cache (modification times kept, so that
    numba takes the copied cache as fresh); returns the folder to put on PYTHONPATH."""
    import fcomp
    from fcomp.sim.simulate import simulate

    simulate({"friction.model": "coulomb", "solver.horizon": 0.01})  # rk4 cached at the source
    root = tmp_path / "site"
    shutil.copytree(Path(fcomp.__file__).parent, root / "fcomp")
    return root


def _env_from(root: Path, env: dict | None = None) -> dict:
    env = {**os.environ, "PYTHONPATH": str(root), **(env or {})}
    env.pop("NUMBA_CACHE_DIR", None)
    return env


def _run_from(root: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fcomp", *RUN_ARGS], capture_output=True,
                          text=True, env=_env_from(root, env), cwd=root, timeout=600)


def _damage(root: Path, suffix: str) -> None:
    """The rk4 kernel's cache index (``nbi``) or data file (``1.nbc`` names the case: its
    data files are named by their keys, fcomp.sim.jit.KeyedDataFile) in the copy's
    __pycache__, cut to half its size. A checkout that has compiled other versions of the
    sources or other signatures holds one data file for each, and which one holds today's
    kernel is the index's to say: all of them are cut, so that the one the run loads is
    damaged whichever it is."""
    from fcomp.sim.kernel import simulate_kernel

    line = simulate_kernel.py_func.__code__.co_firstlineno  # numba names its files by it
    folder = root / "fcomp" / "sim" / "__pycache__"
    if suffix == "nbi":
        (damaged,) = folder.glob(f"kernel.simulate_kernel-{line}.py*.nbi")
        targets = [damaged]
    else:
        targets = sorted(folder.glob(f"kernel.simulate_kernel-{line}.py*.*.nbc"))
        assert targets, folder
    for damaged in targets:
        data = damaged.read_bytes()
        damaged.write_bytes(data[: len(data) // 2])


def _no_cache_place(root: Path, home: Path) -> dict:
    """The copy's __pycache__ folders and the user's cache folder replaced by files (which
    stops root as well as anyone); returns the environment of a user with that home."""
    for cache in root.rglob("__pycache__"):
        shutil.rmtree(cache)
        cache.write_text("")
    home.mkdir()
    (home / ".cache").write_text("")
    return {"HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache")}


@pytest.fixture(scope="module")
def first_runs(tmp_path_factory) -> dict[str, tuple[Path, subprocess.CompletedProcess]]:
    """The first run from each broken cache below, all started at once: each compiles the
    rk4 kernel, which takes most of a minute, so three at a time on two cores save about a
    minute of the suite against one after the other. Name -> (package copy, its run)."""
    setups = {}
    for suffix in ("nbi", "1.nbc"):
        root = _package_copy(tmp_path_factory.mktemp(f"damaged-{suffix}"))
        _damage(root, suffix)
        setups[suffix] = (root, None)
    root = _package_copy(tmp_path_factory.mktemp("no-cache"))
    setups["none"] = (root, _no_cache_place(root, root.parent / "home"))
    procs = {name: subprocess.Popen([sys.executable, "-m", "fcomp", *RUN_ARGS],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, env=_env_from(root, env), cwd=root)
             for name, (root, env) in setups.items()}
    done = {}
    try:
        for name, proc in procs.items():
            out, err = proc.communicate(timeout=900)
            done[name] = (setups[name][0],
                          subprocess.CompletedProcess(proc.args, proc.returncode, out, err))
    finally:  # a timeout (or any error) leaves no compiling child behind
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return done


@pytest.mark.slow
@pytest.mark.parametrize("suffix", ["nbi", "1.nbc"])
def test_a_damaged_numba_cache_is_compiled_again_once(first_runs, suffix):
    """The rk4 kernel's cache index (or data file) in the package's __pycache__ cut to half
    its size: the run says so in one warning line, compiles the kernel again and ends ok;
    the next run loads the repaired cache in silence (before: an UnpicklingError traceback
    in every command until someone deleted the files)."""
    root, first = first_runs[suffix]
    assert first.returncode == 0 and "Traceback" not in first.stderr, first.stderr
    warned = [line for line in first.stderr.splitlines() if "warning" in line]
    assert len(warned) == 1 and "cache" in warned[0] and "damaged" in warned[0], first.stderr
    assert '"status": "ok"' in first.stdout
    second = _run_from(root)
    assert second.returncode == 0 and second.stderr == "", second.stderr
    assert second.stdout == first.stdout.replace(
        first.stdout.split('"wall_time": ')[1], second.stdout.split('"wall_time": ')[1])


@pytest.mark.slow
def test_no_writable_place_for_numba_s_cache_compiles_without_one(first_runs):
    """The package's __pycache__ and the user's cache folder cannot be created (a file is
    in their place): one warning line, then the run compiles without a cache and ends ok
    (before: 'cannot cache function' in a traceback, in every simulating command)."""
    _, res = first_runs["none"]
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    warned = [line for line in res.stderr.splitlines() if "warning" in line]
    assert len(warned) == 1 and "no writable place for numba's cache" in warned[0], res.stderr
    assert "numba has no cache" in res.stderr and '"status": "ok"' in res.stdout


# -- limits of a config and of the command line -------------------------------------------


def _one_error(res) -> str:
    line = one_line(res.stderr)
    assert res.exit_code == 2, res.stderr
    return line


@pytest.mark.parametrize("text, needles", [
    # a sampled axis of a billion draws: MemoryError before
    ('[[sweep]]\n"observer.k" = [1, 2]\n"plant.M" = { uniform = [4, 6] }\n'
     "samples = 1000000000\nseed = 0\n",
     ["sweep[0].samples", "1,000,000,000 draws", "1e+05 runs", "MAX_RUNS"]),
    # a product of listed axes beyond the limit
    ('[[sweep]]\n"observer.k" = [' + ", ".join(str(i + 1) for i in range(400)) + ']\n'
     '"plant.M" = [' + ", ".join(str(i + 1) for i in range(400)) + ']\n',
     ["sweep[0]", "160,000 runs", "MAX_RUNS"]),
    # a 5000-digit integer: ValueError before
    ('[base]\n"observer.k" = 1' + "0" * 4999 + "\n",
     ["observer.k", "5000 digits", "4300 digits", "MAX_INT_DIGITS"]),
    # nested a few thousand levels: RecursionError before
    ('[base]\n"observer.k" = ' + "[" * 3000 + "]" * 3000 + "\n",
     ["observer.k", "nested too deep", "32 levels", "MAX_NESTING"]),
    ('[base]\n"observer.k" = ' + "{a = " * 3000 + "1" + "}" * 3000 + "\n",
     ["observer.k", "nested too deep", "32 levels"]),
    # nested deeper than the limit, not deep enough to exhaust the stack
    ('[base]\n"observer.k" = ' + "[" * 40 + "]" * 40 + "\n",
     ["base.observer.k", "nested too deep", "32 levels"]),
], ids=["samples", "product", "digits", "arrays", "tables", "nesting"])
def test_config_limits_are_one_line_naming_the_key(tmp_path, text, needles):
    cfg = _write(tmp_path, f'name = "x"\n[table]\nrows = ["observer.k"]\n{text}')
    line = _one_error(invoke("sweep", cfg, "--out", tmp_path / "out", "--dry-run"))
    assert str(cfg) in line and all(n in line for n in needles), line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value, needles", [
    ("1" + "0" * 4999, ["--set observer.k", "5000 digits", "4300 digits"]),
    ("[" * 3000 + "]" * 3000, ["--set observer.k", "nested too deep", "32 levels"]),
], ids=["digits", "nesting"])
def test_set_limits_are_one_line_naming_the_key(value, needles):
    line = _one_error(invoke("run", "--set", f"observer.k={value}"))
    assert all(n in line for n in needles), line


def test_a_value_too_long_to_quote_is_cut_in_the_message(tmp_path):
    """A 4000-digit integer (Python reads it) where a number is wanted: one line that
    quotes its first digits and its length, not all 4000."""
    cfg = _write(tmp_path, 'name = "x"\n[base]\n"observer.k" = 1' + "0" * 3999 + "\n")
    line = _one_error(invoke("sweep", cfg, "--out", tmp_path / "out", "--dry-run"))
    assert "observer.k" in line and "(4000 characters)" in line and len(line) < 400, line


def test_an_output_path_that_is_not_utf8_is_refused_before_running(tmp_path):
    """--out with the byte 0xff in its name: one line, exit 2, nothing computed or created
    (before: the runs were computed, then the merge crashed in pyarrow, and every rerun
    the same way); report and check of such a directory: one line as well."""
    out = Path(os.fsdecode(bytes(tmp_path) + b"/out\xff"))
    res = invoke("sweep", _write(tmp_path, SHORT), "--out", out, "--quiet")
    line = _one_error(res)
    assert "out\\xff" in line and "UTF-8" in line, line
    assert not out.exists()
    (out / "short").mkdir(parents=True)
    shutil.copy(Path(__file__).parents[1] / "results" / "table2" / "metrics.parquet",
                out / "short")
    for cmd in ("report", "check", "clean"):
        line = _one_error(invoke(cmd, out))
        assert "out\\xff" in line and "UTF-8" in line, (cmd, line)


def test_a_huge_config_is_kept_in_the_metadata_by_its_digest(tmp_path):
    """A config of 2 MB (a long comment: legal TOML): each table's metadata holds its size
    and SHA-256, not its text (before: the whole text in every table file)."""
    import hashlib

    text = SHORT + "# " + "x" * 2_000_000 + "\n"
    out = tmp_path / "out"
    sweep(config.load(_write(tmp_path, text)), out)
    _, meta = store.read_table(out / "short" / "metrics.parquet")
    assert hashlib.sha256(text.encode()).hexdigest() in meta["config"]
    assert len(meta["config"]) < 1000
    for name in ("metrics.parquet", "table.parquet"):
        assert (out / "short" / name).stat().st_size < 100_000
    small = tmp_path / "small"
    sweep(config.load(_write(tmp_path, SHORT, "s.toml")), small)  # a config as it is
    assert store.read_table(small / "short" / "metrics.parquet")[1]["config"] == SHORT


# -- interrupts: how fast, and how quietly ------------------------------------------------


def _busy(proc: subprocess.Popen, cpu_s: float, children: int = 0) -> bool:
    """Whether ``proc`` (or, with ``children``, that many of its worker processes) has
    spent ``cpu_s`` seconds of CPU each: its runs are in the kernel by then."""
    import psutil

    try:
        procs = [psutil.Process(proc.pid)]
        if children:
            procs = [c for c in procs[0].children(recursive=True)
                     if "popen_loky" in " ".join(c.cmdline())]
            if len(procs) < children:
                return False
        return all(sum(p.cpu_times()[:2]) >= cpu_s for p in procs)
    except psutil.Error:
        return False


def _interrupt(args, sig=signal.SIGINT, cpu_s: float = 2.0, children: int = 0):
    """(seconds from the signal, sent to the process group as a terminal does, to the exit;
    exit code; stderr) of a command busy in long runs."""
    proc = popen(*args, start_new_session=True)
    try:
        assert wait_for(lambda: _busy(proc, cpu_s, children) or proc.poll() is not None, 120)
        assert proc.poll() is None, proc.communicate()[1]
        start = time.perf_counter()
        os.killpg(proc.pid, sig)
        proc.wait(timeout=60)
        took = time.perf_counter() - start
        return took, proc.returncode, proc.stderr.read()
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)


#: A LuGre run of 4e7 steps (1e-6 s over the default 40 s): a minute of kernel.
LONG_RUN = ("run", "--set", "friction.model=lugre", "--set", "solver.step=1e-6")
#: Two LuGre runs of 4e7 steps each.
LONG_SWEEP = """
name = "long"
[base]
"friction.model" = "lugre"
"observer.a_max" = 0.94
"solver.step" = 1e-5
"solver.horizon" = 400.0
"solver.log_interval" = 1e-2
[[sweep]]
"observer.k" = [5, 6]
[table]
rows = ["observer.k"]
"""


@pytest.mark.slow
@pytest.mark.parametrize("where", ["run", "sweep", "loky"])
def test_ctrl_c_ends_a_long_run_within_a_fifth_of_a_second(tmp_path, where):
    """Ctrl-C in the middle of a long run: exit 130 with one line, within 0.2 s in one
    process and 0.5 s on loky workers (the better of two tries: the machine is shared).
    Before: 0.4-0.7 s, most of it the interpreter's finalization after the line."""
    cfg = _write(tmp_path, LONG_SWEEP)
    args = {"run": LONG_RUN,
            "sweep": ("sweep", cfg, "--out", tmp_path / "a", "--backend", "sequential",
                      "--quiet"),
            "loky": ("sweep", cfg, "--out", tmp_path / "b", "--backend", "loky", "--jobs",
                     "2", "--quiet")}[where]
    limit = 0.5 if where == "loky" else 0.2
    best = None
    for _ in range(2):
        took, code, err = _interrupt(args, cpu_s=1.5, children=2 if where == "loky" else 0)
        assert code == 130 and "interrupted" in one_line(err), err
        best = took if best is None else min(best, took)
        if best < limit:
            break
    assert best < limit, f"{best:.3f} s"


@pytest.mark.slow
def test_sighup_during_a_loky_sweep_is_one_line(tmp_path):
    """The terminal closed (SIGHUP to the whole process group) while two loky workers run:
    exit 130 and fcomp's one line (before: 47 lines and 9 tracebacks of loky's resource
    tracker, which died of the hang-up and was relaunched)."""
    cfg = _write(tmp_path, LONG_SWEEP)
    _, code, err = _interrupt(("sweep", cfg, "--out", tmp_path / "out", "--backend", "loky",
                               "--jobs", "2", "--quiet"), signal.SIGHUP, cpu_s=1.5, children=2)
    assert code == 130 and "interrupted" in one_line(err), err


def test_jobs_beyond_the_cores_start_and_report_the_cores(tmp_path):
    """--jobs 10000 on a loky sweep of four runs: as many workers as the runs and the
    cores allow, and the summary names that number (before: 'on 10000 loky workers')."""
    import joblib

    res = invoke("sweep", _write(tmp_path, SHORT), "--out", tmp_path / "out", "--backend",
                 "loky", "--jobs", "10000", "--quiet")
    assert res.exit_code == 0, res.stderr
    assert f"on {min(4, joblib.cpu_count())} loky workers" in res.stderr, res.stderr


def test_a_tuning_whose_every_evaluation_diverges_exits_1(tmp_path):
    """Every evaluation diverges (a divergence bound of 1e-3 that the reference's 1 m
    crosses): the tuned table is written, then one line says that no cell was tuned, and
    the exit code is 1, as for failed runs (before: exit 0). A tuning with some cells
    untuned still exits 0 (tests/test_tune.py)."""
    cfg = _write(tmp_path, SHORT.replace('"solver.horizon" = 2.0',
                                         '"solver.horizon" = 2.0\n"solver.bound" = 1e-3'))
    res = invoke("tune", cfg, "--param", "observer.k", "--bounds", "1", "5", "--grid", "3",
                 "--out", tmp_path / "out", "--backend", "sequential", "--quiet")
    assert res.exit_code == 1, res.output
    assert "fcomp: no evaluation of any of the 4 cells ended ok" in res.stderr
    assert (tmp_path / "out" / "short" / "tuned.parquet").is_file()


# -- --scheduler naming something that is not a Dask scheduler ----------------------------


def _server(greeting: bytes | None):
    """A real server on a free local port: it accepts connections and sends ``greeting``
    (an SSH server's banner), or nothing (as an HTTP server, which waits for a request);
    returns (its address, a function that stops it)."""
    import socket
    import threading

    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    conns = []

    def serve():
        while True:
            try:
                conn, _ = listener.accept()
            except OSError:
                return
            conns.append(conn)
            if greeting:
                conn.sendall(greeting)

    threading.Thread(target=serve, daemon=True).start()

    def stop():
        with contextlib.suppress(OSError):
            listener.shutdown(socket.SHUT_RDWR)  # wakes the accept() of the thread
        listener.close()
        for c in conns:
            c.close()

    return f"tcp://127.0.0.1:{listener.getsockname()[1]}", stop


@pytest.mark.parametrize("greeting, needle", [
    (None, "no greeting within 5 s"),
    (b"SSH-2.0-OpenSSH_9.6p1 Ubuntu-3ubuntu13\r\n", "it sent b'SSH-2.0-'"),
], ids=["http-like", "ssh-like"])
def test_a_scheduler_address_that_is_no_dask_scheduler_is_one_line(tmp_path, greeting,
                                                                    needle):
    """--scheduler at a server that is not Dask's: one line naming the address, exit 2,
    within a few seconds (before: past 60 s for an HTTP server, a traceback 'Unable to
    allocate 2.82 EiB' for an SSH server)."""
    pytest.importorskip("dask.distributed")
    address, stop = _server(greeting)
    try:
        start = time.monotonic()
        res = invoke("sweep", _write(tmp_path, LONG_SWEEP), "--out", tmp_path / "out",
                     "--backend", "dask", "--scheduler", address, "--quiet")
        took = time.monotonic() - start
    finally:
        stop()
    line = _one_error(res)
    assert f"--scheduler {address}: not a Dask scheduler" in line and needle in line, line
    assert took < 30, took


def test_a_scheduler_address_where_nothing_listens_is_one_line(tmp_path):
    import socket

    pytest.importorskip("dask.distributed")
    with socket.socket() as sock:  # a free port, bound and let go: nothing listens there
        sock.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    res = invoke("sweep", _write(tmp_path, LONG_SWEEP), "--out", tmp_path / "out",
                 "--backend", "dask", "--scheduler", address, "--quiet")
    line = _one_error(res)
    assert f"--scheduler {address}: cannot connect" in line, line
