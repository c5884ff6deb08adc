"""Tuning one parameter per table cell: a coarse grid, then a bounded scalar refinement, or a
bisection on the stability boundary.

For every run (cell) of an experiment, :func:`tune` looks for the value of one parameter,
within bounds, that minimises a metric of fcomp.sim.metrics (``settling_time``, ``iae``, ...),
or, with the objective ``stable``, for the largest value at which the run stays bounded and
settles (its stability margin in that parameter). The paper picked its predictor filter N
this way by hand for the cells where N = 100 failed (the footnotes of Tables 2 and 3).

The search runs in a search variable u: the value itself, or log10 of it with ``log``.

- minimise: the objective on ``grid`` points spread evenly in u over the bounds, then
  scipy.optimize.minimize_scalar (bounded, Brent) between the neighbours of the best grid
  point; the answer is the best of all evaluations. A run that diverged or lacks the metric
  counts as +inf.
- ``stable``: a run is stable when it ended ok and settled (a finite settling time under
  the cell's metric conventions). The largest stable grid point and its unstable right
  neighbour bracket the boundary, which scipy.optimize.bisect narrows to ``xtol``; the
  result is the last stable value and the first unstable one.

Each search is a pure function of the objective values it has seen. The driver replays
every cell's search from the start with the values known so far; a search that needs a
value not yet known stops with :class:`Pending`, and the points all cells wait for are run
together as one batch through fcomp.sweep.runner.execute (in parallel, each evaluation persisted
as ``runs/<hash>.arrow`` under the experiment's results, so an interrupted tuning resumes
where it stopped and evaluations shared with a sweep are reused). The searches are
deterministic, so the batching and the number of workers change nothing.
"""

from __future__ import annotations

import json
import math
import time
import typing
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
import pandas as pd
from scipy import optimize

from fcomp.sweep import outdir, runner, store
from fcomp.experiment.config import Experiment, Run
from fcomp.errors import ParameterError, nearest
from fcomp.model.params import (METRICS_SECTION, SimParams, field_names, flatten, make_params,
                                metrics_hash, run_hash)
from fcomp.sweep.provenance import config_record, provenance
from fcomp.model.registry import METRIC_NAMES
from fcomp.experiment.layout import CASE
from fcomp.studies.tuned import STABLE, TUNED_FILE, read_tuned

#: The objective that asks for the stability margin instead of a minimum.
OBJECTIVES = (*METRIC_NAMES, STABLE)
#: The file a tuning writes beside the sweep's tables.


@dataclass(frozen=True)
class TuneSpec:
    """What to tune: ``param`` within [lo, hi] (searched in log10 with ``log``), for
    ``objective``; ``grid`` coarse points; ``xtol`` the tolerance of the refinement or the
    bisection in the search variable (log10 units with ``log``; default 1e-3 of the
    search interval); ``maxiter`` the refinement's iteration limit."""

    param: str
    lo: float
    hi: float
    log: bool = False
    objective: str = "settling_time"
    grid: int = 9
    xtol: float | None = None
    maxiter: int = 30

    def to_u(self, value: float) -> float:
        return math.log10(value) if self.log else float(value)

    def to_value(self, u: float) -> float:
        return float(10.0 ** u) if self.log else float(u)

    @property
    def u_bounds(self) -> tuple[float, float]:
        return self.to_u(self.lo), self.to_u(self.hi)

    @property
    def tolerance(self) -> float:
        a, b = self.u_bounds
        return self.xtol if self.xtol is not None else 1e-3 * (b - a)

    def grid_points(self) -> list[float]:
        a, b = self.u_bounds
        return [float(u) for u in np.linspace(a, b, self.grid)]


def check_spec(spec: TuneSpec) -> None:
    """Refuse a parameter that is not a number of the simulation, bad bounds, an unknown
    objective or a grid too small to bracket anything (ParameterError naming the option)."""
    sim = [n for n in field_names() if n.split(".")[0] != METRICS_SECTION]
    if spec.param not in sim:
        raise ParameterError(f"--param: unknown parameter '{spec.param}'{nearest(spec.param, sim)}")
    section, name = spec.param.split(".")
    annotation = SimParams.model_fields[section].annotation.model_fields[name].annotation
    if float not in (annotation, *typing.get_args(annotation)):
        raise ParameterError(f"--param {spec.param}: not a real-valued parameter; "
                             "tune searches over a real interval")
    if not (math.isfinite(spec.lo) and math.isfinite(spec.hi) and spec.lo < spec.hi):
        raise ParameterError(f"--bounds {spec.lo:g} {spec.hi:g}: need finite LOW < HIGH")
    if spec.log and spec.lo <= 0:
        raise ParameterError(f"--bounds {spec.lo:g} {spec.hi:g}: --log needs LOW > 0")
    if spec.objective not in OBJECTIVES:
        raise ParameterError(f"--objective: unknown objective '{spec.objective}'; "
                             f"allowed: {', '.join(OBJECTIVES)}")
    if spec.grid < 3:
        raise ParameterError(f"--grid: need at least 3 points (got {spec.grid})")
    if spec.xtol is not None and not spec.xtol > 0:
        raise ParameterError(f"--xtol: must be positive (got {spec.xtol:g})")


