"""Sweeps: run an experiment's simulations in parallel and record each as it finishes.

The runs go through joblib (``loky`` processes by default, ``dask`` for a cluster) with
``return_as="generator_unordered"``; the driver persists every finished run at once
(fcomp.sweep.store), skips runs already on disk, and merges the per-run files into the sweep's
tables at the end. A diverged or failing run is a row with its status, not a lost sweep.
A run on disk whose metric conventions differ from the config's is measured again from its
stored response, without simulating it again.

Where the runs are computed is fcomp.sweep.backends' choice (by default: in this process for a
small sweep, on loky workers otherwise).

A run is computed once even when two sweeps share a directory: the driver claims each run
before handing it to a worker (fcomp.sweep.outdir.Claims) and skips, then waits for, runs that
another process has claimed. Workers end with their driver (fcomp.sweep.workers), no more are
started than there are runs, and the runs in flight when a worker process dies (killed by
the system) are each run once more, alone in a fresh worker; one that kills that worker too
is recorded as an error.
"""

from __future__ import annotations

import contextlib
import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from fcomp.sweep import outdir, store
from fcomp.experiment import robust
from fcomp.sweep.backends import _backend, check_backend, choose_backend, effective_jobs
from fcomp.experiment.conditioning import (CHECK_LABEL, HALF_STEP, PERTURBATIONS, perturbed,
                                           with_spreads)
from fcomp.experiment.config import Experiment, Run
from fcomp.errors import ParameterError, RunFileWarning
from fcomp.sim.metrics import RESPONSE_COLUMNS, empty_metrics, response_metrics
from fcomp.model.params import metrics_hash
from fcomp.sweep.provenance import config_record, provenance
from fcomp.model.registry import BACKENDS
from fcomp.experiment.stepcheck import halved, with_step_diffs
from fcomp.experiment.layout import CASE, SAMPLE
from fcomp.experiment.table import paper_layout
from fcomp.sweep.task import make_row, measured_row, run_one
from fcomp.sim.specialise import METHODS
from fcomp.sim.warm import cached, warm_specialised, warm_up
from fcomp.sweep.workers import WorkerDied, children_ignore_ctrl_c, run_alone


#: Told (runs done, runs in all, the row of the run that finished or None) as runs finish.
Progress = Callable[[int, int, dict[str, Any] | None], None]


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
    others: int = 0  # runs another process computed while this sweep waited for them
    checks: int = 0  # of total: the runs of --check-step or --check-conditioning
    checks_are: str = "at half the step"  # what those runs are, for the summary line
    again: int = 0  # of ran: runs computed once more, their files removed or damaged meanwhile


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
         timeseries: bool = False, schemas: dict[str, Any] | None = None) -> Plan:
    """Which of ``runs`` are to simulate, to measure again or done in ``target``
    (OUT/<name>): a run is redone when it is not on disk (or ``force``), or when
    ``timeseries`` wants its missing series (not for runs that ended in an error). A run
    file that is not what fcomp writes for its run (``schemas``, :func:`run_schema`) does not
    count as done (a RunFileWarning names it)."""
    if schemas is None:
        schemas = {r.run_hash: run_schema(r) for r in runs}
    states = {} if force else store.run_states(target, schemas)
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


def run_schema(run: Run):
    """The schema of ``run``'s file in runs/ (fcomp.sweep.store.run_schema of its row)."""
    return store.run_schema(make_row(run, empty_metrics(), "ok", "", math.nan, math.nan))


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


def checked_target(out: str | Path, name: str, jobs: int, backend: str,
                   timeseries: bool = False) -> Path:
    """``out/<name>``, after refusing a bad worker count, an unknown backend, or a results
    directory that cannot hold the files (not writable, a name too long, links out of it:
    fcomp.errors.OutputError naming the path); nothing is created."""
    effective_jobs(jobs)
    check_backend(backend)
    target = Path(out) / name
    outdir.check_utf8(target)
    outdir.check_writable(target, outdir.RUN_FOLDERS if timeseries else outdir.RUN_FOLDERS[:2])
    outdir.check_links(target)
    return target


@dataclass(frozen=True)
class Execution:
    """What :func:`execute` did: runs simulated and re-measured, and how they ran."""

    ran: int
    remeasured: int
    backend: str = ""  # "" when nothing was simulated
    workers: int = 0
    others: int = 0  # runs another process computed meanwhile


