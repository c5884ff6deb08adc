"""The files of tuning results (fcomp.studies.tune writes them): a Parquet table whose metadata
holds the search, by default a results directory's tuned.parquet, under any name when
copied (results/studies/tune/). How to tell one, read one and find them under a directory.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from fcomp.sweep import store
from fcomp.errors import ParameterError

#: The objective that asks for the stability margin (fcomp.studies.tune), and the file of a result.
STABLE = "stable"
TUNED_FILE = "tuned.parquet"


def is_tuning(path: str | Path) -> bool:
    """Whether ``path`` is a file fcomp tune wrote (a Parquet table with tuning metadata),
    whatever its name."""
    path = Path(path)
    if not path.is_file() or path.suffix != ".parquet":
        return False
    try:
        return "tune" in store.read_table(path)[1]
    except ParameterError:
        return False


def read_tuned(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A tuning result (any file fcomp tune wrote, or the directory holding a
    tuned.parquet) and its metadata."""
    path = Path(path)
    if path.is_dir():
        path = path / TUNED_FILE
    if not path.is_file():
        raise ParameterError(f"{path}: no tuning result (run fcomp tune first)")
    df, meta = store.read_table(path)
    if "tune" not in meta:
        raise ParameterError(f"{path}: not a tuning result (no tuning metadata)")
    return df, meta


#: Files of a results directory that are never tuning results (fcomp.sweep.runner writes them).
_SWEEP_FILES = ("metrics.parquet", "table.parquet")


def find_tuned(root: str | Path) -> list[Path]:
    """Every tuning result at ``root``: the file itself, or in the directory each
    ``*.parquet`` fcomp tune wrote (the tuned.parquet of ``fcomp tune``, or a copy under
    another name, as results/studies/tune/ holds) and each ``*/tuned.parquet``."""
    root = Path(root)
    if root.is_file():
        return [root] if is_tuning(root) else []
    here = [p for p in sorted(root.glob("*.parquet"))
            if p.name not in _SWEEP_FILES and is_tuning(p)]
    return here + [p for p in sorted(root.glob(f"*/{TUNED_FILE}")) if p not in here]


__all__ = ["STABLE", "TUNED_FILE", "is_tuning", "read_tuned", "find_tuned"]
