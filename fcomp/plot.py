"""Figures of simulations: the paper's Figures 6-9 (or any plot config), and the figure of
one ``fcomp run``, with matplotlib's object API (no pyplot state, any backend-free canvas).

A plot config is an experiment config with a ``[plot]`` section: every run of its sweep is
simulated and drawn as one line in each panel. Lines are told apart by colour and by line
style (the first legend parameter sets the style, the next the colour; with one parameter
both change), legends use the paper's names (``1st order Pade inverse, k = 5``), lines
that coincide to within COINCIDE of a panel's range are named in a note, and
``[[plot.mark]]`` entries mark values (Figure 8's x_ss). The format is the file's suffix.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from fcomp import store
from fcomp.config import Experiment
from fcomp.errors import ParameterError
from fcomp.paper import CASE_LABELS, PREDICTOR_LABELS
from fcomp.table import CASE

#: Figure formats, by file suffix.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")

#: Two lines coincide when their RMS difference is below this fraction of the range they
#: span: at the figures' size they are then drawn over each other.
COINCIDE = 0.01

STYLES = ("-", "--", ":", "-.")
WIDTHS = (2.2, 1.6, 1.4, 1.2)  # wider first, so that a coinciding line shows underneath


def check_figure_path(path: Path, option: str = "--out") -> None:
    """Refuse a figure file name whose suffix names no format fcomp writes."""
    if Path(path).suffix.lower() not in FIGURE_SUFFIXES:
        raise ParameterError(f"{option} {path}: unknown figure type '{Path(path).suffix}'; "
                             f"allowed: {', '.join(FIGURE_SUFFIXES)}")


def panels() -> tuple[str, ...]:
    """What a panel may show: a logged signal, or "r-x", the tracking error. (The kernel's
    log layout is imported here, not with the module, which figures of sweeps use without
    loading numba.)"""
    from fcomp.packing import LOG_COLUMNS

    return (*LOG_COLUMNS, "r-x")


def check_panels(exp: Experiment) -> None:
    """Refuse a plot config whose panels or marks name no logged signal."""
    if exp.spec.plot is None:
        raise ParameterError(f"{exp.path}: plot: this config has no [plot] section")
    allowed = panels()
    for panel in exp.spec.plot.panels:
        if panel not in allowed:
            raise ParameterError(
                f"{exp.path}: plot.panels: unknown signal '{panel}'; allowed: {', '.join(allowed)}"
            )
    for i, mark in enumerate(exp.spec.plot.mark):
        if mark.panel not in exp.spec.plot.panels:
            raise ParameterError(f"{exp.path}: plot.mark[{i}].panel: '{mark.panel}' is not a "
                                 f"panel; panels: {', '.join(exp.spec.plot.panels)}")
        if not any(all(r.labels.get(k) == v for k, v in mark.where.items()) for r in exp.runs):
            raise ParameterError(f"{exp.path}: plot.mark[{i}].where: matches no run")


def _series(result, name: str) -> np.ndarray:
    if name == "r-x":
        return result["r"] - result["x"]
    return result[name]


def value_label(name: str, value: Any) -> str:
    """A parameter value as a legend shows it: the paper's name of a case or predictor,
    ``k = 5`` for a number, ``name = value`` otherwise."""
    if name == CASE:
        return CASE_LABELS.get(value, str(value))
    if name == "predictor.name":
        return PREDICTOR_LABELS.get(value, str(value))
    short = {"observer.k": "k", "measurement.delay": "T_d"}.get(name, name.rsplit(".", 1)[-1])
    shown = f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else str(value)
    return f"{short} = {shown}"


def _keep(t: np.ndarray, t_max: float | None) -> np.ndarray:
    """The samples drawn: up to t_max, the horizon's own sample left out (a square wave
    switches exactly there, which would draw a jump the run never responds to)."""
    end = t[-1] if t_max is None else min(t_max, t[-1])
    return t < end if end >= t[-1] else t <= end


def _styles(runs, names: tuple[str, ...]) -> list[dict[str, Any]]:
    """Colour and line style per run: the first legend parameter picks the style, the next
    ones the colour; with a single parameter each value gets its own colour and style."""
    keys = [tuple(_param(r, n) for n in names) for r in runs]
    if len(names) <= 1:
        values = list(dict.fromkeys(keys))
        return [{"color": f"C{values.index(k) % 10}", "ls": STYLES[values.index(k) % 4],
                 "lw": WIDTHS[values.index(k) % 4]} for k in keys]
    firsts = list(dict.fromkeys(k[0] for k in keys))
    rests = list(dict.fromkeys(k[1:] for k in keys))
    return [{"ls": STYLES[firsts.index(k[0]) % 4], "lw": WIDTHS[firsts.index(k[0]) % 4],
             "color": f"C{rests.index(k[1:]) % 10}"} for k in keys]


def _param(run, name: str) -> Any:
    if name in run.labels:
        return run.labels[name]
    section, field = name.split(".", 1)
    return getattr(getattr(run.params, section), field)


def coinciding(lines: list[tuple[str, np.ndarray]], fraction: float = COINCIDE) -> list[list[str]]:
    """Groups of lines (label, values on one grid) whose RMS difference is below
    ``fraction`` of the range they span together."""
    if len(lines) < 2:
        return []
    lo = min(float(np.nanmin(y)) for _, y in lines)
    hi = max(float(np.nanmax(y)) for _, y in lines)
    tol = fraction * (hi - lo if hi > lo else 1.0)
    group = list(range(len(lines)))

    def root(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            a, b = lines[i][1], lines[j][1]
            if len(a) == len(b) and float(np.sqrt(np.nanmean((a - b) ** 2))) < tol:
                group[root(j)] = root(i)
    out: dict[int, list[str]] = {}
    for i, (label, _) in enumerate(lines):
        out.setdefault(root(i), []).append(label)
    return [g for g in out.values() if len(g) > 1]


def figure(exp: Experiment, out: str | Path) -> Path:
    """Simulate the runs of ``exp`` and save its plot at ``out`` (PNG, PDF or SVG)."""
    from matplotlib.figure import Figure

    from fcomp.simulate import simulate

    check_panels(exp)
    check_figure_path(Path(out))
    spec = exp.spec.plot
    fig = Figure(figsize=(7.5, 2.7 * len(spec.panels)), layout="constrained")
    axes = fig.subplots(len(spec.panels), 1, squeeze=False, sharex=True)[:, 0]
    names = spec.legend or tuple(k for k in exp.axes if any(k in r.labels for r in exp.runs))
    styles = _styles(exp.runs, names)
    drawn: dict[str, list[tuple[str, np.ndarray]]] = {p: [] for p in spec.panels}
    first = None
    for run, style in zip(exp.runs, styles):
        result = simulate(run.params)
        first = first or result
        keep = _keep(result.t, spec.t_max)
        label = ", ".join(value_label(n, _param(run, n)) for n in names) or None
        for ax, name in zip(axes, spec.panels):
            y = _series(result, name)[keep]
            ax.plot(result.t[keep], y, label=label, **style)
            drawn[name].append((label or "", y))
        for mark in spec.mark:
            if all(run.labels.get(k) == v for k, v in mark.where.items()):
                _mark(axes[list(spec.panels).index(mark.panel)], result, mark, style["color"])
    if "x" in spec.panels and first is not None:
        keep = _keep(first.t, spec.t_max)
        axes[list(spec.panels).index("x")].plot(first.t[keep], first["r"][keep], color="k",
                                                ls=(0, (4, 3)), lw=0.8, label="reference r(t)")
    for i, (ax, name) in enumerate(zip(axes, spec.panels)):
        ax.set_ylabel(spec.ylabels[i] if i < len(spec.ylabels) else name)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best", ncols=2 if len(drawn[name]) > 4 else 1)
        groups = coinciding(drawn[name])
        if groups:
            text = "; ".join(_and(g) for g in groups)
            note = f"coinciding lines (RMS difference < {COINCIDE:.0%} of the range): {text}"
            ax.set_title(textwrap.fill(note, 120), fontsize=7, loc="left", style="italic")
    axes[-1].set_xlabel("t [s]")
    if spec.title:
        fig.suptitle(spec.title, fontsize=10)
    return _save(fig, out)


def _and(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _mark(ax, result, mark, color: str) -> None:
    """Mark the signal's value at each instant of ``mark.at``: a dot and its value."""
    t = result.t
    y = _series(result, mark.panel)
    for at in mark.at:
        value = float(np.interp(at, t, y))
        sign = "+" if value >= 0 else "-"
        ax.plot([at], [value], "o", color=color, ms=4)
        ax.annotate(f"${mark.name}^{sign}$ = {value:.3f}", (at, value),
                    xytext=(-6, -14 if value >= 0 else 8), textcoords="offset points",
                    ha="right", fontsize=8, color=color)


