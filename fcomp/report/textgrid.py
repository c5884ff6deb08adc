"""Plain-text tables that fit a width, as the paper tables of fcomp.report.tables do: the row
names wrap inside their column, and when even that is too wide the value columns are split
over several tables, each repeating the leading columns; a line is never broken.

Used by the tuning report (fcomp.report.tune_report) and the robustness summary (fcomp.experiment.robust).
A header may hold a line break ("settling_time\\nat config") to stay narrow.
"""

from __future__ import annotations

import textwrap
from io import StringIO

#: The report's marks (fcomp.report.tables), escaped for LaTeX by :func:`tex_escape`.
#: The mark of a cell that is not converged in the solver's step (fcomp.experiment.stepcheck).
STEP_MARK = "‡"

#: The mark of a cell with no single value under the conditioning check
#: (fcomp.experiment.conditioning): the cell shows our range instead.
RANGE_MARK = "§"

#: The mark of an ill-conditioned cell whose range holds the paper's value (within
#: tolerance of it).
IN_RANGE = "∈"

#: Narrowest a wrapped row-name column gets, in characters (as fcomp.report.tables's).
MIN_ROW_WIDTH = 24
#: One space either side of a column.
PAD = 2


def narrow(label: str, longest: int = 12) -> str:
    """A long dotted header over two lines ("controller.\\nassumed_delay")."""
    return label.replace(".", ".\n", 1) if len(label) > longest else label


def one_line(header: str) -> str:
    """A header as one line again (markdown, LaTeX)."""
    return header.replace(".\n", ".").replace("\n", " ")


def _width(header: str, column: list[str]) -> int:
    return max(*(len(line) for line in header.split("\n")), *(len(c) for c in column), 1)


def chunks(widths: list[int], keep: int, limit: int) -> list[list[int]]:
    """The value columns (indices from ``keep`` on) of each table, as many per table as fit
    in ``limit`` beside the ``keep`` leading columns (the first one wrapped to
    MIN_ROW_WIDTH at most); each table gets at least one."""
    fixed = min(widths[0], MIN_ROW_WIDTH) + sum(widths[1:keep]) + PAD * keep
    out: list[list[int]] = [[]]
    used = fixed
    for j in range(keep, len(widths)):
        if out[-1] and used + widths[j] + PAD > limit:
            out.append([])
            used = fixed
        out[-1].append(j)
        used += widths[j] + PAD
    return out


def fit(title: str, header: list[str], rows: list[list[str]], width: int | None,
        keep: int = 1, notes: tuple[str, ...] = ()) -> str:
    """``rows`` under ``header`` as text no wider than ``width`` (None: no limit): the
    title and ``notes`` wrapped to it, the first column left-aligned and wrapped, the others
    right-aligned; the first ``keep`` columns repeat in every part."""
    from rich.console import Console
    from rich.table import Table

    limit = width or 10_000
    widths = [_width(h, [r[j] for r in rows]) for j, h in enumerate(header)]
    parts = chunks(widths, keep, limit) if len(header) > keep else [[]]
    console = Console(width=10_000, record=True, file=StringIO(), color_system=None)
    out = [textwrap.fill(title, limit)]
    for n, part in enumerate(parts, 1):
        lead = list(range(keep))
        rest = sum(widths[j] + PAD for j in [*lead[1:], *part]) + PAD
        row_w = min(widths[0], max(MIN_ROW_WIDTH, limit - rest))
        table = Table(box=None, padding=(0, 1), show_edge=False,
                      title=f"(part {n} of {len(parts)})" if len(parts) > 1 else None,
                      title_justify="left")
        table.add_column(header[0], justify="left", width=row_w, overflow="fold")
        for j in [*lead[1:], *part]:
            table.add_column(header[j], justify="right", no_wrap=True, min_width=widths[j])
        for r in rows:
            table.add_row(*(r[j] for j in [*lead, *part]))
        console.print(table)
    text = console.export_text()
    out += [line.rstrip() for line in text.splitlines()]
    out += [textwrap.fill(note, limit) for note in notes if note]
    return "\n".join(out) + "\n"


def tex_escape(text: str) -> str:
    """``text`` with LaTeX's special characters and the report's marks escaped."""
    for a, b in (("\\", "\\textbackslash{}"), ("_", "\\_"), ("%", "\\%"), ("&", "\\&"),
                 ("#", "\\#"), ("•", "$\\bullet$"), ("†", "$\\dagger$"), ("*", "$^{*}$"),
                 (STEP_MARK, "$\\ddagger$"), (RANGE_MARK, "\\S{}"), (IN_RANGE, "$\\in$")):
        text = text.replace(a, b)
    return text


def _tex(text: str) -> str:
    text = tex_escape(text).replace("—", "--").replace("≥", "$\\geq$")
    return text.replace("≤", "$\\leq$").replace("°", "$^{\\circ}$")


def _stack(text: str, align: str, where: str) -> str:
    """A cell; one with line breaks as a nested tabular (no package needed)."""
    lines = [_tex(line) for line in text.split("\n")]
    if len(lines) == 1:
        return lines[0]
    # "\\{}": a line that starts with "[" is no optional argument of the line break
    return (f"\\begin{{tabular}}[{where}]{{@{{}}{align}@{{}}}}" + "\\\\{}".join(lines)
            + "\\end{tabular}")


def latex(title: str, header: list[str], rows: list[list[str]], notes=(),
          label: str | None = None) -> str:
    """The table as one booktabs table for a page: \\small, the first column wrapped in a
    quarter of the line, two-line heads and cells (a line break in their text) stacked; the
    title and the notes in its caption."""
    caption = ". ".join(filter(None, [title, "; ".join(n for n in notes if n)]))
    lines = ["\\begin{table}", "\\centering", "\\small",
             f"\\caption{{{_tex(caption)}}}", *([f"\\label{{{label}}}"] if label else []),
             "\\begin{tabular}{@{}p{0.25\\linewidth}" + "r" * (len(header) - 1) + "@{}}",
             "\\toprule", " & ".join(_stack(h, "c", "b") for h in header) + " \\\\",
             "\\midrule"]
    lines += [" & ".join(_stack(c, "r", "t") for c in r) + " \\\\" for r in rows]
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}"]
    return "\n".join(lines) + "\n"


__all__ = ["fit", "latex", "chunks", "narrow", "one_line", "MIN_ROW_WIDTH"]
