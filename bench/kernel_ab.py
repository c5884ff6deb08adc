"""Kernel speed of this checkout against another one (before/after a change), side by side.

    python bench/kernel_ab.py --other PATH [--reps 7] [--horizon 10]
                              [--same-process [--json FILE]]

PATH is another checkout of fcomp (for example ``git worktree add /tmp/before HEAD~3``).
Each repetition runs one fresh process per checkout, alternating A B A B, and each process
times one ``simulate()`` call in process CPU time (numba cache warm; CPU time leaves out
waiting for a core on a shared machine) for a Coulomb and a LuGre run at h = 1e-5 under
plain RK4 and a Coulomb run at h = 1e-4 under rk4_events. Medians per step are printed as a
markdown table, with the median and range of the repetitions' own ratios; the logs
of the two checkouts are compared too (bit-identical or not).

``--same-process`` times both checkouts in one process instead: the other checkout's
package is copied, once, to a temporary folder as the package ``fcomp_other`` (its module
paths renamed in its text; its kernels compile there once, into that copy's numba cache),
and each repetition calls both ``simulate()``, in turns (A B, then B A), in thread CPU
time. A fresh process per run puts the machine's state of that second into each ratio;
two runs a fraction of a second apart share it, and the ratio's spread narrows (on a
quiet machine, 2026-12-25: a range of 0.71-1.46 across processes, 0.98-1.06 in one; both
widen under load). The table then also gives a 95 % interval of the median ratio
(bootstrap over the repetitions) and the ratio of the two fastest runs: a neighbour on the
core's caches or on its other hardware thread only adds time, so the fastest run is the
least disturbed. The interval leaves out what two runs of the same code differ by from
one compile or one placement in memory to the next: two same-process runs of the same
pair gave medians 1.00 and 1.03.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: The runs timed, by name.
CASES = {"coulomb": {"friction.model": "coulomb", "solver.step": 1e-5},
         "lugre": {"friction.model": "lugre", "solver.step": 1e-5},
         "coulomb rk4_events": {"friction.model": "coulomb", "solver.method": "rk4_events",
                                "solver.step": 1e-4}}

#: A child process of the other checkout: this file's _timed on its fcomp, in process CPU
#: time (argv: horizon, CASES as JSON, this file's folder).
CHILD = r"""
import json, sys, time
sys.path.append(sys.argv[3])
import fcomp
from kernel_ab import _timed
out = {}
for fr, case in json.loads(sys.argv[2]).items():
    _timed(fcomp, case, 0.01)  # load the cached kernel
    ns, digest = _timed(fcomp, case, float(sys.argv[1]), time.process_time)
    out[fr] = {"ns_per_step": ns, "log": digest}
