"""A results directory's guards (fcomp.sweep.outdir), run files checked against their run
(fcomp.sweep.store) and runs alone in a worker of their own (fcomp.sweep.workers), in-process (issue 12)."""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal

import pyarrow as pa
import pyarrow.feather as feather
import pytest

from fcomp.experiment import config
from fcomp.sweep import outdir, store
from fcomp.errors import OutputError, RunFileWarning
from fcomp.sweep.runner import run_schema, sweep
from fcomp.sweep.workers import WorkerDied, children_ignore_ctrl_c, run_alone


def _hold_claim(out, run_hash, held, release):
    with outdir.Claims(out) as claims:
        assert claims.take(run_hash)
        held.set()
        release.wait(30)


def test_a_claim_is_held_against_other_processes_until_released_or_ended(tmp_path):
    """POSIX record locks: another process cannot take a claimed run, can once the holder
    lets it go or ends, and runs with other hashes stay free meanwhile."""
    ctx = multiprocessing.get_context("spawn")
    held, release = ctx.Event(), ctx.Event()
    child = ctx.Process(target=_hold_claim, args=(tmp_path, "0123456789abcdef", held, release))
    child.start()
    try:
        assert held.wait(60)
        with outdir.Claims(tmp_path) as claims:
            assert not claims.take("0123456789abcdef")
            assert claims.take("fedcba9876543210")
            release.set()
            child.join(30)
            assert claims.take("0123456789abcdef")
    finally:
        release.set()
        child.join(30)


def test_a_claimed_run_is_free_again_when_its_holder_is_killed(tmp_path):
    ctx = multiprocessing.get_context("spawn")
    held, release = ctx.Event(), ctx.Event()
    child = ctx.Process(target=_hold_claim, args=(tmp_path, "0123456789abcdef", held, release))
    child.start()
    assert held.wait(60)
    child.kill()
    child.join(30)
    with outdir.Claims(tmp_path) as claims:
        assert claims.take("0123456789abcdef")


def test_lock_files_are_never_followed_nor_truncated(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / outdir.LOCK).write_text("kept")
    with outdir.locked(out):
        pass
    assert (out / outdir.LOCK).read_text() == "kept"  # opened without O_TRUNC
    (out / outdir.CLAIMS).symlink_to(victim)
    with pytest.raises(OutputError, match="symbolic link"):
        with outdir.Claims(out) as claims:
            claims.take("0123456789abcdef")
    with pytest.raises(OutputError, match="symbolic link"):
        outdir.check_links(out)
    assert victim.read_text() == "precious"


def test_links_inside_the_directory_are_allowed_and_links_out_refused(tmp_path):
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    (out / "elsewhere").mkdir()
    (out / "responses").symlink_to(out / "elsewhere")  # stays inside: allowed
    (out / "runs" / "a.arrow").symlink_to(out / "elsewhere")
    outdir.check_links(out)
    (out / "runs" / "b.arrow").symlink_to(tmp_path)
    with pytest.raises(OutputError, match="b.arrow.*outside"):
        outdir.check_links(out)


def test_check_writable_names_what_cannot_be_created(tmp_path):
    with pytest.raises(OutputError, match="255 bytes"):
        outdir.check_writable(tmp_path / ("n" * 256))
    outdir.check_writable(tmp_path / ("n" * 255))
    (tmp_path / "res" / "responses").mkdir(parents=True)
    (tmp_path / "res" / "runs").write_text("")
    with pytest.raises(OutputError, match="runs: not writable"):
        outdir.check_writable(tmp_path / "res")
    assert not (tmp_path / ("n" * 255)).exists()  # probes create nothing


def test_run_files_count_only_when_they_are_their_runs(small_config, tmp_path):
    """A file copied over another run's, one fcomp did not write (a status column) and one
    with a column of another type are not done: warned about, left out of the tables."""
    exp = config.load(small_config)
    s = sweep(exp, tmp_path, jobs=1)
    schemas = {r.run_hash: run_schema(r) for r in exp.runs}
    files = sorted((s.out / "runs").glob("*.arrow"))
    shutil.copy(files[0], files[1])
    feather.write_feather(pa.table({"status": ["ok"]}), files[2])
    t = feather.read_table(files[3])
    i = t.schema.get_field_index("observer.k")
    feather.write_feather(t.set_column(i, "observer.k", pa.array(["1"])), files[3])
    with pytest.warns(RunFileWarning) as caught:
        states = store.run_states(s.out, schemas)
    assert set(states) == set(schemas) - {f.stem for f in files[1:4]}
    messages = " ".join(str(w.message) for w in caught)
    assert "copied over it" in messages and "lacks the column" in messages
    assert "column observer.k is" in messages
    with pytest.warns(RunFileWarning):
        df = store.read_runs(s.out, set(schemas), schemas)
    assert len(df) == 7 and df["run_hash"].is_unique
    with pytest.warns(RunFileWarning) as caught:
        assert len(store.run_states(s.out)) == 8  # without schemas: the hash is checked
    assert "has no run_hash column" in " ".join(str(w.message) for w in caught)
    with pytest.warns(RunFileWarning):
        again = sweep(exp, tmp_path, jobs=1)
    assert (again.ran, again.skipped) == (3, 7)


def test_a_sweep_starts_no_more_workers_than_runs(small_config, tmp_path, monkeypatch):
    import fcomp.sweep.runner as runner

    seen = []
    real = runner._backend

    def spy(jobs, backend, scheduler):  # records the count, then runs in this process
        seen.append(jobs)
        return real(1, "sequential", scheduler)

    monkeypatch.setattr(runner, "_backend", spy)
    exp = config.load(small_config)
    sweep(exp, tmp_path, jobs=16, backend="loky")
    import joblib

    assert seen == [min(10, joblib.cpu_count())]  # nor more than the cores


def test_run_alone_returns_or_reports_the_death_of_its_worker():
    assert run_alone(divmod, 7, 2) == (3, 1)
    assert run_alone(os.getpid) != os.getpid()  # in a process of its own
    with pytest.raises(WorkerDied, match="exit code"):
        run_alone(os._exit, 3)


def test_workers_start_with_ctrl_c_blocked_and_the_driver_keeps_it():
    """A Ctrl-C at the terminal reaches every process of the group: the workers started
    inside children_ignore_ctrl_c block it from their first instruction and ignore it once
    initialized; the driver's own mask is back afterwards."""
    with children_ignore_ctrl_c():
        assert signal.SIGINT in run_alone(signal.pthread_sigmask, signal.SIG_BLOCK, set())
        assert run_alone(signal.getsignal, signal.SIGINT) == signal.SIG_IGN
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, set())
