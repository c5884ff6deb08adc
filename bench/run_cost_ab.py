"""A run's cost outside the kernel, this checkout against another one, side by side.

    python bench/run_cost_ab.py --other PATH [--reps 5] [--runs 20]

PATH is another checkout of fcomp (for example ``git worktree add /tmp/before 9f0fa93``,
the code before issue 15's work on short runs; warm its kernels first with
``PYTHONPATH=/tmp/before python -m fcomp.sim.warm``). Each repetition runs one fresh process
per checkout, alternating A B A B; each process takes Table 2's runs one after the other,
as a sweep in one process does, and times per run (ms, medians over the runs):

- kernel: the kernel's own time (simulate()'s wall_time);
- simulate_rest: simulate() minus the kernel's own time (parameters, packing, the log's
  columns);
- metrics_row: the metrics (fcomp.sim.metrics.result_metrics) and the row (make_row);
- response: the response file (store.write_response);
- row: the row file (store.write_run), each in a fresh path, as in a sweep.

The issue's "fixed cost per run (metrics, row, file)" is metrics_row + row. Medians of the
repetitions' medians are printed and written to bench/results/run_cost_ab.json (or the
file that ``--json`` names).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, statistics, sys, tempfile, time
from pathlib import Path
from fcomp.experiment import config
from fcomp.sweep import store
from fcomp.sim.metrics import RESPONSE_COLUMNS, result_metrics
from fcomp.sim.simulate import simulate
try:
    from fcomp.sweep.task import make_row
except ImportError:  # before fcomp/sweep/task.py
    from fcomp.sweep.runner import _row as make_row
runs = config.load(Path(sys.argv[1])).runs[: int(sys.argv[2]) + 1]
parts = {k: [] for k in ("kernel", "simulate_rest", "metrics_row", "response", "row")}
with tempfile.TemporaryDirectory() as out:
    out = Path(out)
    for i, r in enumerate(runs):
        t0 = time.perf_counter()
        res = simulate(r.params)
        t1 = time.perf_counter()
        row = make_row(r, result_metrics(res, r.metrics), res.status, "", res.t_fail, 0.0)
        t2 = time.perf_counter()
        store.write_response(out, r.run_hash, {k: res.data[k] for k in RESPONSE_COLUMNS})
        t3 = time.perf_counter()
        store.write_run(out, row)
        t4 = time.perf_counter()
        if i:  # the first run loads the kernel and builds the row's schema
            for k, v in zip(parts, (res.wall_time, t1 - t0 - res.wall_time, t2 - t1,
                                    t3 - t2, t4 - t3)):
                parts[k].append(1e3 * v)
print(json.dumps({k: statistics.median(v) for k, v in parts.items()}))
"""


def child(path: Path, runs: int) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(path)}
    out = subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "configs" / "table2.toml"),
                          str(runs)], capture_output=True, text=True, env=env, check=True,
                         cwd=path)
    return json.loads(out.stdout.strip().splitlines()[-1])


KEYS = ["simulate_rest", "metrics_row", "response", "row", "fixed", "all"]


def markdown(d: dict) -> str:
    """The table of bench/results/run_cost_ab.json, for docs/performance.md."""
    med = d["median_ms"]
    L = ["| ms per Table 2 run | rest of simulate() | metrics and row | response file | "
         "row file | metrics, row, row file | all |", "|---" * 7 + "|"]
    for name in ("other", "this"):
        L.append(f"| {d[name]} | " + " | ".join(f"{med[name][k]:.2f}" for k in KEYS) + " |")
    L.append("| ratio | " + " | ".join(f"{med['this'][k] / med['other'][k]:.2f}x"
                                      for k in KEYS) + " |")
    return "\n".join(L)


def _commit(path: Path) -> str:
    """The checkout's commit (not its path, which names one machine)."""
    out = subprocess.run(["git", "-C", str(path), "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True)
    return out.stdout.strip() or "unknown"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--other", required=True, type=Path)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--json", default="run_cost_ab.json",
                    help="file name in bench/results/ (docs/performance.md renders "
                         "run_cost_ab.json, the comparison with 9f0fa93)")
    a = ap.parse_args()
    sides = {"this": ROOT, "other": a.other.resolve()}
    got: dict[str, list[dict[str, float]]] = {k: [] for k in sides}
    for _ in range(a.reps):
        for name, path in sides.items():
            got[name].append(child(path, a.runs))
    med = {name: {k: statistics.median(r[k] for r in rs) for k in rs[0]}
           for name, rs in got.items()}
    for m in med.values():
        m["fixed"] = m["metrics_row"] + m["row"]
        m["all"] = m["simulate_rest"] + m["metrics_row"] + m["response"] + m["row"]
    keys = KEYS
    print("| ms per Table 2 run | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for name in ("other", "this"):
        print(f"| {name} | " + " | ".join(f"{med[name][k]:.2f}" for k in keys) + " |")
    print("| this / other | " + " | ".join(f"{med['this'][k] / med['other'][k]:.2f}"
                                           for k in keys) + " |")
    (ROOT / "bench" / "results" / a.json).write_text(json.dumps(
        {"other": _commit(a.other), "this": _commit(ROOT), "reps": a.reps, "runs": a.runs, "median_ms": med,
         "each": got}, indent=1))


if __name__ == "__main__":
    main()
