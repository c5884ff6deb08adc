"""Faults an operator meets, through the console script in real subprocesses (issue 12).

One test per class of fault: links in a results directory, tampered run files, runaway step
counts, interrupts (during start-up, a long run, a Dask sweep), workers orphaned by a killed
parent, a worker killed by the system, write errors, and two sweeps sharing a directory.
Each asserts what the user sees (exit code, one line on stderr, no traceback) and what is
left on disk.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pyarrow as pa
import pyarrow.feather as feather
import pyarrow.parquet as pq
import pytest

from fcomp.sweep import store

pytestmark = pytest.mark.slow

#: The console script, as a user starts it (not ``python -m``: the interrupt during start-up
#: has to be handled before the package is imported).
FCOMP = Path(sys.executable).with_name("fcomp")

#: Four Coulomb runs of about 0.1 s each.
SHORT = """
name = "short"
[base]
"friction.model" = "coulomb"
"solver.step" = 1e-3
"solver.horizon" = 2.0
[[sweep]]
"observer.k" = [1, 2, 3, 4]
[table]
rows = ["observer.k"]
"""

#: LuGre runs at h = 1e-6 over the paper's 40 s: 4e7 RK4 steps, tens of seconds each.
LONG = """
name = "long"
[base]
"friction.model" = "lugre"
"solver.step" = 1e-6
"solver.log_interval" = 1e-2
[[sweep]]
"observer.k" = [1, 2]
[table]
rows = ["observer.k"]
"""


def _write(tmp_path: Path, text: str, name: str = "cfg.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def fcomp(*args, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(FCOMP), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, **kw)


def popen(*args, **kw) -> subprocess.Popen:
    return subprocess.Popen([str(FCOMP), *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def one_line(stderr: str) -> str:
    """The single line of a user error (no traceback, nothing else)."""
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def metrics(out: Path, name: str) -> pd.DataFrame:
    df, _ = store.read_table(out / name / "metrics.parquet")
    return df.drop(columns=["wall_time"])


def workers_of(pid: int) -> list[psutil.Process]:
    """The loky worker processes of a sweep."""
    try:
        children = psutil.Process(pid).children()
    except psutil.NoSuchProcess:
        return []
    found = []
    for c in children:
        try:
            if "loky" in " ".join(c.cmdline()) and "resource_tracker" not in " ".join(c.cmdline()):
                found.append(c)
        except psutil.NoSuchProcess:
            pass
    return found


def wait_for(predicate, timeout: float, step: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step)
    return predicate()


# -- security ---------------------------------------------------------------------------


def test_links_in_a_results_directory_are_not_followed(tmp_path):
    """A .lock that links to another file, a runs/ folder or a run file that links out of
    the results directory: refused with one line, the linked file untouched."""
    cfg = _write(tmp_path, SHORT)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out"
    (out / "short").mkdir(parents=True)
    (out / "short" / ".lock").symlink_to(victim)
    res = fcomp("sweep", cfg, "--out", out, "--quiet")
    assert victim.read_text() == "precious"
    assert res.returncode == 2 and ".lock" in one_line(res.stderr)
    assert not (out / "short" / "runs").exists()  # refused before any run

    (out / "short" / ".lock").unlink()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "short" / "runs").symlink_to(elsewhere)
    res = fcomp("sweep", cfg, "--out", out, "--quiet")
    assert res.returncode == 2 and "runs" in one_line(res.stderr)
    assert not list(elsewhere.iterdir())

    (out / "short" / "runs").unlink()
    assert fcomp("sweep", cfg, "--out", out, "--quiet").returncode == 0
    first = sorted((out / "short" / "runs").glob("*.arrow"))[0]
    shutil.copy(first, elsewhere / "outside.arrow")
    first.unlink()
    first.symlink_to(elsewhere / "outside.arrow")
    res = fcomp("sweep", cfg, "--out", out, "--quiet")
    assert res.returncode == 2 and first.name in one_line(res.stderr)


def test_a_run_file_damaged_anywhere_is_refused_or_read_never_a_crash(tmp_path):
    """Any one byte of a row file changed (every third byte, two ways): reading it gives the
    row or None with a warning, never an exception nor a crash (Arrow does not check the
    data it reads; without store's full validation some bytes of the dictionary-encoded
    columns crashed the process). A file whose numbers changed but which is still a valid
    row of that run reads as that row: the check is of form, not of content."""
    import warnings

    from fcomp.experiment import config
    from fcomp.sim.metrics import empty_metrics
    from fcomp.sweep.task import make_row

    run = config.load(Path(__file__).resolve().parents[1] / "configs" / "table2.toml").runs[5]
    row = make_row(run, empty_metrics(), "ok", "", math.nan, 0.0)
    store.write_run(tmp_path, row)
    path = store.run_path(tmp_path, run.run_hash)
    store._WRITTEN.pop(path)
    good = path.read_bytes()
    refused = 0
    for i in range(0, len(good), 3):
        for delta in (1, 0x80):
            bad = bytearray(good)
            bad[i] = (bad[i] + delta) % 256
            path.write_bytes(bytes(bad))
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                table = store._read_run_file(path, None, None)
            if table is None:
                refused += 1
                assert len(caught) == 1 and "not taken" in str(caught[0].message)
            else:
                table.to_pylist()
    assert refused > len(good) // 3  # most damage is seen


def test_tampered_run_files_are_redone_with_a_warning(tmp_path):
    """A run file copied over another and one replaced by an Arrow file holding only a
    status column do not count as done: both are redone (one warning line each) and the
    merged table equals an untouched sweep's."""
    cfg = _write(tmp_path, SHORT)
    out = tmp_path / "out"
    assert fcomp("sweep", cfg, "--out", out, "--quiet").returncode == 0
    expected = metrics(out, "short")
    files = sorted((out / "short" / "runs").glob("*.arrow"))
    shutil.copy(files[0], files[1])
    feather.write_feather(pa.table({"status": ["ok"]}), files[2])
    res = fcomp("sweep", cfg, "--out", out, "--quiet")
    assert res.returncode == 0, res.stderr
    assert "2 ran, 2 already done" in res.stderr  # the summary is on stderr
    warnings = [line for line in res.stderr.splitlines() if line.startswith("fcomp: warning:")]
    assert len(warnings) == 2 and "Traceback" not in res.stderr, res.stderr
    assert files[1].name in warnings[0] + warnings[1] and files[2].name in warnings[0] + warnings[1]
    pd.testing.assert_frame_equal(metrics(out, "short"), expected)


