"""Sweeps: run an experiment's simulations in parallel and record each as it finishes.

The runs go through joblib (``loky`` processes by default, ``dask`` for a cluster) with
``return_as="generator_unordered"``; the driver persists every finished run at once
(fcomp.store), skips runs already on disk, and merges the per-run files into the sweep's
tables at the end. A diverged or failing run is a row with its status, not a lost sweep.
A run on disk whose metric conventions differ from the config's is measured again from its
stored response, without simulating it again.

A run is computed once even when two sweeps share a directory: the driver claims each run
before handing it to a worker (fcomp.outdir.Claims) and skips, then waits for, runs that
another process has claimed. Workers end with their driver (fcomp.workers), no more are
started than there are runs, and the runs in flight when a worker process dies (killed by
the system) are each run once more, alone in a fresh worker; one that kills that worker too
is recorded as an error.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from fcomp import __version__, outdir, store
from fcomp.config import Experiment, Run
from fcomp.errors import ParameterError
from fcomp.metrics import RESPONSE_COLUMNS, empty_metrics, response_metrics, result_metrics
from fcomp.params import flatten, metrics_hash
from fcomp.simulate import simulate
from fcomp.table import CASE, paper_layout
from fcomp.workers import WorkerDied, children_ignore_ctrl_c, init_worker, run_alone

BACKENDS = ("loky", "threading", "sequential", "dask")
SCHEDULER_ENV = "FCOMP_SCHEDULER"


@dataclass(frozen=True)
class SweepSummary:
    """What a sweep did: counts, failures and where the tables are."""

    out: Path
    total: int
    ran: int
    skipped: int
    failed: tuple[str, ...]  # "labels: status (message)" per failed run
    wall_time: float
    remeasured: int = 0  # runs measured again from their stored response, not simulated
    others: int = 0  # runs another process computed while this sweep waited for them


def measured_row(run: Run, metrics: dict[str, float]) -> dict[str, Any]:
    """The labels, parameters, metric conventions and metrics of a run's row."""
    row: dict[str, Any] = {CASE: run.labels.get(CASE)}
    flat = flatten(run.params)
    flat["predictor.coeffs"] = [float(c) for c in flat["predictor.coeffs"]]
    row.update(flat)
    row.update(flatten(run.metrics))
    row.update(metrics)
    row["metrics_hash"] = metrics_hash(run.metrics)
    return row


def run_one(run: Run, timeseries: bool = False):
    """Simulate one run (executed in a worker): returns (its metrics row, the response its
    metrics need or None, its whole time series when ``timeseries``, else None)."""
    start = time.perf_counter()
    series = response = None
    try:
        result = simulate(run.params)
        metrics = result_metrics(result, run.metrics)
        status, message, t_fail = result.status, "", result.t_fail
        if status == "diverged":
            message = f"state left the bound or became non-finite at t = {t_fail:.6g} s"
        else:
            response = {k: result.data[k] for k in RESPONSE_COLUMNS}
        if timeseries:
            series = dict(result.data)
    except Exception as exc:  # a bug in one run must not kill the sweep
        metrics, status, t_fail = empty_metrics(), "error", math.nan
        message = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    row = _row(run, metrics, status, message, t_fail, time.perf_counter() - start)
    return row, response, series


def _row(run: Run, metrics: dict[str, float], status: str, message: str, t_fail: float,
         wall_time: float) -> dict[str, Any]:
    row = measured_row(run, metrics)
    row.update(
        status=status,
        message=message,
        t_fail=t_fail,
        wall_time=wall_time,
        run_hash=run.run_hash,
        fcomp_version=__version__,
    )
    return row


def run_schema(run: Run):
    """The schema of ``run``'s file in runs/ (fcomp.store.run_schema of its row)."""
    return store.run_schema(_row(run, empty_metrics(), "ok", "", math.nan, math.nan))


