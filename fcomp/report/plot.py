"""Figures of simulations: the paper's Figures 6-9 (or any plot config), and the figure of
one ``fcomp run`` (zoomed to its transient, with its rise, settling time and band marked),
with matplotlib's object API (no pyplot state, any backend-free canvas).

A plot config is an experiment config with a ``[plot]`` section: every run of its sweep is
simulated and drawn as one line in each panel. Lines are told apart by line style and by
colour and marker together, never by colour alone (the first legend parameter sets the
style, the next colour and marker; with one parameter all three change; colours from
Okabe and Ito's colour-blind-safe PALETTE), legends use the paper's names (``1st order
Pade inverse, k = 5``), lines that coincide to within COINCIDE of a panel's range are
named in a note, and ``[[plot.mark]]`` entries mark values (Figure 8's x_ss). The format
is the file's suffix.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from fcomp.sweep import store
from fcomp.experiment.config import Experiment
from fcomp.errors import ParameterError
from fcomp.report.figstyle import check_style
from fcomp.model.paper import CASE_LABELS, PREDICTOR_LABELS
from fcomp.experiment.layout import CASE

#: Figure formats, by file suffix.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")

#: Two lines coincide when their RMS difference is below this fraction of the range they
#: span: at the figures' size they are then drawn over each other.
COINCIDE = 0.01

STYLES = ("-", "--", ":", "-.")
WIDTHS = (2.2, 1.6, 1.4, 1.2)  # wider first, so that a coinciding line shows underneath

#: Okabe and Ito's colour-blind-safe palette ("Color Universal Design"), without its black
#: (kept for references) and with its yellow last (faint on white).
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442")
#: Markers, a different count from PALETTE's, so that colour and marker repeat at
#: different periods.
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">")
#: Markers along a time series: spaced by this fraction of the axes' diagonal.
MARK_EVERY = 0.07


def check_figure_path(path: Path, option: str = "--out") -> None:
    """Refuse a figure file name whose suffix names no format fcomp writes."""
    if Path(path).suffix.lower() not in FIGURE_SUFFIXES:
        raise ParameterError(f"{option} {path}: unknown figure type '{Path(path).suffix}'; "
                             f"allowed: {', '.join(FIGURE_SUFFIXES)}")


def panels() -> tuple[str, ...]:
    """What a panel may show: a logged signal, or "r-x", the tracking error. (The kernel's
    log layout is imported here, not with the module, which figures of sweeps use without
    loading numba.)"""
    from fcomp.sim.packing import LOG_COLUMNS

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


def _marker(i: int) -> dict[str, Any]:
    return {"marker": MARKERS[i % len(MARKERS)], "markevery": (0.02 * (i % 5), MARK_EVERY),
            "ms": 4.5, "mfc": "none", "mew": 1.1}


def _styles(runs, names: tuple[str, ...]) -> list[dict[str, Any]]:
    """Colour, marker and line style per run, so that no line is told apart by colour
    alone: the first legend parameter picks the line style, the next ones the colour and
    the marker together; with a single parameter each value gets its own colour, marker
    and style. Colours from PALETTE (colour-blind safe)."""
    keys = [tuple(_param(r, n) for n in names) for r in runs]
    if len(names) <= 1:
        values = list(dict.fromkeys(keys))
        return [{"color": PALETTE[values.index(k) % len(PALETTE)],
                 "ls": STYLES[values.index(k) % 4], "lw": WIDTHS[values.index(k) % 4],
                 **_marker(values.index(k))} for k in keys]
    firsts = list(dict.fromkeys(k[0] for k in keys))
    rests = list(dict.fromkeys(k[1:] for k in keys))
    return [{"ls": STYLES[firsts.index(k[0]) % 4], "lw": WIDTHS[firsts.index(k[0]) % 4],
             "color": PALETTE[rests.index(k[1:]) % len(PALETTE)],
             **_marker(rests.index(k[1:]))} for k in keys]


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


def figure(exp: Experiment, out: str | Path, style: str = "screen") -> Path:
    """Simulate the runs of ``exp`` and save its plot at ``out`` (PNG, PDF or SVG) in
    ``style`` (fcomp.report.figstyle)."""
    from matplotlib.figure import Figure

    from fcomp.sim.simulate import simulate

    check_panels(exp)
    check_figure_path(Path(out))
    check_style(style)
    spec = exp.spec.plot
    fig = Figure(figsize=(7.5, 2.7 * len(spec.panels)), layout="constrained")
    axes = fig.subplots(len(spec.panels), 1, squeeze=False, sharex=True)[:, 0]
    names = spec.legend or tuple(k for k in exp.axes if any(k in r.labels for r in exp.runs))
    styles = _styles(exp.runs, names)
    drawn: dict[str, list[tuple[str, np.ndarray]]] = {p: [] for p in spec.panels}
    first = None
    for run, line in zip(exp.runs, styles):
        result = simulate(run.params)
        first = first or result
        keep = _keep(result.t, spec.t_max)
        label = ", ".join(value_label(n, _param(run, n)) for n in names) or None
        for ax, name in zip(axes, spec.panels):
            y = _series(result, name)[keep]
            ax.plot(result.t[keep], y, label=label, **line)
            drawn[name].append((label or "", y))
        for mark in spec.mark:
            if all(run.labels.get(k) == v for k, v in mark.where.items()):
                _mark(axes[list(spec.panels).index(mark.panel)], result, mark, line["color"])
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
    return _save(fig, out, style)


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


def _save(fig, out: str | Path, style: str = "screen") -> Path:
    """Save ``fig`` at ``out`` in ``style`` (fcomp.report.figstyle: screen, or paper for a
    column-width figure at 300 dpi)."""
    from fcomp.report import figstyle

    out = Path(out)
    figstyle.apply(fig, style)
    with store.atomic_file(out) as fh:  # whole or not at all, even on Ctrl-C
        fig.savefig(fh, format=out.suffix.lstrip(".").lower() or "png",
                    dpi=figstyle.dpi(style), metadata=_metadata(out))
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


def transient_end(result, metrics: dict[str, float]) -> float:
    """Where ``fcomp run --plot`` ends its time axis by default: the transient and as much
    again after it (twice the settling time, at least 1 s past it), or the whole horizon
    when the run did not settle or did not end ok."""
    settle = metrics.get("settling_time", math.nan)
    start = float(result.params.reference.start)
    if result.status != "ok" or not math.isfinite(settle):
        return float(result.t[-1])
    return min(float(result.t[-1]), start + max(2.0 * settle, settle + 1.0))


def run_title(title: str, params) -> str:
    """The run's title and, under it, the parameters a reader of the paper looks for first:
    the observer gain k, the delay T_d, the predictor and its filter N, the friction law."""
    from fcomp.model.paper import PREDICTOR_LABELS as names

    pred = params.predictor.name
    parts = [f"k = {params.observer.k:g}", f"T_d = {params.measurement.delay:g} s",
             f"{names.get(pred, pred)}, N = {params.predictor.N:g}",
             f"{params.friction.model} friction"]
    if not params.observer.compensation:
        parts[0] = "no compensation"
    return f"fcomp run: {title}\n" + ", ".join(parts)


def run_figure(result, out: str | Path, title: str, conventions=None,
               t_max: float | None = None, style: str = "screen") -> Path:
    """The figure of one run: position (with the reference and the measured position),
    control force, friction-estimation error and velocity-prediction error over time.

    The time axis ends at ``t_max`` (default: :func:`transient_end`; ``math.inf`` for the
    whole horizon). The panel of the measured signal (``conventions.signal``, x by
    default) marks the rise (from its low to its high level, shaded), the settling time
    and the settling band around the final value, as fcomp.sim.metrics measures them under
    ``conventions`` (default fcomp.model.params.Metrics()); the title names k, T_d, N. Saved in
    ``style`` (fcomp.report.figstyle)."""
    from matplotlib.figure import Figure

    from fcomp.sim.metrics import _first_crossing, result_metrics
    from fcomp.model.params import Metrics

    check_figure_path(Path(out), "--plot")
    check_style(style)
    conv = conventions if conventions is not None else Metrics()
    metrics = result_metrics(result, conv)
    end = transient_end(result, metrics) if t_max is None else t_max
    fig = Figure(figsize=(7.5, 8), layout="constrained")
    axes = fig.subplots(len(RUN_PANELS), 1, sharex=True)
    keep = _keep(result.t, None if not math.isfinite(end) else end)
    t = result.t[keep]
    for ax, (signals, ylabel) in zip(axes, RUN_PANELS):
        for j, name in enumerate(s for s in signals if s != "r"):
            line = {"color": PALETTE[j], "ls": STYLES[j % 4], "lw": 1.3}
            ax.plot(t, result[name][keep], label=RUN_LABELS[name], **line)
        if "r" in signals:
            ax.plot(t, result["r"][keep], label=RUN_LABELS["r"], color="k", ls="--", lw=0.8)
        if conv.signal in signals and result.status == "ok":
            _step_marks(ax, result, metrics, conv, _first_crossing)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, alpha=0.3)
        if len(signals) > 1:
            ax.legend(fontsize=7, loc="lower right")
    axes[-1].set_xlabel("t [s]")
    axes[-1].set_xlim(float(t[0]), min(end, float(result.t[-1])))
    status = "" if result.status == "ok" else \
        f" ({result.status} at t = {result.t_fail:.3g} s)" if math.isfinite(result.t_fail) \
        else f" ({result.status})"
    shown = "" if end >= result.t[-1] else f"; t to {end:.3g} of {result.t[-1]:g} s"
    fig.suptitle(run_title(title, result.params) + status + shown, fontsize=9)
    return _save(fig, out, style)


def _step_marks(ax, result, metrics: dict[str, float], conv, first_crossing) -> None:
    """The rise (shaded from the low to the high level's first crossing), the settling time
    (a vertical line) and the band (a shaded strip around the final value) on ``ax``."""
    start = float(result.params.reference.start)
    t = result.t
    keep = t >= start
    y = result[conv.signal]
    y_ss = metrics["steady_state"]
    y_ref = y_ss if conv.relative_to == "final" else float(result.params.reference.amplitude)
    sign = 1.0 if y_ref >= 0 else -1.0
    band = conv.settle_band * abs(y_ref)
    ax.axhspan(y_ref - band, y_ref + band, facecolor=PALETTE[2], alpha=0.3,
               edgecolor=PALETTE[2], lw=0.6,
               label=f"±{conv.settle_band:.0%} band around {y_ref:.4g}")
    rise = metrics["rise_time"]
    if math.isfinite(rise):
        lo = start + first_crossing(t[keep] - start, sign * y[keep], sign * conv.rise_low * y_ref)
        ax.axvspan(lo, lo + rise, color=PALETTE[4], alpha=0.15, lw=0,
                   label=f"rise {conv.rise_low:.0%}-{conv.rise_high:.0%}: {rise:.3g} s")
    settle = metrics["settling_time"]
    if math.isfinite(settle):
        ax.axvline(start + settle, color=PALETTE[3], ls="-.", lw=1.1,
                   label=f"settled: {settle:.4g} s")
