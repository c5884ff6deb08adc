"""Small sweeps: one process against loky workers (issues 13 and 15), and what ``auto`` picks.

    python bench/sweep_backend.py [--sizes 2 4 8 16 32] [--repeat 3]

Each sweep runs in a fresh interpreter, as ``fcomp sweep`` does (the kernel already in
numba's cache), over n Coulomb runs of Table 1's defaults (40 s at h = 1e-4, 400,000 RK4
steps each): with ``sequential`` (in the driver), ``loky`` on 2 workers, and ``auto``.
The sweep's wall time is timed inside the child, from the call of fcomp.sweep.runner.sweep to
its return (interpreter start and imports are the same for all three); in one process it
includes loading the kernel from numba's cache (L, timed apart by a warm-up in the
sequential children), on workers the workers' start and their loading it. The
repetitions of all sizes and backends are interleaved, medians quoted.

It also derives what fcomp.sweep.backends.WORKER_START_S stands for. With W the sequential
sweep's time less L: the workers' start S = loky - W/2 at the smallest size; their
parallel efficiency e = W / (2 (loky - S)) at the largest; loky is then the faster for
W > W* = (S - L) / (1 - 1 / (2 e)). auto compares the runs' expected cost C
(fcomp.sweep.backends.expected_cost, in idle-core seconds) with the threshold as C/2 > T on 2
workers, so the T that matches this machine is C*/2, C* the expected cost of W* (at the
largest size's ratio C/W). Writes bench/results/sweep_backend.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, tempfile, time
from fcomp.experiment import config
from fcomp.sweep.runner import sweep
from fcomp.sim.warm import warm_up
n, backend = int(sys.argv[1]), sys.argv[2]
exp = config.from_dict({"name": "small", "base": {"friction.model": "coulomb"},
                        "sweep": [{"observer.k": [1 + 0.1 * i for i in range(n)]}],
                        "table": {"rows": ["observer.k"]}})
load = 0.0
if backend == "sequential":  # the kernel's load, which the sweep would otherwise include
    t0 = time.perf_counter()
    warm_up()
    load = time.perf_counter() - t0
from fcomp.sweep.backends import expected_cost
with tempfile.TemporaryDirectory() as out:
    t0 = time.perf_counter()
    s = sweep(exp, out, jobs=2, backend=backend)
    wall = time.perf_counter() - t0 + load
print(json.dumps({"n": n, "backend": backend, "wall": wall, "load": load, "used": s.backend,
                  "workers": s.workers, "expected": sum(expected_cost(r) for r in exp.runs)}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2, 4, 8, 16, 32])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    backends = ("sequential", "loky", "auto")
    walls: dict[tuple[int, str], list[float]] = {}
    loads: list[float] = []
    expected: dict[int, float] = {}
    used: dict[int, str] = {}
    for _ in range(args.repeat):
        for n in args.sizes:
            for b in backends:
                out = subprocess.run([sys.executable, "-c", CHILD, str(n), b], check=True,
                                     capture_output=True, text=True, cwd=ROOT)
                rec = json.loads(out.stdout.splitlines()[-1])
                walls.setdefault((n, b), []).append(rec["wall"])
                expected[n] = rec["expected"]
                if b == "sequential" and n == args.sizes[0]:
                    loads.append(rec["load"])
                if b == "auto":
                    used[n] = f"{rec['used']} ({rec['workers']})"
    med = {k: statistics.median(v) for k, v in walls.items()}
    print(f"wall seconds of the sweep, median of {args.repeat}; Coulomb runs of 400k steps\n")
    print("| runs | sequential | loky, 2 workers | auto | auto chose |")
    print("|---|---|---|---|---|")
    for n in args.sizes:
        print(f"| {n} | {med[(n, 'sequential')]:.2f} | {med[(n, 'loky')]:.2f} | "
              f"{med[(n, 'auto')]:.2f} | {used[n]} |")
    from fcomp.sweep.backends import WORKER_START_S

    n0, n1 = args.sizes[0], args.sizes[-1]
    load = statistics.median(loads)
    work = {n: med[(n, "sequential")] - load for n in (n0, n1)}
    start = med[(n0, "loky")] - work[n0] / 2
    eff = work[n1] / (2 * (med[(n1, "loky")] - start))
    w_star = (start - load) / (1 - 1 / (2 * eff)) if eff > 0.5 else float("inf")
    threshold = w_star * expected[n1] / work[n1] / 2
    print(f"\nkernel load in one process L = {load:.2f} s; workers' start S = {start:.2f} s "
          f"(at {n0} runs); their efficiency e = {eff:.2f} (at {n1}); workers faster from "
          f"W* = {w_star:.1f} s of runs; T matching this machine {threshold:.2f} s "
          f"(fcomp.sweep.backends.WORKER_START_S = {WORKER_START_S})")
    out = ROOT / "bench" / "results" / "sweep_backend.json"
    out.write_text(json.dumps({"repeat": args.repeat, "median_wall_s": {
        f"{n}:{b}": v for (n, b), v in med.items()}, "auto_chose": used,
        "loky_start_s": start, "load_s": load, "expected_s": expected, "efficiency": eff,
        "crossover_work_s": w_star, "threshold_s": threshold, "worker_start_s": WORKER_START_S}, indent=1) + "\n")


if __name__ == "__main__":
    main()
