"""Does each cell of Tables 2 and 3 have one answer? The whole tables at h and h/2, per method.

    python bench/step_halving.py [--quick] [--out bench/results/step_halving.json]
    python bench/step_halving.py --update table2:rk4_events   # one ladder again, the rest kept

For each table (the runs of configs/table2.toml and table3.toml exactly as committed, with
the solver method and step replaced) and each method on a ladder of steps, every run is
simulated at h and at h/2, and a run *agrees* when its rise time and settling time move by
at most 0.01 s and its steady state by at most 0.001 (a metric missing at both steps
agrees; missing at one only does not). Also, per method and step, the cost: kernel CPU time
per simulated second, the median over the runs.

Then the limit: on the rows that plain RK4 does converge on (no friction, no compensation,
exactly known velocity), rk4 at h = 2e-6 s against rk4_events at the tables' committed
steps.

Writes the JSON and prints markdown (bench/run.py puts it in docs/performance.md).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

OUT = ROOT / "bench" / "results" / "step_halving.json"
TOL = {"rise_time": 0.01, "settling_time": 0.01, "steady_state": 0.001}
#: (method, steps h whose h/2 is also run) per table
LADDERS = {
    "table2": [("rk4", (1e-4, 5e-5, 2.5e-5)), ("rk4_events", (1e-3, 5e-4, 2.5e-4, 1e-4))],
    "table3": [("rk4", (2.5e-5, 1.25e-5)), ("rk4_lugre_exp", (5e-4, 2.5e-4, 1e-4)),
               ("rk4_events", (1e-3, 5e-4, 2.5e-4, 1e-4))],
}
CONTINUOUS = ("no_friction", "no_compensation", "exact")  # rows plain RK4 converges on
REF_STEP = 2e-6


def runs_of(table: str, method: str, h: float, cases=None):
    """(label, params, conventions) of every run of a table (of its ``cases`` only, if
    given) with the method and step h."""
    from fcomp.experiment import config

    exp = config.load(ROOT / "configs" / f"{table}.toml",
                      base={"solver.method": method, "solver.step": h})
    return [(", ".join(f"{k}={v}" for k, v in r.labels.items()), r.params, r.metrics)
            for r in exp.runs if cases is None or r.labels.get("case") in cases]


def measure(job):
    """One simulation: (label, status, metrics of TOL, CPU s per simulated s, events)."""
    from fcomp import simulate
    from fcomp.sim.metrics import result_metrics

    label, params, conventions = job
    c0 = time.process_time()
    r = simulate(params)
    cpu = time.process_time() - c0
    m = result_metrics(r, conventions)
    return (label, r.status, {k: m[k] for k in TOL}, cpu / params.solver.horizon,
            r.n_events)


def agree(a: dict, b: dict) -> bool:
    for k, tol in TOL.items():
        x, y = a[k], b[k]
        if math.isnan(x) and math.isnan(y):
            continue
        if math.isnan(x) or math.isnan(y) or abs(x - y) > tol:
            return False
    return True


def study(workers: int, quick: bool, only: set[tuple[str, str]] | None = None,
          previous: dict | None = None) -> dict:
    """The whole study; with ``only`` ((table, method) pairs) the ladders of those alone,
    the other rows and the limit kept from ``previous``."""
    out = {"tolerances": TOL, "tables": {}}
    with ProcessPoolExecutor(workers) as ex:
        for table, ladder in LADDERS.items():
            rows = []
            for method, steps in ladder:
                if only is not None and (table, method) not in only:
                    rows += [r for r in previous["tables"][table] if r["method"] == method]
                    continue
                steps = steps[:2] if quick else steps
                results = {}
                for h in sorted({s for h in steps for s in (h, h / 2)}, reverse=True):
                    results[h] = list(ex.map(measure, runs_of(table, method, h)))
                for h in steps:
                    a, b = results[h], results[h / 2]
                    moved = [x[0] for x, y in zip(a, b) if x[1] != y[1] or not agree(x[2], y[2])]
                    rows.append({
                        "method": method, "h": h, "runs": len(a),
                        "agree": len(a) - len(moved), "moved": moved,
                        "cpu_ms_per_s": 1e3 * statistics.median(x[3] for x in a),
                        "events_median": (statistics.median(x[4] for x in a)
                                          if a[0][4] is not None else None),
                    })
                    print(f"{table} {method} h={h:g}: {rows[-1]['agree']}/{len(a)} agree",
                          flush=True)
            out["tables"][table] = rows
        if only is not None:
            out["limit"] = previous["limit"]
            return out
        # the limit of the rows rk4 converges on
        limit = []
        for table, h_events in (("table2", 1e-3), ("table3", 5e-4)):
            ref = list(ex.map(measure, runs_of(table, "rk4", REF_STEP, CONTINUOUS)))
            ev = list(ex.map(measure, runs_of(table, "rk4_events", h_events, CONTINUOUS)))
            diffs = {k: max(abs(x[2][k] - y[2][k]) for x, y in zip(ref, ev)
                            if not (math.isnan(x[2][k]) or math.isnan(y[2][k])))
                     for k in TOL}
            limit.append({"table": table, "h_events": h_events, "runs": len(ref),
                          "agree": sum(agree(x[2], y[2]) for x, y in zip(ref, ev)),
                          "max_diff": diffs,
                          "rk4_ref_cpu_s_per_s": statistics.median(x[3] for x in ref)})
            print(f"limit {table}: {limit[-1]['agree']}/{len(ref)}", flush=True)
        out["limit"] = limit
    return out


def markdown(res: dict) -> str:
    L = ["| table | method | h [s] | runs agreeing at h and h/2 | CPU ms per simulated s "
         "(median) | switching instants (median) | runs that moved |", "|---|---|---|---|---|---|---|"]
    for table, rows in res["tables"].items():
        for r in rows:
            ev = "" if r["events_median"] is None else f"{r['events_median']:.0f}"
            moved = "; ".join(r["moved"][:4]) + (" ..." if len(r["moved"]) > 4 else "")
            L.append(f"| {table} | {r['method']} | {r['h']:g} | {r['agree']} / {r['runs']} | "
                     f"{r['cpu_ms_per_s']:.2f} | {ev} | {moved} |")
    L += ["", "The limit, on the rows plain RK4 converges on (no friction, no compensation, "
          f"exactly known velocity): rk4 at h = {REF_STEP:g} s against rk4_events.", "",
          "| table | rk4_events h [s] | runs agreeing | largest difference (rise / settling / "
          "steady) | rk4 at 2e-6: CPU s per simulated s |", "|---|---|---|---|---|"]
    for r in res["limit"]:
        d = r["max_diff"]
        L.append(f"| {r['table']} | {r['h_events']:g} | {r['agree']} / {r['runs']} | "
                 f"{d['rise_time']:.1e} / {d['settling_time']:.1e} / {d['steady_state']:.1e} |"
                 f" {r['rk4_ref_cpu_s_per_s']:.2f} |")
    return "\n".join(L)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="two steps per method only")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--update", action="append", metavar="TABLE:METHOD", default=None,
                    help="rerun only these ladders (e.g. table2:rk4_events) and keep the "
                         "other rows of the existing JSON; repeatable")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    if a.update:
        import datetime

        previous = json.loads(Path(a.out).read_text())
        only = {tuple(u.split(":", 1)) for u in a.update}
        res = study(a.workers, a.quick, only, previous)
        res["elapsed_s"] = previous["elapsed_s"]
        res["updated"] = previous.get("updated", []) + [
            {"date": datetime.date.today().isoformat(), "ladders": sorted(a.update),
             "elapsed_s": round(time.perf_counter() - t0, 1)}]
    else:
        res = study(a.workers, a.quick)
        res["elapsed_s"] = time.perf_counter() - t0
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(markdown(res))


if __name__ == "__main__":
    main()
