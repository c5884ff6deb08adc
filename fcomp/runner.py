"""Sweeps: run an experiment's simulations in parallel and record each as it finishes.

The runs go through joblib (``loky`` processes by default, ``dask`` for a cluster) with
``return_as="generator_unordered"``; the driver persists every finished run at once
(fcomp.store), skips runs already on disk, and merges the per-run files into the sweep's
tables at the end. A diverged or failing run is a row with its status, not a lost sweep.
A run on disk whose metric conventions differ from the config's is measured again from its
stored response, without simulating it again.

The default backend, ``auto``, runs a small sweep in this process: starting loky workers
(a fresh interpreter each, importing numba and loading the compiled kernel) costs seconds,
more than a few short runs take (:func:`choose_backend`; bench/sweep_backend.py).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
import traceback
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from fcomp import __version__, robust, store
from fcomp.config import Experiment, Run
from fcomp.errors import ParameterError
from fcomp.metrics import RESPONSE_COLUMNS, empty_metrics, response_metrics, result_metrics
from fcomp.params import flatten, metrics_hash
from fcomp.provenance import provenance
from fcomp.registry import BACKENDS
from fcomp.relevance import acting
from fcomp.simulate import simulate
from fcomp.table import CASE, SAMPLE, paper_layout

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
    backend: str = ""  # how the runs ran ("sequential", "loky", ...), "" when none ran
    workers: int = 0


@dataclass(frozen=True)
class Plan:
    """What a sweep does with each run of its experiment, from what is on disk."""

    todo: tuple[Run, ...]  # to simulate
    stale: tuple[Run, ...]  # on disk under other metric conventions: to measure again
    done: tuple[Run, ...]  # on disk as the config wants them

    def states(self) -> dict[str, str]:
        """run_hash -> 'to run', 'to re-measure' or 'done'."""
        out = {r.run_hash: "done" for r in self.done}
        out |= {r.run_hash: "to re-measure" for r in self.stale}
        return out | {r.run_hash: "to run" for r in self.todo}


def plan(runs: Sequence[Run], target: Path, force: bool = False,
         timeseries: bool = False) -> Plan:
    """Which of ``runs`` are to simulate, to measure again or done in ``target``
    (OUT/<name>): a run is redone when it is not on disk (or ``force``), or when
    ``timeseries`` wants its missing series (not for runs that ended in an error)."""
    states = {} if force else store.run_states(target)
    todo, stale, done = [], [], []
    for r in runs:
        state = states.get(r.run_hash)
        if state is None or (timeseries and not state["timeseries"] and state["status"] != "error"):
            todo.append(r)
        elif state["metrics_hash"] != metrics_hash(r.metrics):
            stale.append(r)
        else:
            done.append(r)
    return Plan(tuple(todo), tuple(stale), tuple(done))


def measured_row(run: Run, metrics: dict[str, float]) -> dict[str, Any]:
    """The labels, parameters, metric conventions and metrics of a run's row."""
    row: dict[str, Any] = {CASE: run.labels.get(CASE)}
    flat = acting(run.params)  # parameters that do not act on the run are None
    if flat["predictor.coeffs"] is not None:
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
    n_events = None
    try:
        result = simulate(run.params)
        n_events = result.n_events
        metrics = result_metrics(result, run.metrics)
        status, message, t_fail = result.status, "", result.t_fail
        if status == "diverged":
            message = f"state left the bound or became non-finite at t = {t_fail:.6g} s"
        elif status == "chattering":
            from fcomp.events import MAX_EVENTS_PER_STEP

            message = (f"switching instants accumulate at t = {t_fail:.6g} s (more than "
                       f"{MAX_EVENTS_PER_STEP} in one step); the run was stopped")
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
        n_events=n_events,  # switching instants located (rk4_events only)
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


#: What the first sweep after an install or a kernel change says while numba compiles.
COMPILING = "compiling the kernel (first run only; this takes a minute or two)"


