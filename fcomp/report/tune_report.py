"""Reports of tuning results (tuned.parquet, fcomp.studies.tune): one line per table cell, the
config's value and its objective beside the tuned value and its objective, and for the
paper's tables the N of the paper's footnotes.

A tuning result is any Parquet file fcomp tune wrote, whatever its name (the
tuned.parquet of a results directory, or the copies under results/studies/tune/): its
metadata holds the search. A tuned value at a bound of the search is marked (≥, ≤), since
the optimum or the margin may lie beyond it. Text fits a width (fcomp.report.textgrid).

Formatting only; fcomp.report.tables includes these reports after the tables of a results
directory, and ``fcomp tune`` prints its own at the end.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd

from fcomp.model.paper import published
from fcomp.experiment.layout import CASE, NO_OBSERVER_CASES, TableLayout
from fcomp.experiment.table import axis_label, row_label
from fcomp.report.textgrid import fit, latex, narrow, one_line
from fcomp.studies.tuned import STABLE, read_tuned

FORMATS = ("text", "markdown", "csv", "latex")


def paper_n(paper_table: int | None, case: Any, k: Any, delay: Any) -> float:
    """The filter N the paper used in a cell of Table 2 or 3 (100 unless a footnote says
    otherwise); NaN outside the paper's cells."""
    if not paper_table or case is None or delay is None:
        return math.nan
    pub = published(paper_table)
    sel = (pub["case"] == case) & ((pub["delay"] - float(delay)).abs() < 1e-9)
    if case not in NO_OBSERVER_CASES and k is not None:
        sel &= (pub["k"] - float(k)).abs() < 1e-9
    hit = pub[sel]
    return float(hit["N"].iloc[0]) if len(hit) else math.nan


def at_bound(value: float, spec: dict[str, Any]) -> str:
    """"low" or "high" when a tuned value lies at a bound of the search (within the
    search's tolerance in its search variable, fcomp.studies.tune.TuneSpec): the optimum, or the
    margin, may then lie beyond it; "" otherwise."""
    if value is None or not math.isfinite(value) or (spec["log"] and value <= 0):
        return ""
    u = (lambda x: math.log10(x)) if spec["log"] else float
    lo, hi = u(spec["lo"]), u(spec["hi"])
    tol = spec.get("xtol") or 1e-3 * (hi - lo)
    return "low" if u(value) - lo <= tol else "high" if hi - u(value) <= tol else ""


def _bound(rec: Any, spec: dict[str, Any]) -> str:
    """A cell's :func:`at_bound`; for a stability margin only "high", when the run is
    stable up to the upper bound (no unstable value found above it)."""
    if spec["objective"] == STABLE:
        up, value = rec["upper"], rec["value"]
        return "high" if math.isnan(up) and math.isfinite(value) else ""
    return at_bound(rec["value"], spec)


#: How a value at a bound of the search is printed, and what the mark means.
BOUND_MARK = {"low": "≤", "high": "≥"}


def tuned_cells(df: pd.DataFrame, meta: dict[str, Any]) -> pd.DataFrame:
    """One row per cell: its table row label and column value, the paper's N (when the
    tuned parameter is predictor.N of a paper table), the tuning's numbers, and ``bound``
    (:func:`at_bound` of the tuned value)."""
    layout = TableLayout(**meta.get("layout", {}))
    spec = meta["tune"]
    out = []
    for _, rec in df.iterrows():
        key = tuple(rec.get(n) if n != CASE else rec.get(CASE) for n in layout.rows)
        case, k = rec.get(CASE), rec.get("observer.k")
        delay = rec.get("measurement.delay")
        paper = (paper_n(meta.get("paper_table"), case, k, delay)
                 if spec["param"] == "predictor.N" else math.nan)
        out.append({"row": row_label(key, layout), "column": rec.get(layout.columns),
                    "paper": paper, **{c: rec[c] for c in (
                        "config_value", "config_objective", "value", "objective", "upper",
                        "evaluations")}, "bound": _bound(rec, spec)})
    return pd.DataFrame(out)


