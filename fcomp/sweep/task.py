"""One run as a worker computes it: simulate it (fcomp.sim.simulate), measure its response
(fcomp.sim.metrics) and build its row of metrics.parquet.

This module is what a loky or Dask worker imports to run a task: numba, numpy, pydantic and
the parameter modules, not pandas nor pyarrow (the driver writes the files, fcomp.sweep.store),
which keeps a worker's start short (bench/sweep_backend.py measures it).
"""

from __future__ import annotations

import math
import time
import traceback
from typing import Any

from fcomp import __version__
from fcomp.experiment.config import Run
from fcomp.sim.metrics import RESPONSE_COLUMNS, empty_metrics, result_metrics
from fcomp.model.params import flatten, metrics_hash
from fcomp.model.relevance import acting
from fcomp.sim.simulate import simulate
from fcomp.experiment.layout import CASE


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


def run_one(run: Run, timeseries: bool = False, specialise: bool = False):
    """Simulate one run (executed in a worker): returns (its metrics row, the response its
    metrics need or None, its whole time series when ``timeseries``, else None);
    ``specialise`` as for fcomp.sim.simulate.simulate."""
    start = time.perf_counter()
    series = response = None
    n_events = math.nan
    try:
        result = simulate(run.params, specialise=specialise)
        if result.n_events is not None:
            n_events = float(result.n_events)
        metrics = result_metrics(result, run.metrics)
        status, message, t_fail = result.status, "", result.t_fail
        if status == "diverged":
            message = f"state left the bound or became non-finite at t = {t_fail:.6g} s"
        elif status == "chattering":
            from fcomp.sim.events import MAX_EVENTS_PER_STEP

            message = (f"switching instants accumulate at t = {t_fail:.6g} s (more than "
                       f"{MAX_EVENTS_PER_STEP} in one step); the run was stopped")
        else:
            response = {k: result.data[k] for k in RESPONSE_COLUMNS}
        if timeseries:
            series = dict(result.data)
    except Exception as exc:  # a bug in one run must not kill the sweep
        metrics, status, t_fail = empty_metrics(), "error", math.nan
        message = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    row = make_row(run, metrics, status, message, t_fail, time.perf_counter() - start, n_events)
    return row, response, series


def make_row(run: Run, metrics: dict[str, float], status: str, message: str, t_fail: float,
             wall_time: float, n_events: float = math.nan) -> dict[str, Any]:
    """A run's row of metrics.parquet: :func:`measured_row` and how the run ended."""
    row = measured_row(run, metrics)
    row.update(
        status=status,
        message=message,
        t_fail=t_fail,
        n_events=n_events,  # switching instants located (rk4_events only), a float
        wall_time=wall_time,
        run_hash=run.run_hash,
        fcomp_version=__version__,
    )
    return row