def _rewrite(path: Path, drop: str | None = None, meta: bytes | None = None) -> None:
    table = pq.read_table(path)
    if drop is not None:
        table = table.drop_columns([drop])
    if meta is not None:
        table = table.replace_schema_metadata({b"fcomp": meta})
    pq.write_table(table, path)


@pytest.fixture(scope="module")
def paper_result(tmp_path_factory):
    """A finished sweep that names paper Table 2 (so that check reads it too)."""
    root = tmp_path_factory.mktemp("paper")
    cfg = _write(root, SHORT.replace('name = "short"', 'name = "short"\npaper_table = 2'))
    assert fcomp("sweep", cfg, "--out", root / "out", "--quiet").returncode == 0
    return root / "out"


@pytest.mark.parametrize("damage, needle", [
    ({"drop": "settling_time"}, "settling_time"),
    ({"drop": "status"}, "status"),
    ({"drop": "observer.k"}, "observer.k"),
    ({"meta": b"not json"}, "metadata"),
    ({"meta": b'{"layout": 5}'}, "metadata"),
    ({"meta": b'{"name": "short", "paper_table": 7, "layout": {}, "config": ""}'}, "paper_table"),
])
def test_report_and_check_refuse_a_damaged_metrics_table(paper_result, tmp_path, damage, needle):
    """In-process (typer's CliRunner): what is tested is how the tables are read."""
    from typer.testing import CliRunner

    from fcomp.cli import app

    out = tmp_path / "out"
    shutil.copytree(paper_result, out)
    _rewrite(out / "short" / "metrics.parquet", **damage)
    for cmd in ("report", "check"):
        res = CliRunner().invoke(app, [cmd, str(out)])
        line = one_line(res.output)
        assert res.exit_code == 2 and "metrics.parquet" in line and needle in line, line


