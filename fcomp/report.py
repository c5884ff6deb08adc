"""Paper-style tables from sweep results, with the published values beside ours.

Formatting only: the numbers come from metrics.parquet (fcomp.store); the published ones
from fcomp.paper. The layout follows the paper: a row per (case, k), the cases in config
order ("No friction exists", "No friction cancellation", then the six cases per gain), and a
column per metric and T_d.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import pandas as pd
from pydantic import BaseModel, ConfigDict, ValidationError

from fcomp import store
from fcomp.errors import ParameterError, lower_first
from fcomp.paper import published
from fcomp.table import CASE, TableLayout, cells, wide

FORMATS = ("text", "markdown", "csv", "latex")
METRIC_LABELS = {"rise_time": "Rise time (s)", "settling_time": "Settling time (s)",
                 "steady_state": "Steady state"}


def result_cells(df: pd.DataFrame, layout: TableLayout, paper_table: int | None) -> pd.DataFrame:
    """The long-form cells of a result, beside the published Table ``paper_table`` if any."""
    return cells(df, layout, published(paper_table) if paper_table else None)


class ResultMeta(BaseModel):
    """The metadata fcomp writes with a merged table (fcomp.runner.merge); keys added by
    other versions are ignored."""

    model_config = ConfigDict(extra="ignore", frozen=True)
    name: str
    config: str = ""
    paper_table: Literal[2, 3] | None = None
    layout: TableLayout = TableLayout()
    complete: bool = True


def read_result(path: Path) -> tuple[pd.DataFrame, ResultMeta]:
    """A metrics.parquet and its metadata, checked: a ParameterError naming the file when the
    metadata is not what fcomp writes or a column the report needs (status, the layout's
    rows, columns and metrics) is missing or not numeric where numbers are needed."""
    df, raw = store.read_table(path)
    try:
        meta = ResultMeta.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise ParameterError(f"{path}: its metadata is not what fcomp writes ({where}: "
                             f"{lower_first(err['msg'])})") from None
    layout = meta.layout
    needed = ["status", *layout.rows, layout.columns, *layout.metrics]
    missing = [c for c in dict.fromkeys(needed) if c not in df.columns]
    if missing:
        raise ParameterError(f"{path}: lacks the column{'s' if len(missing) > 1 else ''} "
                             f"{', '.join(missing)} that its table layout needs")
    for c in [layout.columns, *layout.metrics]:
        if not pd.api.types.is_numeric_dtype(df[c]):
            raise ParameterError(f"{path}: column {c} holds {df[c].dtype}, not numbers")
    if CASE in layout.rows and not df[CASE].map(lambda v: v is None or isinstance(v, str)).all():
        raise ParameterError(f"{path}: column {CASE} holds values that are not names")
    return df, meta


def find_results(root: Path) -> list[Path]:
    """Every metrics.parquet at or below ``root``."""
    root = Path(root)
    if (root / "metrics.parquet").is_file():
        return [root / "metrics.parquet"]
    return sorted(root.glob("*/metrics.parquet"))


def render(long: pd.DataFrame, layout: TableLayout, fmt: str, title: str) -> str:
    """A table in text, markdown, csv or latex."""
    has_paper = long["paper"].notna().any()
    columns = sorted(long["column"].unique())
    short = {"rise_time": "rise", "settling_time": "settling", "steady_state": "steady"}
    header = ["Row"] + [f"{short.get(m, m)} T_d={c:g}" for m in layout.metrics
                        for c in columns]
    rows = []
    for row, part in long.groupby("row", sort=False):
        line = [row]
        for m in layout.metrics:
            for c in columns:
                hit = part[(part["metric"] == m) & (part["column"] == c)]
                line.append(_cell(hit, has_paper))
        rows.append(line)
    if fmt == "markdown":
        lines = [f"### {title}", "", "| " + " | ".join(header) + " |",
                 "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines) + "\n"
    if fmt == "latex":
        lines = [f"% {title}", "\\begin{tabular}{l" + "r" * (len(header) - 1) + "}",
                 " & ".join(_tex(h) for h in header) + " \\\\ \\hline"]
        lines += [" & ".join(_tex(c) for c in r) + " \\\\" for r in rows]
        lines.append("\\end{tabular}")
        return "\n".join(lines) + "\n"
    return _rich_text(title, header, rows)


def _cell(hit: pd.DataFrame, has_paper: bool) -> str:
    if hit.empty:
        return ""
    rec = hit.iloc[0]
    if rec["status"] != "ok":
        return str(rec["status"])
    ours = "—" if math.isnan(rec["ours"]) else f"{rec['ours']:.2f}"
    if not has_paper or math.isnan(rec["paper"]):
        return ours
    diff = "" if math.isnan(rec["diff"]) else f" {rec['diff']:+.2f}"
    return f"{ours} ({rec['paper']:.2f}{diff})"


def _tex(text: str) -> str:
    return text.replace("_", "\\_").replace("%", "\\%").replace("—", "--")


def _rich_text(title: str, header: list[str], rows: list[list[str]]) -> str:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, show_lines=False, box=None, padding=(0, 1))
    for h in header:
        table.add_column(h, justify="left" if h == "Row" else "right", no_wrap=True)
    for r in rows:
        table.add_row(*r)
    width = sum(max(len(h), *(len(r[i]) for r in rows)) + 2 for i, h in enumerate(header))
    console = Console(width=max(80, width + 4), record=True, file=_Null())
    console.print(table)
    return console.export_text()


class _Null:
    def write(self, _: str) -> int:
        return 0

    def flush(self) -> None:
        pass


def report(root: Path, fmt: str = "text") -> str:
    """The report of every result under ``root`` (csv: one wide table, a row per table row
    of every result, with ours, the paper's value and the difference per cell)."""
    parts = []
    frames = []
    for path in find_results(root):
        df, meta = read_result(path)
        layout = meta.layout
        long = result_cells(df, layout, meta.paper_table)
        title = meta.name
        if meta.paper_table:
            n_in = int(long["within"].sum())
            title += f" vs paper Table {meta.paper_table} (ours (paper diff)); " \
                     f"{n_in}/{len(long)} cells within tolerance"
        if fmt == "csv":
            table = wide(long, layout, with_paper=bool(meta.paper_table))
            frames.append(table.assign(result=meta.name))
            continue
        parts.append(render(long, layout, fmt, title))
    if fmt == "csv":
        if not frames:
            return ""
        table = pd.concat(frames, ignore_index=True)
        return table[["result", *[c for c in table.columns if c != "result"]]].to_csv(index=False)
    return "\n".join(parts)
