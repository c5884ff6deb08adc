"""Robustness summaries of sweeps with sampled axes: per table cell, the median and the 5 %
and 95 % quantiles of each metric over its runs, and the fractions that diverged or did not
settle.

The runs of a cell are the draws of a block's sampled axes (fcomp.sampling) at one
combination of its listed axes. Conventions of the summary:

- a time that a run does not have (rise_time when the response never reaches the upper
  level, settling_time when it does not settle before the end, either when the run
  diverged) counts as +inf: it is longer than the horizon. So a quantile above the share
  of runs that settle is inf, printed as "inf";
- the other metrics (steady_state, overshoot, iae, ...) are summarised over the runs that
  have them; a diverged run has none;
- quantiles are order statistics (numpy's ``inverted_cdf``): each is the value of one run,
  never interpolated between runs (nor between a finite time and inf).

Formatting only hooks into fcomp.report; the numbers come from the merged metrics rows.
"""

from __future__ import annotations

import math
import numpy as np
import pandas as pd

from fcomp.table import CASE, SAMPLE, TableLayout, axis_label, cell_key, row_label
from fcomp.textgrid import fit, latex, narrow, one_line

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


def _fmt(v: float) -> str:
    return "—" if math.isnan(v) else ("inf" if math.isinf(v) else f"{v:.3f}")


def render(table: pd.DataFrame, layout: TableLayout, fmt: str, title: str,
           width: int | None = None) -> str:
    """The summary in text (no wider than ``width``; None: no limit), markdown, latex or
    csv: a
    line per cell, each metric as ``median [5 %, 95 %]``. A cell of fewer than FEW_RUNS
    runs is marked (FEW_MARK), with a note that its 5 % and 95 % quantiles are its
    smallest and largest value."""
    if fmt == "csv":
        return table.to_csv(index=False)
    header = ["Row", narrow(axis_label(layout.columns)), "runs", "diverged", "not\nsettled"]
    header += [f"{m}\nmedian [5 %, 95 %]" for m in layout.metrics]
    rows = []
    for _, rec in table.iterrows():
        column = rec["column"]
        few = FEW_MARK if rec["runs"] < FEW_RUNS else ""
        line = [rec["row"], f"{column:g}" if isinstance(column, float) else str(column),
                f"{int(rec['runs'])}{few}", f"{rec['diverged']:.0%}", f"{rec['unsettled']:.0%}"]
        line += [f"{_fmt(rec[f'{m}:median'])} [{_fmt(rec[f'{m}:q05'])}, {_fmt(rec[f'{m}:q95'])}]"
                 for m in layout.metrics]
        rows.append(line)
    notes = []
    few = int((table["runs"] < FEW_RUNS).sum()) if len(table) else 0
    if few:
        notes.append(f"{FEW_MARK} fewer than {FEW_RUNS} runs ({few} of {len(table)} cells): "
                     "the 5 % and 95 % quantiles are then the smallest and largest run, not "
                     "estimates of those quantiles; more samples give them")
    if fmt == "latex":  # each metric's quantiles under its median, to fit a page
        stacked = [r[:5] + [c.replace(" [", "\n[", 1) for c in r[5:]] for r in rows]
        return latex(title, header, stacked, notes)
    if fmt == "markdown":
        flat = [one_line(h) for h in header]
        lines = [f"### {title}", "", "| " + " | ".join(flat) + " |",
                 "|" + "---|" * len(flat)]
        body = lines + ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(body + ([""] + notes if notes else [])) + "\n"
    return fit(title, header, rows, width, keep=2, notes=tuple(notes))


__all__ = ["FEW_RUNS", "QUANTILES", "TIMES", "is_sampled", "quantiles", "summary", "render"]