def execute(
    runs: Sequence[Run],
    target: Path,
    jobs: int = 2,
    backend: str = "auto",
    force: bool = False,
    timeseries: bool = False,
    scheduler: str | None = None,
    progress: Progress | None = None,
    notify: Callable[[str], None] | None = None,
    responses: bool = True,
    claims: outdir.Claims | None = None,
    specialise: bool = False,
) -> Execution:
    """Simulate every run of ``runs`` that is not yet persisted under ``target`` (one file
    per run, named by its hash) and re-measure those stored under other metric
    conventions. Each finished run is persisted at once, its claim held until ``claims``
    (fcomp.sweep.outdir.Claims of ``target``, given by a caller that merges after; else this
    call's own) closes. ``progress(done, total, row)`` is
    called once with ``(0, total, None)`` before anything runs, then after every finished
    run; ``notify`` receives messages such as fcomp.sim.warm.COMPILING; ``jobs`` reads as joblib's
    n_jobs (-1: all cores). ``responses=False`` keeps no response files (a later change of
    conventions then simulates those runs again instead of re-measuring them).
    ``specialise`` runs rk4 and rk4_lugre_exp on kernels compiled for each combination of
    model choices (fcomp.sim.specialise), all compiled here before workers start."""
    jobs = effective_jobs(jobs)
    schemas = {r.run_hash: run_schema(r) for r in runs}
    todo_plan = plan(runs, target, force, timeseries, schemas)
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
    methods = {r.params.solver.method for r in todo}
    used, workers = choose_backend(backend, jobs, todo)
    processes = used in ("loky", "dask") and workers > 1
    # compile in this process, once, what workers would otherwise compile each at once; a
    # kernel that numba's cache holds is left to them (loading it here would only delay
    # their start, by most of a second)
    if specialise:  # the runs of these methods use kernels of their own (warm_specialised)
        methods -= METHODS
    if methods and (not processes or not all(cached(m) for m in methods)):
        warm_up(notify, methods)
    if specialise and processes:  # each combination once, here, not in two workers at once
        warm_specialised([r.params for r in todo], notify)
    work = _Work(target, schemas, force, timeseries, progress, len(todo), responses,
                 specialise)
    with contextlib.nullcontext(claims) if claims is not None else outdir.Claims(target) \
            as work.claims, \
            children_ignore_ctrl_c() if processes else contextlib.nullcontext():
        _compute(todo, work, workers, used, scheduler)
    return Execution(work.ran, remeasured, used, workers, work.others)


