"""Can a compiled kernel take a friction law from a module outside fcomp, and keep it in
numba's cache? (issue 20, "blocks from outside the package")

The one way numba lets a compiled loop call a law it was not compiled with is to pass
the law as an argument: a first-class function. This script writes a toy loop and two laws
to a temporary folder. Each law's loop is then run in several fresh processes. It counts
the entries numba's cache holds for the loop afterwards, and times each process's first
call.

If the loop were served from the cache, each law would add one entry, and every process
after the first would load it. Measured here: every process adds an entry, so every process
compiles the loop again. fcomp's kernels take tens of seconds to compile cold
(docs/performance.md, section 4), so an outside law would cost that much in every command and in
every worker.

    python bench/outside_block.py [--runs 3]

Writes bench/results/outside_block.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAWS = '''
import numba, numpy as np

@numba.njit(cache=True)
def coulomb(v, z):
    return 4.0 * np.sign(v), 0.0

@numba.njit(cache=True)
def dahl(v, z):
    return 1e5 * z, v - 1e5 * abs(v) * z / 4.0
'''
LOOP = '''
import numba

@numba.njit(cache=True)
def loop(law, n):
    s = 0.0; v = 1.0; z = 0.0
    for i in range(n):
        F, dz = law(v, z); v -= 1e-7 * F; z += 1e-7 * dz; s += v
    return s
'''
CHILD = '''
import json, sys, time
sys.path.insert(0, sys.argv[1])
import laws, loop
start = time.perf_counter()
loop.loop(getattr(laws, sys.argv[2]), 10)
print(json.dumps({"first_call_s": time.perf_counter() - start}))
'''


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="processes per law")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "laws.py").write_text(LAWS)
        (folder / "loop.py").write_text(LOOP)
        out = {"runs_per_law": args.runs, "laws": {}}
        for law in ("coulomb", "dahl"):
            times = []
            for _ in range(args.runs):
                res = subprocess.run([sys.executable, "-c", CHILD, str(folder), law],
                                     capture_output=True, text=True, check=True)
                times.append(round(json.loads(res.stdout)["first_call_s"], 3))
            out["laws"][law] = {"first_call_s": times}
        entries = sorted((folder / "__pycache__").glob("loop.loop-*.nbc"))
        out["loop_cache_entries"] = len(entries)
        out["entries_if_cached"] = 2
        out["served_from_cache"] = len(entries) == 2
    print(json.dumps(out, indent=2))
    dest = ROOT / "bench" / "results" / "outside_block.json"
    dest.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {dest.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
