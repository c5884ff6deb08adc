"""What a friction model from a module outside the package costs (issue 20, "blocks from
outside the package"; docs/model.md, "A model from outside the package").

fcomp/model/friction/dahl.py is copied into a package in a temporary folder and run both
ways, as the built-in "dahl" and as "<package>.dahl", in fresh processes (as commands and
workers start), alternating built-in / outside, each timing one ``simulate()`` in process
CPU time after a short run that loads the kernel. Per process it records numba's cache
misses of the kernels (the kernels of models from outside compile once, for all of them;
0 after that: loaded) and the cache hits of the outside model's callback (1 from the
second process on). The first outside process
compiles the callback; the script first clears its cache entries, so that the cost of that
compile is measured too.

    python bench/outside_block.py [--reps 5] [--horizon 10]

Writes bench/results/outside_block.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "fcomp_bench_outside"
CASES = {"rk4_lugre_exp": {"solver.method": "rk4_lugre_exp", "solver.step": 1e-5},
         "rk4_events": {"solver.method": "rk4_events", "solver.step": 1e-4}}
CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from fcomp import simulate
from fcomp.sim import events, kernel, packing
model, horizon, cases = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
out = {}
for name, case in cases.items():
    base = {"friction.model": model, "observer.k": 1.0, "measurement.delay": 0.1,
            "predictor.name": "pade1", **case}
    simulate({**base, "solver.horizon": 0.01})  # load the kernel (and the callback)
    c0 = time.process_time()
    simulate({**base, "solver.horizon": horizon})
    steps = round(horizon / case["solver.step"])
    out[name] = (time.process_time() - c0) / steps * 1e9
misses = sum(sum(k.stats.cache_misses.values()) for k in (kernel.simulate_kernel,
                                                             events.simulate_events_kernel))
hits = packing.outside_law(model)._cache_hits if "." in model else None
print(json.dumps({"ns_per_step": out, "kernel_cache_misses": misses, "callback_cache_hits": hits,
                  "process_s": time.perf_counter() - t0}))
"""


def child(folder: Path, model: str, horizon: float) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(ROOT)])}
    res = subprocess.run([sys.executable, "-c", CHILD, model, str(horizon), json.dumps(CASES)],
                         env=env, cwd=folder, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=5, help="processes per side")
    ap.add_argument("--horizon", type=float, default=10.0, help="simulated seconds per case")
    a = ap.parse_args()
    for stale in (ROOT / "fcomp" / "sim" / "__pycache__").glob("packing.outside_law*"):
        stale.unlink()  # the callback's compile is part of what the first process costs
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / PACKAGE).mkdir()
        (folder / PACKAGE / "__init__.py").write_text("")
        shutil.copy(ROOT / "fcomp" / "model" / "friction" / "dahl.py", folder / PACKAGE)
        sides = {"built_in": "dahl", "outside": f"{PACKAGE}.dahl"}
        child(folder, "dahl", 0.01)  # the kernels from the cache (or compiled) before timing
        runs = {side: [] for side in sides}
        for _ in range(a.reps):
            for side, model in sides.items():
                runs[side].append(child(folder, model, a.horizon))
    out = {"reps": a.reps, "horizon_s": a.horizon, "cases": CASES, "processes": runs,
           "ns_per_step_median": {}, "outside_over_built_in": {}}
    for case in CASES:
        med = {side: statistics.median(r["ns_per_step"][case] for r in rs)
               for side, rs in runs.items()}
        out["ns_per_step_median"][case] = {side: round(v, 1) for side, v in med.items()}
        out["outside_over_built_in"][case] = round(med["outside"] / med["built_in"], 3)
    # the kernels of models from outside compile once, in the first such process ever run
    out["kernels_compiled_after_first"] = any(r["kernel_cache_misses"]
                                              for r in runs["outside"][1:])
    out["callbacks_from_cache_after_first"] = all(
        r["callback_cache_hits"] == 1 for r in runs["outside"][1:])
    out["first_outside_process_s"] = round(runs["outside"][0]["process_s"], 2)
    out["later_outside_process_s_median"] = round(
        statistics.median(r["process_s"] for r in runs["outside"][1:]), 2)
    print(json.dumps({k: v for k, v in out.items() if k != "processes"}, indent=2))
    dest = ROOT / "bench" / "results" / "outside_block.json"
    dest.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {dest.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
