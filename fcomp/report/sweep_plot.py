"""Figures of a sweep's results: a metric against a swept parameter, read from the sweep's
metrics.parquet (nothing is simulated again).

``fcomp plot RESULTS/NAME --metric settling_time --x measurement.delay --hue case`` draws
one line per value of ``--hue`` (and per value of any other sweep axis that varies, so
that no line joins points of different runs), told apart by colour (colour-blind safe),
marker and line style, the legend outside the axes, ``--logy`` for a log scale and the
``--only`` selection in the title; with ``--y`` a heat map of the metric over
x and y, its value written in each cell. A missing metric (a run that did not settle, or
diverged) is a gap in a line or a grey cell. The format is the file's suffix.
"""

from __future__ import annotations

import math
import textwrap
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fcomp.errors import ParameterError, nearest
from fcomp.sim.metrics import METRIC_LABELS
from fcomp.model.paper import CASE_LABELS, PREDICTOR_LABELS
from fcomp.report.plot import MARKERS, PALETTE, STYLES, _save, check_figure_path
from fcomp.model.registry import METRIC_NAMES
from fcomp.experiment.layout import CASE


def sweep_axes(meta: dict[str, Any]) -> list[str]:
    """The sweep axes of the config stored with a result (its [[sweep]] keys, in order)."""
    try:
        raw = tomllib.loads(meta.get("config", ""))
    except tomllib.TOMLDecodeError:
        return []
    blocks = raw.get("sweep", [])
    blocks = [blocks] if isinstance(blocks, dict) else blocks
    return list(dict.fromkeys(a for b in blocks if isinstance(b, dict) for a in b))


def axis_label(name: str) -> str:
    """A parameter with its description and unit: 'measurement.delay (T_d [s])'."""
    from fcomp.model.params import SimParams

    if name == CASE:
        return "case"
    section, _, field = name.partition(".")
    info = SimParams.model_fields.get(section)
    fields = getattr(getattr(info, "annotation", None), "model_fields", {})
    desc = getattr(fields.get(field), "description", None)
    if not desc:
        return name
    return f"{name} ({desc.replace(' (Table 1)', '')})"


def _missing(value: Any) -> bool:
    """None, NaN, or pandas' <NA> (an integer parameter that does not act on a run)."""
    return value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value))


def _value_name(column: str, value: Any) -> str:
    if _missing(value):
        return ""  # the parameter does not act on these runs (fcomp.model.relevance)
    if column == CASE:
        return CASE_LABELS.get(value, str(value))
    if column == "predictor.name":
        return PREDICTOR_LABELS.get(value, str(value))
    if isinstance(value, float):
        value = f"{value:g}"
    short = {"observer.k": "k", "measurement.delay": "T_d"}.get(column, column)
    return f"{short} = {value}"


def _check(df: pd.DataFrame, metric: str, names: dict[str, str | None]) -> None:
    if metric not in METRIC_NAMES:
        raise ParameterError(f"--metric: unknown metric '{metric}'; allowed: "
                             f"{', '.join(METRIC_NAMES)}")
    columns = [c for c in df.columns if c == CASE or "." in c]
    for option, name in names.items():
        if name is not None and name not in df.columns:
            raise ParameterError(f"{option}: unknown column '{name}'{_suggest(name, columns)}; "
                                 f"allowed: case or a parameter (fcomp sweep --dry-run lists "
                                 "the ones that vary)")


def _suggest(name: str, columns: list[str]) -> str:
    """' (did you mean: measurement.delay?)' for 'delay': a field name, or a close name."""
    fields = [c for c in columns if c.rsplit(".", 1)[-1] == name]
    return f" (did you mean: {', '.join(fields)}?)" if fields else nearest(name, columns)


def _positions(values: pd.Series) -> tuple[np.ndarray, list[Any] | None]:
    """x positions: numbers as they are, anything else as categories in order of first
    appearance (returned for the tick labels)."""
    numeric = pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)
    if numeric:
        return values.to_numpy(dtype=float, na_value=np.nan), None
    cats = list(dict.fromkeys(values))
    return np.array([cats.index(v) for v in values], dtype=float), cats


