"""``fcomp show RESULTS/NAME``: the stored responses of a sweep's runs overlaid, one panel
per signal, read from the files (nothing is simulated again), as a small Simulink Data
Inspector.

A sweep keeps each ok run's response in ``responses/`` (t, r, x, x_o and e: what its
metrics need, fcomp.sim.metrics.RESPONSE_COLUMNS) and, with ``--timeseries``, every logged
signal in ``timeseries/``; a run is drawn from its time series when there is one, else
from its response. The runs are those of metrics.parquet that ``--only`` selects, at most
MAX_RUNS, each told apart by colour (colour-blind safe), marker and line style, and named
in the legend by what varies between them.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from fcomp.sweep import store
from fcomp.errors import ParameterError, nearest
from fcomp.sim.metrics import RESPONSE_COLUMNS
from fcomp.report.plot import MARKERS, PALETTE, STYLES, _save, check_figure_path
from fcomp.report.sweep_plot import _value_name, only_rows, read_metrics, sweep_axes
from fcomp.experiment.layout import CASE
from fcomp.experiment.selection import shown_value

#: The signals drawn without --signals: both are in every stored response.
DEFAULT_SIGNALS = ("x", "e")
#: More runs than this overlaid are lines no reader tells apart.
MAX_RUNS = 12
#: Markers per line.
MARKS = 12


def signal_meanings() -> dict[str, tuple[str, str]]:
    """The logged signals that a panel may show: name -> (meaning, unit). (The kernel's log
    layout is imported here, not with the module.)"""
    from fcomp.sim.packing import LOG_MEANING

    return {k: v for k, v in LOG_MEANING.items() if k != "t"}


def parse_signals(text: str) -> tuple[str, ...]:
    """``x,u,a_hat`` -> ("x", "u", "a_hat"); an unknown name is a ParameterError that lists
    the allowed ones."""
    names = tuple(s.strip() for s in text.split(",") if s.strip())
    if not names:
        raise ParameterError("--signals: give one or more signal names, comma-separated "
                             f"(e.g. {','.join(DEFAULT_SIGNALS)})")
    allowed = signal_meanings()
    for name in names:
        if name not in allowed:
            raise ParameterError(f"--signals: unknown signal '{name}'{nearest(name, allowed)}; "
                                 f"allowed: {', '.join(allowed)}")
    return tuple(dict.fromkeys(names))


def stored(target: Path, run_hash: str) -> dict[str, np.ndarray] | None:
    """What is stored of a run's log: its time series if kept, else its response, else
    None."""
    return store.read_timeseries(target, run_hash) or store.read_response(target, run_hash)


def _selected(df, only: dict[str, list[Any]], results: Path):
    """The rows of ``df`` that ``only`` selects; a value no run takes is a ParameterError
    that lists the values there are."""
    for key, values in only.items():
        part = only_rows(df, {key: values})
        if part.empty:
            present = list(dict.fromkeys(df[key].dropna())) if key in df else []
            raise ParameterError(
                f"--only {', '.join(f'{key}={shown_value(v)}' for v in values)}: matches no run of "
                f"{results}; values of {key}: {', '.join(map(shown_value, present[:12]))}"
                + (" ..." if len(present) > 12 else ""))
        df = part
    return df


def _marks(t: np.ndarray, end: float, j: int) -> list[int]:
    """Where run ``j`` gets its markers: MARKS instants evenly spread over [0, end], offset
    per run so that markers of coinciding lines do not cover each other (spaced in time,
    not along the line, which a chattering signal makes very long)."""
    at = (np.arange(MARKS) + 0.2 + 0.6 * ((j * 0.37) % 1.0)) * end / MARKS
    return sorted(set(np.searchsorted(t, at).clip(0, len(t) - 1).tolist()))


def _axes(df, meta: dict[str, Any]) -> tuple[list[str], list[str]]:
    """The sweep axes (and case) of the selected runs: (those that vary between them, those
    that take one value)."""
    keys = [k for k in dict.fromkeys([CASE, *sweep_axes(meta)]) if k in df.columns]
    varying = [k for k in keys if df[k].nunique(dropna=False) > 1]
    return varying, [k for k in keys if k not in varying]


def _labels(df, keys: list[str]) -> list[str]:
    """Each selected run's name in the legend: its values of ``keys``."""
    return [", ".join(filter(None, (_value_name(k, row[k]) for k in keys))) or "the run"
            for _, row in df.iterrows()]


def _t_end(df) -> float:
    """The default end of the time axis: the slowest run's transient and as long again
    (as fcomp run --plot), or the horizon when a run did not settle."""
    horizon = float(df["solver.horizon"].max())
    settle = df["settling_time"].astype(float)
    if settle.isna().any() or not np.isfinite(settle).all():
        return horizon
    start = df["reference.start"].astype(float).fillna(0.0)
    return min(horizon, float((start + np.maximum(2.0 * settle, settle + 1.0)).max()))