# -- runaway runs ------------------------------------------------------------------------


@pytest.mark.parametrize("sets, needle", [
    (["solver.step=1e-300", "measurement.delay=0"], "solver.step"),
    (["solver.horizon=1e9", "solver.log_interval=1e3"], "steps"),
    (["solver.horizon=1e7", "solver.step=1e-3", "solver.log_interval=1e3"], "steps"),
])
def test_runaway_step_counts_are_config_errors(tmp_path, sets, needle):
    start = time.monotonic()
    res = fcomp("run", *[a for s in sets for a in ("--set", s)], timeout=60)
    line = one_line(res.stderr)
    assert res.returncode == 2 and needle in line and "limit" in line, line
    assert time.monotonic() - start < 30
    base = "\n".join(f'"{k}" = {v}' for k, v in (s.split("=") for s in sets))
    cfg = _write(tmp_path, f'name = "runaway"\n[base]\n{base}\n')
    res = fcomp("sweep", cfg, "--out", tmp_path / "out", timeout=60)
    assert res.returncode == 2 and needle in one_line(res.stderr)
    assert not (tmp_path / "out").exists()


# -- interrupts --------------------------------------------------------------------------


@pytest.mark.parametrize("delay", [0.15, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0, 4.0])
def test_sigint_during_start_up_is_one_line_and_exit_130(tmp_path, delay):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) while the console
    script imports its modules (about a second), then while its two workers start (each
    imports fcomp before it runs anything)."""
    cfg = _write(tmp_path, LONG)
    proc = popen("sweep", cfg, "--out", tmp_path / "out", "--jobs", "2", "--backend", "loky",
                 "--quiet", start_new_session=True)
    time.sleep(delay)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # finished before the signal: nothing to check
        pytest.skip("the sweep ended before the signal")
    if delay < 0.5 and "init_import_site" in err:  # the interpreter's own first tens of
        pytest.skip("the signal came before the interpreter ran any fcomp code")  # ms
    assert proc.returncode == 130, err
    assert "interrupted" in one_line(err)


def _wait_running(proc: subprocess.Popen, seconds: float) -> None:
    """Until the process has burnt ``seconds`` of CPU (imports done, the kernel running)."""
    p = psutil.Process(proc.pid)
    assert wait_for(lambda: sum(p.cpu_times()[:2]) >= seconds, 60)


#: A driver that leaves its pool's semaphores behind, as an interrupt can while the workers
#: start: it kills its worker and exits without shutting the pool down.
LEAKING_DRIVER = """
import contextlib, os, signal, sys
from joblib.externals.loky import get_reusable_executor
from fcomp.sweep.workers import children_ignore_ctrl_c
with children_ignore_ctrl_c() if sys.argv[1] == "fcomp" else contextlib.nullcontext():
    executor = get_reusable_executor(max_workers=1)
    executor.submit(abs, -1).result()
    for process in list(executor._processes.values()):
        os.kill(process.pid, signal.SIGKILL)
    os._exit(0)