class Pending(Exception):
    """A search needs the objective at these points of the search variable first."""

    def __init__(self, points: Iterable[float]):
        super().__init__()
        self.points = tuple(points)


class Memo:
    """The objective values a cell's search has been given, by search-variable point; asking
    for an unknown point raises Pending."""

    def __init__(self, values: dict[float, float]):
        self.values = values

    def __call__(self, u: float) -> float:
        u = float(u)
        if u not in self.values:
            raise Pending((u,))
        return self.values[u]

    def many(self, points: list[float]) -> list[float]:
        missing = [u for u in points if u not in self.values]
        if missing:
            raise Pending(missing)
        return [self.values[u] for u in points]


def minimise(f: Memo, spec: TuneSpec) -> tuple[float, float, float]:
    """(best u, objective there, nan): the coarse grid, then minimize_scalar between the
    neighbours of its best point; the best of all evaluations wins (ties: the lowest u).
    All +inf on the grid: (nan, inf, nan)."""
    us = spec.grid_points()
    fs = f.many(us)
    if all(math.isinf(v) for v in fs):
        return math.nan, math.inf, math.nan
    i = int(np.argmin(fs))
    a, b = us[max(i - 1, 0)], us[min(i + 1, len(us) - 1)]
    with np.errstate(invalid="ignore"):  # inf - inf in the parabolic step: golden section
        optimize.minimize_scalar(f, bounds=(a, b), method="bounded",
                                 options={"xatol": spec.tolerance, "maxiter": spec.maxiter})
    u, v = min(f.values.items(), key=lambda item: (item[1], item[0]))
    return u, v, math.nan


def margin(f: Memo, spec: TuneSpec) -> tuple[float, float, float]:
    """(last stable u, 1.0 or 0.0, first unstable u above it): the largest stable grid point
    and the unstable one after it, narrowed by bisection. Stable up to the upper bound:
    (its u, 1, nan); nowhere stable on the grid: (nan, 0, the lowest u)."""
    us = spec.grid_points()
    stable = [s > 0.5 for s in f.many(us)]
    if not any(stable):
        return math.nan, 0.0, us[0]
    s = max(i for i, ok in enumerate(stable) if ok)
    if s == len(us) - 1:
        return us[-1], 1.0, math.nan
    a, b = us[s], us[s + 1]
    last = optimize.bisect(lambda u: 0.5 - f(u), a, b, xtol=spec.tolerance)
    inside = sorted((u, v > 0.5) for u, v in f.values.items() if a <= u <= b)
    lo = max(u for u, ok in inside if ok and u <= last)
    hi = min(u for u, ok in inside if not ok and u >= last)
    return lo, 1.0, hi


def search(f: Memo, spec: TuneSpec) -> tuple[float, float, float]:
    """The search of ``spec.objective`` on one cell's objective values."""
    return margin(f, spec) if spec.objective == STABLE else minimise(f, spec)


def solve(fn: Callable[[float], float], spec: TuneSpec) -> tuple[float, float, float]:
    """The search of ``spec`` on a plain function of the parameter's value, evaluated one
    point at a time (the sequential driver; :func:`tune` batches points over cells)."""
    values: dict[float, float] = {}
    while True:
        try:
            u, v, upper = search(Memo(values), spec)
        except Pending as p:
            values.update({x: float(fn(spec.to_value(x))) for x in p.points})
            continue
        value = spec.to_value(u) if math.isfinite(u) else math.nan
        return value, v, spec.to_value(upper) if math.isfinite(upper) else math.nan


def objective_of(row: dict[str, Any], spec: TuneSpec) -> float:
    """One evaluation's objective from its stored row: the metric (+inf when the run did not
    end ok or the metric is missing), or for ``stable`` 1.0 (ended ok and settled) or 0.0."""
    ok = row.get("status") == "ok"
    name = "settling_time" if spec.objective == STABLE else spec.objective
    value = row.get(name)
    finite = ok and value is not None and math.isfinite(value)
    if spec.objective == STABLE:
        return 1.0 if finite else 0.0
    return float(value) if finite else math.inf


