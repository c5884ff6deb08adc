"""The figure of a tuning result: the objective against the tuned parameter, for each cell.

One panel per table row, one line per column value (T_d for the paper's tables) through the
cell's evaluations; a star at the tuned value and a ring at the config's own value, the
search's bounds dotted; the title and the axes name the objective and the parameter with
their units. With
the objective ``stable`` the curve is 1 where the run ended ok and settled, 0 where not.
Runs that diverged or lack the metric (+inf) are drawn as crosses on the panel's top edge.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from fcomp.sim.metrics import METRIC_LABELS
from fcomp.report.plot import MARKERS, PALETTE, STYLES, _save, check_figure_path
from fcomp.report.sweep_plot import axis_label as param_label
from fcomp.experiment.table import axis_label
from fcomp.report.tune_report import tuned_cells
from fcomp.studies.tuned import STABLE, read_tuned


def tuning_figure(result: str | Path, out: str | Path, style: str = "screen") -> Path:
    """Draw the tuning result at ``result`` (tuned.parquet or its directory) at ``out``
    (.png, .pdf or .svg) in ``style`` (fcomp.report.figstyle; paper: two columns of panels, not
    three)."""
    from matplotlib.figure import Figure

    from fcomp.report.figstyle import check_style

    check_figure_path(Path(out))
    check_style(style)
    df, meta = read_tuned(result)
    spec = meta["tune"]
    labels = tuned_cells(df, meta)
    rows = list(dict.fromkeys(labels["row"]))
    ncol = min(2 if style == "paper" else 3, len(rows))
    nrow = math.ceil(len(rows) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 2.8 * nrow), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    column = axis_label(meta.get("layout", {}).get("columns", "measurement.delay"))
    objective = ("stable (1: ended ok and settled)" if spec["objective"] == STABLE
                 else METRIC_LABELS.get(spec["objective"], spec["objective"]))
    param = param_label(spec["param"])
    for ax, row in zip(axes, rows):
        part = df[(labels["row"] == row).to_numpy()]
        tops = []
        for j, ((_, rec), col) in enumerate(zip(part.iterrows(),
                                                labels.loc[labels["row"] == row, "column"])):
            x = np.asarray(rec["eval_values"], dtype=float)
            y = np.asarray(rec["eval_objectives"], dtype=float)
            finite = np.isfinite(y)
            line, = ax.plot(x[finite], y[finite], lw=1, ms=3, color=PALETTE[j % len(PALETTE)],
                            marker=MARKERS[j % len(MARKERS)], ls=STYLES[j % len(STYLES)],
                            label=f"{column}={col:g}" if isinstance(col, float) else str(col))
            tops.append((x[~finite], line.get_color()))
            if math.isfinite(rec["value"]) and math.isfinite(rec["objective"]):
                ax.plot([rec["value"]], [rec["objective"]], "*", ms=10, color=line.get_color())
            if math.isfinite(rec["config_objective"]):
                ax.plot([rec["config_value"]], [rec["config_objective"]], "o", ms=7,
                        mfc="none", color=line.get_color())
        top = ax.get_ylim()[1]
        for x, color in tops:
            ax.plot(x, np.full(x.shape, top), "x", color=color, ms=4)
        if spec["log"]:
            ax.set_xscale("log")
        for bound in (spec["lo"], spec["hi"]):
            ax.axvline(bound, color="0.5", ls=":", lw=0.8)
        ax.set_title(row, fontsize=8)
        ax.set_xlabel(textwrap.fill(param, 45), fontsize=7)
        ax.set_ylabel(textwrap.fill(objective, 30), fontsize=7)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    for ax in axes[len(rows):]:
        ax.set_visible(False)
    fig.suptitle(textwrap.fill(f"{meta.get('name')}: {objective} against {param}", 95)
                 + "\nstar: tuned, ring: the config's value, x: diverged or no value, "
                 "dotted: the search's bounds", fontsize=9)
    return _save(fig, out, style)


__all__ = ["tuning_figure"]