"""


@pytest.mark.parametrize("start", ["plain", "fcomp"])
def test_resource_trackers_do_not_warn_about_an_interrupted_pool(start):
    """The resource tracker outlives its driver and lists the leaked semaphores on the
    terminal when it ends (loky's, in a CI run interrupted at 4 s); started by fcomp it stays
    silent. The plain start shows that the driver does leak them."""
    done = subprocess.run([sys.executable, "-c", LEAKING_DRIVER, start], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0
    assert ("leaked semlock" in done.stderr) == (start == "plain"), done.stderr


def test_sigint_during_a_run_keeps_outputs_whole(tmp_path):
    """Once the interrupt reaches Python, `fcomp run` says so in one line, exits 130 and
    writes no output file."""
    series = tmp_path / "series.parquet"
    # 2e7 steps, about 5 s of kernel: still running after 2 s of CPU on a faster machine
    proc = popen("run", "--set", "friction.model=lugre", "--set", "solver.step=2e-7",
                 "--set", "solver.horizon=4", "--timeseries", series, start_new_session=True)
    _wait_running(proc, 2.0)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted" in one_line(err)
    assert not series.exists() and not list(tmp_path.glob(".*tmp"))


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_sigint_stops_a_long_run_within_two_seconds(tmp_path, command):
    cfg = _write(tmp_path, LONG)
    args = (["run", "--set", "friction.model=lugre", "--set", "solver.step=1e-6"]
            if command == "run" else ["sweep", cfg, "--out", tmp_path / "out", "--jobs", "1",
                                      "--quiet"])
    proc = popen(*args, start_new_session=True)
    _wait_running(proc, 3.0)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=2.0)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # not stopped in time: no need to wait longer
        proc.communicate()
        raise
    assert proc.returncode == 130 and "interrupted" in one_line(err)


def _interrupted_dask_sweep(tmp_path) -> tuple[int, str]:
    pytest.importorskip("dask.distributed")
    cfg = _write(tmp_path, LONG)  # runs of seconds: still computing after 4 s of worker CPU
    out = tmp_path / "out"
    proc = popen("sweep", cfg, "--out", out, "--backend", "dask", "--jobs", "2", "--quiet",
                 start_new_session=True)
    # the cluster is up and computing when its worker processes burn CPU
    assert wait_for(lambda: sum(sum(c.cpu_times()[:2]) for c in
                                psutil.Process(proc.pid).children(recursive=True)) > 4.0, 90)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def test_sigint_during_a_dask_sweep_ends_with_exit_130_and_its_line(tmp_path):
    """fcomp's own line and exit code, and no traceback from fcomp's code."""
    code, err = _interrupted_dask_sweep(tmp_path)
    assert code == 130, err
    ours = [line for line in err.splitlines() if line.startswith("fcomp:")]
    assert ours == ["fcomp: interrupted; finished runs are kept, rerun the same command to "
                    "resume"], err
    package = Path(store.__file__).resolve().parent  # no traceback frame in fcomp's code
    assert f'File "{package}' not in err, err


def test_sigint_during_a_dask_sweep_is_one_line(tmp_path):
    """Nothing else on stderr: in particular no teardown noise from the workers' processes,
    which write to the driver's stderr (fcomp.sweep.workers.dask_setup)."""
    code, err = _interrupted_dask_sweep(tmp_path)
    assert code == 130 and "interrupted" in one_line(err)


# -- dying processes ---------------------------------------------------------------------


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGHUP])
def test_workers_exit_when_their_parent_is_killed(tmp_path, sig):
    """--jobs 8 on two runs starts two workers; a SIGKILL or SIGHUP (a closed terminal) of
    the sweep's process, not of its group, leaves no worker computing for more than a few
    seconds."""
    cfg = _write(tmp_path, LONG)
    proc = popen("sweep", cfg, "--out", tmp_path / "out", "--jobs", "8", "--backend", "loky",
                 "--quiet")
    workers = []
    try:
        assert wait_for(lambda: len(workers_of(proc.pid)) >= 2, 60)
        time.sleep(3.0)  # both runs in the kernel
        workers = workers_of(proc.pid)
        assert len(workers) == 2
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
        if sig == signal.SIGHUP:  # handled: ends like Ctrl-C
            assert proc.returncode == 130 and "interrupted" in one_line(err)
        gone, alive = psutil.wait_procs(workers, timeout=5.0)
        assert not alive, f"{len(alive)} orphaned workers still running"
    finally:  # never leave an orphan behind, whatever failed
        for w in workers:
            with contextlib.suppress(psutil.Error):
                w.kill()


#: Four short runs and one that needs far more CPU time than the limit below.
CRASH = SHORT.replace('name = "short"', 'name = "crash"') + """
[[sweep]]
"observer.k" = [9]
"friction.model" = ["lugre"]
"solver.step" = [1e-6]
"solver.horizon" = [40.0]
"""


def _cpu_limit(seconds: int):
    def limit():
        resource.setrlimit(resource.RLIMIT_CPU, (seconds, seconds + 1))
    return limit


