"""fcomp's numba kernel against the same loop written by hand in C (bench/c_loop/).

    python bench/c_loop.py [--reps 15] [--steps 400000] [--opt -O3] [--march native]
                           [--state-loops] [--out bench/results/c_loop.json] [--asm]
                           [--dispatch]

For each configuration below, up to five implementations of one plain-RK4 run:

- fcomp: fcomp.sim.kernel.simulate_kernel, called directly on the packed parameters;
- C fast (fast.c): written for speed from the paper's equations, one build per
  configuration (its choices as -D constants): only the states it moves, the delay slots
  found once a step and once for both delays, one finiteness test a step;
- C fast, one exp: the same with the observer's g and g' from one exponential;
- C specialised: loop.c, which follows the kernel function for function, compiled with the
  configuration's model choices as preprocessor constants (-DFIX_FRICTION=... ), so that
  the branches on them fold away;
- C run-time: loop.c compiled once, reading the choices from the parameter struct and
  branching on them as the numba kernel does (loop.c has linear delays only: a
  configuration with Hermite delays runs fcomp and fast.c alone).

All C builds get the numbers from fcomp itself (fcomp.sim.packing.pack and initial_state),
so all start from the same bits; the logs are compared bit for bit (largest difference
reported if not). Timing: thread CPU time (time.thread_time_ns; waiting for a core on a
shared machine is not counted) around each call, repetitions interleaved (in turns: the
order of the implementations reversed every other repetition), medians per step (and the
minima, which vary less on a loaded machine). A ratio fcomp / C is the median over the
repetitions of fcomp's time over that C build's in the same repetition, which the
machine's speed of the moment moves much less than the times themselves, with a bootstrap
95 % interval of that median (bench/kernel_ab.py's median_interval; it leaves out what
differs from one compile or one placement in memory to the next). Prints markdown tables
and writes the numbers as JSON.

--dispatch also times loop.c with one model choice at a time fixed (one -DFIX_... each,
the others branched on at run time), against C run-time in the same repetitions: what
each of the choices fcomp's one kernel branches on costs a C loop of its structure.

The C code is compiled with gcc, without fast-math and with -ffp-contract=off, into
build/c_loop/ (git-ignored), together with fcomp_layout.h: the parameter struct, the
state, log and delay-line indices and the registry codes, generated from fcomp.sim.packing
and fcomp.model.registry so that the C side cannot drift from the kernel's layout. numba's
LLVM fuses no multiply-add; gcc's default -ffp-contract=fast would, and its logs then
differ from the second logged row on (by about 1e-13). --asm writes numba's assembly and
LLVM IR and gcc's assembly of each build there and counts the FMA instructions in each.
"""

from __future__ import annotations

import argparse
import ctypes
import datetime
import hashlib
import json
import math
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from kernel_ab import median_interval  # noqa: E402  (bench/ is on sys.path)
from fcomp.sim import kernel, packing  # noqa: E402
from fcomp.sim.simulate import new_log  # noqa: E402
from fcomp.sim.packing import FIELDS, LOG_COLUMNS, NLOG, initial_state, log_rows, pack  # noqa: E402
from fcomp.model.params import make_params  # noqa: E402
from fcomp.model.registry import (CONTROLLER, DELAY_INTERP, FRICTION,  # noqa: E402
                                  G_FUNCTION, METHOD, PREDICTOR, REFERENCE, SIGN, STATUS,
                                  STATUS_NAMES)

SOURCE = ROOT / "bench" / "c_loop" / "loop.c"
FAST = ROOT / "bench" / "c_loop" / "fast.c"
BUILD = ROOT / "build" / "c_loop"
#: The kernel's stop flag, never set here (fcomp.sim.simulate sets it on Ctrl-C).
NO_STOP = np.zeros(1, dtype=np.int8)
OUT = ROOT / "bench" / "results" / "c_loop.json"

#: The Table 2 setting (configs/table2.toml's base) with the pade1 predictor, k = 5 and
#: T_d = 0.1 s; Table 3 is the same with LuGre friction at the step Table 3 uses.
TABLE = {"friction.model": "coulomb", "controller.Kp": 4.0, "controller.Kv": 20.0,
         "reference.filter": False, "observer.a_max": 0.94, "predictor.name": "pade1",
         "observer.k": 5.0, "measurement.delay": 0.1}
