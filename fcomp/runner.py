"""Sweeps: run an experiment's simulations in parallel and record each as it finishes.

The runs go through joblib (``loky`` processes by default, ``dask`` for a cluster) with
``return_as="generator_unordered"``; the driver persists every finished run at once
(fcomp.store), skips runs already on disk, and merges the per-run files into the sweep's
tables at the end. A diverged or failing run is a row with its status, not a lost sweep.
A run on disk whose metric conventions differ from the config's is measured again from its
stored response, without simulating it again.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from fcomp import __version__, robust, store
from fcomp.config import Experiment, Run
from fcomp.errors import ParameterError
from fcomp.metrics import RESPONSE_COLUMNS, empty_metrics, response_metrics, result_metrics
from fcomp.params import flatten, metrics_hash
from fcomp.simulate import simulate
from fcomp.table import CASE, SAMPLE, paper_layout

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
    row = measured_row(run, metrics)
    row.update(
        status=status,
        message=message,
        t_fail=t_fail,
        wall_time=time.perf_counter() - start,
        run_hash=run.run_hash,
        fcomp_version=__version__,
    )
    return row, response, series


def remeasure(run: Run, target: Path) -> bool:
    """Measure a persisted run again under the run's metric conventions, from its stored
    response; False when the row or the response is not on disk (the run must be redone)."""
    old = store.read_run(target, run.run_hash)
    if old is None:
        return False
    if old["status"] == "ok":
        response = store.read_response(target, run.run_hash)
        if response is None:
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
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
    except (OSError, ValueError, TimeoutError) as exc:
        raise ParameterError(
            f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({exc})"
        ) from None

    def close() -> None:  # a second Ctrl-C or SIGTERM here must not leave the cluster up
        with contextlib.suppress(Exception, KeyboardInterrupt):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception, KeyboardInterrupt):
                cluster.close()

    return joblib.parallel_config(backend="dask"), -1, close


def checked_target(out: str | Path, name: str, jobs: int, backend: str) -> Path:
    """``out/<name>``, after refusing a bad worker count, an unknown backend or an output
    directory that cannot be written (nothing is created)."""
    if jobs < 1:
        raise ParameterError(f"--jobs: must be at least 1 (got {jobs})")
    check_backend(backend)
    target = Path(out) / name
    try:
        store.check_writable(target)
    except OSError as exc:
        raise ParameterError(
            f"--out {out}: results directory is not writable ({exc.strerror})"
        ) from None
    return target


def execute(
    runs: Sequence[Run],
    target: Path,
    jobs: int = 2,
    backend: str = "loky",
    force: bool = False,
    timeseries: bool = False,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    responses: bool = True,
) -> tuple[int, int]:
    """Simulate every run of ``runs`` that is not yet persisted under ``target`` (one file
    per run, named by its hash) and re-measure those stored under other metric conventions;
    returns (runs simulated, runs re-measured). Each finished run is persisted at once.
    ``responses=False`` keeps no response files (a later change of conventions then
    simulates those runs again instead of re-measuring them)."""
    import joblib

    states = {} if force else store.run_states(target)
    todo, stale = [], []
    for r in runs:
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
    if todo:
        warm_up()
        ctx, n_jobs, close = _backend(jobs, backend, scheduler)
        try:
            with ctx:
                par = joblib.Parallel(n_jobs=n_jobs, return_as="generator_unordered")
                results = par(joblib.delayed(run_one)(r, timeseries) for r in todo)
                for i, (row, response, series) in enumerate(results, 1):
                    # before the row: a run on disk has its response and series
                    if response is not None and responses:
                        store.write_response(target, row["run_hash"], response)
                    if series is not None:
                        store.write_timeseries(target, row["run_hash"], series)
                    store.write_run(target, row)
                    if progress is not None:
                        progress(i, len(todo), row)
        finally:
            close()
    return len(todo), remeasured


def sweep(
    exp: Experiment,
    out: str | Path,
    jobs: int = 2,
    backend: str = "loky",
    force: bool = False,
    timeseries: bool = False,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
    responses: bool = True,
) -> SweepSummary:
    """Run every run of ``exp`` not yet in ``out/<name>``, then merge the tables.

    Each finished run is persisted at once; failures (diverged or error) of this sweep and of
    earlier, resumed ones are listed in the summary. ``responses=False`` keeps no response
    files (about 1 MB a run at a 1 ms log over 40 s; see execute).
    """
    start = time.perf_counter()
    target = checked_target(out, exp.name, jobs, backend)
    ran, remeasured = execute(exp.runs, target, jobs=jobs, backend=backend, force=force,
                              timeseries=timeseries, scheduler=scheduler, progress=progress,
                              responses=responses)
    df = merge(exp, target)
    failed = [_failure_line(exp, row) for _, row in df.iterrows() if row["status"] != "ok"]
    return SweepSummary(target, len(exp.runs), ran, len(exp.runs) - ran - remeasured,
                        tuple(failed), time.perf_counter() - start, remeasured)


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
    samples = {r.run_hash: r.labels[SAMPLE] for r in exp.runs if SAMPLE in r.labels}
    with store.locked(target):
        df = store.read_runs(target, set(order))
        if df.empty:
            return df
        df = df.assign(_order=df["run_hash"].map(order)).sort_values("_order")
        df = df.drop(columns="_order").reset_index(drop=True)
        df[CASE] = df["run_hash"].map(cases)
        if samples:  # a config with sampled axes: its table is the summary over the draws
            df[SAMPLE] = df["run_hash"].map(samples)
        meta = {"config": exp.source, "name": exp.name, "paper_table": exp.spec.paper_table,
                "layout": exp.spec.table.model_dump(), "complete": len(df) == len(order),
                "sampled": bool(samples)}
        table = (robust.summary if samples else paper_layout)(df, exp.spec.table)
        store.write_table(target / "metrics.parquet", df, meta)
        store.write_table(target / "table.parquet", table, meta)
    return df


__all__ = ["sweep", "execute", "checked_target", "run_one", "remeasure", "merge", "SweepSummary", "BACKENDS"]