def line_style(i: int) -> dict[str, Any]:
    """The i-th line of a sweep's figure: its colour (PALETTE, colour-blind safe), marker
    and line style, each cycling at its own period (7, 9 and 4 x 7), so that no two of the
    first 252 lines look alike and none is told apart by colour alone."""
    return {"color": PALETTE[i % len(PALETTE)], "marker": MARKERS[i % len(MARKERS)],
            "ls": STYLES[(i // len(PALETTE)) % len(STYLES)]}


def selection_text(only: dict[str, list[Any]] | None) -> str:
    """'Heun's method, k = 5 or 10' for the --only selection, '' without one."""
    parts = []
    for key, values in (only or {}).items():
        shown = " or ".join(_tick(key, v) for v in values)
        parts.append(shown if key == CASE else f"{_short_name(key)} = {shown}")
    return ", ".join(parts)


def _short_name(column: str) -> str:
    return {"observer.k": "k", "measurement.delay": "T_d"}.get(column, column)


def metric_figure(df: pd.DataFrame, meta: dict[str, Any], metric: str, x: str, out: Path,
                  hue: str | None = None, y: str | None = None, logy: bool = False,
                  only: dict[str, list[Any]] | None = None, style: str = "screen") -> Path:
    """Draw ``metric`` of the runs in ``df`` (a metrics.parquet table) against ``x``: lines
    (one per ``hue`` value and per other varying sweep axis; the legend outside the axes),
    or a heat map over x and ``y``; the metric on a log scale with ``logy`` (a log colour
    scale for a heat map); ``only``, the selection the rows were picked by, goes into the
    title. Save it at ``out`` in ``style`` (fcomp.report.figstyle)."""
    from fcomp.report.figstyle import check_style

    check_figure_path(out)
    check_style(style)
    return _save(build_metric_figure(df, meta, metric, x, hue, y, logy, only), out, style)


def build_metric_figure(df: pd.DataFrame, meta: dict[str, Any], metric: str, x: str,
                        hue: str | None = None, y: str | None = None, logy: bool = False,
                        only: dict[str, list[Any]] | None = None):
    """The matplotlib Figure of :func:`metric_figure`, not saved."""
    from matplotlib.figure import Figure

    _check(df, metric, {"--x": x, "--hue": hue, "--y": y})
    if y is not None and hue is not None:
        raise ParameterError("--hue: not with --y (a heat map has one value per cell)")
    if df.empty:
        raise ParameterError("no runs to draw (check --only)")
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    name = meta.get("name", "")
    if y is None:
        _lines(fig, ax, df, meta, metric, x, hue, logy)
        title = f"{name}: {METRIC_LABELS[metric].split(' [')[0]} against {x}"
    else:
        _heat_map(fig, ax, df, meta, metric, x, y, logy)
        title = f"{name}: {METRIC_LABELS[metric].split(' [')[0]} over {x} and {y}"
    chosen = selection_text(only)
    if chosen:
        title += f" ({chosen})"
    fig.suptitle(textwrap.fill(title, 90), fontsize=10)
    return fig


def _lines(fig, ax, df, meta, metric, x, hue, logy=False) -> None:
    keys = [hue] if hue else []
    keys += [a for a in sweep_axes(meta) if a in df.columns and a not in (x, hue)
             and df.groupby(keys + [x], dropna=False)[a].nunique(dropna=False).gt(1).any()]
    pos, cats = _positions(df[x])
    df = df.assign(_x=pos)
    groups = df.groupby(keys, sort=False, dropna=False) if keys else [((), df)]
    missing = 0
    for i, (key, part) in enumerate(groups):
        key = key if isinstance(key, tuple) else (key,)
        part = part.sort_values("_x")
        label = ", ".join(filter(None, (_value_name(k, v) for k, v in zip(keys, key)))) or None
        values = part[metric].astype(float)
        missing += int(values.isna().sum())
        ax.plot(part["_x"], values, ms=5, lw=1.4, label=label, **line_style(i))
    if cats is not None:
        ax.set_xticks(range(len(cats)), [_tick(x, c) for c in cats], rotation=20, ha="right",
                      fontsize=8)
    elif df["_x"].nunique() <= 12:  # a few swept values: a tick at each
        ax.set_xticks(sorted(df["_x"].dropna().unique()))
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(METRIC_LABELS[metric] + (" (log scale)" if logy else ""))
    if logy:
        from matplotlib.ticker import FuncFormatter, LogLocator

        ax.set_yscale("log")
        ax.yaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
        for axis_format in (ax.yaxis.set_major_formatter, ax.yaxis.set_minor_formatter):
            axis_format(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.grid(True, alpha=0.3, which="both" if logy else "major")
    if keys:  # outside the axes, under them: it covers no data
        fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", fontsize=7,
                   ncols=min(3, len(ax.lines)))
    if missing:
        ax.set_title(f"{missing} runs without a value (not settled, or failed) are gaps",
                     fontsize=7, loc="left", style="italic")


def _heat_map(fig, ax, df, meta, metric, x, y, logy=False) -> None:
    dup = df.groupby([y, x], dropna=False).size()
    if (dup > 1).any():
        others = [a for a in sweep_axes(meta) if a in df.columns and a not in (x, y)
                  and df[a].nunique(dropna=False) > 1]
        raise ParameterError(
            f"--y {y}: several runs fall in one cell of {x} x {y}; pick one value of "
            f"{', '.join(others) or 'the other axes'} with --only KEY=VALUE"
        )
    grid = df.pivot(index=y, columns=x, values=metric).astype(float)
    grid = grid.reindex(index=_order(df[y]), columns=_order(df[x]))
    xs, ys = list(grid.columns), list(grid.index)
    data = np.ma.masked_invalid(grid.to_numpy())
    from matplotlib import colormaps

    cmap = colormaps["viridis"].with_extremes(bad="0.85")
    numeric_y = pd.api.types.is_numeric_dtype(df[y]) and not pd.api.types.is_bool_dtype(df[y])
    # numbers grow upwards, as on a plot; names read downwards in config order, as in a table
    norm = None
    if logy:
        from matplotlib.colors import LogNorm

        norm = LogNorm()
        data = np.ma.masked_where(~(data > 0), data)
    im = ax.imshow(data, cmap=cmap, aspect="auto", origin="lower" if numeric_y else "upper",
                   norm=norm)
    bar = fig.colorbar(im, ax=ax, label=METRIC_LABELS[metric] + (" (log scale)" if logy else ""))
    if logy:
        from matplotlib.ticker import FuncFormatter

        bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        bar.ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.set_xticks(range(len(xs)), [_tick(x, v) for v in xs], fontsize=8)
    ax.set_yticks(range(len(ys)), [_tick(y, v) for v in ys], fontsize=8)
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(axis_label(y))
    lo, hi = (float(data.min()), float(data.max())) if data.count() else (0.0, 1.0)
    for i in range(len(ys)):
        for j in range(len(xs)):
            v = grid.iat[i, j]
            dark = math.isfinite(v) and hi > lo and (v - lo) / (hi - lo) < 0.5
            ax.text(j, i, "-" if not math.isfinite(v) else f"{v:#.3g}", ha="center",
                    va="center", fontsize=7, color="w" if dark else "k")


def _order(values: pd.Series) -> list[Any]:
    """Numbers ascending, names in order of first appearance (config order)."""
    seen = list(dict.fromkeys(values))
    numeric = pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)
    return sorted(seen) if numeric else seen


def _tick(column: str, value: Any) -> str:
    return _value_name(column, value).split(" = ")[-1]


def read_metrics(results: Path) -> tuple[pd.DataFrame, dict[str, Any], Path]:
    """The metrics table and metadata of one sweep's results (RESULTS/NAME, or its
    metrics.parquet)."""
    from fcomp.sweep import store

    path = results if results.suffix == ".parquet" else results / "metrics.parquet"
    if not path.is_file():
        raise ParameterError(f"{results}: no metrics.parquet (a sweep's results directory, "
                             "RESULTS/NAME, is needed)")
    df, meta = store.read_table(path)
    return df, meta, path.parent


def only_rows(df: pd.DataFrame, only: dict[str, list[Any]]) -> pd.DataFrame:
    """The rows whose column takes one of the values asked for, for every key."""
    for key, values in only.items():
        if key not in df.columns:
            raise ParameterError(f"--only {key}: unknown column '{key}'"
                                 f"{_suggest(key, [c for c in df.columns if '.' in c])}")
        df = df[df[key].isin(values)]
    return df