def evaluation(cell: Run, spec: TuneSpec, u: float, where: str) -> Run:
    """The run of ``cell`` with the tuned parameter at the search point u."""
    value = spec.to_value(u)
    flat = flatten(cell.params)
    flat[spec.param] = value
    labels = ", ".join(f"{k}={v}" for k, v in cell.labels.items())
    params = make_params(flat, source=f"{where}: {spec.param} = {value:g} for run [{labels}]")
    return Run({**cell.labels, spec.param: value}, params, run_hash(params), cell.metrics)


@dataclass(frozen=True)
class TuneSummary:
    """What a tuning did: the tuned table, where it is, how many evaluations it took."""

    out: Path
    table: pd.DataFrame
    evaluations: int
    ran: int
    rounds: int
    wall_time: float
    meta: dict[str, Any]  # the spec and the config, as stored with the table
    cells_in_file: int = 0  # the cells of tuned.parquet: these and those of a former tuning


def tune(
    exp: Experiment,
    spec: TuneSpec,
    out: str | Path,
    jobs: int = 2,
    backend: str = "loky",
    scheduler: str | None = None,
    force: bool = False,
    progress: Callable[[int, int, int, dict | None, dict], None] | None = None,
    other: str = "replace",
    notify: Callable[[str], None] | None = None,
    specialise: bool | None = None,
) -> TuneSummary:
    """Tune ``spec.param`` for every run of ``exp``; writes ``out/<name>/tuned.parquet``
    with the provenance of fcomp.sweep.provenance.

    A tuned.parquet already there from the same search (the same spec and config) is
    merged by cell: the cells tuned now replace theirs, the others are kept (so tunings of
    parts of a config, with ``--only``, add up). One from another search is replaced when
    ``other`` is "replace" (the default, for scripts that copy each result away), or
    refused with a ParameterError naming it when "refuse" (``fcomp tune`` without
    ``--replace``), before anything runs.

    ``progress(round, done, total, row, labels)`` is called as evaluations of a round
    finish (``row`` None at the start of a round), ``notify`` with the runner's messages
    (a kernel compiling). ``specialise`` as for fcomp.sweep.runner.sweep (None: the
    environment's, fcomp.sim.specialise.ENV)."""
    from fcomp.sim.specialise import wanted

    specialise = wanted(specialise)
    start = time.perf_counter()
    check_spec(spec)
    if other not in ("replace", "refuse"):
        raise ValueError(f"other: 'replace' or 'refuse', not {other!r}")
    target = runner.checked_target(out, exp.name, jobs, backend)
    meta = {"tune": asdict(spec), "name": exp.name, "config": config_record(exp.source),
            "paper_table": exp.spec.paper_table, "layout": exp.spec.table.model_dump()}
    previous = _previous(target / TUNED_FILE, meta, other)
    # the directory is held until tuned.parquet is written: fcomp clean, which counts the
    # evaluations as unreferenced, leaves them alone meanwhile (fcomp.sweep.outdir.Claims.use)
    with outdir.Claims(target) as claims:
        claims.use()
        return _tune(exp, spec, target, jobs, backend, scheduler, force, progress, notify,
                     claims, start, meta, previous, specialise)


