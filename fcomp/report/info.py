"""``fcomp info FILE``: what a result file is and what made it (its provenance record,
fcomp.sweep.provenance), read from the file alone.

A file is recognised by its content, not its name (results/studies/ holds copies under
other names): a tuning result by the search in its metadata, a sweep's metrics by its
``run_hash`` and ``status`` columns, a table by its ``row`` column (a robustness summary
when the sweep was sampled), a time series by its ``t`` column. Anything else, or a file
without fcomp's metadata, is a ParameterError naming the file.
"""

from __future__ import annotations

import json
import textwrap
import tomllib
from pathlib import Path
from typing import Any

from fcomp.errors import ParameterError
from fcomp.sweep.provenance import KEYS

#: What each kind of file is, as the first line says it.
KINDS = {
    "metrics": "a sweep's metrics, one row per run (fcomp sweep)",
    "table": "a sweep's table in the paper's layout (fcomp sweep)",
    "robustness": "a robustness summary, quantiles over the draws of a sampled sweep "
                  "(fcomp sweep)",
    "tuned": "a tuning result, one row per cell (fcomp tune)",
    "series": "a run's time series (fcomp run --timeseries, fcomp sweep --timeseries)",
}


def kind(df, meta: dict[str, Any]) -> str | None:
    """The key of KINDS that a table and its fcomp metadata are, or None."""
    cols = set(df.columns)
    if "tune" in meta:
        return "tuned"
    if {"run_hash", "status"} <= cols:
        return "metrics"
    if "row" in cols and "layout" in meta:
        return "robustness" if meta.get("sampled") else "table"
    if "t" in cols:
        return "series"
    return None


def read(path: str | Path) -> tuple[Any, dict[str, Any]]:
    """(table, fcomp metadata) of a result file: a Parquet file fcomp wrote, or a .mat
    time series of ``fcomp run --timeseries``."""
    path = Path(path)
    if path.is_dir():
        found = [p.name for p in sorted(path.glob("*.parquet"))]
        hint = f" such as {path / found[0]}" if found else ""
        raise ParameterError(f"{path}: a directory; give one of its result files{hint}")
    if not path.is_file():
        raise ParameterError(f"{path}: no such file")
    if path.parent.name in ("responses", "runs"):
        raise ParameterError(f"{path}: a run's {path.parent.name[:-1]} file of a sweep, not a "
                             f"result file; fcomp info {path.parent.parent / 'metrics.parquet'}")
    if path.suffix.lower() == ".mat":
        return _read_mat(path)
    from fcomp.sweep import store

    df, meta = store.read_table(path)
    return df, meta


def _read_mat(path: Path) -> tuple[Any, dict[str, Any]]:
    import pandas as pd
    from scipy.io import loadmat

    try:
        mat = loadmat(path, simplify_cells=True)
    except (ValueError, OSError, TypeError) as exc:
        raise ParameterError(f"{path}: not a readable MATLAB file ({exc})") from None
    info = mat.get("fcomp")
    try:
        meta = json.loads(info["meta"])
    except (TypeError, KeyError, ValueError):
        raise ParameterError(f"{path}: not an fcomp result (no 'fcomp' struct with its "
                             "metadata)") from None
    columns = {k: v for k, v in mat.items() if not k.startswith("__") and k != "fcomp"}
    return pd.DataFrame({k: list(v) if hasattr(v, "__len__") else [v]
                         for k, v in columns.items()}), meta


def _description(meta: dict[str, Any]) -> str:
    try:
        return str(tomllib.loads(meta.get("config") or "").get("description", ""))
    except tomllib.TOMLDecodeError:
        return ""


def _columns(names: list[str]) -> str:
    """'113: case, status, ...; parameters (60): plant (M, x0), friction (model, Fc)'."""
    from fcomp.model.params import field_names

    fields = set(field_names())
    plain = [n for n in names if n not in fields]
    sections: dict[str, list[str]] = {}
    for n in names:
        if n in fields:
            head, _, tail = n.partition(".")
            sections.setdefault(head, []).append(tail)
    text = f"{len(names)}: " + ", ".join(plain)
    if sections:
        params = "; ".join(f"{s} ({', '.join(ts)})" for s, ts in sections.items())
        text += f"{'; ' if plain else ''}parameters ({sum(map(len, sections.values()))}): " \
                + params
    return text


def _count(df, column: str) -> str:
    counts = df[column].value_counts()
    return ", ".join(f"{n} {v}" for v, n in counts.items())


def describe(path: str | Path, width: int | None = 100) -> str:
    """The text of ``fcomp info``: what the file is, its config, runs and columns, then its
    provenance record, each as ``name  value`` lines wrapped to ``width`` (None: no
    limit)."""
    path = Path(path)
    df, meta = read(path)
    what = kind(df, meta)
    if what is None:
        raise ParameterError(f"{path}: has fcomp's metadata but none of the columns of a "
                             "result file (run_hash, row, t)")
    rows: list[tuple[str, str]] = []
    name = meta.get("name")
    if name:
        table = meta.get("paper_table")
        description = _description(meta)
        rows.append(("config", name + (f" (the paper's Table {table})" if table else "")
                     + (f": {description}" if description else "")))
    if what == "metrics":
        state = "" if meta.get("complete", True) else \
            "; not every run of the config (a sweep with --only, or one still running)"
        rows.append(("runs", f"{len(df)} ({_count(df, 'status')}){state}"))
    elif what == "tuned":
        spec = meta["tune"]
        rows.append(("search", f"{spec.get('param')} in [{spec.get('lo'):g}, "
                               f"{spec.get('hi'):g}]{' (log)' if spec.get('log') else ''}, "
                               f"objective {spec.get('objective')}"))
        runs = f", {int(df['evaluations'].sum())} evaluations" if "evaluations" in df else ""
        rows.append(("cells", f"{len(df)}{runs}"))
    elif what in ("table", "robustness"):
        layout = meta.get("layout") or {}
        runs = f", {int(df['runs'].sum())} runs" if "runs" in df else ""
        rows.append(("rows", f"{len(df)} ({', '.join(layout.get('rows', []))} by "
                             f"{layout.get('columns')}){runs}"))
    else:
        t = df["t"]
        rows.append(("samples", f"{len(df)}, t = {t.iloc[0]:g} to {t.iloc[-1]:g} s"
                     if len(df) else "0"))
        if meta.get("run"):
            rows.append(("run", str(meta["run"])))
    rows.append(("columns", _columns([str(c) for c in df.columns])))
    prov = meta.get("provenance")
    lines = [f"{path}: {KINDS[what]}"]
    if width is not None:
        lines = textwrap.wrap(lines[0], max(width, 40), subsequent_indent="  ",
                              break_on_hyphens=False)
    if isinstance(prov, dict):
        rows += [(k, str(prov[k])) for k in KEYS if k in prov]
        rows += [(k, str(v)) for k, v in prov.items() if k not in KEYS]
        missing = [k for k in KEYS if k not in prov]
        if missing:
            rows.append(("not recorded", ", ".join(missing) + " (an older fcomp wrote it)"))
    else:
        rows.append(("provenance", "none recorded (written before fcomp recorded one)"))
    key_width = max(len(k) for k, _ in rows)
    for key, value in rows:
        head = f"  {key:<{key_width}}  "
        if width is None:
            lines.append(head + value)
        else:
            lines += textwrap.wrap(value, max(width, len(head) + 20), initial_indent=head,
                                   subsequent_indent=" " * len(head),
                                   break_on_hyphens=False) or [head.rstrip()]
    return "\n".join(lines) + "\n"


__all__ = ["describe", "kind", "read", "KINDS"]
