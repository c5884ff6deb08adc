"""The report as a user reads it (issue 13): tables that fit the terminal, one per metric,
the column axis named, cells within tolerance and the paper's N marks shown, no -0.00;
LaTeX through pandas' Styler; a long-form CSV. Read from the committed results/."""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from fcomp.sweep import store
from fcomp.cli import app
from fcomp.model.paper import published
from fcomp.report.tables import WITHIN, number, report, result_cells
from fcomp.experiment.layout import TableLayout

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
runner = CliRunner()


def _cells(name: str) -> pd.DataFrame:
    df, meta = store.read_table(RESULTS / name / "metrics.parquet")
    return result_cells(df, TableLayout(**meta["layout"]), meta["paper_table"])


@pytest.mark.parametrize("value, signed, text", [
    (-0.001, False, "0.00"), (-0.001, True, "+0.00"), (0.004, True, "+0.00"),
    (-0.006, True, "-0.01"), (1.005, False, "1.00"), (16.98, False, "16.98"),
    (math.nan, False, "—"),
])
def test_numbers_have_two_decimals_and_no_negative_zero(value, signed, text):
    assert number(value, signed) == text


@pytest.mark.parametrize("width", [60, 80, 100, 140])
def test_text_report_fits_the_width_and_shows_every_cell_once(width):
    text = report(RESULTS, "text", width)
    assert "-0.00" not in text
    assert max(len(line) for line in text.splitlines()) <= width
    for name in ("table2", "table3"):
        part = text.split(f"{name} vs paper")[1].split("vs paper")[0]
        cells = _cells(name)
        # every cell is printed whole, once: one tolerance mark per cell within it
        legend = 1  # the legend under the tables names the mark once
        assert part.count(WITHIN) == int(cells["within"].sum()) + legend
        assert part.count(" (") >= len(cells)


def test_report_without_a_limit_has_one_line_per_row():
    text = report(RESULTS / "table2", "text", None)
    cells = _cells("table2")
    rows = list(dict.fromkeys(cells["row"]))
    for metric in ("Rise time (s)", "Settling time (s)", "Steady state"):
        table = text.split(metric)[1].split("\n\n")[0].splitlines()
        assert [line.split("  ")[0].strip() for line in table[2:2 + len(rows)]] == rows
        assert table[1].split() == ["Row", "T_d", "=", "0.1", "T_d", "=", "0.2", "T_d", "=",
                                    "0.3"]


def test_paper_n_marks_follow_the_cells_with_a_reduced_n():
    """Table 2's footnote: * is N = 1. Every cell of ours with N = 1 carries *, and there
    are as many as the paper's cells with N = 1 (the configs follow the footnotes; the
    paper prints 26 of these 27 marks: rise time, Euler, k = 5, T_d = 0.3 has none)."""
    text = report(RESULTS / "table2", "markdown")
    marked = sum(line.count("*") for line in text.splitlines() if line.startswith("| "))
    paper = published(2)
    assert marked == int((paper["N"] == 1).sum()) == 27
    assert "* N = 1 (the paper's footnotes)" in text
    table3 = report(RESULTS / "table3", "markdown")
    for mark in ("*", "†"):  # the N mark, then the step's and the conditioning's if any
        found = re.findall(rf"{re.escape(mark)}‡?§? \(", table3)
        assert len(found) == int((published(3)["marker"] == mark).sum())


def test_the_column_axis_is_named_from_the_config(tmp_path):
    df, meta = store.read_table(RESULTS / "table2" / "metrics.parquet")
    layout = TableLayout(rows=["case", "measurement.delay"], columns="observer.k",
                         metrics=["rise_time"])
    sub = df[df["case"].isin(["exact", "pade1"])]
    store.write_table(tmp_path / "metrics.parquet", sub,
                      {**meta, "layout": layout.model_dump(), "paper_table": None})
    text = report(tmp_path, "text", 100)
    assert "k = 1" in text and "k = 5" in text and "T_d = " not in text.split("\n")[3]


def test_latex_is_one_booktabs_table_per_metric_that_fits_a_page():
    tex = report(RESULTS / "table2", "latex")
    tables = tex.split("\\begin{table}")[1:]
    assert len(tables) == 3  # rise, settling, steady state, as the text report
    for metric, table in zip(("rise_time", "settling_time", "steady_state"), tables):
        for needle in ("\\toprule", "\\midrule", "\\bottomrule", "\\small",
                       f"\\label{{tab:table2-{metric}}}",
                       "\\caption{Table 2: velocity predictors under Coulomb friction: ",
                       # names wrap in a third of the line, beside three columns of T_d
                       "\\begin{tabular}{@{}p{0.3\\linewidth}rrr@{}}"):
            assert needle in table, (metric, needle)
        body = table.split("\\midrule")[1].split("\\bottomrule")[0].strip().splitlines()
        assert len(body) == 14 and all(line.count("&") == 3 for line in body)
    # ours over the paper's value and the difference, bold within tolerance
    assert "\\textbf{0.57}\\\\(0.57 +0.00)" in tables[0] and "$^{*}$" in tex
    # the first caption explains every mark and what -- means; the others point to it
    first = tables[0].split("\\caption{", 1)[1].split("\n", 1)[0]
    assert "-- no value" in first and "\\S{} no single value" in first
    assert "-{}-check-conditioning" in first and "--check" not in first
    assert "Marks as in Table~\\ref{tab:table2-rise_time}" in tables[1]


def test_csv_is_the_long_form_one_line_per_cell():
    res = runner.invoke(app, ["report", str(RESULTS), "--format", "csv"])
    assert res.exit_code == 0
    long = pd.read_csv(io.StringIO(res.stdout))
    assert len(long) == 2 * 126
    assert list(long.columns[:2]) == ["result", "row"]
    for column in ("column", "metric", "ours", "paper", "diff", "within", "marker", "axis"):
        assert column in long.columns
    assert set(long["axis"]) == {"measurement.delay"}
    ours = _cells("table3")
    got = long[long["result"] == "table3"].reset_index(drop=True)
    assert (got["within"] == ours["within"]).all()
    assert got["diff"].to_numpy() == pytest.approx((got["ours"] - got["paper"]).to_numpy())


def test_report_width_option_and_no_limit():
    narrow = runner.invoke(app, ["report", str(RESULTS / "table2"), "--width", "70"])
    assert narrow.exit_code == 0 and max(map(len, narrow.stdout.splitlines())) <= 70
    wide = runner.invoke(app, ["report", str(RESULTS / "table2"), "--width", "0"])
    assert max(map(len, wide.stdout.splitlines())) > 100
