"""The paper's table layout: how the runs of a sweep become the rows and columns of a table.

A :class:`TableLayout` (the ``[table]`` section of a config) names the parameters whose
values make a row (by default the case, i.e. the paper's row name, and the observer gain),
the parameter whose values are the columns (by default the delay T_d) and the metrics shown.
:func:`cells` turns a sweep's metrics rows into the long form, one row per table cell, with
the published value beside ours when a published table is given; :func:`paper_layout` is
the wide form stored as table.parquet. Formatting is fcomp.report.tables's.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from fcomp.experiment.conditioning import CONDITIONED, HIGH, LOW, SPREAD, moves
from fcomp.experiment.conditioning import TOLERANCE as CONDITION_TOLERANCE
from fcomp.experiment.layout import CASE, NO_OBSERVER_CASES, TableLayout, norm_key
from fcomp.model.paper import CASE_LABELS, TOLERANCE
from fcomp.experiment.stepcheck import SUFFIX as STEP_SUFFIX

if TYPE_CHECKING:  # pandas loads when a table is built: a worker unpickling a Run needs none
    import pandas as pd

def _row_key(rec: pd.Series, layout: TableLayout) -> tuple:
    return tuple(norm_key(rec[c]) if c in rec else None for c in layout.rows)


def axis_label(name: str) -> str:
    """A parameter's short name in a table: observer.k -> k, measurement.delay -> T_d."""
    return {"observer.k": "k", "measurement.delay": "T_d"}.get(name, name)


def row_label(key: tuple, layout: TableLayout) -> str:
    """'Cancellation without prediction, k=5': the paper's row name and the other row axes."""
    parts = dict(zip(layout.rows, key))
    case = parts.get(CASE)
    label = CASE_LABELS.get(case, str(case)) if case is not None else ""
    rest = []
    for k, v in parts.items():
        if k == CASE or v is None or (k == "observer.k" and case in NO_OBSERVER_CASES):
            continue
        rest.append(f"{axis_label(k)}={v:g}" if isinstance(v, float) else f"{axis_label(k)}={v}")
    return ", ".join(([label] if label else []) + rest)


def _published_index(pub: pd.DataFrame | None) -> dict[tuple, tuple[float, str]] | None:
    """The published table (the long form of fcomp.model.paper.published) as (case, metric,
    T_d, k) -> (value, footnote marker); k is None in the rows without an observer, and
    each (case, metric, T_d, None) also stands for the first row of any k."""
    if pub is None:
        return None
    index: dict[tuple, tuple[float, str]] = {}
    for rec in pub.to_dict("records"):
        mark = rec.get("marker")
        entry = (float(rec["value"]), mark if isinstance(mark, str) else "")
        key = (rec["case"], rec["metric"], round(float(rec["delay"]), 9))
        k = rec["k"]
        if not (isinstance(k, float) and math.isnan(k)):
            index.setdefault(key + (round(float(k), 9),), entry)
        index.setdefault(key + (None,), entry)
    return index


def _published(index: dict | None, parts: dict, column: float, metric: str) -> tuple[float, str]:
    """(published value, footnote marker) of a cell; (NaN, "") where the paper has none."""
    if index is None or CASE not in parts:
        return math.nan, ""
    k = parts.get("observer.k")
    k = None if k is None or parts[CASE] in NO_OBSERVER_CASES else round(float(k), 9)
    return index.get((parts[CASE], metric, round(float(column), 9), k), (math.nan, ""))


def _conditioning(run: pd.Series, metric: str) -> tuple[bool | None, float, float, bool]:
    """(whether the cell has one value, the least and the largest value, whether the metric
    is missing in some of the runs) under the conditioning check (fcomp.experiment.conditioning):
    None, NaNs and False where its run is not checked. A metric without a tolerance of the
    check (overshoot, iae, ...) follows its run's verdict."""
    checked = run.get(CONDITIONED)
    if checked is None or norm_key(checked) is None or run["status"] != "ok":
        return None, math.nan, math.nan, False
    low, high = float(run[metric + LOW]), float(run[metric + HIGH])
    width = float(run[metric + SPREAD])
    single = not moves(metric, width) if metric in CONDITION_TOLERANCE else bool(checked)
    return single, low, high, math.isinf(width)