def remeasure(run: Run, target: Path) -> bool:
    """Measure a persisted run again under the run's metric conventions, from its stored
    response; False when the row or the response is not on disk (the run must be redone)."""
    old = store.read_run(target, run.run_hash, run_schema(run))
    if old is None:
        return False
    if old["status"] == "ok":
        response = store.read_response(target, run.run_hash)
        if response is None or not set(RESPONSE_COLUMNS) <= set(response):
            return False
        metrics = response_metrics(run.params, response, run.metrics)
    else:
        metrics = empty_metrics()
    row = {**old, **measured_row(run, metrics)}
    store.write_run(target, row)
    return True


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel once before workers start."""
    simulate({"solver.horizon": 0.01, "solver.step": 1e-3, "solver.log_interval": 1e-3,
              "measurement.delay": 0.0})


def check_backend(backend: str) -> None:
    """Refuse an unknown backend, or dask without dask.distributed, before anything runs."""
    if backend not in BACKENDS:
        raise ParameterError(
            f"--backend: unknown backend {backend!r}; allowed: {', '.join(BACKENDS)}"
        )
    if backend == "dask":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise ParameterError(
                "--backend dask: dask.distributed is not installed; "
                "install it with: pip install 'fcomp[dask]'"
            ) from None


def _backend(jobs: int, backend: str, scheduler: str | None):
    """(joblib config context, n_jobs, cleanup) for a backend name."""
    import joblib

    if backend == "loky":  # workers that leave Ctrl-C to this process, end with it
        return (joblib.parallel_config(backend="loky", initializer=init_worker,
                                       initargs=(os.getpid(),)), jobs, lambda: None)
    if backend != "dask":
        name, n = ("threading", 1) if backend == "sequential" else (backend, jobs)
        return joblib.parallel_config(backend=name), n, lambda: None
    from dask.distributed import Client, LocalCluster

    scheduler = scheduler or os.environ.get(SCHEDULER_ENV)
    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout="20s")
        else:
            # workers that leave Ctrl-C and logging to this process (fcomp.workers.
            # dask_setup), the scheduler's HTTP server on a free port (no warning when 8787
            # is taken)
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", preload=["fcomp.workers"])
            client = Client(cluster)
    except (OSError, ValueError, TimeoutError) as exc:
        raise ParameterError(
            f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({exc})"
        ) from None

    def close() -> None:  # a second Ctrl-C or SIGTERM here must not leave the cluster up
        with _quiet_logs("distributed"):
            with contextlib.suppress(Exception, KeyboardInterrupt):
                client.close()
            if cluster is not None:
                with contextlib.suppress(Exception, KeyboardInterrupt):
                    cluster.close()

    return joblib.parallel_config(backend="dask"), -1, close


@contextlib.contextmanager
def _quiet_logs(name: str):
    """No log lines from the logger ``name``'s handlers for a while: while a local cluster
    shuts down after an interrupt, distributed reports each worker it has to kill (busy in
    the kernel, it does not stop when asked); the interrupt's one line says enough."""
    handlers = list(logging.getLogger(name).handlers)
    levels = [h.level for h in handlers]
    for h in handlers:
        h.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for h, level in zip(handlers, levels):
            h.setLevel(level)


