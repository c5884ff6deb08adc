"""The reproduction check: every cell of a paper-table result against the published value.

A cell is within tolerance when |ours - paper| <= fcomp.model.paper.TOLERANCE[metric] (0.05 s on
rise and settling times, 0.01 on steady-state values). A cell that the conditioning check
(fcomp.experiment.conditioning) finds without a single value is counted apart: it has no number to
compare, only a range, and the check says whether the paper's value lies in it. Against a
baseline (the committed results/), a cell that was within tolerance there and is outside
now is a regression.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from fcomp.model.paper import TOLERANCE
from fcomp.report.tables import find_results, read_result, result_cells
from fcomp.experiment.table import axis_label


def paper_cells(root: Path) -> dict[str, pd.DataFrame]:
    """Long-form cells (ours, paper, diff, within) of each paper-table result under root."""
    out = {}
    for path in find_results(root):
        df, meta = read_result(path)
        if meta.paper_table:
            out[meta.name] = result_cells(df, meta.layout, meta.paper_table).assign(
                axis=axis_label(meta.layout.columns))
    return out


def check(root: Path, baseline: Path | None = None,
          every: bool = False) -> tuple[list[str], int]:
    """Lines to print and the number of regressions against ``baseline``: per result the
    count within tolerance, then the deviation of every cell outside it (of every cell
    with ``every``), in table order."""
    ours = paper_cells(root)
    if not ours:
        raise FileNotFoundError(f"{root}: no result that names a paper table")
    base = paper_cells(baseline) if baseline is not None else {}
    if baseline is not None:
        missing = sorted(set(ours) - set(base))
        if missing:
            raise FileNotFoundError(
                f"--baseline {baseline}: no baseline result for {', '.join(missing)}"
            )
    tol = ", ".join(f"{k} {v:g}" for k, v in TOLERANCE.items())
    lines = [f"tolerances: {tol}"]
    regressions = 0
    for name, c in ours.items():
        n_in = int(c["within"].sum())
        ill = c[c["conditioned"] == False]  # noqa: E712 (None: not checked)
        if ill.empty:
            lines.append(f"{name}: {n_in}/{len(c)} cells within tolerance")
        else:
            inside = int(ill["in_range"].sum())
            lines.append(f"{name}: {n_in}/{len(c) - len(ill)} cells with one value within "
                         f"tolerance; {len(ill)} cells with no single value (the paper's "
                         f"value inside our range in {inside}, outside in {len(ill) - inside})")
        key = ["row", "column", "metric"]
        if name in base:
            merged = c.merge(base[name][key + ["within"]], on=key, suffixes=("", "_base"))
            gone = merged["within_base"] & ~merged["within"]
            # a cell that has no single value now is not a worse number: it has none
            ranged = gone & (merged["conditioned"] == False)  # noqa: E712
            lost = merged[gone & ~ranged]
            for rec in lost.itertuples():
                lines.append(f"  REGRESSION {rec.row} {rec.axis}={rec.column:g} {rec.metric}: "
                             f"ours {rec.ours:.3f}, paper {rec.paper:.2f}")
            for rec in merged[ranged].itertuples():
                lines.append(f"  no longer a single value {rec.row} {rec.axis}={rec.column:g} "
                             f"{rec.metric}: within tolerance in the baseline, ours now "
                             f"{rec.low:.3f}-{rec.high:.3f}, paper {rec.paper:.2f}")
            regressions += len(lost)
        single = c[c["conditioned"] != False]  # noqa: E712
        for rec in (single if every else single[~single["within"]]).itertuples():
            mark = "within " if rec.within else "outside"
            lines.append(f"  {mark} {rec.row} {rec.axis}={rec.column:g} {rec.metric}: "
                         f"ours {rec.ours:.3f}, paper {rec.paper:.2f} ({rec.diff:+.3f})")
        for rec in ill.itertuples():
            where = "inside" if rec.in_range else "outside"
            lines.append(f"  no single value {rec.row} {rec.axis}={rec.column:g} "
                         f"{rec.metric}: ours {rec.low:.3f}-{rec.high:.3f}, paper "
                         f"{rec.paper:.2f} ({where} our range)")
    return lines, regressions
