"""Is a kernel compiled for one configuration worth its compile? fcomp's against two builds.

    python bench/specialise.py [--reps 7] [--rounds 2] [--steps 400000]

fcomp compiles one plain-RK4 kernel for every configuration: the model choices are fields
of its parameter tuple, branched on at run time. A kernel specialised for one
configuration has them as constants, so that LLVM folds the branches away (what
bench/c_loop's "C specialised" build does with preprocessor constants). Two ways to build
one, side by side with fcomp's generic kernel:

- *constants*: the package copied into a temporary directory, where every read
  ``p.<field>`` in fcomp/sim of a model choice (friction model, controller form,
  reference, observer g and sign, projection, predictor and its order, delay
  interpolation, method), and of each sensor or drift parameter that is 0 in the
  configuration, is replaced by its value; numba then prunes the branches before it types
  them;
- *literal types*: fcomp's own kernel compiled for a parameter tuple whose model-choice
  members have numba literal types (``types.literal(code)``), so that their values are
  constants of the compiled code: what ``fcomp sweep --specialise`` and
  ``simulate(..., specialise=True)`` run (fcomp.sim.specialise; numba's cache keeps such
  a compile as any other signature).

Both leave the arithmetic alone, so their logs must equal fcomp's bit for bit (checked).
For each configuration of bench/c_loop.py, child processes take turns (fcomp, constants,
literal types, --rounds times); each times its kernel against bench/c_loop's C fast
(fast.c), interleaved in that process (thread CPU time, medians of --reps), so that the
ratio to C fast carries the machine's speed of the moment out. A specialised kernel's
first call in a fresh cache is its cold compile, the cost it adds for each combination
of model choices a user runs (fcomp's own kernel compiles once for all of them).
Writes bench/results/specialise.json.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results" / "specialise.json"

if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fcomp.sim.specialise import MODEL_CHOICES as CHOICES  # noqa: E402  (constants in both)
#: Parameters whose value 0 switches a part of the loop off: constants when they are 0.
OFF_WHEN_ZERO = ("measurement_noise_x", "measurement_noise_v", "measurement_bias_v",
                 "measurement_quant_x", "measurement_quant_v", "friction_fc_ramp",
                 "friction_fc_step")

#: What a child process runs: the kernel of whichever fcomp its PYTHONPATH gives, against
#: C fast, interleaved; prints one JSON line.
CHILD = r"""
import hashlib, json, statistics, sys, time
sys.path.append(sys.argv[1])                # the repository (after the fcomp to time)
sys.path.insert(0, sys.argv[1] + "/bench")
import c_loop
from fcomp.model.params import make_params
from fcomp.sim import kernel
from fcomp.sim.packing import initial_state, pack
name, steps, reps, literal = sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
overrides = c_loop.CONFIGS[name]
p = make_params({**overrides, "solver.horizon": round(steps * overrides["solver.step"], 12)})
kp, y0 = pack(p), initial_state(p)
cp = c_loop.c_params(kp)
fixed = {m: int(getattr(kp, f)) for m, f in c_loop.FAST_DEFINES}
fast = c_loop.CLoop(c_loop.build(fixed, c_loop.flags("-O3", "native"), False, c_loop.FAST))
fast.check(cp)
log = c_loop.empty_log("fcomp", kp)
t0 = time.perf_counter()
if literal == "1":  # the model choices' members as literal types, as --specialise runs
    from fcomp.sim import specialise
    entry = specialise.entry(kernel.simulate_kernel, (kp, y0, log, c_loop.NO_STOP))
else:
    entry = kernel.simulate_kernel
runners = {"fcomp": lambda log: entry(kp, y0, log, c_loop.NO_STOP),
           "c_fast": lambda log: fast(cp, y0, log)}
rows = runners["fcomp"](log)[0]
first = time.perf_counter() - t0              # compile (or cache load) and one run
digest = hashlib.sha256(log[:rows].tobytes()).hexdigest()
ns = {k: [] for k in runners}
for _ in range(reps):
    for k, run in runners.items():
        log = c_loop.empty_log(k, kp)
        t = time.thread_time_ns()
        run(log)
        ns[k].append((time.thread_time_ns() - t) / kp.n_steps)
m = {k: statistics.median(v) for k, v in ns.items()}
print(json.dumps({"first_call_s": first, "log_sha256": digest, "median_ns": m,
                  "over_c_fast": m["fcomp"] / m["c_fast"]}))