CONFIGS = {
    "Table 2: coulomb, h = 1e-4": {**TABLE, "solver.step": 1e-4},
    "Table 3: lugre, h = 2.5e-5": {**TABLE, "friction.model": "lugre", "solver.step": 2.5e-5},
    "defaults: coulomb, h = 1e-5": {"friction.model": "coulomb", "solver.step": 1e-5},
    "defaults: lugre, h = 1e-5": {"friction.model": "lugre", "solver.step": 1e-5},
    "lugre, h = 1e-5, hermite delays": {"friction.model": "lugre", "solver.step": 1e-5,
                                        "measurement.interp": "hermite"},
}

#: fcomp_c_unsupported's reason codes.
UNSUPPORTED = {1: "solver.method is not rk4", 2: "friction.model is not none/coulomb/lugre",
               3: "predictor heun (or an order above 4)", 4: "observer.g is not lncosh",
               5: "controller.form is not step", 6: "reference.kind is not step",
               7: "measurement.interp is not linear", 8: "measurement noise",
               10: "the specialised build was compiled for other model choices",
               11: "a delay below one step, or a drifting Fc (fast.c)",
               20: "log array too short", 21: "out of memory"}

#: The model choices the specialised build fixes: (-D macro, kernel field).
SPECIALISED = (("FIX_FRICTION", "friction_model"), ("FIX_PREDICTOR", "predictor_name"),
               ("FIX_PREDICTOR_ORDER", "predictor_order"),
               ("FIX_REFERENCE_FILTER", "reference_filter"), ("FIX_PROJECTION", "projection"),
               ("FIX_COMPENSATION", "observer_compensation"))

#: C macro prefixes of the registries the C code names codes of.
REGISTRIES = {"FRICTION": FRICTION, "PREDICTOR": PREDICTOR, "G": G_FUNCTION, "SIGN": SIGN,
              "REFERENCE": REFERENCE, "CONTROLLER": CONTROLLER, "METHOD": METHOD,
              "INTERP": DELAY_INTERP, "STATUS": STATUS}

#: fcomp.sim.packing's names of the state components (the kernel's index constants).
STATE_NAMES = ("X", "V", "ZB", "VMV", "IV", "XM1", "VMP", "IMP", "XM2", "IP", "RF", "ZO",
               "W0", "W1", "W2", "W3", "WH")

CTYPE = {float: ("double", ctypes.c_double), int: ("int64_t", ctypes.c_int64),
         bool: ("int64_t", ctypes.c_int64)}


#: The kernel's scalar fields; the callbacks of a friction model from outside the package
#: (friction_outside_*) are not the C loops' business.
SCALARS = [f for f in FIELDS if f.kind in CTYPE]


class KParams(ctypes.Structure):
    """fcomp.sim.packing.KernelParams as the C struct kparams of fcomp_layout.h."""

    _fields_ = [(f.name, CTYPE[f.kind][1]) for f in SCALARS]


def layout_header() -> str:
    """fcomp_layout.h: everything loop.c takes from fcomp's layout, generated from it."""
    assert sorted(getattr(packing, n) for n in STATE_NAMES) == list(range(packing.NSTATE))
    # loop.c writes ln 2 as a hex literal; it must be the value the kernel uses
    assert float.fromhex("0x1.62e42fefa39efp-1") == math.log(2.0)
    out = ["/* Generated by bench/c_loop.py from fcomp.sim.packing and fcomp.model.registry. */",
           "#ifndef FCOMP_LAYOUT_H", "#define FCOMP_LAYOUT_H", "#include <stdint.h>", "",
           "/* fcomp.sim.packing.FIELDS, in order (booleans as 0/1) */", "typedef struct {"]
    out += [f"    {CTYPE[f.kind][0]} {f.name};" for f in SCALARS]
    out += ["} kparams;", "", "/* state components (fcomp.sim.packing.STATE) */",
            f"#define NSTATE {packing.NSTATE}"]
    out += [f"#define ST_{n} {getattr(packing, n)}" for n in STATE_NAMES]
    out += ["", "/* log columns (fcomp.sim.packing.LOG_COLUMNS) */", f"#define NLOG {NLOG}"]
    out += [f"#define LOG_{c.upper()} {j}" for j, c in enumerate(LOG_COLUMNS)]
    out += ["", "/* delay-line columns (fcomp.sim.packing.DELAYED) */",
            f"#define NDELAYED {packing.NDELAYED}"]
    out += [f"#define {n} {getattr(kernel, n)}" for n in ("B_X", "B_V", "B_VMV", "B_XM2")]
    out += ["", "/* registry codes (fcomp.model.registry) */"]
    for prefix, reg in REGISTRIES.items():
        out += [f"#define {prefix}_{name.upper()} {code}" for name, code in reg.items()]
    out += ["", "#endif", ""]
    return "\n".join(out)