def _save(fig, out: str | Path) -> Path:
    out = Path(out)
    with store.atomic_file(out) as fh:  # whole or not at all, even on Ctrl-C
        fig.savefig(fh, format=out.suffix.lstrip(".").lower() or "png", dpi=110,
                    metadata=_metadata(out))
    return out


def _metadata(out: Path) -> dict[str, Any] | None:
    """Fixed file metadata, so that redrawing an unchanged figure gives the same bytes."""
    suffix = out.suffix.lower()
    if suffix == ".pdf":
        return {"CreationDate": None, "ModDate": None}
    if suffix == ".svg":
        return {"Date": None}
    return None


#: The panels of ``fcomp run --plot``: (signals, y label with its unit).
RUN_PANELS = ((("r", "x", "x_o"), "position [m]"), (("u",), "control force u [N]"),
              (("e",), "e = a_c - a_hat [m/s²]"), (("e_v",), "e_v = v - v_hat [m/s]"))
RUN_LABELS = {"r": "reference r", "x": "position x", "x_o": "measured x_o = x(t - T_d)",
              "u": "u", "e": "e", "e_v": "e_v"}


def run_figure(result, out: str | Path, title: str) -> Path:
    """The figure of one run: position (with the reference and the measured position),
    control force, friction-estimation error and velocity-prediction error over time."""
    from matplotlib.figure import Figure

    check_figure_path(Path(out), "--plot")
    fig = Figure(figsize=(7.5, 8), layout="constrained")
    axes = fig.subplots(len(RUN_PANELS), 1, sharex=True)
    keep = _keep(result.t, None)
    t = result.t[keep]
    for ax, (signals, ylabel) in zip(axes, RUN_PANELS):
        for j, name in enumerate(s for s in signals if s != "r"):
            style = {"color": f"C{j}", "ls": STYLES[j % 4], "lw": 1.3}
            ax.plot(t, result[name][keep], label=RUN_LABELS[name], **style)
        if "r" in signals:
            ax.plot(t, result["r"][keep], label=RUN_LABELS["r"], color="k", ls="--", lw=0.8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, alpha=0.3)
        if len(signals) > 1:
            ax.legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    status = "" if result.status == "ok" else \
        f" ({result.status} at t = {result.t_fail:.3g} s)" if math.isfinite(result.t_fail) \
        else f" ({result.status})"
    fig.suptitle(f"fcomp run: {title}{status}", fontsize=10)
    return _save(fig, out)
