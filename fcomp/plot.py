"""Figures: redraw the paper's Figures 6-9 (or any plot config) as PNG with matplotlib (Agg).

A plot config is an experiment config with a ``[plot]`` section: every run of its sweep is
simulated and drawn as one line in each panel.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fcomp import store
from fcomp.config import Experiment
from fcomp.errors import ParameterError
from fcomp.packing import LOG_COLUMNS
from fcomp.simulate import simulate
from fcomp.table import CASE

#: What a panel may show: a logged signal, or "r-x", the tracking error.
PANELS = (*LOG_COLUMNS, "r-x")


def check_panels(exp: Experiment) -> None:
    """Refuse a plot config whose panels name no logged signal."""
    if exp.spec.plot is None:
        raise ParameterError(f"{exp.path}: plot: this config has no [plot] section")
    for panel in exp.spec.plot.panels:
        if panel not in PANELS:
            raise ParameterError(
                f"{exp.path}: plot.panels: unknown signal '{panel}'; allowed: {', '.join(PANELS)}"
            )


def _series(result, name: str) -> np.ndarray:
    if name == "r-x":
        return result["r"] - result["x"]
    return result[name]


def _short(name: str) -> str:
    """Legend name of a parameter: predictor.name -> predictor, observer.k -> k."""
    section, _, field = name.rpartition(".")
    return section if field == "name" else field


def figure(exp: Experiment, out: str | Path) -> Path:
    """Simulate the runs of ``exp`` and save its plot as a PNG at ``out``."""
    from matplotlib.figure import Figure

    check_panels(exp)
    spec = exp.spec.plot
    fig = Figure(figsize=(7.5, 2.6 * len(spec.panels)), layout="constrained")
    axes = fig.subplots(len(spec.panels), 1, squeeze=False)[:, 0]
    for run in exp.runs:
        result = simulate(run.params)
        t = result.t
        keep = t <= (spec.t_max or t[-1])
        names = spec.legend or tuple(k for k in run.labels if k != CASE)
        flat = {f"{s}.{n}": v for s, m in run.params for n, v in m}
        label = ", ".join(f"{_short(n)}={flat.get(n, run.labels.get(n))}" for n in names)
        if CASE in run.labels and CASE not in names:
            label = f"{run.labels[CASE]} {label}".strip()
        for ax, name in zip(axes, spec.panels):
            ax.plot(t[keep], _series(result, name)[keep], lw=1.2, label=label or None)
    if "x" in spec.panels and exp.runs:
        ref = simulate(exp.runs[0].params)
        keep = ref.t <= (spec.t_max or ref.t[-1])
        axes[list(spec.panels).index("x")].plot(ref.t[keep], ref["r"][keep], "k--", lw=0.8,
                                                label="reference")
    for i, (ax, name) in enumerate(zip(axes, spec.panels)):
        ax.set_ylabel(spec.ylabels[i] if i < len(spec.ylabels) else name)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    if spec.title:
        fig.suptitle(spec.title, fontsize=10)
    out = Path(out)
    with store.atomic_file(out) as fh:  # whole or not at all, even on Ctrl-C
        fig.savefig(fh, format="png", dpi=110)
    return out
