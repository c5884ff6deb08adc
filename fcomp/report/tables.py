"""Paper-style tables from sweep results, with the published values beside ours.

Formatting only: the numbers come from metrics.parquet (fcomp.sweep.store), the cells from
fcomp.experiment.table (``cells``: one row per table cell, ours beside the paper's), the published
values from fcomp.model.paper. The rows follow the paper: a row per (case, k) in config order,
a column per value of the config's column axis (T_d for the paper's tables).

- ``text`` and ``markdown``: one table per metric, each cell ``ours (paper difference)``;
  ✓ marks a cell within the reproduction tolerance, and the paper's footnote mark (*, •,
  †) follows our value where the cell used a reduced N; ‡ marks a cell that moves by more
  than fcomp.experiment.stepcheck.STEP_TOLERANCE at half the step (``fcomp sweep --check-step``), with
  a line under the tables; § marks a cell with no single value under the conditioning
  check (``fcomp sweep --check-conditioning``), printed as our range, with ∈ where the
  paper's value lies in it. Text tables fit a width (the
  terminal's): row names wrap inside their column and, when even that is too wide, the
  columns are split over several tables; a row is never broken across lines.
- ``latex``: one booktabs table per metric, narrow enough for a page (row names wrapped,
  our value over the paper's in each cell), captioned from the config's description with
  the legend of every mark, labelled ``tab:<name>-<metric>``.
- ``csv``: the long form, one line per cell (result, row, row axes, column, metric, ours,
  paper, diff, status, within, marker, step_diff, conditioned, low, high, in_range, N).
"""

from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path
from typing import Any, Literal

import pandas as pd
from pydantic import BaseModel, ConfigDict, ValidationError

from fcomp.experiment import robust
from fcomp.report import robust_text
from fcomp.sweep import store
from fcomp.experiment.conditioning import TOLERANCE as CONDITION_TOLERANCE
from fcomp.errors import ParameterError, lower_first
from fcomp.model.paper import TOLERANCE, published
from fcomp.model.registry import REPORT_FORMATS as FORMATS
from fcomp.experiment.stepcheck import exceeds, tolerance_text
from fcomp.experiment.layout import CASE, TableLayout
from fcomp.experiment.table import axis_label, cells
from fcomp.report.textgrid import IN_RANGE, MIN_ROW_WIDTH, RANGE_MARK, STEP_MARK, tex_escape
from fcomp.report.tune_report import tuned_report
from fcomp.studies.tuned import find_tuned

METRIC_LABELS = {"rise_time": "Rise time (s)", "settling_time": "Settling time (s)",
                 "steady_state": "Steady state"}

#: The mark of a cell within tolerance of the paper.
WITHIN = "✓"

#: The derivative-filter coefficient N of the paper's tables unless a footnote says other.
PAPER_N = 100.0

#: Appended to such a range where the metric is missing in some of those runs (a response
#: that never stays in the settling band, say): '11.29-12.79/—'.
NO_VALUE_IN_SOME = "/—"


def result_cells(df: pd.DataFrame, layout: TableLayout, paper_table: int | None) -> pd.DataFrame:
    """The long-form cells of a result, beside the published Table ``paper_table`` if any."""
    return cells(df, layout, published(paper_table) if paper_table else None)


