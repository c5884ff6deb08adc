"""Step-size convergence of the two solver methods on Table-3-like LuGre runs (issue: kernel).

    python bench/convergence.py [--ref-step 2e-6] [--workers 2] [--quick]
    python bench/convergence.py --config configs/table3.toml [--out FILE]

With ``--config``, the configurations are the runs of that experiment exactly as the sweep
makes them (for Table 3: with the projection of a_hat and the 1 % settling band of the
reproduction). The summary also counts, per step, how many configurations match.

For each configuration (LuGre friction, Kp = 4, Kv = 20, no reference filter, observer gain
k in {1, 3}, predictor exact / pade1 / heun, T_d in {0.1, 0.3}, N as Table 3 assigns it,
40 s) a reference run is made with plain RK4 at ``--ref-step``. Then each method ("rk4",
"rk4_lugre_exp") is run on a ladder of steps, and a step *matches* when the run ends like
the reference (ok / diverged) and its rise time and settling time are within 0.01 s and its
steady state within 0.001 of the reference's. The largest step of a method is the largest
ladder step at which that run and the runs at all smaller steps match (so a lucky match
above a failing step does not count). Configurations whose reference diverges (the loop
itself is unstable there) are listed but not used.

Writes bench/results/convergence.json and prints a markdown summary (bench/run.py puts it
in docs/performance.md).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

OUT = ROOT / "bench" / "results" / "convergence.json"
METHODS = ("rk4", "rk4_lugre_exp")
LADDER = (2e-3, 1e-3, 5e-4, 2.5e-4, 2e-4, 1e-4, 5e-5, 2.5e-5, 2e-5, 1e-5, 5e-6)
TOL = {"rise_time": 0.01, "settling_time": 0.01, "steady_state": 0.001}


def table3_N(pred: str, k: int, delay: float) -> float:
    """Derivative-filter coefficient N of a Table 3 cell (the paper's footnote markers)."""
    if pred == "exact" or delay < 0.2:
        return 100.0
    return 10.0 if k == 1 else 0.3


def configs() -> list[dict]:
    out = []
    for k, pred, d in itertools.product((1, 3), ("exact", "pade1", "heun"), (0.1, 0.3)):
        out.append({
            "friction.model": "lugre", "controller.Kp": 4.0, "controller.Kv": 20.0,
            "reference.filter": False, "observer.k": float(k), "predictor.name": pred,
            "predictor.N": table3_N(pred, k, d), "measurement.delay": d,
            "solver.horizon": 40.0,
        })
    return out


def from_config(path: str) -> list[dict]:
    """Every run of an experiment config as a flat parameter dict, labelled by its axes."""
    from fcomp.experiment import config
    from fcomp.model.params import flatten

    out = []
    for run in config.load(path).runs:
        flat = {**flatten(run.params), **flatten(run.metrics)}
        flat["_label"] = ", ".join(f"{v}" for v in run.labels.values())
        out.append(flat)
    return out


def label(c: dict) -> str:
    if "_label" in c:
        return c["_label"]
    return (f"k={c['observer.k']:g} {c['predictor.name']} Td={c['measurement.delay']:g} "
            f"N={c['predictor.N']:g}")


def run_one(args):
    """One run: (status, metrics, wall time, x sampled every 1 ms)."""
    cfg, method, h = args
    from fcomp import simulate
    from fcomp.sim.metrics import result_metrics
    from fcomp.model.params import make_metrics, split_metrics

    sim, met = split_metrics({k: v for k, v in cfg.items() if k != "_label"})
    r = simulate({**sim, "solver.method": method, "solver.step": h,
                  "solver.log_interval": max(1e-3, h)})
    m = result_metrics(r, make_metrics(met))
    keep = {name: m[name] for name in TOL}
    x = r["x"]  # logged every 1 ms, or every step when h > 1 ms: then put on the 1 ms grid
    if h > 1e-3 and r.status == "ok":
        x = np.interp(np.arange(len(x) * int(round(h / 1e-3)) - 1) * 1e-3, r.t, x)
    return r.status, keep, r.wall_time, float(r.t_fail), x


def matches(ref, run) -> bool:
    if run[0] != ref[0]:
        return False
    if ref[0] != "ok":
        return True
    for name, tol in TOL.items():
        a, b = ref[1][name], run[1][name]
        if math.isnan(a) and math.isnan(b):
            continue
        if not abs(a - b) <= tol:
            return False
    return True


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref-step", type=float, default=2e-6)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="only the first two configurations")
    ap.add_argument("--config", help="the runs of this experiment config instead")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    cfgs = from_config(args.config) if args.config else configs()
    cfgs = cfgs[:2] if args.quick else cfgs
    jobs = [(c, "rk4", args.ref_step) for c in cfgs]
    jobs += [(c, m, h) for c in cfgs for m in METHODS for h in LADDER]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as ex:
        res = list(ex.map(run_one, jobs, chunksize=1))
    elapsed = time.perf_counter() - t0
    n = len(cfgs)
    refs, ladder = res[:n], res[n:]
    rows = []
    for ci, c in enumerate(cfgs):
        ref = refs[ci]
        row = {"config": label(c), "overrides": c, "ref_status": ref[0],
               "ref_metrics": ref[1], "ref_wall": ref[2], "methods": {}}
        for mi, m in enumerate(METHODS):
            base = (ci * len(METHODS) + mi) * len(LADDER)
            runs = ladder[base:base + len(LADDER)]
            ok = [matches(ref, r) for r in runs]
            largest = None
            for j in range(len(LADDER) - 1, -1, -1):  # from the smallest step upwards
                if not ok[j]:
                    break
                largest = LADDER[j]
            xerr, xerr2 = [], []
            for r in runs:
                if r[0] == "ok" and ref[0] == "ok":
                    d = np.abs(r[4] - ref[4])
                    xerr.append(float(np.max(d)))
                    xerr2.append(float(np.max(d[:2001])))
                else:
                    xerr.append(None)
                    xerr2.append(None)
            row["methods"][m] = {
                "steps": list(LADDER), "match": ok, "largest_step": largest,
                "status": [r[0] for r in runs], "metrics": [r[1] for r in runs],
                "wall": [r[2] for r in runs], "x_err": xerr, "x_err_2s": xerr2,
            }
        rows.append(row)
    summary = {"ref_step": args.ref_step, "tolerances": TOL, "elapsed_s": elapsed,
               "config": args.config, "rows": rows}
    used = [r for r in rows if usable(r)]
    for m in METHODS:
        steps = [r["methods"][m]["largest_step"] for r in used]
        summary[f"{m}_largest_all"] = None if (not steps or None in steps) else min(steps)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(summary, indent=1))
    print(markdown(summary))
    return summary


