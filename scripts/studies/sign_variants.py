"""The compensation's sign as a well-posed function (issue 19): whole tables, one setting.

The printed law switches the compensation M a_hat sgn(v_hat) of eqs. (32)-(35) on the sign
of v_hat however small it is. ``observer.sign`` offers a dead band (sgn = 0 while
|v_hat| < eps) and a smooth tanh(v_hat / eps) instead. Each setting below is applied to the
[base] of configs/table2.toml and table3.toml for every run alike (as
scripts/studies/candidates.py does), swept with the conditioning check
(fcomp.experiment.conditioning) on 2 workers, and its metrics.parquet kept under
results/studies/sign/<setting>/<table>/. :func:`render` turns those files into the
markdown table of docs/reproduction.md (a test compares the two).

    python scripts/studies/sign_variants.py          # sweep what is missing, print the table
    python scripts/studies/sign_variants.py --render # print the table from the kept files
"""
from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "results" / "studies" / "sign"
TABLES = ("table2", "table3")

#: setting name -> the overrides of [base]; "sgn" is the printed law (the committed tables).
SETTINGS: dict[str, dict[str, object]] = {
    "sgn": {},
    **{f"deadband-{eps:g}": {"observer.sign": "deadband", "observer.sign_eps": eps}
       for eps in (1e-6, 1e-4, 1e-2)},
    **{f"tanh-{eps:g}": {"observer.sign": "tanh", "observer.sign_eps": eps}
       for eps in (1e-6, 1e-4, 1e-2)},
}


def run(name: str) -> None:
    """Sweep both tables under setting ``name`` with the conditioning check and keep their
    metrics.parquet and table.parquet (the runs themselves in a temporary directory)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from candidates import variant

    from fcomp.sweep.runner import sweep

    with tempfile.TemporaryDirectory() as tmp:
        for table in TABLES:
            s = sweep(variant(table, SETTINGS[name]), Path(tmp), jobs=2,
                      check_conditioning=True)
            keep = OUT / name / table
            keep.mkdir(parents=True, exist_ok=True)
            for f in ("metrics.parquet", "table.parquet"):
                shutil.copyfile(s.out / f, keep / f)
            print(f"{name} {table}: {s.total} runs in {s.wall_time:.0f} s", file=sys.stderr,
                  flush=True)


def counts(root: Path = OUT) -> pd.DataFrame:
    """Per setting and table: runs, conditioned runs, cells with one value, those within
    the paper's tolerance, and cells without one value whose range holds the paper's."""
    from fcomp.sweep import store
    from fcomp.report.reproduce import paper_cells

    rows = []
    for name in SETTINGS:
        if not (root / name).is_dir():
            continue
        cells = paper_cells(root / name)
        for table in TABLES:
            if table not in cells:
                continue
            df, _ = store.read_table(root / name / table / "metrics.parquet")
            c = cells[table]
            single = c[c["conditioned"] == True]  # noqa: E712 (None: a run not ok)
            ranged = c[c["conditioned"] == False]  # noqa: E712
            rows.append({"setting": name, "table": table, "runs": len(df),
                         "conditioned": int((df["conditioned"] == True).sum()),  # noqa: E712
                         "not_ok": int((df["status"] != "ok").sum()),
                         "single": len(single), "within": int(single["within"].sum()),
                         "ranged": len(ranged), "in_range": int(ranged["in_range"].sum()),
                         "cells": len(c)})
    return pd.DataFrame(rows)


def render(root: Path = OUT) -> str:
    """The markdown table of docs/reproduction.md, from the files under ``root``."""
    df = counts(root)
    lines = ["| compensation sign | T2 runs conditioned (not ok) | T2 cells within / with one "
             "value | T2 paper in range of the others | T3 runs conditioned (not ok) "
             "| T3 cells within / with one value | T3 paper in range of the others |",
             "|---|---|---|---|---|---|---|"]
    for name in SETTINGS:
        part = df[df["setting"] == name]
        if len(part) != len(TABLES):
            continue
        cols = []
        for table in TABLES:
            r = part[part["table"] == table].iloc[0]
            bad = f" ({r.not_ok})" if r.not_ok else ""
            cols += [f"{r.conditioned}/{r.runs}{bad}", f"{r.within}/{r.single}",
                     f"{r.in_range}/{r.ranged}"]
        kind, _, eps = name.partition("-")
        label = "sgn (as printed)" if not eps else f"{kind}, eps = {eps} m/s"
        lines.append(f"| {label} | " + " | ".join(cols) + " |")
    return "\n".join(lines)


def main(args: list[str]) -> None:
    if "--render" not in args:
        for name in SETTINGS:
            if not all((OUT / name / t / "metrics.parquet").exists() for t in TABLES):
                run(name)
    print(render())


if __name__ == "__main__":
    main(sys.argv[1:])
