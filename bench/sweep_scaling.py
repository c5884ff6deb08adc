"""Sweep scaling (issue 7): wall time and driver peak memory from 100 to 1,000 runs.

Each size runs in a fresh subprocess (so VmHWM, the peak resident set, is that sweep's own)
on the first n runs of configs/sweeps/sensitivity.toml, with the loky backend on 2 workers, or with
``--backend dask`` on a local cluster. Prints a markdown table and writes
bench/results/sweep_scaling_<backend>.json (rendered into docs/performance.md by run.py).

    python bench/sweep_scaling.py [--backend loky|dask] [--sizes 100 300 1000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import dataclasses, json, sys, time
from fcomp.experiment import config
from fcomp.sweep.runner import sweep
from fcomp.sim.warm import warm_up
n, backend, out = int(sys.argv[1]), sys.argv[2], sys.argv[3]
exp = config.load(sys.argv[4])
exp = dataclasses.replace(exp, runs=exp.runs[:n])
warm_up()
def hwm():  # kB; not ru_maxrss, which a child inherits from its parent's peak
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM"))
base = hwm()
t0 = time.perf_counter()
s = sweep(exp, out, jobs=2, backend=backend)
wall = time.perf_counter() - t0
peak = hwm()
print(json.dumps({"n": n, "wall": wall, "rss_before_mb": base / 1024, "rss_peak_mb": peak / 1024,
                  "failed": len(s.failed)}))
"""


def measure(n: int, backend: str) -> dict:
    with tempfile.TemporaryDirectory() as out:
        res = subprocess.run([sys.executable, "-c", CHILD, str(n), backend, out,
                              str(ROOT / "configs" / "sweeps" / "sensitivity.toml")],
                             capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(res.stdout.strip().splitlines()[-1])


def markdown(results: list[dict]) -> str:
    """The table of section 7 of docs/performance.md, one row per backend and size."""
    names = {"loky": "loky, 2 workers", "dask": "dask LocalCluster, 2 workers"}
    L = ["| backend | runs | wall [s] | s per run | driver RSS before [MB] "
         "| driver peak RSS [MB] | failed |", "|---|---|---|---|---|---|---|"]
    for d in results:
        for m in d["rows"]:
            L.append(f"| {names.get(d['backend'], d['backend'])} | {m['n']:,} | {m['wall']:.1f} "
                     f"| {m['wall'] / m['n']:.3f} | {m['rss_before_mb']:.0f} "
                     f"| {m['rss_peak_mb']:.0f} | {m['failed']} |")
    return "\n".join(L)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--backend", default="loky")
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000])
    args = ap.parse_args()
    rows = [measure(n, args.backend) for n in args.sizes]
    print(markdown([{"backend": args.backend, "rows": rows}]))

    out = ROOT / "bench" / "results" / f"sweep_scaling_{args.backend}.json"
    out.write_text(json.dumps({"backend": args.backend, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