def usable(row) -> bool:
    """A configuration counts when its reference run stays bounded and settles."""
    return row["ref_status"] == "ok" and not math.isnan(row["ref_metrics"]["settling_time"])


def _fmt(h):
    return "none" if h is None else f"{h:g}"


def markdown(s: dict) -> str:
    lines = [
        f"Reference: plain RK4 at h = {s['ref_step']:g} s. A step matches when rise and "
        f"settling time are within {TOL['rise_time']} s and the steady state within "
        f"{TOL['steady_state']} of the reference (and it, and every smaller step, ends the "
        "same way).",
        "",
        "| configuration | reference (rise / settle / final) | largest rk4 step | "
        "largest rk4_lugre_exp step | step ratio | max abs x err, t <= 2 s, rk4 / exp "
        "at their largest steps |",
        "|---|---|---|---|---|---|",
    ]
    for r in s["rows"]:
        if r["ref_status"] != "ok":
            lines.append(f"| {r['config']} | diverges (unstable loop; not used) | | | | |")
            continue
        if not usable(r):
            m = r["ref_metrics"]
            lines.append(f"| {r['config']} | does not settle (final {m['steady_state']:.3g}; "
                         "not used) | | | | |")
            continue
        m = r["ref_metrics"]
        a = r["methods"]["rk4"]["largest_step"]
        b = r["methods"]["rk4_lugre_exp"]["largest_step"]
        ratio = f"{b / a:.0f}x" if a and b else "-"
        ea, eb = r["methods"]["rk4"], r["methods"]["rk4_lugre_exp"]
        err_a = ea["x_err_2s"][ea["steps"].index(a)] if a else None
        err_b = eb["x_err_2s"][eb["steps"].index(b)] if b else None
        err = "-" if err_a is None or err_b is None else f"{err_a:.1e} / {err_b:.1e}"
        lines.append(
            f"| {r['config']} | {m['rise_time']:.3f} / {m['settling_time']:.3f} / "
            f"{m['steady_state']:.4f} | {_fmt(a)} | {_fmt(b)} | {ratio} | "
            f"{err} |"
        )
    used = [r for r in s["rows"] if usable(r)]
    lines += ["", f"Configurations that settle: {len(used)} of {len(s['rows'])}. Of them, "
              "matching the reference at each step (a match here is at that step alone):", "",
              "| step [s] | " + " | ".join(_fmt(h) for h in LADDER) + " |",
              "|---|" + "---|" * len(LADDER)]
    for m in METHODS:
        counts = [sum(r["methods"][m]["match"][j] for r in used) for j in range(len(LADDER))]
        lines.append(f"| {m} | " + " | ".join(str(c) for c in counts) + " |")
    a, b = s["rk4_largest_all"], s["rk4_lugre_exp_largest_all"]
    if a and b:
        lines += ["", f"Largest step good for every configuration that settles: rk4 {a:g} s, "
                  f"rk4_lugre_exp {b:g} s ({b / a:.0f}x fewer steps)."]
    else:
        lines += ["", "No step of "
                  + " and ".join(m for m, v in (("rk4", a), ("rk4_lugre_exp", b)) if not v)
                  + " is good for every configuration that settles (counts above)."]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