class ResultMeta(BaseModel):
    """The metadata fcomp writes with a merged table (fcomp.sweep.runner.merge); keys added by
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
    if CASE in layout.rows and not df[CASE].map(lambda v: isinstance(v, str) or pd.isna(v)).all():
        raise ParameterError(f"{path}: column {CASE} holds values that are not names")
    return df, meta




def find_results(root: Path) -> list[Path]:
    """Every metrics.parquet at or below ``root``."""
    root = Path(root)
    if (root / "metrics.parquet").is_file():
        return [root / "metrics.parquet"]
    return sorted(root.glob("*/metrics.parquet"))


def number(value: float, signed: bool = False) -> str:
    """Two decimals, never -0.00: a value that rounds to zero is 0.00 (+0.00 signed)."""
    if math.isnan(value):
        return "—"
    if round(value, 2) == 0:
        value = 0.0
    return f"{value:+.2f}" if signed else f"{value:.2f}"


def footnotes(paper_table: int | None) -> dict[float, str]:
    """The paper's footnote mark of each reduced N in Table ``paper_table`` (Table 2: * is
    N = 1; Table 3: * N = 10, • N = 1, † N = 0.3)."""
    if not paper_table:
        return {}
    pub = published(paper_table)
    marked = pub[pub["marker"].notna() & (pub["marker"] != "")]
    return {float(n): str(m) for n, m in zip(marked["N"], marked["marker"])}


def _mark(rec: Any, marks: dict[float, str]) -> str:
    return (_n_mark(rec, marks) + (STEP_MARK if _moves(rec) else "")
            + (RANGE_MARK if _ill(rec) else ""))


def _ill(rec: Any) -> bool:
    """Whether a cell has no single value under the conditioning check."""
    return rec.get("conditioned") is False


def _ours(rec: Any) -> str:
    """Our value, or our range 'low-high' for a cell with no single value."""
    if _ill(rec):
        missing = NO_VALUE_IN_SOME if rec.get("missing_in_some") else ""
        return range_text(rec["low"], rec["high"]) + missing
    return number(rec["ours"])


def range_text(low: float, high: float) -> str:
    """'1.07-38.37': a range with two decimals, or as many more (up to four) as it takes
    for its ends to differ ('0.995-0.997')."""
    for digits in (2, 3, 4):
        a, b = f"{low:.{digits}f}", f"{high:.{digits}f}"
        if a != b:
            return f"{a}-{b}"
    return number(low)  # one value present (the others missing), or equal to 4 decimals


def _moves(rec: Any) -> bool:
    return exceeds(rec["metric"], rec.get("step_diff", math.nan))


def _n_mark(rec: Any, marks: dict[float, str]) -> str:
    n = rec["N"]
    if n is None or (isinstance(n, float) and math.isnan(n)) or float(n) == PAPER_N or not marks:
        return ""
    return marks.get(float(n), f"[N={float(n):g}]")


def step_note(long: pd.DataFrame) -> str:
    """The line under the tables of a step-checked result, '' for one not checked."""
    if "step_diff" not in long or not long["step_diff"].notna().any():
        return ""
    checked = int(long["step_diff"].notna().sum())
    moved = sum(_moves(rec) for rec in long.to_dict("records"))
    if not moved:
        return (f"step checked (--check-step, --check-conditioning): all {checked} checked cells move by at most "
                f"{tolerance_text()} (rise, settling, steady state) at half the step")
    return (f"{STEP_MARK} moves by more than {tolerance_text()} (rise, settling, steady state) "
            f"at half the step (--check-step, --check-conditioning): {moved} of {checked} checked cells are not "
            "converged in the solver's step")


def conditioning_note(long: pd.DataFrame) -> str:
    """The line under the tables of a result swept with --check-conditioning, '' for one
    not checked."""
    if "conditioned" not in long or not long["conditioned"].notna().any():
        return ""
    checked = int(long["conditioned"].notna().sum())
    ill = int((long["conditioned"] == False).sum())  # noqa: E712 (None is not False)
    what = (f"{RANGE_MARK} no single value: our range (least-largest) over the run and its "
            "perturbed runs of --check-conditioning (half step, 1e-12 to 1e-6 m/s of noise "
            "and +-1e-9 m/s of offset on v_o, the stiction reading toggled where it acts), "
            "which move it by more than "
            f"{tolerance_text(CONDITION_TOLERANCE)}")
    if not ill:
        return (f"conditioning checked (--check-conditioning): all {checked} checked cells "
                f"have one value to {tolerance_text(CONDITION_TOLERANCE)}")
    paper = ""
    if long["paper"].notna().any():
        inside = int(long["in_range"].sum())
        paper = f"; {IN_RANGE} the paper's value in our range ({inside} of {ill})"
    partly = ""
    if "missing_in_some" in long and long["missing_in_some"].any():
        partly = (f"; {NO_VALUE_IN_SOME} no value in some of those runs (the range is that "
                  "of the others)")
    return f"{what}: {ill} of {checked} checked cells{paper}{partly}"


def cell_parts(rec: Any, has_paper: bool, marks: dict[float, str]) -> tuple[str, ...]:
    """The parts of a cell: (ours, N mark, paper, difference, within mark), or (status,)
    for a run that did not end ok; a cell with no single value shows our range, no
    difference and IN_RANGE where the paper's value lies in it."""
    if rec["status"] != "ok":
        return (str(rec["status"]),)
    ours, mark = _ours(rec), _mark(rec, marks)
    if not has_paper or math.isnan(rec["paper"]):
        return (ours, mark, "", "", "")
    if _ill(rec):
        return (ours, mark, number(rec["paper"]), "", IN_RANGE if rec["in_range"] else "")
    diff = "" if math.isnan(rec["diff"]) else number(rec["diff"], signed=True)
    return (ours, mark, number(rec["paper"]), diff, WITHIN if rec["within"] else "")