def _tune(exp: Experiment, spec: TuneSpec, target: Path, jobs: int, backend: str,
          scheduler: str | None, force: bool, progress, notify, claims, start: float,
          meta: dict[str, Any], previous: pd.DataFrame | None,
          specialise: bool = False) -> TuneSummary:
    """The rounds of :func:`tune` in ``target``, its directory held by ``claims``."""
    cells = list(exp.runs)
    memo: list[dict[float, float]] = [{} for _ in cells]
    own_objective: dict[int, float] = {}
    rows: dict[str, dict[str, Any]] = {}
    results: list[tuple[float, float, float] | None] = [None] * len(cells)
    ran = rounds = 0
    while True:
        wanted: dict[tuple[int, float], Run] = {}
        for i, cell in enumerate(cells):
            try:
                results[i] = search(Memo(memo[i]), spec)
            except Pending as p:
                for u in p.points:
                    wanted[(i, u)] = evaluation(cell, spec, u, exp.path)
        batch = {r.run_hash: r for r in wanted.values()}
        if rounds == 0:  # the config's own values: the sweep's runs, reused when on disk
            batch.update({c.run_hash: c for c in cells})
        if not batch:
            break
        rounds += 1

        labels = {h: r.labels for h, r in batch.items()}

        def tick(done: int, total: int, row: dict | None, _round: int = rounds) -> None:
            if progress is not None:
                progress(_round, done, total, row,
                         labels.get(row.get("run_hash"), {}) if row else {})

        # evaluations on disk under the same conventions are read, not planned again: the
        # runner's planning reads the state of every stored run, once per round
        for h, run in batch.items():
            row = None if force else store.read_run(target, h)
            if row is not None and row.get("metrics_hash") == metrics_hash(run.metrics):
                rows[h] = row
        missing = [r for h, r in batch.items() if h not in rows]
        if missing:
            ran += runner.execute(missing, target, jobs=jobs, backend=backend, force=force,
                                  scheduler=scheduler, progress=tick, notify=notify,
                                  responses=False, claims=claims,
                                  specialise=specialise).ran
        for run in missing:
            row = store.read_run(target, run.run_hash)
            if row is None:
                raise RuntimeError(f"{target}: the evaluation {run.run_hash} was not persisted")
            rows[run.run_hash] = row
        for (i, u), run in wanted.items():
            memo[i][u] = objective_of(rows[run.run_hash], spec)
        if rounds == 1:
            for i, cell in enumerate(cells):
                own_objective[i] = objective_of(rows[cell.run_hash], spec)
    table = _tuned_rows(exp, spec, cells, results, memo, own_objective)
    merged = table
    if previous is not None:  # the same search: its other cells are kept, in their order
        kept = previous[~previous["run_hash"].isin(table["run_hash"])]
        if len(kept):
            merged = pd.concat([kept, table], ignore_index=True)
    store.write_table(target / TUNED_FILE, merged, {**meta, "provenance": provenance()})
    n_eval = sum(len(m) for m in memo)
    return TuneSummary(target, table, n_eval, ran, rounds, time.perf_counter() - start, meta,
                       len(merged))


def _previous(path: Path, meta: dict[str, Any], other: str) -> pd.DataFrame | None:
    """The cells of a tuned.parquet of the same search at ``path`` (None when there is
    none, or one of another search that ``other`` = "replace" lets go)."""
    if not path.is_file():
        return None
    df, old = store.read_table(path)
    if all(old.get(k) == json.loads(json.dumps(v)) for k, v in meta.items()):
        return df
    if other == "refuse":
        spec = old.get("tune", {})
        what = (f"a tuning of {spec.get('param')} for {spec.get('objective')} in "
                f"[{spec.get('lo'):g}, {spec.get('hi'):g}]" if "lo" in spec
                else "another result")
        if spec and old.get("config") != meta["config"]:
            what += " of another config"
        raise ParameterError(f"{path}: holds {what}; --replace replaces it, or give "
                             "another --out")
    return None


def _tuned_rows(exp: Experiment, spec: TuneSpec, cells: list[Run], results, memo,
                own_objective) -> pd.DataFrame:
    layout = exp.spec.table
    out = []
    for i, cell in enumerate(cells):
        u, best, upper = results[i]
        flat = flatten(cell.params)
        points = sorted(memo[i].items())
        row: dict[str, Any] = {CASE: cell.labels.get(CASE)}
        row.update({n: flat[n] for n in (*layout.rows, layout.columns) if n in flat})
        row.update({
            "param": spec.param,
            "objective_name": spec.objective,
            "config_value": flat[spec.param],
            "config_objective": own_objective[i],
            "value": spec.to_value(u) if math.isfinite(u) else math.nan,
            "objective": best,
            "upper": spec.to_value(upper) if math.isfinite(upper) else math.nan,
            "evaluations": len(points),
            "eval_values": [spec.to_value(p) for p, _ in points],
            "eval_objectives": [v for _, v in points],
            "run_hash": cell.run_hash,
        })
        out.append(row)
    return pd.DataFrame(out)


def select(exp: Experiment, where: dict[str, list[Any]]) -> Experiment:
    """The experiment restricted to the runs whose labels match: every key of ``where``
    (a sweep axis) must have one of its values. An unknown axis or no match at all is a
    ParameterError naming --where."""
    if not where:
        return exp
    axes = exp.axes
    for key in where:
        if key not in axes:
            raise ParameterError(f"--where {key}: not a sweep axis of {exp.path}; "
                                 f"axes: {', '.join(axes)}")
    keep = tuple(r for r in exp.runs
                 if all(r.labels.get(k, _MISSING) in vals for k, vals in where.items()))
    if not keep:
        text = " ".join(f"{k}={v}" for k, vals in where.items() for v in vals)
        raise ParameterError(f"--where {text}: matches no run of {exp.path}")
    return replace(exp, runs=keep)


_MISSING = object()


__all__ = ["TuneSpec", "TuneSummary", "tune", "search", "minimise", "margin", "select",
           "read_tuned", "solve", "OBJECTIVES", "STABLE", "TUNED_FILE"]