def test_a_worker_killed_twice_is_an_error_row(tmp_path):
    """Every process of the sweep may use 5 s of CPU (as a memory limit would kill a
    process, the system kills it beyond): the long run kills its worker, is retried once in
    a fresh worker, kills that one too and is recorded as an error; the others finish."""
    cfg = _write(tmp_path, CRASH)
    out = tmp_path / "out"
    res = fcomp("sweep", cfg, "--out", out, "--jobs", "2", "--backend", "loky", "--quiet",
                timeout=180,
                preexec_fn=_cpu_limit(5))
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert "5 runs: 5 ran, 0 already done, 1 failed" in res.stderr
    df = metrics(out, "crash")
    assert list(df["status"]) == ["ok"] * 4 + ["error"]
    assert re.search(r"worker", df["message"].iloc[-1])
    failed = [line for line in res.stderr.splitlines() if line.startswith("  failed")]
    assert len(failed) == 1 and "observer.k=9" in failed[0]


def test_a_worker_killed_once_is_retried(tmp_path):
    """Runs of about 9 s of kernel; the worker is killed once it has burnt 3 s of CPU (about
    1.5 s of start and 1.5 s into its run), so its run is in flight even on a machine a few
    times faster."""
    cfg = _write(tmp_path, LONG)
    ref = tmp_path / "ref"
    assert fcomp("sweep", cfg, "--out", ref, "--quiet", timeout=180).returncode == 0
    out = tmp_path / "out"
    proc = popen("sweep", cfg, "--out", out, "--jobs", "2", "--backend", "loky", "--quiet")
    assert wait_for(lambda: len(workers_of(proc.pid)) >= 2, 60)
    victim = workers_of(proc.pid)[0]

    def busy() -> bool:
        try:
            return sum(victim.cpu_times()[:2]) >= 3.0
        except psutil.NoSuchProcess:  # gone before: the assert below says so
            return True

    assert wait_for(busy, 60) and victim.is_running(), "the worker ended before its kill"
    victim.kill()
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err
    pd.testing.assert_frame_equal(metrics(out, "long"), metrics(ref, "long"))


# -- write errors ------------------------------------------------------------------------


def test_a_config_name_too_long_for_the_filesystem_is_refused_before_running(tmp_path):
    cfg = _write(tmp_path, SHORT.replace('"short"', f'"{"n" * 300}"'))
    res = fcomp("sweep", cfg, "--out", tmp_path / "out", "--quiet")
    line = one_line(res.stderr)
    assert res.returncode == 2 and "name" in line and "255" in line, line
    assert not (tmp_path / "out").exists()


def test_an_unusable_runs_folder_is_refused_before_running(tmp_path):
    cfg = _write(tmp_path, SHORT)
    (tmp_path / "out" / "short").mkdir(parents=True)
    (tmp_path / "out" / "short" / "runs").write_text("a file, not a folder")
    res = fcomp("sweep", cfg, "--out", tmp_path / "out", "--quiet")
    assert res.returncode == 2 and "runs" in one_line(res.stderr)
    assert not (tmp_path / "out" / "short" / "responses").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_runs_folder_is_refused_before_running(tmp_path):
    cfg = _write(tmp_path, SHORT)
    runs = tmp_path / "out" / "short" / "runs"
    runs.mkdir(parents=True)
    runs.chmod(0o555)
    try:
        res = fcomp("sweep", cfg, "--out", tmp_path / "out", "--quiet")
    finally:
        runs.chmod(0o755)
    assert res.returncode == 2 and "runs" in one_line(res.stderr)


def _file_size_limit(nbytes: int):
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


def test_a_write_that_fails_mid_sweep_is_one_line_and_keeps_finished_runs(tmp_path):
    """Files may not grow beyond 100 kB (as on a full disk, a write fails): the 8 s run's
    response cannot be written. One line names the file and the OS error; the runs that
    finished before it are readable and a rerun without the limit skips them."""
    cfg = _write(tmp_path, 'name = "full"\n[[sweep]]\n"solver.horizon" = [1.0, 1.5, 8.0]\n'
                           '[table]\nrows = ["solver.horizon"]\n')
    out = tmp_path / "out"
    res = fcomp("sweep", cfg, "--out", out, "--jobs", "1", "--quiet",
                preexec_fn=_file_size_limit(100_000))
    line = one_line(res.stderr)
    assert res.returncode == 2 and "responses" in line and "File too large" in line, line
    runs = sorted((out / "full" / "runs").glob("*"))
    assert len(runs) == 2 and all(feather.read_table(f).num_rows == 1 for f in runs)
    assert not [p for p in (out / "full").rglob("*") if p.name.endswith(".tmp")]
    res = fcomp("sweep", cfg, "--out", out, "--quiet")
    assert res.returncode == 0 and "1 ran, 2 already done" in res.stderr