def aligned(column: list[tuple[str, ...]]) -> list[str]:
    """The cells of one column as text whose parts line up: '0.57  (0.57 +0.00) ✓',
    '8.20• (2.28 +5.92)  ', 'diverged'."""
    full = [c for c in column if len(c) == 5]
    w = [max((len(c[i]) for c in full), default=0) for i in range(5)]
    out = []
    for c in column:
        if len(c) != 5:
            out.append(c[0])
            continue
        ours, mark, paper, diff, within = c
        text = f"{ours:>{w[0]}}{mark:<{w[1]}}"
        if w[2]:
            text += f" ({paper:>{w[2]}}" + (f" {diff:>{w[3]}}" if w[3] else "") + ")"
        if w[4]:
            text += f" {within:<{w[4]}}"
        out.append(text)
    return out


def cell_text(rec: Any, has_paper: bool, marks: dict[float, str]) -> str:
    """One cell alone, as :func:`aligned` writes it."""
    return aligned([cell_parts(rec, has_paper, marks)])[0].rstrip()


def grid(long: pd.DataFrame, metric: str, marks: dict[float, str],
         text=None) -> tuple[list[str], list[float], list[list[str]]]:
    """(row names, column values, cell texts) of one metric's table; ``text(rec,
    has_paper, marks)`` formats a cell, by default with the parts of a column aligned."""
    has_paper = bool(long["paper"].notna().any())
    part = long[long["metric"] == metric]
    columns = sorted(part["column"].unique())
    rows = list(dict.fromkeys(part["row"]))
    index = {(r, c): rec for r, c, rec in zip(part["row"], part["column"],
                                              part.to_dict("records"))}
    if text is not None:
        body = [[text(index[(r, c)], has_paper, marks) if (r, c) in index else ""
                 for c in columns] for r in rows]
        return rows, columns, body
    by_column = [aligned([cell_parts(index[(r, c)], has_paper, marks) if (r, c) in index
                          else ("",) for r in rows]) for c in columns]
    return rows, columns, [list(cells_of_row) for cells_of_row in zip(*by_column)]


def _legend(long: pd.DataFrame, marks: dict[float, str]) -> str:
    parts = []
    if long["paper"].notna().any():
        tol = tolerance_text(TOLERANCE, ", ")
        parts.append(f"cells: ours (paper difference); {WITHIN} within tolerance "
                     f"(rise, settling, steady state: {tol})")
    ok = long[long["status"] == "ok"]
    if ok["ours"].isna().any():
        parts.append("— no value (a response that never stays in the settling band, or "
                     "never rises through its levels)")
    used = {m for n, m in marks.items() if n in set(long["N"].dropna().astype(float))}
    if used:
        parts.append("N = 100 except " + ", ".join(
            f"{m} N = {n:g}" for n, m in marks.items() if m in used) + " (the paper's footnotes)")
    return "; ".join(parts)


def render(long: pd.DataFrame, layout: TableLayout, fmt: str, title: str,
           width: int | None = None, paper_table: int | None = None,
           meta: "ResultMeta | None" = None) -> str:
    """A result's tables in text (``width``: the terminal's, None for no limit), markdown
    or latex."""
    marks = footnotes(paper_table)
    head = axis_label(layout.columns)
    if fmt == "latex":
        return _latex(long, layout, title, marks, meta)
    legend = _legend(long, marks)
    out = []
    for metric in layout.metrics:
        rows, columns, body = grid(long, metric, marks,
                                   text=cell_text if fmt == "markdown" else None)
        header = [f"{head} = {c:g}" for c in columns]
        name = METRIC_LABELS.get(metric, metric)
        if fmt == "markdown":
            out += [f"#### {name}", "", "| Row | " + " | ".join(header) + " |",
                    "|---|" + "---|" * len(header)]
            out += ["| " + " | ".join([r, *b]) + " |" for r, b in zip(rows, body)]
            out.append("")
        else:
            out.append(_text_tables(name, rows, header, body, width))
    top = [f"### {title}", ""] if fmt == "markdown" else [textwrap.fill(title, width or 10_000)]
    tail = [textwrap.fill(line, width) if width and fmt == "text" else line
            for line in (legend, step_note(long), conditioning_note(long)) if line]
    return "\n".join(top + ([""] if fmt != "markdown" else []) + out + tail) + "\n"


