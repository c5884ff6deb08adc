"""The step check of a sweep (``fcomp sweep --check-step``): is a metric fixed by the model,
or does it still move with the solver's step?

Each run is run again at half its step, as a run of its own (its own hash and file in runs/,
so that it is resumed, parallel and reused like any run). The merged metrics.parquet then
holds, per metric, ``{metric}_step_diff`` = value at h/2 - value at h: NaN where the metric
is missing at both steps (a response that never settles), +inf where it exists at one step
only or the run fails at h/2 only, and no column at all when no half-step run is on disk. A cell whose difference
exceeds :data:`STEP_TOLERANCE` (0.01 s on times, 0.001 on the steady state: a fifth and a
tenth of the comparison's tolerance, fcomp.model.paper.TOLERANCE) is not a result yet; the report
marks it (fcomp.report.tables).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, Mapping

from fcomp.model.params import flatten, make_params, run_hash
from fcomp.model.registry import METRIC_NAMES

if TYPE_CHECKING:  # types only: a worker that imports this module loads neither
    import pandas as pd

    from fcomp.experiment.config import Run

#: Largest change at half the step under which a metric counts as converged.
STEP_TOLERANCE = {"rise_time": 0.01, "settling_time": 0.01, "steady_state": 0.001}
#: Suffix of the step-difference column of each metric in metrics.parquet.
SUFFIX = "_step_diff"
#: The column of metrics.parquet with the run hash of each row's half-step run (so that
#: ``fcomp clean`` keeps its files).
CHECK_HASH = "step_check_hash"


def halved(run: "Run") -> "Run":
    """``run`` with half its step (same labels and metric conventions, its own hash)."""
    flat = flatten(run.params)
    flat["solver.step"] = run.params.solver.step / 2
    labels = ", ".join(f"{k}={v}" for k, v in run.labels.items())
    params = make_params(flat, source=f"run [{labels}] at half the step")
    return dataclasses.replace(run, params=params, run_hash=run_hash(params))


def step_diff(full: float, half: float) -> float:
    """half - full; NaN when both are missing, +inf when only one is."""
    if math.isnan(full) and math.isnan(half):
        return math.nan
    if math.isnan(full) or math.isnan(half):
        return math.inf
    return half - full


def with_step_diffs(df: pd.DataFrame, halves: Mapping[str, Mapping[str, Any]]) -> pd.DataFrame:
    """``df`` (metrics rows, one per run) with a ``{metric}_step_diff`` column per metric
    and the half-step run's hash (:data:`CHECK_HASH`), from ``halves`` (run_hash of a row -> the row of its half-step run); NaN for the runs
    without one or that did not end ok at h, +inf where the half-step run did not end ok.
    ``df`` unchanged when ``halves`` is empty."""
    if not halves:
        return df
    columns: dict[str, list[Any]] = {name + SUFFIX: [] for name in METRIC_NAMES}
    columns[CHECK_HASH] = []
    for row in df.to_dict("records"):
        half = halves.get(row["run_hash"])
        columns[CHECK_HASH].append(None if half is None else half["run_hash"])
        for name in METRIC_NAMES:
            if half is None or row["status"] != "ok":
                diff = math.nan  # not checked, or nothing to compare at h
            elif half["status"] != "ok":
                diff = math.inf  # ok at h, failed at h/2
            else:
                diff = step_diff(float(row[name]), float(half[name]))
            columns[name + SUFFIX].append(diff)
    return df.assign(**columns)


def exceeds(metric: str, diff: float) -> bool:
    """Whether a step difference marks its cell (NaN: not checked or missing at both)."""
    return not math.isnan(diff) and abs(diff) > STEP_TOLERANCE.get(metric, 0.0)


def tolerance_text(tolerance: Mapping[str, float] = STEP_TOLERANCE, sep: str = " / ") -> str:
    """'0.01 s / 0.01 s / 0.001': a tolerance per metric, in its order, times in seconds."""
    return sep.join(f"{v:g}" + (" s" if k.endswith("_time") else "")
                    for k, v in tolerance.items())


__all__ = ["STEP_TOLERANCE", "SUFFIX", "CHECK_HASH", "halved", "step_diff", "with_step_diffs", "exceeds",
           "tolerance_text"]