print(json.dumps(out))
"""


def child(path: Path, horizon: float) -> dict:
    env = {**os.environ, "PYTHONPATH": str(path)}
    res = subprocess.run([sys.executable, "-c", CHILD, str(horizon), json.dumps(CASES),
                          str(Path(__file__).resolve().parent)], env=env, cwd=path,
                         capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


#: The other checkout's package, as imported beside this one.
OTHER = "fcomp_other"


def _renamed(text: str) -> str:
    """A module's text with the package's module paths (``fcomp.sim``, ``from fcomp
    import``, ``import fcomp``) renamed to :data:`OTHER`; names such as "fcomp" in a
    string (a version lookup, a metadata key) stay."""
    text = re.sub(r"\bfcomp\.(?=[A-Za-z_])", OTHER + ".", text)
    return re.sub(r"(?m)^(\s*)(from|import) fcomp\b", rf"\1\2 {OTHER}", text)


def other_package(path: Path) -> Path:
    """The folder that holds the checkout ``path``'s package copied as :data:`OTHER`, made
    once per text of that package (its numba cache then lives in the copy)."""
    src = path / "fcomp"
    files = sorted(f for f in src.rglob("*") if f.is_file() and "__pycache__" not in f.parts)
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()[:16]
    root = Path(tempfile.gettempdir()) / f"fcomp-kernel-ab-{digest}"
    if not (root / OTHER).is_dir():
        partial = root / "partial"
        shutil.rmtree(partial, ignore_errors=True)
        shutil.copytree(src, partial, ignore=shutil.ignore_patterns("__pycache__"))
        for f in partial.rglob("*.py"):
            f.write_text(_renamed(f.read_text()))
        partial.rename(root / OTHER)
    return root


def _timed(fcomp, case: dict, horizon: float, clock=time.thread_time) -> tuple[float, str]:
    """(CPU ns per step by ``clock``, digest of the log) of one run of ``fcomp.simulate``
    (``fcomp`` the package: this checkout's, the other's copy, or a child's)."""
    p = {**case, "solver.horizon": horizon}
    c0 = clock()
    r = fcomp.simulate(p)
    cpu = clock() - c0
    digest = hashlib.sha256(b"".join(r.data[c].tobytes() for c in r.data)).hexdigest()
    return cpu / round(horizon / case["solver.step"]) * 1e9, digest


def median_interval(ratios: list[float], level: float = 0.95) -> tuple[float, float]:
    """The bootstrap interval (percentiles, 10,000 resamples, a fixed seed) of the median
    of ``ratios``."""
    rng = np.random.default_rng(0)
    draws = rng.choice(np.asarray(ratios), size=(10_000, len(ratios)), replace=True)
    medians = np.median(draws, axis=1)
    tail = (1.0 - level) / 2.0
    return float(np.quantile(medians, tail)), float(np.quantile(medians, 1.0 - tail))


def commit_of(path: Path) -> str:
    """The short commit of the checkout ``path``, with "+ changes" when its fcomp/ differs
    from that commit."""
    git = ["git", "-C", str(path)]
    head = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip() or "unknown"
    dirty = subprocess.run([*git, "status", "--porcelain", "--", "fcomp"], capture_output=True,
                           text=True).stdout.strip()
    return f"{head} + changes" if dirty else head


def markdown(rows: list[dict]) -> list[str]:
    """The lines of the table of a same-process comparison's ``rows``."""
    L = ["| run | this ns/step | other ns/step | this / other, per repetition: median "
         "(95 % interval; range) | this / other, fastest runs | logs bit-identical |",
         "|---|---|---|---|---|---|"]
    for r in rows:
        (lo, hi), (least, most) = r["interval"], r["range"]
        L.append(f"| {r['run']} | {r['this_ns']:.0f} | {r['other_ns']:.0f} | "
                 f"{r['ratio']:.3f} ({lo:.3f}-{hi:.3f}; {least:.3f}-{most:.3f}) | "
                 f"{r['fastest_ratio']:.3f} | {'yes' if r['same_logs'] else 'no'} |")
    return L


def same_process(other: Path, reps: int, horizon: float) -> dict:
    """Both checkouts timed in this process, in turns (the module docstring): the
    comparison as a dict, its table printed row by row."""
    sys.path[:0] = [str(ROOT), str(other_package(other))]
    this, that = importlib.import_module("fcomp"), importlib.import_module(OTHER)
    print(f"this: {Path(this.__file__).parent}, other: {other} (as {OTHER})", file=sys.stderr)
    out = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "this": commit_of(ROOT), "other": commit_of(other), "reps": reps,
           "horizon_s": horizon, "load_start": os.getloadavg()[0], "rows": []}
    for line in markdown([]):
        print(line)
    for name, case in CASES.items():
        for side in (this, that):  # load (or compile) the kernels before timing
            _timed(side, case, 0.01)
        times = {this: [], that: []}
        logs = {}
        for rep in range(reps):
            for side in ((this, that) if rep % 2 == 0 else (that, this)):
                ns, logs[side] = _timed(side, case, horizon)
                times[side].append(ns)
        ratios = [a / b for a, b in zip(times[this], times[that])]
        row = {"run": name, "this_ns": statistics.median(times[this]),
               "other_ns": statistics.median(times[that]),
               "ratio": statistics.median(ratios), "interval": median_interval(ratios),
               "range": (min(ratios), max(ratios)),
               "fastest_ratio": min(times[this]) / min(times[that]),
               "same_logs": logs[this] == logs[that]}
        out["rows"].append(row)
        print(markdown([row])[-1], flush=True)
    out["load_end"] = os.getloadavg()[0]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", required=True, type=Path)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--horizon", type=float, default=10.0)
    ap.add_argument("--same-process", action="store_true",
                    help="time both checkouts in this process, in turns")
    ap.add_argument("--json", type=Path,
                    help="with --same-process: add the comparison to this file (one entry "
                         "per other commit; bench/results/kernel_ab.json is rendered in "
                         "docs/performance.md)")
    a = ap.parse_args()
    if a.same_process:
        result = same_process(a.other.resolve(), a.reps, a.horizon)
        if a.json:
            kept = json.loads(a.json.read_text())["comparisons"] if a.json.exists() else []
            kept = [c for c in kept if c["other"] != result["other"]] + [result]
            a.json.write_text(json.dumps({"comparisons": kept}, indent=1) + "\n")
        return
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
    for fr in CASES:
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
