"""Whole-table evidence for the reproduction's global choices (docs/reproduction.md).

Each candidate changes the [base] of configs/table2.toml and table3.toml for every run alike
(never per cell; the cases' own settings, such as the frictionless case, still apply on
top), reruns both sweeps on 2 workers and counts the cells within the check's
tolerance (fcomp.model.paper.TOLERANCE). Prints a markdown table.

    python scripts/studies/candidates.py [name ...]
"""
from __future__ import annotations

import sys
import tempfile
import tomllib
from pathlib import Path

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.report.reproduce import paper_cells
from fcomp.sweep.runner import sweep

ROOT = Path(__file__).resolve().parents[2]
DROP = object()  # remove the key from [base]: back to the params.py default

CANDIDATES = {
    "committed": {},
    "no projection (as printed)": {"observer.a_max": DROP},
    "projection a_max = 10": {"observer.a_max": 10.0},
    "projection a_max = 2 Fc/M = 1.6": {"observer.a_max": 1.6},
    "bound on the compensation only": {"observer.bound_on": "compensation"},
    "law fed with u, not u/M (gamma = M)": {"observer.gamma": 5.0},
    "settling band 2 %": {"metrics.settle_band": 0.02},
    "settling band 5 %": {"metrics.settle_band": 0.05},
    "metrics on x_o": {"metrics.signal": "x_o"},
    "steady state = mean of the last 1 s": {"metrics.final_window": 1.0},
    "Kp=5, Kv=15, filter on": {"controller.Kp": 5.0, "controller.Kv": 15.0,
                               "reference.filter": True},
    "pade2 = eq. (28) reading": {"cases.pade2": {"predictor.name": "pade2_eq28"}},
    "step at t = 1 s (horizon 41 s)": {"reference.start": 1.0, "solver.horizon": 41.0},
    "stick-slip Coulomb (T2)": {"friction.model": "stick_slip"},
    "plain rk4, h = 1e-4 (T2)": {"solver.method": "rk4", "solver.step": 1e-4},
    "plain rk4, h = 2.5e-5 (T3)": {"solver.method": "rk4", "solver.step": 2.5e-5},
}


def variant(table: str, change: dict):
    raw = tomllib.loads((ROOT / "configs" / f"{table}.toml").read_text())
    for key, value in change.items():
        if key.startswith("cases."):  # a case preset, e.g. another reading of one predictor
            raw["cases"][key.removeprefix("cases.")].update(value)
        elif value is DROP:
            raw["base"].pop(key, None)
        else:
            raw["base"][key] = value
    return config.from_dict(raw, where=f"{table} variant")


def main(names: list[str]) -> None:
    print("| candidate | T2 within (rise/settle/steady) | T3 within (rise/settle/steady) "
          "| pade2 rows within T2 / T3 | non-ok runs T2 / T3 |")
    print("|---|---|---|---|---|")
    for name in names or CANDIDATES:
        change = CANDIDATES[name]
        tables = (["table2"] if "(T2)" in name else ["table3"] if "(T3)" in name
                  else ["table2", "table3"])
        cols, bad, p2 = [], [], []
        with tempfile.TemporaryDirectory() as out:
            for t in tables:
                exp = variant(t, change)
                s = sweep(exp, out, jobs=2)
                df, _ = store.read_table(s.out / "metrics.parquet")
                bad.append(str(int((df["status"] != "ok").sum())))
            cells = paper_cells(Path(out))
            for t in ("table2", "table3"):
                if t not in cells:
                    cols.append("-")
                    continue
                c = cells[t]
                per = [int(c.loc[c["metric"] == m, "within"].sum())
                       for m in ("rise_time", "settling_time", "steady_state")]
                cols.append(f"{sum(per)}/126 ({per[0]}/{per[1]}/{per[2]})")
                p2.append(f"{int(c.loc[c['case'] == 'pade2', 'within'].sum())}/18")
        print(f"| {name} | {cols[0]} | {cols[1]} | {' / '.join(p2)} | {' / '.join(bad)} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
