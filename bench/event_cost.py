"""The event-located kernel's cost per grid step against plain RK4 at the same step.

    python bench/event_cost.py [--reps 5] [--runs 14] [--other PATH] [--json FILE]

writes bench/results/event_cost.json by default (docs/performance.md is rendered from it).

For each paper table (configs/table2.toml, configs/table3.toml) the first ``--runs`` runs of
the table are taken as the sweep runs them (solver.method = "rk4_events" at the table's
step), and each is run again with the fixed-step method at the same step: plain "rk4" for
Table 2 (Coulomb), the exponential-bristle "rk4_lugre_exp" for Table 3 (LuGre, whose
sigma0 = 1e5 makes plain RK4 diverge at that step). Runs whose fixed-step twin does not
reach the horizon are left out (their step count differs). Each kernel call is timed in
thread CPU time (numba cache warm), repetitions interleaved, and the table's ratio is
sum(event kernel time) / sum(fixed-step kernel time) per repetition; the median and the
range over the repetitions are printed.

With ``--other PATH`` (another checkout, e.g. ``git worktree add /tmp/before HEAD~3``) the
same is measured there, in alternating fresh processes, and the event kernels' times of
the two checkouts are compared; their logs too (bit-identical or not).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIXED = {"table2": "rk4", "table3": "rk4_lugre_exp"}

CHILD = r"""
import hashlib, json, sys, time
from pathlib import Path
from fcomp.experiment import config
from fcomp.sim.simulate import kernel_call, stop_flag
table, runs, reps, fixed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
out = {"event_s": [], "fixed_s": [], "log": "", "steps": 0, "events": 0}
cases = []
for r in config.load(Path("configs") / f"{table}.toml").runs[:runs]:
    twin = r.params.model_copy(update={"solver": r.params.solver.model_copy(
        update={"method": fixed})})
    cases.append((r.params, twin))
digest = hashlib.sha256()
keep = []
for ev, fx in cases:  # load (or compile) both kernels, drop runs whose twin stops early
    run, args = kernel_call(ev)
    o = run(*args, stop_flag())
    runf, argsf = kernel_call(fx)
    of = runf(*argsf, stop_flag())
    if int(of[0]) == int(o[0]) and int(of[1]) == 0:
        keep.append((ev, fx))
        digest.update(args[2][: int(o[0])].tobytes())
        out["steps"] += args[0].n_steps
        out["events"] += int(o[3])
out["log"] = digest.hexdigest()
out["runs"] = len(keep)
for _ in range(reps):
    tot = {"event_s": 0.0, "fixed_s": 0.0}
    for ev, fx in keep:
        for key, p in (("event_s", ev), ("fixed_s", fx)):
            run, args = kernel_call(p)
            stop = stop_flag()
            c0 = time.thread_time()
            run(*args, stop)
            tot[key] += time.thread_time() - c0
    out["event_s"].append(tot["event_s"])
    out["fixed_s"].append(tot["fixed_s"])
print(json.dumps(out))
"""


def child(path: Path, table: str, runs: int, reps: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(path)}
    res = subprocess.run([sys.executable, "-c", CHILD, table, str(runs), str(reps),
                          FIXED[table]], env=env, cwd=path, capture_output=True, text=True,
                         check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--runs", type=int, default=14)
    ap.add_argument("--other", type=Path)
    ap.add_argument("--json", type=Path, default=ROOT / "bench" / "results" / "event_cost.json")
    a = ap.parse_args()
    sides = {"this": ROOT} | ({"other": a.other.resolve()} if a.other else {})
    result = {}
    print("| table | side | runs | grid steps | events | event ms | fixed-step ms | ratio "
          "(median, range) |")
    print("|---|---|---|---|---|---|---|---|")
    for table in FIXED:
        got = {name: [] for name in sides}
        for _ in range(2 if a.other else 1):  # A B A B: each side in two fresh processes
            for name, path in sides.items():
                got[name].append(child(path, table, a.runs, (a.reps + 1) // 2
                                       if a.other else a.reps))
        result[table] = {}
        for name, outs in got.items():
            ev = [e for o in outs for e in o["event_s"]]
            fx = [f for o in outs for f in o["fixed_s"]]
            ratios = [e / f for e, f in zip(ev, fx)]
            o = outs[0]
            result[table][name] = {"runs": o["runs"], "steps": o["steps"],
                                   "events": o["events"], "event_s": ev, "fixed_s": fx,
                                   "ratio_median": statistics.median(ratios),
                                   "ratio_range": [min(ratios), max(ratios)], "log": o["log"]}
            print(f"| {table} | {name} | {o['runs']} | {o['steps']:,} | {o['events']:,} | "
                  f"{statistics.median(ev) * 1e3:.0f} | {statistics.median(fx) * 1e3:.0f} | "
                  f"{statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f}) |")
        if a.other:
            this, other = result[table]["this"], result[table]["other"]
            print(f"| {table} | this / other | | | | "
                  f"{statistics.median(this['event_s']) / statistics.median(other['event_s']):.3f}"
                  f" | | logs bit-identical: {'yes' if this['log'] == other['log'] else 'no'} |")
    out = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "reps": a.reps,
           "runs": a.runs, "load": os.getloadavg(), "tables": result}
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