def sweep(
    exp: Experiment,
    out: str | Path,
    jobs: int = 2,
    backend: str = "loky",
    force: bool = False,
    timeseries: bool = False,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> SweepSummary:
    """Run every run of ``exp`` not yet in ``out/<name>``, then merge the tables.

    Each finished run is persisted at once; failures (diverged or error) of this sweep and of
    earlier, resumed ones are listed in the summary. A run file that is not what fcomp
    writes for its run does not count as done (a RunFileWarning names it). Problems of the
    results directory (not writable, a name too long, links out of it, a write that fails)
    raise fcomp.errors.OutputError naming the path, before any run where they can be seen.
    """
    start = time.perf_counter()
    if jobs < 1:
        raise ParameterError(f"--jobs: must be at least 1 (got {jobs})")
    check_backend(backend)
    target = Path(out) / exp.name
    outdir.check_writable(target, outdir.RUN_FOLDERS if timeseries else outdir.RUN_FOLDERS[:2])
    outdir.check_links(target)
    schemas = {r.run_hash: run_schema(r) for r in exp.runs}
    states = {} if force else store.run_states(target, schemas)
    todo, stale = [], []
    for r in exp.runs:
        state = states.get(r.run_hash)
        if state is None or (timeseries and not state["timeseries"] and state["status"] != "error"):
            todo.append(r)
        elif state["metrics_hash"] != metrics_hash(r.metrics):
            stale.append(r)
    remeasured = 0
    for r in stale:  # in the driver: reading a response and measuring it takes milliseconds
        if remeasure(r, target):
            remeasured += 1
        else:
            todo.append(r)
    work = _Work(target, schemas, force, timeseries, progress, len(todo))
    if todo:
        warm_up()
        processes = backend in ("loky", "dask") and min(jobs, len(todo)) > 1
        with outdir.Claims(target) as work.claims, \
                children_ignore_ctrl_c() if processes else contextlib.nullcontext():
            _compute(todo, work, jobs, backend, scheduler)
    df = merge(exp, target)
    failed = [_failure_line(exp, row) for _, row in df.iterrows() if row["status"] != "ok"]
    return SweepSummary(target, len(exp.runs), work.ran,
                        len(exp.runs) - work.ran - work.others - remeasured, tuple(failed),
                        time.perf_counter() - start, remeasured, work.others)


@dataclass
class _Work:
    """The driver's bookkeeping of the runs it computes."""

    target: Path
    schemas: dict[str, Any]
    force: bool
    timeseries: bool
    progress: Callable[[int, int, dict[str, Any]], None] | None
    total: int
    claims: Any = None  # fcomp.outdir.Claims while computing
    ran: int = 0
    others: int = 0

    def persist(self, row: dict[str, Any], response, series) -> None:
        """Write a finished run (its response and series before its row: a run on disk has
        them) and let its claim go."""
        h = row["run_hash"]
        if response is not None:
            store.write_response(self.target, h, response)
        if series is not None:
            store.write_timeseries(self.target, h, series)
        store.write_run(self.target, row)
        self.claims.release(h)
        self.ran += 1
        if self.progress is not None:
            self.progress(self.ran + self.others, self.total, row)

    def done_elsewhere(self, run: Run) -> bool:
        """Whether another process has stored ``run`` as this sweep would have (same
        conventions; with its time series when they are asked for)."""
        state = store.run_state(self.target, run.run_hash, self.schemas[run.run_hash])
        return state is not None and state["metrics_hash"] == metrics_hash(run.metrics) and (
            not self.timeseries or state["timeseries"] or state["status"] == "error")


def _compute(todo: list[Run], work: _Work, jobs: int, backend: str,
             scheduler: str | None) -> None:
    """Compute ``todo``: rounds over the runs not yet handed out; the runs in flight when a
    worker died, once more each, alone; then the runs other processes had claimed, once
    they let them go (done there: counted, not computed; else computed here)."""
    pending, deferred = list(todo), []
    while pending:
        skipped, lost, pending = _round(pending, work, jobs, backend, scheduler)
        deferred += skipped
        for r in lost:
            try:
                row, response, series = run_alone(run_one, r, work.timeseries)
            except WorkerDied as exc:
                row, response, series = _row(
                    r, empty_metrics(), "error",
                    f"its worker process died twice ({exc}), as when the system kills a "
                    "process that uses too much memory; not retried again",
                    math.nan, math.nan), None, None
            work.persist(row, response, series)
        if not pending:
            for r in deferred:
                work.claims.wait(r.run_hash)  # until the other process has stored it, or ended
                if work.done_elsewhere(r):
                    work.claims.release(r.run_hash)
                    work.others += 1
                else:
                    pending.append(r)
            deferred = []


def _round(runs: list[Run], work: _Work, jobs: int, backend: str, scheduler: str | None):
    """One joblib pass over ``runs``; returns (runs another process holds, runs in flight
    when a worker process died, runs not reached because of it)."""
    import joblib
    from joblib.externals.loky import BrokenProcessPool

    held_elsewhere: list[Run] = []
    in_flight: dict[str, Run] = {}
    reached = 0

    def tasks():  # consumed lazily by joblib: each run is claimed just before it is handed out
        nonlocal reached
        for r in runs:
            reached += 1
            if not work.claims.take(r.run_hash):
                held_elsewhere.append(r)
            elif not work.force and work.done_elsewhere(r):
                work.claims.release(r.run_hash)
                work.others += 1
            else:
                in_flight[r.run_hash] = r
                yield joblib.delayed(run_one)(r, work.timeseries)

    ctx, n_jobs, close = _backend(min(jobs, len(runs)), backend, scheduler)
    try:
        with ctx:
            # batch_size=1: a worker that dies takes only the runs handed to it with it
            par = joblib.Parallel(n_jobs=n_jobs, return_as="generator_unordered", batch_size=1)
            with contextlib.closing(par(tasks())) as results:
                for row, response, series in results:
                    in_flight.pop(row["run_hash"])
                    work.persist(row, response, series)
    except BrokenProcessPool:  # a loky worker died (Dask reruns a lost task itself)
        return held_elsewhere, list(in_flight.values()), runs[reached:]
    finally:
        close()
    return held_elsewhere, [], []


def _failure_line(exp: Experiment, row) -> str:
    run = next(r for r in exp.runs if r.run_hash == row["run_hash"])
    labels = ", ".join(f"{k}={v}" for k, v in run.labels.items())
    return f"[{labels}] {row['status']}: {row['message']}"


def merge(exp: Experiment, target: Path) -> pd.DataFrame:
    """Merge the per-run rows of ``exp`` (in config order) into metrics.parquet and
    table.parquet; both are rewritten atomically under the directory's lock. Labels come
    from the current config, so a renamed case shows its new name."""
    order = {r.run_hash: i for i, r in enumerate(exp.runs)}
    cases = {r.run_hash: r.labels.get(CASE) for r in exp.runs}
    schemas = {r.run_hash: run_schema(r) for r in exp.runs}
    with outdir.locked(target):
        df = store.read_runs(target, set(order), schemas)
        if df.empty:
            return df
        df = df.assign(_order=df["run_hash"].map(order)).sort_values("_order")
        df = df.drop(columns="_order").reset_index(drop=True)
        df[CASE] = df["run_hash"].map(cases)
        meta = {"config": exp.source, "name": exp.name, "paper_table": exp.spec.paper_table,
                "layout": exp.spec.table.model_dump(), "complete": len(df) == len(order)}
        store.write_table(target / "metrics.parquet", df, meta)
        store.write_table(target / "table.parquet", paper_layout(df, exp.spec.table), meta)
    return df


__all__ = ["sweep", "run_one", "run_schema", "remeasure", "merge", "SweepSummary", "BACKENDS"]
