"""Kernel speed of this checkout against another one (before/after a change), side by side.

    python bench/kernel_ab.py --other PATH [--reps 7] [--horizon 10]

PATH is another checkout of fcomp (for example ``git worktree add /tmp/before HEAD~3``).
Each repetition runs one fresh process per checkout, alternating A B A B, and each process
times one ``simulate()`` call in process CPU time (numba cache warm; CPU time leaves out
waiting for a core on a shared machine) for a Coulomb and a LuGre run at h = 1e-5 under
plain RK4 and a Coulomb run at h = 1e-4 under rk4_events. Medians per step are printed as a
markdown table, with the median and range of the repetitions' own ratios; the logs
of the two checkouts are compared too (bit-identical or not).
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
import hashlib, json, sys, time
from fcomp import simulate
out = {}
CASES = {"coulomb": {"friction.model": "coulomb", "solver.step": 1e-5},
         "lugre": {"friction.model": "lugre", "solver.step": 1e-5},
         "coulomb rk4_events": {"friction.model": "coulomb", "solver.method": "rk4_events",
                                "solver.step": 1e-4}}
for fr, case in CASES.items():
    p = {**case, "solver.horizon": float(sys.argv[1])}
    simulate({**p, "solver.horizon": 0.01})  # load the cached kernel
    c0 = time.process_time()
    r = simulate(p)
    cpu = time.process_time() - c0
    steps = round(p["solver.horizon"] / p["solver.step"])
    digest = hashlib.sha256(b"".join(r.data[c].tobytes() for c in r.data)).hexdigest()
    out[fr] = {"ns_per_step": cpu / steps * 1e9, "log": digest}
print(json.dumps(out))
"""


def child(path: Path, horizon: float) -> dict:
    env = {**os.environ, "PYTHONPATH": str(path)}
    res = subprocess.run([sys.executable, "-c", CHILD, str(horizon)], env=env, cwd=path,
                         capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", required=True, type=Path)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--horizon", type=float, default=10.0)
    a = ap.parse_args()
    sides = {"this": ROOT, "other": a.other.resolve()}
    for path in sides.values():  # compile and cache both before timing
        child(path, 0.01)
    runs = {name: [] for name in sides}
    for _ in range(a.reps):
        for name, path in sides.items():
            runs[name].append(child(path, a.horizon))
    print("| friction | this ns/step | other ns/step | this / other | this / other, per "
          "repetition: median (range) | logs bit-identical |")
    print("|---|---|---|---|---|---|")
    for fr in ("coulomb", "lugre", "coulomb rk4_events"):
        med = {n: statistics.median(r[fr]["ns_per_step"] for r in rs) for n, rs in runs.items()}
        # each repetition's two processes ran one after the other: their ratio leaves out
        # the machine's slower drifts, which move both
        pair = [this[fr]["ns_per_step"] / other[fr]["ns_per_step"]
                for this, other in zip(runs["this"], runs["other"])]
        same = runs["this"][0][fr]["log"] == runs["other"][0][fr]["log"]
        print(f"| {fr} | {med['this']:.0f} | {med['other']:.0f} | "
              f"{med['this'] / med['other']:.3f} | {statistics.median(pair):.3f} "
              f"({min(pair):.3f}-{max(pair):.3f}) | {'yes' if same else 'no'} |")


if __name__ == "__main__":
    main()