def show_figure(results: Path, out: Path | None = None, only: dict[str, list[Any]] | None = None,
                signals: tuple[str, ...] = DEFAULT_SIGNALS, t_max: float | None = None,
                style: str = "screen") -> Path:
    """Overlay the stored ``signals`` of the runs of ``results`` (RESULTS/NAME) that
    ``only`` selects; save the figure at ``out`` (default RESULTS/NAME/show-<signals>.png)
    in ``style`` (fcomp.report.figstyle) and return its path. A selection without runs or with
    more than MAX_RUNS, runs without stored responses, or a signal not stored is a
    ParameterError saying which and why."""
    from fcomp.report.figstyle import check_style

    where = read_metrics(Path(results))[2]
    out = Path(out) if out is not None else where / f"show-{'-'.join(signals)}.png"
    check_figure_path(out)
    check_style(style)
    return _save(build_show_figure(results, only, signals, t_max), out, style)


def build_show_figure(results: Path, only: dict[str, list[Any]] | None = None,
                      signals: tuple[str, ...] = DEFAULT_SIGNALS, t_max: float | None = None):
    """The matplotlib Figure of :func:`show_figure`, not saved: a panel per signal (in
    ``signals`` order), a line per drawn run in each."""
    from matplotlib.figure import Figure

    df, meta, where = read_metrics(Path(results))
    df = _selected(df, only or {}, results)
    if len(df) > MAX_RUNS:
        raise ParameterError(f"{results}: the selection holds {len(df)} runs; at most "
                             f"{MAX_RUNS} are overlaid (narrow it with --only KEY=VALUE)")
    logs = [stored(where, h) for h in df["run_hash"]]
    have = [i for i, log in enumerate(logs) if log is not None]
    if not have:
        raise ParameterError(
            f"{results}: no stored response of the {len(df)} selected runs (a sweep with "
            "--no-responses keeps none, a failed run has none); sweep again with --force, "
            "without --no-responses, to keep them")
    kept = set.intersection(*(set(logs[i]) for i in have))
    for name in signals:
        if name not in kept:
            held = ", ".join(c for c in RESPONSE_COLUMNS if c != "t")
            raise ParameterError(
                f"--signals {name}: not stored for the selected runs of {results} (a response "
                f"keeps {held}; fcomp sweep --timeseries keeps every signal)")
    varying, shared = _axes(df, meta)
    common = ", ".join(filter(None, (_value_name(k, df[k].iloc[0]) for k in shared)))
    labels = _labels(df, varying) if len(df) > 1 else [common or "the run"]
    rows = df.reset_index(drop=True)
    end = _t_end(rows.iloc[have]) if t_max is None else t_max
    meanings = signal_meanings()
    fig = Figure(figsize=(7.5, 1.2 + 2.2 * len(signals)), layout="constrained")
    axes = fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0]
    for j, i in enumerate(have):
        log = logs[i]
        keep = log["t"] <= end
        line = {"color": PALETTE[j % len(PALETTE)], "ls": STYLES[(j // len(PALETTE)) % 4],
                "lw": 1.3, "marker": MARKERS[j % len(MARKERS)],
                "markevery": _marks(log["t"][keep], min(end, float(log["t"][-1])), j),
                "ms": 4.5, "mfc": "none", "mew": 1.1}
        for ax, name in zip(axes, signals):
            ax.plot(log["t"][keep], log[name][keep], label=labels[i], **line)
    if "x" in signals:  # the reference once, in black: the same step for every run
        log = logs[have[0]]
        keep = log["t"] <= end
        axes[list(signals).index("x")].plot(log["t"][keep], log["r"][keep], color="k",
                                            ls=(0, (4, 3)), lw=0.8, label="reference r")
    for ax, name in zip(axes, signals):
        meaning, unit = meanings[name]
        ax.set_ylabel(f"{name} [{unit}]", fontsize=8)
        ax.set_title(meaning, fontsize=8, loc="left")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    t_last = max(float(logs[i]["t"][-1]) for i in have)
    axes[-1].set_xlim(0.0, min(end, t_last))
    title = f"{meta.get('name', '')}: stored responses" + (f" of {common}" if common else "")
    missing = len(df) - len(have)
    if missing:
        title += f"; {missing} of {len(df)} runs have none (not drawn)"
    if end < t_last:
        title += f"; t to {end:.3g} of {t_last:g} s"
    fig.suptitle(textwrap.fill(title, 100), fontsize=10)
    handles, names = axes[0].get_legend_handles_labels()
    if "x" in signals and axes[list(signals).index("x")] is not axes[0]:
        h, n = axes[list(signals).index("x")].get_legend_handles_labels()
        handles, names = handles + h[-1:], names + n[-1:]
    if len(names) > 1:
        fig.legend(handles, names, loc="outside lower center", fontsize=7,
                   ncols=min(3, len(names)))
    return fig


__all__ = ["show_figure", "build_show_figure", "parse_signals", "stored", "DEFAULT_SIGNALS",
           "MAX_RUNS"]