def _num(v: float, fmt: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if math.isinf(v):
        return "inf"
    return format(v, fmt)


def _short(param: str) -> str:
    """The parameter's name within its section (predictor.N -> N), for narrow headers."""
    return param.rsplit(".", 1)[-1]


def _table(df: pd.DataFrame, meta: dict[str, Any]) -> tuple[list[str], list[list[str]],
                                                             list[str]]:
    """The header (two-line heads), the rows and the notes of a tuning report."""
    spec = meta["tune"]
    layout = TableLayout(**meta.get("layout", {}))
    cells = tuned_cells(df, meta)
    p, obj = _short(spec["param"]), spec["objective"]
    stable = obj == STABLE
    header = ["Row", narrow(axis_label(layout.columns))]
    show_paper = cells["paper"].notna().any()
    if show_paper:
        header.append(f"paper\n{p}")
    if stable:
        header += [f"config\n{p}", "stable\nthere", "stable\nup to", "unstable\nfrom",
                   "evals"]
    else:
        header += [f"config\n{p}", f"{obj}\nat config", f"tuned\n{p}", f"{obj}\ntuned",
                   "evals"]
    rows = []
    for rec in cells.itertuples():
        line = [rec.row, _num(rec.column, "g")]
        if show_paper:
            line.append(_num(rec.paper))
        line.append(_num(rec.config_value))
        tuned = BOUND_MARK.get(rec.bound, "") + _num(rec.value)
        if stable:
            line += ["yes" if rec.config_objective > 0.5 else "no", tuned, _num(rec.upper)]
        else:
            line += [_num(rec.config_objective, ".3f"), tuned, _num(rec.objective, ".3f")]
        line.append(str(int(rec.evaluations)))
        rows.append(line)
    notes = []
    dash = {j for r in rows for j, c in enumerate(r) if j >= 2 and c.endswith("—")}
    if dash:
        meaning = {f"paper\n{p}": "the paper has no such cell",
                   "stable\nup to": "no value of the search is stable",
                   "unstable\nfrom": "none found, stable up to the upper bound",
                   f"tuned\n{p}": "every evaluation diverged or lacks the metric"}
        said = [f"{one_line(header[j])}: {meaning[header[j]]}" for j in sorted(dash)
                if header[j] in meaning]
        notes.append("— " + ("; ".join(said) if said else "no value"))
    if any(c.endswith("inf") for r in rows for c in r):
        notes.append("inf: the run diverged or lacks the metric (did not settle)")
    at = int((cells["bound"] != "").sum())
    if at:
        what = "the margin" if stable else "the optimum"
        notes.append(f"≥, ≤: tuned to the search's upper or lower bound ({at} of "
                     f"{len(cells)} cells); {what} may lie beyond it (widen --bounds)")
    return header, rows, notes


def _title(meta: dict[str, Any]) -> str:
    spec = meta["tune"]
    p = spec["param"]
    scale = "log10" if spec["log"] else "linear"
    what = ("largest stable value (ended ok and settled)" if spec["objective"] == STABLE
            else f"minimum of {spec['objective']}")
    return (f"{meta.get('name')}: {p} tuned in [{spec['lo']:g}, {spec['hi']:g}] ({scale}), "
            f"{what}; grid {spec['grid']}")


def render_tuned(df: pd.DataFrame, meta: dict[str, Any], fmt: str = "text",
                 width: int | None = None) -> str:
    """The report of one tuning result in text (no wider than ``width``; None: no
    limit), markdown, latex or csv."""
    spec = meta["tune"]
    if fmt == "csv":
        return tuned_cells(df, meta).assign(
            result=meta.get("name"), param=spec["param"],
            objective_name=spec["objective"]).to_csv(index=False)
    header, rows, notes = _table(df, meta)
    title = _title(meta)
    if fmt == "markdown":
        flat = [one_line(h) for h in header]
        lines = [f"### {title}", "", "| " + " | ".join(flat) + " |", "|" + "---|" * len(flat)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines + [""] + notes) + "\n"
    if fmt == "latex":
        return latex(title, header, rows, notes, label=f"tab:{meta.get('name')}-tuned-"
                     f"{spec['param']}-{spec['objective']}")
    return fit(title, header, rows, width, keep=2, notes=tuple(notes))


def tuned_report(path: str | Path, fmt: str = "text", width: int | None = None) -> str:
    """The report of the tuning result at ``path`` (a file fcomp tune wrote, or the
    directory of a tuned.parquet)."""
    df, meta = read_tuned(path)
    return render_tuned(df, meta, fmt, width)


__all__ = ["at_bound", "paper_n", "tuned_cells", "render_tuned",
           "tuned_report", "FORMATS"]