def gcc_version() -> str:
    return subprocess.run(["gcc", "--version"], capture_output=True, text=True,
                          check=True).stdout.splitlines()[0]


def flags(opt: str, march: str) -> list[str]:
    """gcc flags: no fast-math, no fused multiply-add, code for this CPU as numba's."""
    return [opt, f"-march={march}", "-fno-fast-math", "-ffp-contract=off", "-std=c11",
            "-Wall", "-Wextra", "-fPIC"]


LISTINGS: list[Path] = []  # gcc's assembly of the builds of this run (--asm)


#: The C builds, each compared with fcomp's kernel, and their names in the tables.
C_IMPLS = ("c_fast", "c_fast1", "c_spec", "c_runtime")
NAMES = {"c_fast": "C fast", "c_fast1": "C fast, one exp", "c_spec": "C specialised",
         "c_runtime": "C run-time"}

#: fast.c's -D constants: (macro, kernel field).
FAST_DEFINES = (("FRICTION", "friction_model"), ("ORDER", "predictor_order"),
                ("FILTER", "reference_filter"), ("PROJECTION", "projection"),
                ("COMPENSATION", "observer_compensation"))


def build(defines: dict[str, int], base_flags: list[str], asm: bool,
          source: Path = SOURCE) -> Path:
    """Compile loop.c (or ``source``) with the -D defines into a shared library in BUILD
    (reused while the source, the generated header and the flags are unchanged); returns
    its path."""
    BUILD.mkdir(parents=True, exist_ok=True)
    header = layout_header()
    (BUILD / "fcomp_layout.h").write_text(header)
    dflags = [f"-D{k}={v}" for k, v in defines.items()]
    cmd = ["gcc", *base_flags, *dflags, "-I", str(BUILD)]
    key = hashlib.sha256("\0".join([source.read_text(), header, *cmd]).encode()).hexdigest()
    tag = "spec_" + "_".join(str(v) for v in defines.values()) if defines else "runtime"
    lib = BUILD / f"{source.stem}_{tag}_{key[:12]}.so"
    if not lib.exists():
        tmp = lib.with_suffix(f".{os.getpid()}.tmp")
        subprocess.run([*cmd, "-shared", "-o", str(tmp), str(source), "-lm"], check=True)
        tmp.replace(lib)
    if asm:
        listing = BUILD / f"{source.stem}_{tag}.s"
        subprocess.run([*cmd, "-S", "-o", str(listing), str(source)], check=True)
        LISTINGS.append(listing)
    return lib


class CLoop:
    """One build of loop.c, loaded with ctypes."""

    def __init__(self, path: Path):
        self.lib = ctypes.CDLL(str(path))
        self.lib.fcomp_c_simulate.restype = ctypes.c_int64
        self.lib.fcomp_c_simulate.argtypes = [
            ctypes.POINTER(KParams), ctypes.POINTER(ctypes.c_double),
            ctypes.POINTER(ctypes.c_double), ctypes.c_int64, ctypes.POINTER(ctypes.c_int64),
            ctypes.POINTER(ctypes.c_double)]
        self.lib.fcomp_c_unsupported.restype = ctypes.c_int64
        self.lib.fcomp_c_unsupported.argtypes = [ctypes.POINTER(KParams)]

    def check(self, cp: KParams) -> None:
        why = self.unsupported(cp)
        if why:
            raise SystemExit(f"c_loop: not supported by {self.lib._name}: {why}")

    def unsupported(self, cp: KParams) -> str:
        """Why this build cannot run ``cp`` ("" when it can)."""
        why = self.lib.fcomp_c_unsupported(ctypes.byref(cp))
        return UNSUPPORTED[why] if why else ""

    def __call__(self, cp: KParams, y0: np.ndarray, log: np.ndarray):
        """(rows, status, t_fail) as the numba kernel returns them."""
        rows, t_fail = ctypes.c_int64(), ctypes.c_double()
        dptr = ctypes.POINTER(ctypes.c_double)
        status = self.lib.fcomp_c_simulate(ctypes.byref(cp), y0.ctypes.data_as(dptr),
                                           log.ctypes.data_as(dptr), log.shape[0],
                                           ctypes.byref(rows), ctypes.byref(t_fail))
        if status < 0:
            raise RuntimeError(f"c_loop: {UNSUPPORTED.get(-status, status)}")
        return rows.value, status, t_fail.value