"""


def specialised_copy(dest: Path, kp) -> dict[str, object]:
    """fcomp copied to ``dest``, its fcomp/sim reading the model choices of ``kp`` (and its
    zero sensor and drift parameters) as constants; returns what was fixed."""
    shutil.copytree(ROOT / "fcomp", dest / "fcomp",
                    ignore=shutil.ignore_patterns("__pycache__"))
    fixed = {f: getattr(kp, f) for f in CHOICES}
    fixed.update({f: 0.0 for f in OFF_WHEN_ZERO if getattr(kp, f) == 0.0})
    pattern = re.compile(r"\bp\.(" + "|".join(fixed) + r")\b")
    for path in (dest / "fcomp" / "sim").rglob("*.py"):
        text = path.read_text()
        path.write_text(pattern.sub(lambda m: f"({fixed[m.group(1)]!r})", text))
    return {k: (v if isinstance(v, (bool, float)) else int(v)) for k, v in fixed.items()}


def child(pythonpath: Path, name: str, steps: int, reps: int, literal: bool = False,
          cache: Path | None = None) -> dict:
    """One child's measurement (CHILD): fcomp from ``pythonpath``, with ``literal`` its
    kernel specialised by fcomp.sim.specialise, numba's cache in ``cache`` (None: where
    fcomp keeps it)."""
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    res = subprocess.run([sys.executable, "-c", CHILD, str(ROOT), name, str(steps), str(reps),
                          "1" if literal else "0"], env=env, cwd=pythonpath,
                         capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def summary(runs: list[dict]) -> dict:
    """Medians over one side's children; the first child's first call is the cold one."""
    return {"over_c_fast": statistics.median(r["over_c_fast"] for r in runs),
            "ns": statistics.median(r["median_ns"]["fcomp"] for r in runs),
            "first_call_s": [r["first_call_s"] for r in runs],
            "logs": {r["log_sha256"] for r in runs}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--rounds", type=int, default=2, help="child processes per side")
    ap.add_argument("--steps", type=int, default=400_000)
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args()
    sys.path.insert(0, str(ROOT / "bench"))
    import c_loop
    from fcomp.model.params import make_params
    from fcomp.sim.packing import pack

    load_start = os.getloadavg()
    rows = []
    print("| configuration | fcomp / C fast | constants / C fast | literal types / C fast | "
          "constants / fcomp | literal types / fcomp | cold compile: constants, literal "
          "types [s] | logs |", flush=True)
    for name, overrides in c_loop.CONFIGS.items():
        kp = pack(make_params({**overrides, "solver.horizon": 1.0}))
        with tempfile.TemporaryDirectory() as tmp, tempfile.TemporaryDirectory() as cache:
            fixed = specialised_copy(Path(tmp), kp)
            runs = {"fcomp": [], "constants": [], "literal": []}
            for _ in range(a.rounds):
                runs["fcomp"].append(child(ROOT, name, a.steps, a.reps))
                runs["constants"].append(child(Path(tmp), name, a.steps, a.reps))
                runs["literal"].append(child(ROOT, name, a.steps, a.reps, True, Path(cache)))
        s = {side: summary(r) for side, r in runs.items()}
        row = {"configuration": name, "fixed": fixed, "literal_members": list(CHOICES),
               "logs_bit_identical": len(set().union(*(v["logs"] for v in s.values()))) == 1,
               **{side: {k: v for k, v in d.items() if k != "logs"} for side, d in s.items()},
               "runs": runs}
        for side in ("constants", "literal"):
            row[side]["over_fcomp"] = s[side]["ns"] / s["fcomp"]["ns"]
            row[side]["cold_compile_s"] = s[side]["first_call_s"][0]
        rows.append(row)
        print(f"| {name} | {s['fcomp']['over_c_fast']:.2f} | "
              f"{s['constants']['over_c_fast']:.2f} | {s['literal']['over_c_fast']:.2f} | "
              f"{row['constants']['over_fcomp']:.2f} | {row['literal']['over_fcomp']:.2f} | "
              f"{row['constants']['cold_compile_s']:.1f}, "
              f"{row['literal']['cold_compile_s']:.1f} | "
              f"{'bit-identical' if row['logs_bit_identical'] else 'DIFFER'} |", flush=True)
    result = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "load_start": load_start, "load_end": os.getloadavg(), "reps": a.reps,
        "rounds": a.rounds, "steps": a.steps, "configurations": rows,
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