@dataclass
class _Work:
    """The driver's bookkeeping of the runs it computes."""

    target: Path
    schemas: dict[str, Any]
    force: bool
    timeseries: bool
    progress: Progress | None
    total: int
    responses: bool = True
    specialise: bool = False
    claims: Any = None  # fcomp.sweep.outdir.Claims while computing
    ran: int = 0
    others: int = 0

    def persist(self, row: dict[str, Any], response, series) -> None:
        """Write a finished run (its response and series before its row: a run on disk has
        them) and let its claim go."""
        h = row["run_hash"]
        if response is not None and self.responses:
            store.write_response(self.target, h, response)
        if series is not None:
            store.write_timeseries(self.target, h, series, {"provenance": provenance()})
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
                row, response, series = run_alone(run_one, r, work.timeseries,
                                                  work.specialise)
            except WorkerDied as exc:
                row, response, series = make_row(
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
                yield joblib.delayed(run_one)(r, work.timeseries, work.specialise)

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


def sweep(
    exp: Experiment,
    out: str | Path,
    jobs: int = 2,
    backend: str = "auto",
    force: bool = False,
    timeseries: bool = False,
    scheduler: str | None = None,
    progress: Progress | None = None,
    notify: Callable[[str], None] | None = None,
    only: dict[str, list[Any]] | None = None,
    responses: bool = True,
    check_step: bool = False,
    check_conditioning: bool = False,
    specialise: bool | None = None,
) -> SweepSummary:
    """Run every run of ``exp`` not yet in ``out/<name>`` (:func:`execute`), then merge
    the tables. ``check_step`` runs each of them again at half its step
    (:func:`step_checks`); the tables then hold the metrics' step differences.
    ``check_conditioning`` runs each under the perturbations of fcomp.experiment.conditioning (the
    half step among them); the tables then hold the metrics' spreads as well.

    Failures (diverged or error) of this sweep and of earlier, resumed ones are listed in
    the summary. ``only`` runs a subset (fcomp.experiment.selection); the tables are still those of
    every run of ``exp`` on disk. ``responses=False`` keeps no response files (about 0.1 MB
    a run at a 1 ms log over 40 s). ``specialise`` as for :func:`execute`; None takes it
    from the environment (fcomp.sim.specialise.ENV).
    """
    from fcomp.experiment.selection import select
    from fcomp.sim.specialise import wanted

    specialise = wanted(specialise)
    start = time.perf_counter()
    whole, exp = exp, select(exp, only or {})
    target = checked_target(out, exp.name, jobs, backend, timeseries)
    checks = check_runs(exp.runs, check_step, check_conditioning)
    runs = [*exp.runs, *checks]
    # the directory is held from the plan to the merge: fcomp clean leaves it alone
    with outdir.Claims(target) as claims:
        claims.use()
        done = execute(runs, target, jobs=jobs, backend=backend, force=force,
                       timeseries=timeseries, scheduler=scheduler, progress=progress,
                       notify=notify, responses=responses, claims=claims,
                       specialise=specialise)
        df = merge(whole, target)
        lost = _lost(exp.runs, checks, df, target, timeseries)
        again = None
        if lost:  # removed or damaged by someone else meanwhile: computed once more
            warnings.warn(f"{target}: {len(lost)} run file{'s' if len(lost) > 1 else ''} "
                          "removed or damaged while the sweep ran; computing "
                          f"{'them' if len(lost) > 1 else 'it'} again", RunFileWarning,
                          stacklevel=2)
            again = execute(lost, target, jobs=jobs, backend=backend, timeseries=timeseries,
                            scheduler=scheduler, notify=notify, responses=responses,
                            claims=claims, specialise=specialise)
            df = merge(whole, target)
            lost = _lost(exp.runs, checks, df, target, timeseries)
    chosen = {r.run_hash for r in exp.runs}
    failed = [_failure_line(exp, row) for _, row in df.iterrows()
              if row["status"] != "ok" and row["run_hash"] in chosen]
    failed += [f"[{', '.join(f'{k}={v}' for k, v in r.labels.items())}] lost: its run file "
               "was removed or damaged while the sweep ran, and again after it was computed "
               "again; not in the tables (rerun the same command)" for r in lost]
    total = len(runs)
    return SweepSummary(target, total, done.ran,
                        total - done.ran - done.others - done.remeasured,
                        tuple(failed), time.perf_counter() - start, done.remeasured,
                        done.backend, done.workers, done.others, len(checks),
                        "perturbed" if check_conditioning else "at half the step",
                        again.ran + again.remeasured + again.others if again else 0)


def _lost(runs: Sequence[Run], checks: Sequence[Run], df: pd.DataFrame, target: Path,
          timeseries: bool) -> list[Run]:
    """The runs of a sweep that its merged table ``df`` lacks, and the check runs that are
    no longer on disk as the sweep left them: their files were removed or damaged after
    they were written (by another process: fcomp clean holds off, a person need not)."""
    merged = set(df["run_hash"]) if "run_hash" in df else set()
    missing = [r for r in runs if r.run_hash not in merged]
    if checks:
        stored = plan(checks, target, timeseries=timeseries)
        missing += [*stored.todo, *stored.stale]
    return missing


def _derived(runs: Sequence[Run], derive: Callable[[Run], list[Run]], option: str) -> list[Run]:
    """The runs ``derive`` makes of each of ``runs`` that are not themselves among
    ``runs``, each once; a ParameterError naming ``option`` and the run when one is refused
    (a halved step of too many steps)."""
    own = {r.run_hash for r in runs}
    out: dict[str, Run] = {}
    for r in runs:
        try:
            made = derive(r)
        except ParameterError as exc:
            raise ParameterError(f"{option}: {exc}") from None
        for d in made:
            if d.run_hash not in own:
                out.setdefault(d.run_hash, d)
    return list(out.values())


def step_checks(runs: Sequence[Run]) -> list[Run]:
    """The half-step run of each of ``runs`` (fcomp.experiment.stepcheck.halved) that is not itself one
    of ``runs``; a ParameterError naming the run when a halved step is refused (too many
    steps)."""
    return _derived(runs, lambda r: [halved(r)], "--check-step")


def conditioning_checks(runs: Sequence[Run]) -> list[Run]:
    """The perturbed runs of each of ``runs`` (fcomp.experiment.conditioning.perturbed, the half-step
    run among them) that are not themselves among ``runs``."""
    return _derived(runs, perturbed, "--check-conditioning")


def check_runs(runs: Sequence[Run], step: bool, conditioning: bool) -> list[Run]:
    """The extra runs of a sweep's checks: the conditioning check's (which include the
    half-step runs), or the step check's, or none."""
    if conditioning:
        return conditioning_checks(runs)
    return step_checks(runs) if step else []


def _stored_checks(runs: Sequence[Run], target: Path, derive: Callable[[Run], list[Run]],
                   probe: Callable[[Run], list[Run]] | None = None
                   ) -> dict[str, list[tuple[Run, dict[str, Any]]]]:
    """run_hash -> (derived run, its stored row) for each run of ``runs`` all of whose
    derived runs (``derive``) are on disk, measured under the same conventions (read under
    the lock); runs whose derivation is refused are left out. ``probe``, a cheaper part of
    ``derive``: a run that has probe runs, none of them on disk, is not derived at all."""
    own = {r.run_hash for r in runs}
    files = {p.stem for p in store.run_dir(target).glob(f"*{store.RUN_SUFFIX}")}
    if not files - own:
        return {}  # no file but the runs' own: no check to look for
    made: dict[str, list[Run]] = {}
    for r in runs:
        with contextlib.suppress(ParameterError):  # a step that cannot be halved: no check
            probes = probe(r) if probe is not None else []
            if probes and not any(d.run_hash in files for d in probes):
                continue
            made[r.run_hash] = derive(r)
    wanted = {d.run_hash: d for ds in made.values() for d in ds}
    if not wanted:
        return {}
    rows = store.read_runs(target, set(wanted), {h: run_schema(d) for h, d in wanted.items()})
    if rows.empty:
        return {}
    by_hash = {row["run_hash"]: row for row in rows.to_dict("records")
               if row["metrics_hash"] == metrics_hash(wanted[row["run_hash"]].metrics)}
    return {h: [(d, by_hash[d.run_hash]) for d in ds] for h, ds in made.items()
            if ds and all(d.run_hash in by_hash for d in ds)}


def _step_check_rows(runs: Sequence[Run], target: Path) -> dict[str, dict[str, Any]]:
    """run_hash -> the stored row of its half-step run, for the runs of ``runs`` that have
    one on disk."""
    found = _stored_checks(runs, target, lambda r: [halved(r)])
    return {h: pairs[0][1] for h, pairs in found.items()}


def _conditioning_rows(runs: Sequence[Run], target: Path
                       ) -> dict[str, list[tuple[str, dict[str, Any]]]]:
    """run_hash -> (perturbation, stored row) of each perturbed run, for the runs of
    ``runs`` whose perturbed runs are all on disk."""
    # probed by its first noise run (0.25 ms a run; deriving all of them costs 2.5 ms)
    found = _stored_checks(runs, target, perturbed, lambda r: perturbed(r, PERTURBATIONS[1:2]))
    return {h: [(d.labels[CHECK_LABEL], row) for d, row in pairs] for h, pairs in found.items()}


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
    schemas = {r.run_hash: run_schema(r) for r in exp.runs}
    with outdir.locked(target):
        df = store.read_runs(target, set(order), schemas)
        if df.empty:
            return df
        df = df.assign(_order=df["run_hash"].map(order)).sort_values("_order")
        df = df.drop(columns="_order").reset_index(drop=True)
        df[CASE] = df["run_hash"].map(cases)
        checked = _conditioning_rows(exp.runs, target)
        # the half-step rows: those the conditioning check has read, the others looked up
        halves = {h: row for h, pairs in checked.items() for label, row in pairs
                  if label == HALF_STEP}
        rest = [r for r in exp.runs if r.run_hash not in halves]
        df = with_step_diffs(df, halves | (_step_check_rows(rest, target) if rest else {}))
        df = with_spreads(df, checked)
        if samples:  # a config with sampled axes: its table is the summary over the draws
            df[SAMPLE] = df["run_hash"].map(samples)
        meta = {"config": config_record(exp.source), "name": exp.name,
                "paper_table": exp.spec.paper_table,
                "layout": exp.spec.table.model_dump(), "complete": len(df) == len(order),
                "sampled": bool(samples), "provenance": provenance()}
        table = (robust.summary if samples else paper_layout)(df, exp.spec.table)
        store.write_table(target / "metrics.parquet", df, meta)
        store.write_table(target / "table.parquet", table, meta)
    return df


__all__ = ["sweep", "execute", "checked_target", "plan", "run_one", "run_schema", "remeasure",
           "merge", "step_checks", "conditioning_checks", "check_runs", "choose_backend", "SweepSummary", "Execution", "Plan", "BACKENDS"]