def c_params(kp) -> KParams:
    """The packed kernel parameters as the C struct (the same doubles, bit for bit)."""
    values = (getattr(kp, f.name) for f in SCALARS)
    return KParams(*(int(v) if isinstance(v, (bool, int)) else float(v) for v in values))


def compare(a: np.ndarray, b: np.ndarray) -> dict:
    """Bit-identity of two logs (NaN payloads included) and, if they differ, the largest
    absolute difference, where it is and how many values differ."""
    if a.shape != b.shape:
        return {"identical": False, "why": f"shapes {a.shape} and {b.shape}"}
    differ = a.view(np.uint64) != b.view(np.uint64)
    if not differ.any():
        return {"identical": True}
    d = np.where(differ, np.abs(a - b), 0.0)
    d = np.where(np.isnan(d), np.inf, d)
    row, col = np.unravel_index(int(np.argmax(d)), d.shape)
    first = np.argwhere(differ)[0]
    return {"identical": False, "n_differ": int(differ.sum()), "max_abs_diff": float(d.max()),
            "at": {"t": float(a[row, 0]), "column": LOG_COLUMNS[col]},
            "first": {"t": float(a[first[0], 0]), "column": LOG_COLUMNS[first[1]]}}


def same_end(a: tuple, b: tuple) -> bool:
    """(rows, status, t_fail) alike, t_fail = nan included."""
    return a[:2] == b[:2] and (a[2] == b[2] or (math.isnan(a[2]) and math.isnan(b[2])))


def fresh_kernel():
    """A private copy of fcomp's plain-RK4 kernel, compiled on first call with fcomp's
    options (fcomp.sim.jit.njit) but outside numba's cache: the same source through the
    same compiler, whose code numba can inspect and which no other process shares."""
    return numba.njit(cache=False, fastmath=False, error_model="numpy", nogil=True)(
        kernel.simulate_kernel.py_func)


def numba_code(kp, y0) -> tuple[str, str]:
    """numba's assembly and LLVM IR of the kernel. numba cannot inspect code loaded from
    its cache, so this compiles :func:`fresh_kernel` (some seconds of CPU)."""
    fresh = fresh_kernel()
    fresh(kp, y0, new_log(log_rows(kp)), NO_STOP)
    sig = fresh.signatures[0]
    return fresh.inspect_asm(sig), fresh.inspect_llvm(sig)


def empty_log(impl: str, kp) -> np.ndarray:
    """A log to fill: column-major for fcomp's kernel, as fcomp.sim.simulate passes it;
    row-major for the C loops, which write it so."""
    return new_log(log_rows(kp)) if impl == "fcomp" else np.empty((log_rows(kp), NLOG))