def _text_tables(name: str, rows: list[str], header: list[str], body: list[list[str]],
                 width: int | None) -> str:
    """One metric's table in plain text, in as many column chunks as ``width`` needs."""
    from rich.console import Console
    from rich.table import Table

    pad = 2  # one space either side of a column
    cols = [max(len(h), *(len(b[j]) for b in body)) for j, h in enumerate(header)]
    natural = max(len("Row"), *(len(r) for r in rows))
    limit = width or 10_000
    # as many value columns per table as fit beside row names wrapped to MIN_ROW_WIDTH,
    # spread evenly over the tables; the row names then take the width that is left
    fit = max(1, (limit - min(natural, MIN_ROW_WIDTH) - pad) // (max(cols) + pad))
    n_tables = -(-len(cols) // fit)
    per = -(-len(cols) // n_tables)
    chunks = [list(range(i, min(i + per, len(cols)))) for i in range(0, len(cols), per)]
    row_w = min(natural, max(MIN_ROW_WIDTH, limit - pad - per * (max(cols) + pad)))
    parts = []
    console = Console(width=max(limit, row_w + max(cols) + 3 * pad), record=True,
                      file=_Null(), color_system=None)
    for chunk in chunks:
        span = f"{chunk[0] + 1}" if len(chunk) == 1 else f"{chunk[0] + 1}-{chunk[-1] + 1}"
        more = f" (column{'s' if len(chunk) > 1 else ''} {span} of {len(cols)})" \
            if len(chunks) > 1 else ""
        table = Table(title=f"{name}{more}", title_justify="left", box=None,
                      padding=(0, 1), show_edge=False)
        table.add_column("Row", justify="left", width=row_w, overflow="fold")
        for j in chunk:  # the cells are padded to one width (cell_text), so left-aligned
            table.add_column(header[j], justify="left", no_wrap=True, min_width=cols[j])
        for r, b in zip(rows, body):
            table.add_row(r, *(b[j] for j in chunk))
        console.print(table)
    text = console.export_text()
    parts.append("\n".join(line.rstrip() for line in text.splitlines()))
    return "\n".join(parts) + "\n"


class _Null:
    def write(self, _: str) -> int:
        return 0

    def flush(self) -> None:
        pass


def _tex_cell(rec: Any, has_paper: bool, marks: dict[float, str]) -> str:
    """A cell for LaTeX: ours in bold when within tolerance, the N and check marks as
    superscripts, and under it, in parentheses, the paper's value and the difference (a
    two-line cell, a nested tabular aligned at its top line, so that three columns fit a
    page)."""
    if rec["status"] != "ok":
        return str(rec["status"])
    mark = _n_mark(rec, marks)
    tex_mark = {"*": "$^{*}$", "•": "$^{\\bullet}$", "†": "$^{\\dagger}$"}.get(
        mark, f"$^{{\\mathrm{{{mark}}}}}$" if mark else "")
    tex_mark += "$^{\\ddagger}$" if _moves(rec) else ""
    tex_mark += "$^{\\S}$" if _ill(rec) else ""
    ours = _ours(rec).replace("—", "--")
    ours = f"\\textbf{{{ours}}}" if rec["within"] else ours
    if not has_paper or math.isnan(rec["paper"]):
        return ours + tex_mark
    diff = "" if math.isnan(rec["diff"]) else f" {number(rec['diff'], signed=True)}"
    if _ill(rec):
        diff = " $\\in$" if rec["in_range"] else ""
    return (f"\\begin{{tabular}}[t]{{@{{}}r@{{}}}}{ours}{tex_mark}\\\\"
            f"({number(rec['paper'])}{diff})\\end{{tabular}}")


#: The width of the row-name column of a LaTeX table, whose names wrap inside it.
TEX_ROW_WIDTH = "0.3\\linewidth"


def _description(meta: "ResultMeta") -> str:
    """The config's description (its TOML ``description``), or its name."""
    import tomllib

    try:
        return tomllib.loads(meta.config).get("description") or meta.name
    except (tomllib.TOMLDecodeError, AttributeError):
        return meta.name


def _latex(long: pd.DataFrame, layout: TableLayout, title: str,
           marks: dict[float, str], meta: "ResultMeta | None" = None) -> str:
    """The tables of a result in LaTeX: one booktabs table per metric, as the text report
    has, each narrow enough for a page (\\small, row names wrapped in a column of
    TEX_ROW_WIDTH, our value over the paper's in each cell), with a caption (the config's
    description, the metric, and in the first the legend of every mark) and a label
    ``tab:<name>-<metric>`` for \\ref."""
    head = axis_label(layout.columns)
    name = meta.name if meta else title.split(" ", 1)[0]
    description = _description(meta) if meta else name
    legend = _legend(long, marks).replace(WITHIN, "bold:")
    notes = "; ".join(filter(None, [title, legend, step_note(long), conditioning_note(long)]))
    notes = notes.replace(NO_VALUE_IN_SOME, "/--").replace("— no value", "-- no value")
    first = f"tab:{name}-{layout.metrics[0]}"
    out = []
    for i, metric in enumerate(layout.metrics):
        rows, columns, body = grid(long, metric, marks, text=_tex_cell)
        label = f"tab:{name}-{metric}"
        what = f"{description}: {METRIC_LABELS.get(metric, metric)}"
        caption = re.sub(r"--(?=[a-z])", "-{}-",  # an option, not an en dash
                         tex_escape(f"{what}. {notes}." if i == 0 else f"{what}."))
        if i:
            caption += f" Marks as in Table~\\ref{{{first}}}."
        lines = ["\\begin{table}", "\\centering", "\\small",
                 f"\\caption{{{caption}}}", f"\\label{{{label}}}",
                 f"\\begin{{tabular}}{{@{{}}p{{{TEX_ROW_WIDTH}}}{'r' * len(columns)}@{{}}}}",
                 "\\toprule",
                 " & ".join(["", *(f"${head} = {c:g}$" for c in columns)]) + " \\\\",
                 "\\midrule"]
        lines += [" & ".join([tex_escape(r), *b]) + " \\\\" for r, b in zip(rows, body)]
        lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}", ""]
        out.append("\n".join(lines))
    return "\n".join(out)


def _title(meta: "ResultMeta", long: pd.DataFrame) -> str:
    title = meta.name
    if meta.paper_table:
        within = int(long["within"].sum())
        ill = int((long["conditioned"] == False).sum())  # noqa: E712 (None is not False)
        if ill:
            title += (f" vs paper Table {meta.paper_table}: {within} of {len(long) - ill} "
                      f"cells with one value within tolerance; {ill} cells with no single "
                      f"value, the paper's in our range in {int(long['in_range'].sum())}")
        else:
            title += (f" vs paper Table {meta.paper_table}: {within} of "
                      f"{len(long)} cells within tolerance")
    return title


def report(root: Path, fmt: str = "text", width: int | None = None) -> str:
    """The report of every result under ``root``; ``width`` limits text tables (None: no
    limit). csv: the long form of every result, one line per cell."""
    parts = []
    frames = []
    for path in find_results(root):
        df, meta = read_result(path)
        layout = meta.layout
        if robust.is_sampled(df):  # sampled axes: quantiles over the draws (fcomp.experiment.robust)
            table = robust.summary(df, layout)
            if fmt == "csv":
                frames.append(table.assign(result=meta.name))
            else:
                title = f"{meta.name}: median [5 %, 95 %] over the samples"
                parts.append(robust_text.render(table, layout, fmt, title, width))
            continue
        long = result_cells(df, layout, meta.paper_table)
        if fmt == "csv":
            frames.append(long.assign(result=meta.name, axis=layout.columns))
            continue
        parts.append(render(long, layout, fmt, _title(meta, long), width, meta.paper_table,
                            meta))
    tuned = [tuned_report(path, fmt, width) for path in find_tuned(root)]  # fcomp.studies.tune results
    if fmt == "csv":
        if not frames:
            return "\n".join(tuned)
        table = pd.concat(frames, ignore_index=True)
        first = [c for c in ("result", "row") if c in table.columns]
        rest = [c for c in table.columns if c not in first]
        return table[first + rest].to_csv(index=False)
    return "\n".join(parts + tuned)


__all__ = ["FORMATS", "report", "render", "find_results", "result_cells", "number"]