def warm_up(notify: Callable[[str], None] | None = None,
            methods: set[str] | frozenset[str] = frozenset({"rk4"})) -> None:
    """Compile (or load from numba's cache) the kernel of each of ``methods`` once, in this
    process, before any worker starts: workers then load it from the cache instead of
    compiling the same kernel at once.

    ``notify`` is told :data:`COMPILING` when numba starts compiling, i.e. when its cache
    cannot serve the kernel (numba's "numba:compile" event fires on cache misses only)."""
    from numba.core import event

    class Compiling(event.Listener):
        told = False

        def on_start(self, ev) -> None:
            if notify is not None and not self.told:
                self.told = True
                notify(COMPILING)

        def on_end(self, ev) -> None:
            pass

    with event.install_listener("numba:compile", Compiling()):
        for method in sorted(methods):
            simulate({"solver.horizon": 0.01, "solver.step": 1e-3, "solver.log_interval": 1e-3,
                      "measurement.delay": 0.0, "solver.method": method})


#: Wall seconds before a pool of loky workers runs its first simulation: each worker is a
#: fresh interpreter that imports fcomp (numba, pandas, pyarrow) and loads the compiled
#: kernel from numba's cache, about 1.7 s of CPU each (bench/sweep_backend.py measured
#: 9 s of wall time on 2 cores that other jobs kept busy). Set high: a sweep that could
#: have gained a little runs in one process rather than one that loses seconds on workers.
WORKER_START_S = 5.0

#: Kernel seconds per RK4 step on an idle core (docs/performance.md, section 1: 205 ns
#: Coulomb, 230 ns LuGre, 270 ns with the exponential bristle step), and the cost of a run
#: besides its steps: its metrics and its two Parquet files, the zstd-compressed response
#: the larger part (about 30 ms idle).
STEP_S = {"lugre": 2.3e-7, "lugre_exp": 2.7e-7, "other": 2.1e-7}
RUN_OVERHEAD_S = 0.03


def expected_cost(run: Run) -> float:
    """Seconds one run is expected to take in one process (the kernel's steps and the
    per-run overhead); used to choose the backend, never to stop a run."""
    s = run.params.solver
    if run.params.friction.model == "lugre":
        per_step = STEP_S["lugre_exp" if s.method == "rk4_lugre_exp" else "lugre"]
    else:
        per_step = STEP_S["other"]
    return s.horizon / s.step * per_step + RUN_OVERHEAD_S


def choose_backend(backend: str, jobs: int, runs: list[Run] | tuple[Run, ...]) -> tuple[str, int]:
    """(backend, workers) for ``runs``. ``auto`` takes ``loky`` on up to ``jobs`` workers
    (never more than there are runs) only when the time it saves, C (1 - 1/n) for C
    seconds of runs on n workers, exceeds the workers' start-up (WORKER_START_S), and
    ``sequential`` (in this process, no start-up) otherwise; any other backend is kept."""
    if backend != "auto":
        return backend, jobs
    n = min(jobs, len(runs))
    total = sum(expected_cost(r) for r in runs)
    if n <= 1 or total * (1 - 1 / n) <= WORKER_START_S:
        return "sequential", 1
    return "loky", n


def effective_jobs(jobs: int) -> int:
    """Workers for ``--jobs`` as joblib reads n_jobs: n > 0 is n, -1 all cores, -2 all but
    one, ...; 0 is refused."""
    if jobs == 0:
        raise ParameterError("--jobs: 0 is not a number of workers; allowed: n >= 1, or -1 "
                             "for all cores (-2 all but one, ...)")
    if jobs > 0:
        return jobs
    import joblib

    return max(1, joblib.cpu_count() + 1 + jobs)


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
            # silence_logs: the nanny's warnings while it stops its workers are no news;
            # nor is the scheduler's HTTP port moving because another cluster holds 8787
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")
                cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.ERROR)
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
    effective_jobs(jobs)
    check_backend(backend)
    target = Path(out) / name
    try:
        store.check_writable(target)
    except OSError as exc:
        raise ParameterError(
            f"--out {out}: results directory is not writable ({exc.strerror})"
        ) from None
    return target


@dataclass(frozen=True)
class Execution:
    """What :func:`execute` did: runs simulated and re-measured, and how they ran."""

    ran: int
    remeasured: int
    backend: str = ""  # "" when nothing was simulated
    workers: int = 0


