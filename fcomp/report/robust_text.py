"""The robustness summary of fcomp.experiment.robust as text, markdown, LaTeX or CSV: a line per
table cell, each metric as its median and 5 % / 95 % quantiles (fcomp.report.tables shows it for
a sweep with sampled axes)."""

from __future__ import annotations

import math

import pandas as pd

from fcomp.experiment.layout import TableLayout
from fcomp.experiment.robust import FEW_MARK, FEW_RUNS
from fcomp.experiment.table import axis_label
from fcomp.report.textgrid import fit, latex, narrow, one_line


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


__all__ = ["render"]
