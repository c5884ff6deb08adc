"""What each model choice fcomp's kernel branches on at run time costs it per step.

    python bench/kernel_dispatch.py [--reps 15] [--steps 400000] [--config NAME ...]
                                    [--out bench/results/kernel_dispatch.json]

The counterpart, for numba's kernel, of ``bench/c_loop.py --dispatch`` (which does this for
the C loop of fcomp's structure): for each configuration, fcomp.sim.kernel.simulate_kernel
is compiled once for each member of fcomp.sim.specialise.MODEL_CHOICES with that member
alone a numba literal type (a constant LLVM folds the branches on away, as ``--specialise``
does for all of them at once), once with all of them, and once generic; each is a fresh
compile of the kernel's source outside numba's cache (some 20-30 s each). Each repetition
runs every build on the same parameters, in turns (the order reversed every other
repetition), in thread CPU time; a ratio is the median of the repetitions' own ratios of a
build's time over the generic kernel's, with a bootstrap 95 % interval. Every build's log is
compared with the generic kernel's bit for bit. Prints a markdown table and writes JSON.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numba

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from c_loop import CONFIGS, NO_STOP, compare, fresh_kernel  # noqa: E402  (bench/ on sys.path)
from kernel_ab import median_interval  # noqa: E402
from fcomp.model.params import make_params  # noqa: E402
from fcomp.sim.packing import initial_state, log_rows, pack  # noqa: E402
from fcomp.sim.simulate import new_log  # noqa: E402
from fcomp.sim.specialise import MODEL_CHOICES, signature  # noqa: E402

OUT = ROOT / "bench" / "results" / "kernel_dispatch.json"


def fresh_build(args: tuple, fixed: tuple[str, ...]):
    """(entry point, compile seconds) of the kernel compiled for ``fixed`` literal members
    (fcomp.sim.specialise.signature), outside numba's cache (c_loop.fresh_kernel)."""
    fn = fresh_kernel()
    t0 = time.perf_counter()
    run = fn.compile(signature(args, fixed))
    return run, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--steps", type=int, default=400_000)
    ap.add_argument("--config", action="append", choices=list(CONFIGS),
                    help="a configuration of bench/c_loop.py (default: its Table 3 one)")
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args()
    names = a.config or ["Table 3: lugre, h = 2.5e-5"]
    load_start = os.getloadavg()
    rows = []
    for name in names:
        overrides = CONFIGS[name]
        h = overrides["solver.step"]
        p = make_params({**overrides, "solver.horizon": round(a.steps * h, 12)})
        kp, y0 = pack(p), initial_state(p)
        args = (kp, y0, new_log(log_rows(kp)), NO_STOP)
        builds, compile_s = {}, {}
        for label, fixed in (("generic", ()), *((c, (c,)) for c in MODEL_CHOICES),
                             ("all", MODEL_CHOICES)):
            builds[label], compile_s[label] = fresh_build(args, fixed)
            print(f"{name}: compiled {label} in {compile_s[label]:.1f} s", file=sys.stderr,
                  flush=True)
        logs = {}
        for label, run in builds.items():
            log = new_log(log_rows(kp))
            n = run(kp, y0, log, NO_STOP)[0]
            logs[label] = log[:n]
        ns = {label: [] for label in builds}
        order = list(builds.items())
        for rep in range(a.reps):
            for label, run in (order if rep % 2 == 0 else order[::-1]):
                log = new_log(log_rows(kp))
                t0 = time.thread_time_ns()
                run(kp, y0, log, NO_STOP)
                ns[label].append((time.thread_time_ns() - t0) / kp.n_steps)
        ratios = {label: [b / g for b, g in zip(ns[label], ns["generic"])] for label in ns}
        rows.append({
            "configuration": name, "overrides": overrides, "n_steps": kp.n_steps,
            "values": {c: int(getattr(kp, c)) for c in MODEL_CHOICES},
            "median_ns_per_step": {k: statistics.median(v) for k, v in ns.items()},
            "over_generic": {k: statistics.median(r) for k, r in ratios.items()},
            "interval": {k: median_interval(r) for k, r in ratios.items()},
            "compile_s": compile_s,
            "logs_bit_identical": {k: compare(logs["generic"], v)["identical"]
                                   for k, v in logs.items()},
            "ns_per_step": ns})
    print("| configuration | choice fixed | value | ns/step | over generic (95 % interval) "
          "| compile [s] | log |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        for label, m in r["median_ns_per_step"].items():
            lo, hi = r["interval"][label]
            value = r["values"].get(label, "")
            same = "bit-identical" if r["logs_bit_identical"][label] else "differs"
            print(f"| {r['configuration']} | {label} | {value} | {m:.0f} | "
                  f"{r['over_generic'][label]:.3f} ({lo:.3f}-{hi:.3f}) | "
                  f"{r['compile_s'][label]:.1f} | {same} |")
    result = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "reps": a.reps, "steps": a.steps, "numba": numba.__version__,
        "load_start": load_start, "load_end": os.getloadavg(), "configurations": rows}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