# -- concurrency -------------------------------------------------------------------------

#: Four runs of about a second each.
SHARED = LONG.replace("1e-6", "1e-5").replace('"observer.k" = [1, 2]',
                                               '"observer.k" = [1, 2, 3, 4]')


def test_two_concurrent_sweeps_compute_each_run_once(tmp_path):
    """Started together, two sweeps of the same config into one directory: each run is
    computed by one of them (the counts of "ran" add up to the runs), each summary accounts
    for every run, and the table is whole (tests/test_reliability.py compares such a table
    with an undisturbed sweep's)."""
    cfg = _write(tmp_path, SHARED)
    out = tmp_path / "out"
    procs = [popen("sweep", cfg, "--out", out, "--jobs", "1", "--quiet") for _ in range(2)]
    results = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], results
    ran = [int(re.search(r"(\d+) ran", e).group(1)) for _, e in results]  # summaries: stderr
    assert sum(ran) == 4, results
    for _, o in results:  # each summary accounts for every run
        counts = re.findall(r"(\d+) (?:ran|done by another sweep|already done)", o)
        assert sum(int(c) for c in counts) == 4, o
    df = metrics(out, "long")
    assert list(df["status"]) == ["ok"] * 4 and df["run_hash"].is_unique


@pytest.mark.parametrize("method", ["rk4", "rk4_events"])
def test_a_set_stop_flag_stops_the_kernel_at_once(method):
    """The kernels' stop flag (fcomp.sim.simulate.stoppable sets it on Ctrl-C): set before the
    run, the kernel returns at its first step, status interrupted, nothing logged."""
    from fcomp.model.params import make_params
    from fcomp.model.registry import STATUS
    from fcomp.sim.simulate import kernel_call, stop_flag

    run, args = kernel_call(make_params({"solver.method": method, "solver.step": 1e-3}))
    stop = stop_flag()
    stop[0] = 1
    out = run(*args, stop)
    assert (out[0], out[1], out[2]) == (0, STATUS["interrupted"], 0.0)


@pytest.mark.parametrize("method, step", [("rk4", 2e-7), ("rk4_events", 1e-6)])
def test_sigint_stops_simulate_in_this_process(method, step):
    """Ctrl-C during a long simulate() call (4 s of LuGre at a tiny step: about 5 s of kernel
    on the development machine, so still several times the 0.5 s before the signal on a
    faster one) raises KeyboardInterrupt within a fraction of a second; a wakeup fd set
    before (as an event loop sets one) is restored and gets the signal's byte. The signal
    comes from another process, as a terminal's does. Python's own SIGINT handler is set
    for the test: a pytest started with & by a shell without job control inherits SIGINT
    ignored, and Python then installs no handler (reproduced: the run went to its end)."""
    import socket

    from fcomp import simulate

    r, w = socket.socketpair()
    w.setblocking(False)
    previous_handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    previous = signal.set_wakeup_fd(w.fileno())
    params = {"friction.model": "lugre", "solver.method": method, "solver.step": step,
              "solver.horizon": 4.0}
    simulate({**params, "solver.horizon": 0.01})  # compiled or loaded before timing
    start = time.perf_counter()
    killer = subprocess.Popen(["sh", "-c", f"sleep 0.5; kill -INT {os.getpid()}"])
    try:
        try:
            simulate(params)
            raised = False
        except KeyboardInterrupt:
            raised = True
        elapsed = time.perf_counter() - start
        assert raised, f"simulate() returned after {elapsed:.2f} s without KeyboardInterrupt"
        assert signal.set_wakeup_fd(w.fileno()) == w.fileno()  # ours is back
        assert r.recv(16) == bytes([signal.SIGINT])
    finally:
        killer.kill()
        killer.wait()
        signal.set_wakeup_fd(previous)
        signal.signal(signal.SIGINT, previous_handler)
        r.close()
        w.close()
    assert elapsed < 1.5, elapsed
