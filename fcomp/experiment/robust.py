"""Robustness summaries of sweeps with sampled axes: per table cell, the median and the 5 %
and 95 % quantiles of each metric over its runs, and the fractions that diverged or did not
settle.

The runs of a cell are the draws of a block's sampled axes (fcomp.experiment.sampling) at one
combination of its listed axes. Conventions of the summary:

- a time that a run does not have (rise_time when the response never reaches the upper
  level, settling_time when it does not settle before the end, either when the run
  diverged) counts as +inf: it is longer than the horizon. So a quantile above the share
  of runs that settle is inf, printed as "inf";
- the other metrics (steady_state, overshoot, iae, ...) are summarised over the runs that
  have them; a diverged run has none;
- quantiles are order statistics (numpy's ``inverted_cdf``): each is the value of one run,
  never interpolated between runs (nor between a finite time and inf).

The numbers come from the merged metrics rows; fcomp.report.robust_text formats them for fcomp.report.tables.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from fcomp.experiment.layout import CASE, SAMPLE, TableLayout, cell_key
from fcomp.experiment.table import row_label

QUANTILES = {"q05": 0.05, "median": 0.5, "q95": 0.95}
#: Below this many runs a cell's 5 % and 95 % order statistics are its smallest and largest
#: run (inverted_cdf: the ceil(q n)-th smallest), so the report says so (FEW_MARK).
FEW_RUNS = 20
FEW_MARK = "°"
#: Metrics whose missing value means "longer than the horizon".
TIMES = ("rise_time", "settling_time")


def is_sampled(df: pd.DataFrame) -> bool:
    """Whether a sweep's metrics rows come from a config with sampled axes."""
    return SAMPLE in df.columns and bool(df[SAMPLE].notna().any())


def quantiles(values: np.ndarray, metric: str) -> dict[str, float]:
    """The QUANTILES of one metric over a cell's runs (see the module docstring)."""
    v = np.asarray(values, dtype=float)
    v = np.where(np.isnan(v), np.inf, v) if metric in TIMES else v[~np.isnan(v)]
    if v.size == 0:
        return {k: math.nan for k in QUANTILES}
    return {k: float(np.quantile(v, q, method="inverted_cdf")) for k, q in QUANTILES.items()}


def summary(df: pd.DataFrame, layout: TableLayout) -> pd.DataFrame:
    """One row per table cell, in table order: its row label, row values and column value,
    the number of runs, the fractions diverged (status not ok) and not settled (ok, without
    a settling time), and ``metric:q05``, ``metric:median``, ``metric:q95`` for each metric
    of the layout."""
    if df.empty:
        return pd.DataFrame()
    keys = [cell_key(_text(rec.get(CASE)), rec, layout) for _, rec in df.iterrows()]
    groups: dict[tuple, list[int]] = {}
    for i, key in enumerate(keys):
        groups.setdefault((key[0], key[1]), []).append(i)
    out = []
    for (row, column), idx in groups.items():
        runs = df.iloc[idx]
        ok = runs["status"] == "ok"
        rec = {"row": row_label(row, layout), **dict(zip(layout.rows, row)), "column": column,
               "runs": len(runs), "diverged": float((~ok).mean()),
               "unsettled": float((ok & runs["settling_time"].isna()).mean())}
        for metric in layout.metrics:
            q = quantiles(runs[metric].to_numpy(dtype=float), metric)
            rec.update({f"{metric}:{k}": v for k, v in q.items()})
        out.append(rec)
    return pd.DataFrame(out)


def _text(value) -> str | None:
    """A case label as read back (a missing one may come back as NaN)."""
    return value if isinstance(value, str) else None


__all__ = ["FEW_RUNS", "QUANTILES", "TIMES", "is_sampled", "quantiles", "summary"]