def fma_count(asm: str) -> int:
    """Fused multiply-add instructions (vfmadd231sd and the like) in an assembly listing."""
    return len(re.findall(r"\bv?f(n)?m(add|sub)\d{3}[sp]d\b", asm))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--steps", type=int, default=400_000, help="RK4 steps per run")
    ap.add_argument("--opt", default="-O3", help="gcc optimisation level")
    ap.add_argument("--march", default="native", help="gcc -march (numba targets this CPU)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--state-loops", action="store_true",
                    help="build loop.c with plain loops over the state (-DSTATE_LOOPS=1)")
    ap.add_argument("--dispatch", action="store_true",
                    help="also time loop.c with each model choice fixed alone")
    ap.add_argument("--asm", action="store_true",
                    help="write numba's and gcc's assembly to build/c_loop/")
    a = ap.parse_args()
    base_flags = flags(a.opt, a.march) + (["-DSTATE_LOOPS=1"] if a.state_loops else [])
    load_start = os.getloadavg()
    started = time.perf_counter()

    runtime = CLoop(build({}, base_flags, a.asm))
    cases = []
    for name, overrides in CONFIGS.items():
        h = overrides["solver.step"]
        p = make_params({**overrides, "solver.horizon": round(a.steps * h, 12)})
        kp = pack(p)
        y0 = initial_state(p)
        cp = c_params(kp)
        defines = {macro: int(getattr(kp, field)) for macro, field in SPECIALISED}
        spec = CLoop(build(defines, base_flags, a.asm))
        fixed = {m: int(getattr(kp, f)) for m, f in FAST_DEFINES}
        fast = CLoop(build(fixed, base_flags, a.asm, FAST))
        fast.check(cp)
        fast1 = CLoop(build({**fixed, "ONE_EXP": 1}, base_flags, a.asm, FAST))
        runners = {"fcomp": lambda log, kp=kp, y0=y0: kernel.simulate_kernel(kp, y0, log,
                                                                             NO_STOP)}
        for impl, lib in (("c_fast", fast), ("c_fast1", fast1), ("c_spec", spec),
                          ("c_runtime", runtime)):
            if not lib.unsupported(cp):  # loop.c has linear delays only
                runners[impl] = lambda log, f=lib, cp=cp, y0=y0: f(cp, y0, log)
        if a.dispatch and "c_runtime" in runners:
            for macro, value in defines.items():
                one = CLoop(build({macro: value}, base_flags, False))
                runners[f"fix_{macro}"] = lambda log, f=one, cp=cp, y0=y0: f(cp, y0, log)
        cases.append({"name": name, "overrides": overrides, "kp": kp, "y0": y0, "cp": cp,
                      "defines": defines, "runners": runners})

    # one untimed run each: loads numba's cached kernel and the libraries, gives the logs
    for c in cases:
        c["logs"], c["ends"] = {}, {}
        for impl, run in c["runners"].items():
            log = empty_log(impl, c["kp"])
            log.fill(np.nan)
            rows, status, t_fail = run(log)
            c["logs"][impl] = log[:rows]
            c["ends"][impl] = (int(rows), STATUS_NAMES[int(status)], float(t_fail))
        c["check"] = {impl: compare(c["logs"]["fcomp"], c["logs"][impl])
                      for impl in c["runners"] if impl != "fcomp"}
        for impl in c["check"]:
            if not same_end(c["ends"][impl], c["ends"]["fcomp"]):
                c["check"][impl]["identical"] = False
                c["check"][impl]["ends"] = c["ends"][impl]
        status, t_fail = c["ends"]["fcomp"][1:]
        c["steps_done"] = (c["kp"].n_steps if status == "ok"
                           else int(round(t_fail / c["kp"].solver_step)))
    fma = None  # counted only with --asm (it needs a fresh compile of the kernel)
    if a.asm:
        asm, llvm = numba_code(cases[0]["kp"], cases[0]["y0"])
        (BUILD / "numba_kernel.s").write_text(asm)
        (BUILD / "numba_kernel.ll").write_text(llvm)
        fma = {"numba": fma_count(asm)}
        fma.update({s.stem: fma_count(s.read_text()) for s in LISTINGS})

    # timing: A B C, C B A, ..., fresh log arrays allocated outside the timed call
    for c in cases:
        c["cpu_ns"] = {impl: [] for impl in c["runners"]}
    for rep in range(a.reps):
        for c in cases:
            order = list(c["runners"].items())
            for impl, run in (order if rep % 2 == 0 else order[::-1]):
                log = empty_log(impl, c["kp"])
                t0 = time.thread_time_ns()
                run(log)
                c["cpu_ns"][impl].append((time.thread_time_ns() - t0) / c["steps_done"])

    load_end = os.getloadavg()
    table = []
    names = " | ".join(NAMES[i] for i in C_IMPLS)
    print(f"| configuration | fcomp ns/step | {names} | "
          + " | ".join(f"fcomp / {NAMES[i]}" for i in C_IMPLS) + " | logs |")
    print("|---|---|" + "---|" * (2 * len(C_IMPLS)) + "---|")
    for c in cases:
        m = {impl: statistics.median(v) for impl, v in c["cpu_ns"].items()}
        paired = {i: [f / b for f, b in zip(c["cpu_ns"]["fcomp"], c["cpu_ns"][i])]
                  for i in C_IMPLS if i in m}
        over = {i: statistics.median(r) for i, r in paired.items()}
        low = {impl: min(v) for impl, v in c["cpu_ns"].items()}
        mark = "; ".join(f"{NAMES.get(i, i)} " + ("identical" if c["check"][i]["identical"] else
                                           f"max diff {c['check'][i].get('max_abs_diff', 0):.1e}")
                         for i in c["check"])
        ns = " | ".join(f"{m[i]:.0f}" if i in m else "-" for i in C_IMPLS)
        ratio = " | ".join(f"{over[i]:.2f}" if i in m else "-" for i in C_IMPLS)
        print(f"| {c['name']} | {m['fcomp']:.0f} | {ns} | {ratio} | {mark} |")
        table.append({"configuration": c["name"], "overrides": c["overrides"],
                     "n_steps": c["kp"].n_steps, "steps_done": c["steps_done"],
                     "status": c["ends"]["fcomp"][1], "log_rows": c["ends"]["fcomp"][0],
                     "specialised_defines": c["defines"],
                     "median_ns_per_step": m, "min_ns_per_step": low,
                     **{f"fcomp_over_{i}": over[i] for i in over},
                     **{f"fcomp_over_{i}_interval": median_interval(r)
                        for i, r in paired.items()},
                     **({"c_runtime_over_c_fast": statistics.median(
                         b / f for b, f in zip(c["cpu_ns"]["c_runtime"], c["cpu_ns"]["c_fast"]))}
                        if "c_runtime" in m else {}),
                     "ns_per_step": c["cpu_ns"], "logs": c["check"],
                     **({"dispatch": {
                         ("all" if i == "c_spec" else i[4:]): statistics.median(
                             f / b for f, b in zip(c["cpu_ns"][i], c["cpu_ns"]["c_runtime"]))
                         for i in c["cpu_ns"] if i.startswith("fix_") or i == "c_spec"}}
                        if a.dispatch and "c_runtime" in m else {})})
    elapsed = time.perf_counter() - started
    # on a loaded machine the fastest repetition varies less than the median
    print(f"\n| configuration | minimum ns/step: fcomp | {names} |")
    print("|---|---|" + "---|" * len(C_IMPLS))
    for r in table:
        low = r["min_ns_per_step"]
        cells = " | ".join(f"{low[i]:.0f}" if i in low else "-" for i in C_IMPLS)
        print(f"| {r['configuration']} | {low['fcomp']:.0f} | {cells} |")
    print("\n| configuration | fcomp / C fast: median (95 % interval) | C run-time / C fast |")
    print("|---|---|---|")
    for r in table:
        lo, hi = r["fcomp_over_c_fast_interval"]
        rt = r.get("c_runtime_over_c_fast")
        print(f"| {r['configuration']} | {r['fcomp_over_c_fast']:.3f} ({lo:.3f}-{hi:.3f}) | "
              + (f"{rt:.3f} |" if rt else "- |"))
    fixed = [r for r in table if r.get("dispatch")]
    if fixed:
        macros = list(fixed[0]["dispatch"])  # "all": C specialised
        print("\n| configuration | fixed / C run-time: " + " | ".join(macros) + " |")
        print("|---|" + "---|" * len(macros))
        for r in fixed:
            print(f"| {r['configuration']} | "
                  + " | ".join(f"{r['dispatch'][k]:.3f}" for k in macros) + " |")
    print(f"\nthread CPU time per step, medians of {a.reps} interleaved repetitions; gcc "
          f"{' '.join(base_flags)}; FMA instructions: {fma or 'not counted (run with --asm)'}; "
          f"load average {load_start[0]:.2f} at the start, {load_end[0]:.2f} at the end; "
          f"{elapsed:.0f} s")
    result = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": {"cpu": cpu_name(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "numba": numba.__version__,
                    "numpy": np.__version__, "gcc": gcc_version(),
                    "load_start": load_start, "load_end": load_end},
        "gcc_flags": base_flags, "reps": a.reps, "steps": a.steps,
        "fma_instructions": fma, "seconds": elapsed, "configurations": table,
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1) + "\n")


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    main()
