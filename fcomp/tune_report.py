"""Reports of tuning results (tuned.parquet, fcomp.tune): one line per table cell, the
config's value and its objective beside the tuned value and its objective, and for the
paper's tables the N of the paper's footnotes.

Formatting only; fcomp.report includes these reports after the tables of a results
directory, and ``fcomp tune`` prints its own at the end.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd

from fcomp.paper import published
from fcomp.table import CASE, NO_OBSERVER_CASES, TableLayout, axis_label, row_label
from fcomp import store
from fcomp.errors import ParameterError

#: The objective that asks for the stability margin (fcomp.tune), and the file of a result.
STABLE = "stable"
TUNED_FILE = "tuned.parquet"


def read_tuned(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A tuned.parquet (or the results directory holding one) and its metadata."""
    path = Path(path)
    if path.is_dir():
        path = path / TUNED_FILE
    if not path.is_file():
        raise ParameterError(f"{path}: no tuning result (run fcomp tune first)")
    df, meta = store.read_table(path)
    if "tune" not in meta:
        raise ParameterError(f"{path}: not a tuning result (no tuning metadata)")
    return df, meta



FORMATS = ("text", "markdown", "csv")


def find_tuned(root: str | Path) -> list[Path]:
    """Every tuned.parquet at or one level below ``root``."""
    root = Path(root)
    if (root / TUNED_FILE).is_file():
        return [root / TUNED_FILE]
    return sorted(root.glob(f"*/{TUNED_FILE}"))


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


def tuned_cells(df: pd.DataFrame, meta: dict[str, Any]) -> pd.DataFrame:
    """One row per cell: its table row label and column value, the paper's N (when the
    tuned parameter is predictor.N of a paper table), and the tuning's numbers."""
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
                        "evaluations")}})
    return pd.DataFrame(out)


def _num(v: float, fmt: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if math.isinf(v):
        return "inf"
    return format(v, fmt)


def render_tuned(df: pd.DataFrame, meta: dict[str, Any], fmt: str = "text") -> str:
    """The report of one tuning result in text, markdown or csv."""
    spec = meta["tune"]
    layout = TableLayout(**meta.get("layout", {}))
    cells = tuned_cells(df, meta)
    if fmt == "csv":
        return cells.assign(result=meta.get("name"), param=spec["param"],
                            objective_name=spec["objective"]).to_csv(index=False)
    p = spec["param"]
    col = axis_label(layout.columns)
    stable = spec["objective"] == STABLE
    header = ["Row", col]
    show_paper = cells["paper"].notna().any()
    if show_paper:
        header.append(f"paper {p}")
    if stable:
        header += [f"config {p}", "stable there", "stable up to", "unstable from", "evals"]
    else:
        header += [f"config {p}", f"{spec['objective']} there", f"tuned {p}",
                   f"{spec['objective']} there", "evals"]
    rows = []
    for rec in cells.itertuples():
        line = [rec.row, _num(rec.column, "g")]
        if show_paper:
            line.append(_num(rec.paper))
        line.append(_num(rec.config_value))
        if stable:
            line += ["yes" if rec.config_objective > 0.5 else "no", _num(rec.value),
                     _num(rec.upper)]
        else:
            line += [_num(rec.config_objective, ".3f"), _num(rec.value),
                     _num(rec.objective, ".3f")]
        line.append(str(int(rec.evaluations)))
        rows.append(line)
    scale = "log10" if spec["log"] else "linear"
    what = ("largest stable value (ended ok and settled)" if stable
            else f"minimum of {spec['objective']}")
    title = (f"{meta.get('name')}: {p} in [{spec['lo']:g}, {spec['hi']:g}] ({scale}), {what}; "
             f"grid {spec['grid']}")
    if fmt == "markdown":
        lines = [f"### {title}", "", "| " + " | ".join(header) + " |",
                 "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines) + "\n"
    return _text(title, header, rows)


def _text(title: str, header: list[str], rows: list[list[str]]) -> str:
    from io import StringIO

    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, box=None, padding=(0, 1))
    for h in header:
        table.add_column(h, justify="left" if h == "Row" else "right", no_wrap=True)
    for r in rows:
        table.add_row(*r)
    width = sum(max(len(h), *(len(r[i]) for r in rows)) + 2 for i, h in enumerate(header))
    console = Console(width=max(80, width + 4), record=True, file=StringIO())
    console.print(table)
    return console.export_text()


def tuned_report(path: str | Path, fmt: str = "text") -> str:
    """The report of the tuning result at ``path`` (a tuned.parquet or its directory)."""
    df, meta = read_tuned(path)
    return render_tuned(df, meta, fmt)


__all__ = ["find_tuned", "paper_n", "tuned_cells", "render_tuned", "tuned_report", "FORMATS"]
