"""Are the committed table steps converged? Reruns Tables 2 and 3 with half the step and
prints, per metric, the largest difference to the committed results/ over the cells that
end the same way (settled or not) in both, and the cells that do not.

    python scripts/studies/step_check.py
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.sweep.runner import sweep

ROOT = Path(__file__).resolve().parents[2]
METRICS = ["rise_time", "settling_time", "steady_state"]
KEY = ["case", "observer.k", "measurement.delay"]


def main() -> None:
    for table in ("table2", "table3"):
        path = ROOT / "configs" / f"{table}.toml"
        step = config.load(path).runs[0].params.solver.step  # one step for the whole table
        exp = config.load(path, base={"solver.step": step / 2})
        with tempfile.TemporaryDirectory() as out:
            s = sweep(exp, out, jobs=2)
            half, _ = store.read_table(s.out / "metrics.parquet")
        ref, _ = store.read_table(ROOT / "results" / table / "metrics.parquet")
        m = ref.merge(half, on=KEY, suffixes=("", "_half"))
        print(f"{table}: h = {step:g} against h = {step / 2:g}, {len(m)} runs")
        for metric in METRICS:
            a, b = m[metric].to_numpy(float), m[metric + "_half"].to_numpy(float)
            same = np.isnan(a) == np.isnan(b)
            both = ~np.isnan(a) & ~np.isnan(b)
            d = np.abs(a - b)[both]
            if not d.size:
                print(f"  {metric}: no cell has a value at both steps")
                continue
            worst = m.loc[both].iloc[int(np.argmax(d))] if d.size else None
            where = (f" at {worst['case']} k={worst['observer.k']:g} "
                     f"T_d={worst['measurement.delay']:g}") if worst is not None else ""
            print(f"  {metric}: max |diff| {d.max():.4f}{where}; "
                  f"{int((np.abs(a - b)[both] > (0.01 if metric != 'steady_state' else 0.001)).sum())}"
                  f" cells beyond 0.01 s / 0.001; {int((~same).sum())} end differently")


if __name__ == "__main__":
    main()