def in_range(paper: float, low: float, high: float, metric: str) -> bool:
    """Whether a published value lies in our range [low, high], widened by the
    reproduction's tolerance (fcomp.model.paper.TOLERANCE)."""
    tol = TOLERANCE.get(metric, 0.0)
    return not math.isnan(paper) and low - tol <= paper <= high + tol


def cells(df: pd.DataFrame, layout: TableLayout, pub: pd.DataFrame | None = None) -> pd.DataFrame:
    """Long form: one row per table cell with ours and, if ``pub`` is given, the published
    value, the difference, whether it is within tolerance and the paper's footnote marker;
    ``N`` is the run's predictor.N (None where the predictor does not act).

    Under a conditioning check, ``conditioned`` says whether the cell has one value (None:
    not checked), ``low`` and ``high`` give our range (of the values present:
    ``missing_in_some`` where some of the runs have none); a cell without one value is never
    ``within`` tolerance, ``in_range`` says whether the paper's value lies in our range.
    Table rows appear in the order of their first run (config order)."""
    import pandas as pd

    out = []
    index = _published_index(pub)
    for _, run in df.iterrows():
        key = _row_key(run, layout)
        parts = dict(zip(layout.rows, key))
        column = float(run[layout.columns])
        for metric in layout.metrics:
            ours = float(run[metric])
            paper, marker = _published(index, parts, column, metric)
            diff = ours - paper if not (math.isnan(paper) or math.isnan(ours)) else math.nan
            conditioned, low, high, partly = _conditioning(run, metric)
            out.append({
                "row": row_label(key, layout), **parts, "column": column, "metric": metric,
                "ours": ours, "paper": paper, "diff": diff, "status": run["status"],
                "within": (conditioned is not False and not math.isnan(diff)
                           and abs(diff) <= TOLERANCE.get(metric, 0.0)),
                "marker": marker,
                # value at h/2 - value at h (fcomp.experiment.stepcheck), NaN when not checked
                "step_diff": float(run.get(metric + STEP_SUFFIX, math.nan)),
                "conditioned": conditioned, "low": low, "high": high,
                "missing_in_some": partly,
                "in_range": conditioned is False and in_range(paper, low, high, metric),
                "N": norm_key(run.get("predictor.N")),
            })
    long = pd.DataFrame(out)
    if long.empty:
        return long
    order = {r: i for i, r in enumerate(dict.fromkeys(long["row"]))}
    return long.sort_values("row", key=lambda s: s.map(order), kind="stable").reset_index(drop=True)


def wide(long: pd.DataFrame, layout: TableLayout, with_paper: bool) -> pd.DataFrame:
    """Wide form: a row per table row, a column ``metric@value`` per metric and column
    value (with ``:paper`` and ``:diff`` beside each when ``with_paper``)."""
    import pandas as pd

    if long.empty:
        return pd.DataFrame()
    long = long.assign(cell=long["metric"] + "@" + long["column"].map(lambda v: f"{v:g}"))
    rows = list(dict.fromkeys(long["row"]))
    cols = []
    for metric in layout.metrics:
        cols += sorted({c for c in long["cell"] if c.startswith(metric + "@")},
                       key=lambda c: float(c.split("@")[1]))
    values = {"ours": ""} | ({"paper": ":paper", "diff": ":diff"} if with_paper else {})
    out = long.drop_duplicates("row").set_index("row")[list(layout.rows)].loc[rows].copy()
    if CASE in layout.rows and "observer.k" in layout.rows:  # the paper prints no k there
        out.loc[out[CASE].isin(list(NO_OBSERVER_CASES)), "observer.k"] = None
    for c in cols:
        part = long[long["cell"] == c].set_index("row")
        for field, suffix in values.items():
            out[c + suffix] = part[field].reindex(rows).astype(float)
    return out.reset_index()


def paper_layout(df: pd.DataFrame, layout: TableLayout) -> pd.DataFrame:
    """The wide table of a sweep's metrics rows, without published values (table.parquet)."""
    return wide(cells(df, layout), layout, with_paper=False)