def execute(
    runs: Sequence[Run],
    target: Path,
    jobs: int = 2,
    backend: str = "auto",
    force: bool = False,
    timeseries: bool = False,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict[str, Any] | None], None] | None = None,
    notify: Callable[[str], None] | None = None,
    responses: bool = True,
) -> Execution:
    """Simulate every run of ``runs`` that is not yet persisted under ``target`` (one file
    per run, named by its hash) and re-measure those stored under other metric
    conventions. Each finished run is persisted at once. ``progress(done, total, row)`` is
    called once with ``(0, total, None)`` before anything runs, then after every finished
    run; ``notify`` receives messages such as :data:`COMPILING`; ``jobs`` reads as joblib's
    n_jobs (-1: all cores). ``responses=False`` keeps no response files (a later change of
    conventions then simulates those runs again instead of re-measuring them)."""
    import joblib

    jobs = effective_jobs(jobs)
    todo_plan = plan(runs, target, force, timeseries)
    todo = list(todo_plan.todo)
    remeasured = 0
    for r in todo_plan.stale:  # in the driver: reading a response and measuring it takes ms
        if remeasure(r, target):
            remeasured += 1
        else:
            todo.append(r)
    if not todo:
        return Execution(0, remeasured)
    if progress is not None:
        progress(0, len(todo), None)
    warm_up(notify, {r.params.solver.method for r in todo})
    used, workers = choose_backend(backend, jobs, todo)
    ctx, n_jobs, close = _backend(workers, used, scheduler)
    try:
        with ctx:
            par = joblib.Parallel(n_jobs=n_jobs, return_as="generator_unordered")
            results = par(joblib.delayed(run_one)(r, timeseries) for r in todo)
            for i, (row, response, series) in enumerate(results, 1):
                # before the row: a run on disk has its response and series
                if response is not None and responses:
                    store.write_response(target, row["run_hash"], response)
                if series is not None:
                    store.write_timeseries(target, row["run_hash"], series,
                                           {"provenance": provenance()})
                store.write_run(target, row)
                if progress is not None:
                    progress(i, len(todo), row)
    finally:
        close()
    return Execution(len(todo), remeasured, used, workers)


def sweep(
    exp: Experiment,
    out: str | Path,
    jobs: int = 2,
    backend: str = "auto",
    force: bool = False,
    timeseries: bool = False,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict[str, Any] | None], None] | None = None,
    notify: Callable[[str], None] | None = None,
    only: dict[str, list[Any]] | None = None,
    responses: bool = True,
) -> SweepSummary:
    """Run every run of ``exp`` not yet in ``out/<name>`` (:func:`execute`), then merge
    the tables.

    Failures (diverged or error) of this sweep and of earlier, resumed ones are listed in
    the summary. ``only`` runs a subset (fcomp.selection); the tables are still those of
    every run of ``exp`` on disk. ``responses=False`` keeps no response files (about 1 MB
    a run at a 1 ms log over 40 s).
    """
    from fcomp.selection import select

    start = time.perf_counter()
    whole, exp = exp, select(exp, only or {})
    target = checked_target(out, exp.name, jobs, backend)
    done = execute(exp.runs, target, jobs=jobs, backend=backend, force=force,
                   timeseries=timeseries, scheduler=scheduler, progress=progress,
                   notify=notify, responses=responses)
    df = merge(whole, target)
    chosen = {r.run_hash for r in exp.runs}
    failed = [_failure_line(exp, row) for _, row in df.iterrows()
              if row["status"] != "ok" and row["run_hash"] in chosen]
    return SweepSummary(target, len(exp.runs), done.ran,
                        len(exp.runs) - done.ran - done.remeasured, tuple(failed),
                        time.perf_counter() - start, done.remeasured, done.backend,
                        done.workers)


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
                "sampled": bool(samples), "provenance": provenance()}
        table = (robust.summary if samples else paper_layout)(df, exp.spec.table)
        store.write_table(target / "metrics.parquet", df, meta)
        store.write_table(target / "table.parquet", table, meta)
    return df


__all__ = ["sweep", "execute", "checked_target", "plan", "run_one", "remeasure", "merge",
           "choose_backend", "SweepSummary", "Execution", "Plan", "BACKENDS"]
