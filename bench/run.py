"""fcomp's benchmarks (`make bench`): writes docs/performance.md.

    python bench/run.py [--reps 5] [--quick] [--no-pycontrol] [--out docs/performance.md]

Measured side by side in one process, repetitions interleaved (A B A B ...), medians
quoted, so that a machine shared with other work slows both sides of a ratio alike:

1. fcomp's kernel: ns per RK4 step and ms per simulated second, Coulomb and LuGre, and
   whether it still reproduces the committed golden logs (tests/golden/kernel_logs.npz)
   bit for bit. bench/kernel_ab.py compares two checkouts (before/after a change).
2. The same loop in plain Python and with NumPy vectors (bench/pure_python.py), run on a
   short horizon and scaled per step; checked to give fcomp's x(t).
3. python-control: the loop as control.nlsys with Pade delays (bench/pycontrol.py),
   input_output_response (solve_ivp), its time and its error on x(t) against a fine fcomp
   reference, next to fcomp's own error and time.
4. Compile time (cold cache in a fresh directory, then cached) and peak memory of one
   40 s LuGre run, each in a subprocess.
5. The step-size convergence studies, from bench/results/convergence.json and
   convergence_table3.json (python bench/convergence.py [--config configs/table3.toml
   --out bench/results/convergence_table3.json]; not re-run here, they take minutes).
6. Sweeps on 1 and 2 workers and `fcomp report`, from bench/results/sweep_speed.json
   (python bench/sweep_speed.py, run first by `make bench`).
7. Sweep scaling from 100 to 1,000 runs, from bench/results/sweep_scaling_*.json
   (python bench/sweep_scaling.py [--backend dask], run first by `make bench`).

CPU time (time.thread_time) is quoted next to wall time: it does not count the time the
process waited for a core.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
for p in (str(ROOT), str(BENCH)):
    if p not in sys.path:
        sys.path.insert(0, p)

from fcomp.model.params import make_params  # noqa: E402

from fcomp.sim import kernel as K  # noqa: E402
from fcomp import simulate  # noqa: E402
from fcomp.sim.packing import initial_state, log_rows, pack  # noqa: E402
from fcomp.sim.simulate import new_log  # noqa: E402


def med(xs):
    return statistics.median(xs)


def kernel_call(kernel, overrides):
    """A closure running ``kernel`` on the packed parameters of ``overrides``:
    returns (wall s, cpu s, log)."""
    p = make_params(overrides)
    kp, y0 = pack(p), initial_state(p)

    def run():
        log = new_log(log_rows(kp))  # as fcomp.sim.simulate passes it
        c0, w0 = time.thread_time(), time.perf_counter()
        kernel(kp, y0, log, np.zeros(1, dtype=np.int8))  # never stopped
        return time.perf_counter() - w0, time.thread_time() - c0, log

    return run, kp.n_steps


def golden_identical() -> bool:
    """Every committed golden log reproduced bit for bit (as tests/test_golden.py checks)."""
    gold = np.load(ROOT / "tests" / "golden" / "kernel_logs.npz")
    columns = json.loads(str(gold["columns"]))
    for name, over in json.loads(str(gold["configs"])).items():
        r = simulate(over)
        log = np.column_stack([r.data[c] for c in columns])
        if log.shape != gold[name].shape or not np.array_equal(log, gold[name], equal_nan=True):
            return False
    return True


def interleaved(fns, reps):
    """Run each fn of ``fns`` (name -> fn returning (wall, cpu, ...)) reps times, A B A B."""
    out = {name: {"wall": [], "cpu": []} for name in fns}
    for name, fn in fns.items():  # warm-up (compilation, caches)
        fn()
    for _ in range(reps):
        for name, fn in fns.items():
            w, c, *_ = fn()
            out[name]["wall"].append(w)
            out[name]["cpu"].append(c)
    return out


# --- 1. the kernel --------------------------------------------------------------------

def bench_kernel(reps, horizon):
    rows = []
    for fr in ("coulomb", "lugre"):
        ov = {"friction.model": fr, "solver.step": 1e-5, "solver.horizon": horizon}
        new, n = kernel_call(K.simulate_kernel, ov)
        res = interleaved({"fcomp": new}, reps)
        row = {"friction": fr, "steps": n}
        row["fcomp"] = {k: med(v) / n * 1e9 for k, v in res["fcomp"].items()}  # ns per step
        rows.append(row)
    # the exponential bristle method, per step, and per simulated second at the steps the
    # convergence study found sufficient
    ov = {"friction.model": "lugre", "solver.method": "rk4_lugre_exp", "solver.step": 1e-5,
          "solver.horizon": horizon}
    expf, n = kernel_call(K.simulate_kernel, ov)
    res = interleaved({"exp": expf}, reps)
    exp_ns = {k: med(v) / n * 1e9 for k, v in res["exp"].items()}
    return rows, exp_ns, golden_identical()


# --- 2. pure Python / NumPy -------------------------------------------------------------

def bench_pure(reps, quick):
    import pure_python as pp

    rows = []
    for fr in ("coulomb", "lugre"):
        ov = {"friction.model": fr, "solver.step": 1e-5, "solver.horizon": 0.05,
              "solver.log_interval": 1e-5}
        p = make_params(ov)
        ref = simulate(p)
        n_py, n_np = (1000, 500) if quick else (5000, 2000)
        # same model: x(t) of both drivers against fcomp's log
        _, x_py = pp.run_python(p, n_py)
        _, x_np = pp.run_numpy(p, n_np)
        err = max(float(np.max(np.abs(x_py - ref["x"][: n_py + 1]))),
                  float(np.max(np.abs(x_np - ref["x"][: n_np + 1]))))

        def timed(f, n):
            def run():
                c0, w0 = time.thread_time(), time.perf_counter()
                f(p, n)
                return (time.perf_counter() - w0) / n, (time.thread_time() - c0) / n
            return run

        fc, nf = kernel_call(K.simulate_kernel, {**ov, "solver.horizon": 10.0,
                                                  "solver.log_interval": 1e-3})

        def fcomp_run():
            w, c, _ = fc()
            return w / nf, c / nf

        res = interleaved({"fcomp": fcomp_run, "python": timed(pp.run_python, n_py),
                           "numpy": timed(pp.run_numpy, n_np)}, max(3, reps // 2))
        row = {"friction": fr, "max_abs_x_diff": err}
        for name, r in res.items():
            row[name] = {k: med(v) * 1e9 for k, v in r.items()}  # ns per step
        rows.append(row)
    return rows


# --- 3. python-control ------------------------------------------------------------------

def bench_pycontrol(reps, quick):
    import control

    import pycontrol as pc

    cases = [("lugre", 0.5 if quick else 10.0, "LSODA"),
             ("coulomb", 0.1 if quick else 0.5, "RK45")]
    rows = []
    for fr, horizon, method in cases:
        base = {"friction.model": fr, "solver.horizon": horizon}
        ref = simulate({**base, "solver.step": 2e-6})
        p = make_params(base)
        t_eval = ref.t

        last = {}

        def pc_run(order=6):
            c0, w0 = time.thread_time(), time.perf_counter()
            x, nfev = pc.simulate_pc(p, t_eval, order, method, rtol=1e-6, atol=1e-9)
            last["x"], last["nfev"] = x, nfev
            return time.perf_counter() - w0, time.thread_time() - c0

        fcomp_cases = {"fcomp rk4 h=1e-5": {**base, "solver.step": 1e-5}}
        if fr == "lugre":
            fcomp_cases["fcomp rk4_lugre_exp h=5e-4"] = {
                **base, "solver.step": 5e-4, "solver.method": "rk4_lugre_exp"}
        fns = {"python-control": pc_run}
        errs, errs2 = {}, {}
        n2 = min(len(t_eval), 2001)  # the first 2 s (1 ms log)
        for name, ov in fcomp_cases.items():
            run, _ = kernel_call(K.simulate_kernel, ov)
            fns[name] = run
            r = simulate(ov)
            errs[name] = float(np.max(np.abs(r["x"] - ref["x"])))
            errs2[name] = float(np.max(np.abs(r["x"][:n2] - ref["x"][:n2])))
        res = interleaved(fns, max(2, reps // 2))
        errs["python-control"] = float(np.max(np.abs(last["x"] - ref["x"])))
        errs2["python-control"] = float(np.max(np.abs(last["x"][:n2] - ref["x"][:n2])))
        row = {"friction": fr, "horizon": horizon, "method": method, "pade_order": 6,
               "nfev": last["nfev"], "rtol": 1e-6, "atol": 1e-9, "control": control.__version__}
        for name in fns:
            row[name] = {"wall_per_s": med(res[name]["wall"]) / horizon,
                         "cpu_per_s": med(res[name]["cpu"]) / horizon,
                         "max_abs_x_err": errs[name], "max_abs_x_err_2s": errs2[name]}
        rows.append(row)
    return rows


# --- 4. compile time and memory ---------------------------------------------------------

COMPILE_SNIPPET = """
import time, json
t0 = time.perf_counter()
from fcomp import simulate
t1 = time.perf_counter()
simulate({"friction.model": "lugre", "solver.horizon": 0.01})
t2 = time.perf_counter()
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM"))
print(json.dumps({"import": t1 - t0, "first_call": t2 - t1, "maxrss_kb": hwm}))
"""

# Peak memory is VmHWM, the high-water mark of this process's own address space. Not
# ru_maxrss: Linux carries the parent's peak over a fork and exec into the child's
# ru_maxrss, so a child of a large benchmark process reports the parent's size.
MEMORY_SNIPPET = """
import json, os, tracemalloc
def rss():  # current resident set, bytes
    return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
def hwm():  # peak resident set of this address space, kB
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM"))
from fcomp import simulate
simulate({"friction.model": "lugre", "solver.horizon": 0.01})
before, peak_before = rss(), hwm()
tracemalloc.start()
r = simulate({"friction.model": "lugre", "solver.step": 1e-5, "solver.horizon": 40})
cur, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
after, peak_after = rss(), hwm()
log_bytes = sum(a.nbytes for a in r.data.values())
print(json.dumps({"rss_before": before, "rss_after": after, "maxrss_before_kb": peak_before,
                  "maxrss_after_kb": peak_after, "tracemalloc_peak": peak,
                  "result_bytes": log_bytes}))
"""


def _sub(code, env_extra=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(env_extra or {})}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, cwd=ROOT, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_compile_memory():
    with tempfile.TemporaryDirectory() as d:
        cold = _sub(COMPILE_SNIPPET, {"NUMBA_CACHE_DIR": d})
        warm = _sub(COMPILE_SNIPPET, {"NUMBA_CACHE_DIR": d})
        # in the cache just filled: a stale default cache would make this run compile,
        # and compiling alone raises the peak by some 70 MB (see "cold" maxrss)
        mem = _sub(MEMORY_SNIPPET, {"NUMBA_CACHE_DIR": d})
    with tempfile.TemporaryDirectory() as d:  # make's install step: both kernels at once
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "fcomp.sim.warm"], capture_output=True, check=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": d})
        install = time.perf_counter() - t0
    return {"cold": cold, "cached": warm, "memory": mem, "install_warm_s": install}


# --- report -----------------------------------------------------------------------------

def machine():
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        cpu = platform.processor()
    import numba

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numba": numba.__version__, "numpy": np.__version__,
            "load": os.getloadavg()}


def render(res) -> str:
    m = res["machine"]
    L = ["# Performance", "",
         f"Written by `python bench/run.py` (measured {res.get('date', 'at an unrecorded date')},"
         f" {res['elapsed']:.0f} s). Machine: {m['cpu']}, {m['cores']} cores, Python "
         f"{m['python']}, numba {m['numba']}, NumPy {m['numpy']}; load average "
         f"{m['load'][0]:.1f} at the start, {res['load_end'][0]:.1f} at the end (the cores "
         "are shared, so every comparison below was measured side by side in one process, "
         "repetitions interleaved, medians quoted; CPU = thread CPU time, which leaves out "
         "waiting for a core).", ""]
    L += ["## 1. The kernel", "",
          "Default parameters (Table 1, pade1 predictor, T_d = 0.1 s), h = 1e-5 s, "
          f"{res['kernel'][0]['steps']:,} steps per run, {res['reps']} runs each. The "
          "committed golden logs (tests/golden/kernel_logs.npz, runs that use every "
          "registered model choice; tests/test_golden.py checks them on every change) were "
          "reproduced bit for bit in this measurement: "
          f"{'yes' if res.get('golden_identical') else 'NO'}.", "",
          "| friction | fcomp ns/step (wall / CPU) | ms per simulated s at h = 1e-5 (CPU) |",
          "|---|---|---|"]
    for r in res["kernel"]:
        f = r["fcomp"]
        L.append(f"| {r['friction']} | {f['wall']:.0f} / {f['cpu']:.0f} | "
                 f"{f['cpu'] * 1e5 / 1e6:.1f} |")
    e = res["kernel_exp"]
    lug = next(r for r in res["kernel"] if r["friction"] == "lugre")["fcomp"]["cpu"]
    L += ["", f"`rk4_lugre_exp` costs {e['cpu']:.0f} ns per step (CPU; plain rk4 "
          f"{lug:.0f}; measured in its own runs). Per simulated second at the steps the "
          "convergence study (section 5) found enough for Table-3 metrics: rk4 at 2.5e-5 s "
          f"{lug * 4e4 / 1e6:.1f} ms, rk4_lugre_exp at 5e-4 s {e['cpu'] * 2e3 / 1e6:.2f} ms "
          f"({lug * 4e4 / (e['cpu'] * 2e3):.0f}x less).", ""]
    L += ["## 2. Pure Python and NumPy", "",
          "bench/pure_python.py: the same loop and RK4 written plainly (Python floats) and "
          "with NumPy state vectors, run for a few thousand steps and scaled; their x(t) "
          "equals fcomp's (max difference below).", "",
          "| friction | fcomp ns/step | Python ns/step | NumPy ns/step | Python / fcomp |"
          " NumPy / fcomp | max abs x difference to fcomp |",
          "|---|---|---|---|---|---|---|"]
    for r in res["pure"]:
        f, p, n = r["fcomp"]["cpu"], r["python"]["cpu"], r["numpy"]["cpu"]
        L.append(f"| {r['friction']} | {f:.0f} | {p:,.0f} | {n:,.0f} | {p / f:,.0f}x | "
                 f"{n / f:,.0f}x | {r['max_abs_x_diff']:.1e} |")
    L.append("")
    if res.get("pycontrol"):
        L += ["## 3. python-control", "",
              "bench/pycontrol.py: the loop as one `control.nlsys`, each of the four delay "
              "lines a 6th-order `control.pade` in state space, integrated by "
              "`control.input_output_response` (scipy solve_ivp, rtol 1e-6, atol 1e-9; "
              "LSODA for LuGre, RK45 for Coulomb, whose sgn(v) stalls LSODA). Error: max "
              "|x(t) - x_ref(t)| over the horizon on the 1 ms log, x_ref = fcomp RK4 at "
              "h = 2e-6 s with the exact delay. Over a whole LuGre run the error is dominated "
              "by the stick-slip phase, where x(t) is sensitive to any perturbation (fcomp's "
              "own RK4 converges there only to ~1e-4, see section 5), so the first 2 s, "
              "sliding, measure accuracy better.", "",
              "| friction, horizon | solver | CPU s per simulated s | wall s per simulated s "
              "| max abs x error: first 2 s / whole run | python-control / this (CPU) |",
              "|---|---|---|---|---|---|"]
        for r in res["pycontrol"]:
            pcc = r["python-control"]["cpu_per_s"]
            for name in [k for k in r if isinstance(r[k], dict)]:
                d = r[name]
                label = (f"python-control ({r['method']}, {r['nfev']:,} RHS calls)"
                         if name == "python-control" else name)
                ratio = "-" if name == "python-control" else f"{pcc / d['cpu_per_s']:,.0f}x"
                L.append(f"| {r['friction']}, {r['horizon']:g} s | {label} | "
                         f"{d['cpu_per_s']:.4f} | {d['wall_per_s']:.4f} | "
                         f"{d['max_abs_x_err_2s']:.1e} / {d['max_abs_x_err']:.1e} | {ratio} |")
        L.append("")
    cm = res["compile_memory"]
    mem = cm["memory"]
    L += ["## 4. Compile time and memory", ""]
    if "date" in cm:  # measured on its own (--compile-memory-only), after the rest
        L += [f"Measured on its own (`python bench/run.py --compile-memory-only`) at "
              f"{cm['date']}, load average {cm['load'][0]:.1f}.", ""]
    L += [
          f"- Cold (empty NUMBA_CACHE_DIR): import {cm['cold']['import']:.2f} s, first "
          f"simulate() {cm['cold']['first_call']:.1f} s (numba compiles the kernel and "
          "writes its cache)"
          + (f"; the compiling process peaks at {cm['cold']['maxrss_kb'] / 1024:.0f} MB, "
             f"a cached start at {cm['cached']['maxrss_kb'] / 1024:.0f} MB."
             if "maxrss_kb" in cm["cold"] else "."),
          f"- Cached: import {cm['cached']['import']:.2f} s, first simulate() "
          f"{cm['cached']['first_call']:.2f} s.",
          f"- One LuGre run, 40 s at h = 1e-5 (4M steps, 1 ms log), in a fresh process "
          "with the kernel in numba's cache: "
          f"peak RSS {mem['maxrss_after_kb'] / 1024:.0f} MB "
          f"({mem['maxrss_before_kb'] / 1024:.0f} MB already before the run: interpreter, "
          "NumPy, numba/LLVM, the loaded kernel); the run raises the resident set by "
          f"{(mem['rss_after'] - mem['rss_before']) / 1e6:.1f} MB; traced Python allocations"
          f" peak at {mem['tracemalloc_peak'] / 1e6:.1f} MB (the log array, whose columns "
          f"the result keeps as views; {mem['result_bytes'] / 1e6:.1f} MB as returned). "
          "Inside the kernel the "
          "only allocation is the delay ring buffer, 64 bytes per step of delay (0.6 MB "
          "here)."]
    if "install_warm_s" in cm:
        L += [f"- make's install step (`python -m fcomp.sim.warm`, empty cache) compiles the rk4 "
              f"and the rk4_events kernels in two processes at once: {cm['install_warm_s']:.0f} "
              "s of wall time; every command after it loads them from the cache. The cold "
              "first call is still far above 10x the cached one: numba's typing and lowering "
              "of the IR-inlined blocks take most of it (LLVM about a sixth), and the ways to "
              "cut it that were tried (no IR inlining of rhs: compile 36 % shorter, kernel "
              "20-28 % slower) cost more speed than the target allows."]
    L.append("")
    L += c_loop_section()
    L += specialise_section(res)
    L += event_cost_section()
    L += kernel_ab_section()
    L += convergence_sections()
    L += step_halving_section()
    L += conditioning_cost_section()
    L += sweep_sections()
    L += ["## Notes", "", textwrap.dedent(NOTES).strip(), ""]
    return "\n".join(L)


def _bench_result(name: str) -> dict | None:
    """bench/results/NAME as written by its benchmark, or None when it has not run."""
    path = ROOT / "bench" / "results" / name
    return json.loads(path.read_text()) if path.exists() else None


def _run_cost(name: str) -> dict | None:
    """A bench/run_cost_ab.py results file (:func:`_bench_result`) with its rendered table
    under "table", or None when it has not run."""
    d = _bench_result(name)
    if d is None:
        return None
    import run_cost_ab  # (bench/ is on sys.path)

    return {**d, "table": run_cost_ab.markdown(d)}


def c_loop_section() -> list[str]:
    """fcomp's kernel against the same loop in C, from bench/c_loop.py's JSON."""
    d = _bench_result("c_loop.json")
    if d is None:
        return []
    from c_loop import C_IMPLS as impls, NAMES  # (bench/ is on sys.path)

    both = [c["median_ns_per_step"] for c in d["configurations"]
            if {"c_fast", "c_fast1"} <= set(c["median_ns_per_step"])]
    faster = sum(m["c_fast1"] < m["c_fast"] for m in both)
    paired = all("fcomp_over_c_fast_interval" in c for c in d["configurations"])
    L = ["### The kernel against hand-written C loops", "",
         f"From `python bench/c_loop.py` (bench/results/c_loop.json, {d['date']}, medians of "
         f"{d['reps']} interleaved repetitions of {d['steps']:,} plain-RK4 steps, thread CPU "
         f"time; gcc {' '.join(d['gcc_flags'][:4])}"
         + ("; a ratio is the median of the repetitions' own ratios, with its bootstrap "
            "95 % interval for C fast" if paired else "; a ratio is one of two medians")
         + "). *C fast* (bench/c_loop/fast.c) is the "
         "bound: written for speed from the paper's equations for one configuration at a "
         "time, with only the states that configuration moves, the delay line's slots found "
         "once per step and once for both delays, and one finiteness test of the state per "
         "step. *C fast, one exp* also takes the observer's g and g' from one exponential "
         "(tanh from the exp of ln cosh): one libm call less per right-hand side, and logs "
         "that differ from fcomp's by rounding (largest difference below); it is faster "
         f"than C fast in {faster} of the {len(both)} configurations that have both (in the "
         "first measurement, 2026-12-22 11:21 UTC, it took about twice C fast's time on the "
         "Table 2 and Table 3 settings, for a reason not found). "
         "*C specialised* and *C run-time* (bench/c_loop/loop.c) follow fcomp's kernel "
         "function for function, with the model choices as preprocessor constants or "
         "branched on at run time (linear delays only). Every log is compared with fcomp's "
         "bit for bit.", "",
         "| configuration | fcomp ns/step | C fast | C fast, one exp | C specialised | C run-time "
         "| fcomp / C fast | fcomp / C fast, one exp | fcomp / C specialised "
         "| fcomp / C run-time | logs |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in d["configurations"]:
        m = c["median_ns_per_step"]
        logs = c.get("logs", {})
        differ = [f"{NAMES.get(i, i)} by up to {v.get('max_abs_diff', 0):.1e}"
                  for i, v in logs.items() if not v.get("identical")]
        same = "bit-identical" + (" but " + ", ".join(differ) if differ else "")
        ns = " | ".join(f"{m[i]:.0f}" if i in m else "-" for i in impls)
        ratio = " | ".join(_c_ratio(c, i) for i in impls)
        L.append(f"| {c['configuration']} | {m['fcomp']:.0f} | {ns} | {ratio} | {same} |")
    over = [c["fcomp_over_c_fast"] for c in d["configurations"]]
    runtime = [c["c_runtime_over_c_fast"] for c in d["configurations"]
               if "c_runtime_over_c_fast" in c]
    # the share of fcomp's distance to C fast that C run-time has too
    share = [(c["c_runtime_over_c_fast"] - 1.0) / (c["fcomp_over_c_fast"] - 1.0)
             for c in d["configurations"]
             if "c_runtime_over_c_fast" in c and c["fcomp_over_c_fast"] > 1.0]
    fastest = [c["min_ns_per_step"]["fcomp"] / c["min_ns_per_step"]["c_fast"]
               for c in d["configurations"]]
    L += ["", f"fcomp's kernel takes {min(over):.2f}-{max(over):.2f}x C fast's time per step, "
          f"{min(fastest):.2f}-{max(fastest):.2f}x in the fastest run of each (issue 23 asks "
          "for at most 1.2x without a kernel per configuration)."]
    if runtime:
        L[-1] += (f" C run-time, loop.c branching on the model choices at run time as fcomp's "
                  f"one kernel does, takes {min(runtime):.2f}-{max(runtime):.2f}x C fast's in "
                  "the same repetitions")
        L[-1] += (f": {100 * min(share):.0f}-{100 * max(share):.0f} % of fcomp's distance to "
                  "C fast is there in C too, in a loop of fcomp's structure compiled once for "
                  "every configuration." if share else ".")
    fixed = [c for c in d["configurations"] if c.get("dispatch")]
    if fixed:
        macros = [k for k in fixed[0]["dispatch"] if k != "all"]
        L += ["", "What each choice costs a C loop that branches on it (`--dispatch`): loop.c "
              "with that one choice fixed at compile time (`-DFIX_...`), the others "
              "branched on at run time, over C run-time's time in the same repetitions; "
              "*all* is C specialised.", "",
              "| configuration | all | " + " | ".join(m[4:].lower() for m in macros) + " |",
              "|---|---|" + "---|" * len(macros)]
        for c in fixed:
            q = c["dispatch"]
            L.append(f"| {c['configuration']} | {q['all']:.3f} | "
                     + " | ".join(f"{q[m]:.3f}" for m in macros) + " |")
    L += [""]
    return L


def _c_ratio(c: dict, impl: str) -> str:
    """A cell fcomp / ``impl`` of the C-loop table: the median ratio, with its interval
    for C fast."""
    if f"fcomp_over_{impl}" not in c:
        return "-"
    cell = f"{c[f'fcomp_over_{impl}']:.2f}"
    if impl == "c_fast" and "fcomp_over_c_fast_interval" in c:
        lo, hi = c["fcomp_over_c_fast_interval"]
        cell += f" ({lo:.2f}-{hi:.2f})"
    return cell


def specialise_section(res) -> list[str]:
    """A kernel compiled for one configuration against fcomp's, from bench/specialise.py."""
    d = _bench_result("specialise.json")
    if d is None:
        return []
    from c_loop import CONFIGS  # (bench/ is on sys.path)

    rows = d["configurations"]
    cold = res["compile_memory"]["cold"]["first_call"] if res else None
    L = ["### A kernel compiled for one configuration", "",
         f"From `python bench/specialise.py` (bench/results/specialise.json, {d['date']}; "
         f"{d['rounds']} child processes per side, taking turns, each timing {d['reps']} "
         f"interleaved repetitions of {d['steps']:,} steps against C fast). fcomp's kernel "
         "branches on the model choices at run time, so that one compile serves every "
         "configuration. A kernel specialised for one configuration has them as constants, "
         "and LLVM folds the branches away. *Literal types* is what `--specialise` (of "
         "`fcomp sweep`, `fcomp run`, `fcomp tune`) and `simulate(..., specialise=True)` run "
         "(fcomp/sim/specialise.py): fcomp's kernel compiled for a parameter tuple whose "
         "model-choice members are numba literal types, kept by numba's cache for each "
         "combination of choices. *Constants* is a copy of the package with those reads, "
         "and the sensor and drift parameters that are 0, written in as numbers, which "
         "numba prunes before it types the code (a measurement, not an option). Both logs "
         "equal fcomp's bit for bit. A cold compile is the first call in a fresh cache "
         "(one run included)"
         + (f"; fcomp's generic kernel takes {cold:.1f} s (section 4) once for all "
            "configurations" if cold else "") + ".", "",
         "| configuration | fcomp / C fast | literal types / C fast | constants / C fast | "
         "literal types / fcomp | constants / fcomp | cold compile: literal types, constants "
         "[s] | runs of 40 s that repay the literal compile | logs |",
         "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lit, con = r["literal"], r["constants"]
        h = CONFIGS[r["configuration"]]["solver.step"]
        saved = (r["fcomp"]["ns"] - lit["ns"]) * 1e-9 * round(40.0 / h)
        repay = f"{lit['cold_compile_s'] / saved:.0f}" if saved > 0 else "never"
        L.append(f"| {r['configuration']} | {r['fcomp']['over_c_fast']:.2f} | "
                 f"{lit['over_c_fast']:.2f} | {con['over_c_fast']:.2f} | "
                 f"{lit['over_fcomp']:.2f} | {con['over_fcomp']:.2f} | "
                 f"{lit['cold_compile_s']:.1f}, {con['cold_compile_s']:.1f} | {repay} | "
                 f"{'bit-identical' if r['logs_bit_identical'] else 'differ'} |")
    lo = min(r["literal"]["over_c_fast"] for r in rows)
    hi = max(r["literal"]["over_c_fast"] for r in rows)
    L += ["", f"The specialised kernel runs at {lo:.2f}-{hi:.2f}x C fast, for the one "
          "combination of model choices it was compiled for. A sweep pays its compile once "
          "for each combination it holds (in its driver, before the workers start; each "
          "paper table varies the predictor), so `--specialise` pays off in a sweep of many "
          "runs of few combinations: a combination repays its compile after the number of "
          "runs in the "
          "table's second last column. The paper's tables run rk4_events, which the option "
          "leaves on its one kernel: compiled the same way by hand, once, it gained much "
          "less per step than the RK4 kernel and compiled for longer (a check, not a "
          "measurement this file holds).", ""]
    return L


def event_cost_section() -> list[str]:
    """The event-located kernel against plain RK4 per grid step, from bench/event_cost.py."""
    d = _bench_result("event_cost.json")
    if d is None:
        return []
    L = ["### The event-located kernel against fixed-step RK4", "",
         f"From `python bench/event_cost.py` (bench/results/event_cost.json, {d['date']}): "
         "a table's runs "
         "as its sweep runs them (rk4_events at the committed step) and the same runs under "
         "the fixed-step method at that step (rk4 for Table 2, rk4_lugre_exp for Table 3, "
         "whose stiff bristles plain RK4 cannot take at that step); kernel thread CPU time "
         "summed over the runs, repetitions interleaved, median and range of the ratio.", "",
         "| table | runs | grid steps | located events | rk4_events ms | fixed-step ms | "
         "rk4_events / fixed step per grid step |", "|---|---|---|---|---|---|---|"]
    for table, sides in d["tables"].items():
        r = sides["this"]
        lo, hi = r["ratio_range"]
        L.append(f"| {table} | {r['runs']} | {r['steps']:,} | {r['events']:,} | "
                 f"{statistics.median(r['event_s']) * 1e3:.0f} | "
                 f"{statistics.median(r['fixed_s']) * 1e3:.0f} | "
                 f"{r['ratio_median']:.2f} ({lo:.2f}-{hi:.2f}) |")
    L += [""]
    return L


def kernel_ab_section() -> list[str]:
    """The kernels against earlier checkouts, from bench/kernel_ab.py --same-process."""
    d = _bench_result("kernel_ab.json")
    if d is None:
        return []
    from kernel_ab import markdown  # (bench/ is on sys.path)

    L = ["### The kernels against earlier code", "",
         "From `python bench/kernel_ab.py --same-process --other PATH --json "
         "bench/results/kernel_ab.json`: this checkout's `simulate()` and the other's, in one "
         "process, in turns, thread CPU time per step of a Coulomb and a LuGre run under "
         "plain RK4 (h = 1e-5 s) and a Coulomb run under rk4_events (h = 1e-4 s); the "
         "repetitions' own ratios this / other, their median with a bootstrap 95 % interval "
         "and their range, and the ratio of the fastest runs. Two runs of the same pair can "
         "differ by more than the interval says (one compile, or one placement in memory, "
         "differs from the next), so a ratio within a few per cent of 1 is no change this "
         "machine resolves. 84359c7 is the code before the model choices became one module "
         "each (stops 29-30), 5d2e8fd the code before any of issue 20's restructuring (with "
         "the event kernel's rework of issue 23 between it and today).", ""]
    for c in d["comparisons"]:
        L += [f"{c['this']} against {c['other']} ({c['date']}, {c['reps']} repetitions of "
              f"{c['horizon_s']:g} s each, load average {c['load_start']:.1f} at the start):",
              ""] + markdown(c["rows"]) + [""]
    return L


def step_halving_section() -> list[str]:
    """The step-halving study of the event-located method, from bench/step_halving.py."""
    import step_halving

    d = _bench_result("step_halving.json")
    if d is None:
        return []
    updated = "".join(f"; rerun {u['date']}: {', '.join(u['ladders'])}"
                      for u in d.get("updated", []))
    return ["### Event location: every run of Tables 2 and 3 at h and h/2", "",
            f"From `python bench/step_halving.py` (bench/results/step_halving.json, "
            f"{d['elapsed_s']:.0f} s on 2 workers, process CPU time{updated}). Each run of "
            "the committed configs, with its method and step replaced, is run at h and h/2; "
            "it agrees when its rise and settling times move by at most 0.01 s and its "
            "steady state by at most 0.001.", "", step_halving.markdown(d), "",
            *step_halving_notes(d), ""]


def conditioning_cost_section() -> list[str]:
    """What --check-conditioning costs a paper table's sweep, from
    bench/conditioning_cost.py's JSON."""
    d = _bench_result("conditioning_cost.json")
    if d is None:
        return []
    L = ["### The conditioning check's cost", "",
         f"From `python bench/conditioning_cost.py` (bench/results/conditioning_cost.json, "
         f"{d['date']}, medians of {d['repeat']} interleaved repetitions, wall time on "
         f"{d['workers']} loky workers, fresh directories): each paper table swept as "
         "committed and with `--check-conditioning` (each run again under 9 or 10 "
         "perturbations, docs/model.md).", "",
         "| table | runs | sweep [s] | runs with the check | sweep with the check [s] | ratio |",
         "|---|---|---|---|---|---|"]
    for t, r in d["tables"].items():
        L.append(f"| {t} | {r['runs']} | {r['plain_s']:.1f} | {r['runs_checked']} | "
                 f"{r['checked_s']:.1f} | {r['ratio']:.1f}x |")
    grow = ", ".join(f"{t} {r['runs_checked'] / r['runs']:.1f}x the runs and "
                     f"{r['ratio']:.1f}x the time" for t, r in d["tables"].items())
    L += ["", f"The check runs {grow}: where the time grows by more than the runs, the "
          "perturbed runs take longer than the runs themselves (likely the noise on v_o, "
          "which makes the compensation's sign switch, each switch a located event). The "
          "default sweep does not run the check.", ""]
    return L


#: The committed method and step of each paper table.
COMMITTED_STEPS = {"table2": ("rk4_events", 1e-3), "table3": ("rk4_events", 2.5e-4)}


def step_halving_notes(d: dict) -> list[str]:
    """What the step-halving table shows, its figures read from the JSON (and, for the
    runs that move, the committed results' conditioning check)."""
    def row(table, method, h=None):
        rows = [r for r in d["tables"][table] if r["method"] == method]
        return min(rows, key=lambda r: r["h"]) if h is None else \
            next(r for r in rows if abs(r["h"] - h) < 1e-15)

    rerun = {lad for u in d.get("updated", []) for lad in u["ladders"]}
    parts = []
    for table, name in (("table2", "Table 2"), ("table3", "Table 3")):
        method, h = COMMITTED_STEPS[table]
        ev, fine = row(table, method, h), row(table, "rk4")
        if f"{table}:{method}" in rerun:  # CPU times of two runs of the study: no ratio
            parts.append(f"on {name} {ev['agree']} against {fine['agree']} runs agree (its "
                         f"{method} rows were rerun, so their CPU times are not compared "
                         "with the others')")
        else:
            parts.append(f"on {name} it costs {fine['cpu_ms_per_s'] / ev['cpu_ms_per_s']:.1f}x "
                         f"less CPU per simulated second ({ev['cpu_ms_per_s']:.2f} against "
                         f"{fine['cpu_ms_per_s']:.2f} ms, {ev['agree']} against "
                         f"{fine['agree']} runs agreeing)")
    ev3 = row("table3", *COMMITTED_STEPS["table3"])
    return [
        "- Plain rk4 reaches 40 of 42 on neither table at any step tried: the sign friction "
        "and the sgn(v_hat) of the compensation switch at the step's resolution, so its "
        "error shrinks only as h (tests/test_events.py: order 1.00 with Coulomb switching, "
        "4.0 for rk4_events). Against the smallest rk4 steps tried, with rk4_events at the "
        f"committed step: {parts[0]}; {parts[1]}.",
        f"- LuGre is smooth in v, but the compensation's sign is not: "
        f"{ev3['events_median']:.0f} located events a run (median) at the committed step.",
        *_moved_runs_note(d),
        "- `fcomp sweep CONFIG --check-step` is the same check on any sweep, stored per run "
        "(`{metric}_step_diff` in metrics.parquet) and marked per cell by `fcomp report`; "
        "`--check-conditioning` includes it.",
    ]


def _moved_runs_note(d: dict) -> list[str]:
    """Whether the runs rk4_events does not converge on are runs with no single value in
    the committed results (swept with --check-conditioning)."""
    import pandas as pd

    out = []
    for table in ("table2", "table3"):
        path = ROOT / "results" / table / "metrics.parquet"
        moved = {m for r in d["tables"][table] if r["method"] == "rk4_events"
                 for m in r["moved"]}
        if not moved or not path.exists():
            continue
        df = pd.read_parquet(path)
        if "conditioned" not in df:
            continue
        ill = 0
        for label in moved:
            sel = pd.Series(True, index=df.index)
            for part in label.split(", "):
                key, value = part.split("=", 1)
                col = df[key]
                sel &= (col.astype(str) == value) if col.dtype == object or \
                    str(col.dtype) in ("category", "string") else (col - float(value)).abs() < 1e-9
            ill += bool((df.loc[sel, "conditioned"] == False).all() and sel.any())  # noqa: E712
        out.append(f"- {table}: of the {len(moved)} runs that rk4_events moves at some step, "
                   f"{ill} have no single value under the conditioning check of the "
                   "committed results (docs/conditioning.md): a sign that rounding decides, "
                   "of which the step is one more perturbation.")
    return out


def convergence_sections() -> list[str]:
    """Section 5 from bench/convergence.py's JSON files: the study on Table-3-like
    configurations, and the same study on the committed Table 3."""
    import convergence

    studies = [
        ("convergence.json", "## 5. Step size: rk4 against rk4_lugre_exp",
         "From `python bench/convergence.py` (bench/results/convergence.json, {t:.0f} s on 2 "
         "workers). Table-3-like runs: LuGre, Kp = 4, Kv = 20, no reference filter, 40 s, N "
         "as Table 3 assigns it.", ""),
        ("convergence_table3.json", "### The same study on the committed Table 3",
         "From `python bench/convergence.py --config configs/table3.toml` "
         "(bench/results/convergence_table3.json, {t:.0f} s on 2 workers): the 42 runs "
         "exactly as the reproduction makes them, with the projection of a_hat and the "
         "1 % settling band.", CONV3_NOTES),
    ]
    L = []
    for name, heading, intro, notes in studies:
        path = ROOT / "bench" / "results" / name
        if path.exists():
            s = json.loads(path.read_text())
            L += [heading, "", intro.format(t=s["elapsed_s"]), "", convergence.markdown(s), ""]
            if notes:
                L += [textwrap.dedent(notes).strip(), ""]
    return L


def sweep_sections() -> list[str]:
    """Sections 6 and 7 from the JSON files of bench/sweep_speed.py and sweep_scaling.py."""
    import sweep_scaling
    import sweep_speed

    L = []
    speed = ROOT / "bench" / "results" / "sweep_speed.json"
    if speed.exists():
        d = json.loads(speed.read_text())
        L += ["## 6. Sweeps: 1 and 2 workers, per-run overhead, the report", "",
              f"From `python bench/sweep_speed.py --repeat {d['repeat']}` "
              "(bench/results/sweep_speed.json).", textwrap.dedent(SWEEP_INTRO).strip(), "",
              sweep_speed.markdown(d), textwrap.dedent(SWEEP_NOTES).strip(), ""]
    d = _run_cost("run_cost_ab.json")
    if d:
        L += ["### A run's cost outside the kernel, against the code before", "",
              f"From `python bench/run_cost_ab.py --other <checkout of {d['other']}>` "
              f"(bench/results/run_cost_ab.json): {d['reps']} fresh processes per checkout, "
              f"alternating, each taking {d['runs']} Table 2 runs one after the other "
              "(medians)."
              + (f" {d['other']} is the code before issue 15's work on short runs."
                 if d["other"] == "9f0fa93" else ""), "",
              d["table"], "", textwrap.dedent(COST_NOTES).strip(), ""]
    d = _run_cost("run_cost_metrics_ab.json")
    if d:
        L += ["### The metrics in views and reused buffers, against the code before", "",
              f"From `python bench/run_cost_ab.py --other <checkout of {d['other']}> --json "
              f"run_cost_metrics_ab.json` (bench/results/run_cost_metrics_ab.json), as "
              f"above: {d['reps']} fresh processes per checkout, alternating, "
              f"{d['runs']} Table 2 runs each (medians).", "",
              d["table"], "", textwrap.dedent(METRICS_COST_NOTES).strip()]
        this, other = d["median_ms"]["this"], d["median_ms"]["other"]
        L += [f"- \"all\" against the kernel's own time in the same runs: "
              f"{100 * this['all'] / this['kernel']:.1f} % of {this['kernel']:.1f} ms "
              f"({100 * other['all'] / other['kernel']:.1f} % before; issue 23's target is "
              "10 %). About half of it is the response file (the \"response file\" "
              "column).", ""]
    scaling = [ROOT / "bench" / "results" / f"sweep_scaling_{b}.json" for b in ("loky", "dask")]
    scaling = [json.loads(p.read_text()) for p in scaling if p.exists()]
    if scaling:
        L += ["## 7. Scaling a sweep from 100 to 1,000 runs", "",
              textwrap.dedent(SCALING_INTRO).strip(), "", sweep_scaling.markdown(scaling), "",
              textwrap.dedent(SCALING_NOTES).strip(), ""]
    return L


CONV3_NOTES = """
- Plain RK4 needs h <= 2.5e-5 s for the bristle state (at 5e-5 s only the frictionless
  runs stay bounded) and at 2.5e-5 s matches the fine reference in 38 of the 42 runs. The
  four it misses (no prediction at k = 1 and 3, heun and pade2 at k = 1, all at
  T_d = 0.2) settle late, when the sign switching of the compensation near rest decides
  the last entry into the 1 % band; they match only at 2e-5 or 5e-6 s, or at no step.
- rk4_lugre_exp matches in 36 of the 42 runs at 2.5e-4 s (10x fewer steps than rk4 at
  2.5e-5) and in 32 at 5e-4 s (20x); per run its largest good step is 40-80x rk4's in 24
  of the 39 runs with friction. The runs it misses are the slow, late-settling ones,
  where it needs the fine step, or no step, as rk4 does. So on this config the faster step reproduces rise times
  and steady states, and the settling times of the runs that settle within a few seconds;
  the study on the configurations above (no projection, 2 % band), where every settling
  run matched at 20x fewer steps, does not carry over to the slow cells.
"""

SWEEP_INTRO = """
Repetitions interleaved, medians. The sweeps run in one process (`runner.sweep`, as the
CLI calls it); loky keeps its 2 workers between them, so the 2-worker medians are of
sweeps whose workers are up (their start is section 4's and docs/startup.md's).
*table3_exp* is configs/table3.toml with `solver.method = "rk4_lugre_exp"` at
h = 5e-4 s. Per-run overhead: one run after the other in one process, `task.run_one` and
the run's two files (response and row) over the kernel's own time, minus one. Overhead
on 2 workers: the sweep's wall time x 2 over the sum of the runs' `run_one` times, minus
one (dispatch, the driver's writing, the last runs' load imbalance, the merge).
"""

SWEEP_NOTES = """
- table3_exp is a speed measurement: at 5e-4 s its metrics equal the paper method's in
  32 of the 42 runs (section 5, the committed Table 3); the rest differ in the settling
  time of slow runs.
- Each worker loads the compiled kernel from numba's cache once; a driver whose kernels
  are not in the cache compiles them first (`warm.warm_up`), so that two workers never
  compile at once, and otherwise leaves them to the workers (`warm.cached`).
- The driver's part of a run is its two files (the table below), and the merge at the
  end takes the rows the driver wrote from memory instead of parsing the files again
  (0.06-0.13 s for Table 2 against 0.31-0.35 s).
- Memory of a sweep, sampled with `ps` 9 s into `fcomp sweep configs/table3.toml
  --backend loky` (2026-12-16): the driver 216 MB (it no longer loads the cached kernel),
  each of the 2 loky workers 186 MB (an interpreter with NumPy, numba, pydantic and the
  loaded kernel; 306-310 MB on 2026-12-15, when a worker imported pandas and pyarrow as
  well), loky's resource tracker 40 MB.
"""

COST_NOTES = """
- What changed: the kernels fill a column-major log, whose columns a result keeps as
  views instead of copying each (rest of simulate()); the response file is LZ4 with
  byte-stream-split floats instead of zstd with dictionaries; the row file is an Arrow
  IPC file instead of a one-row Parquet file (Parquet's cost is per column: 1.3-1.7 ms to
  encode 74 columns against 0.1-0.2 ms), built from the row's cached schema; each small
  file is encoded in memory and written in one call. The metrics and the row cost the
  same as before.
- "metrics, row, row file" is the fixed cost of a run that issue 15 asked to halve; "all"
  adds the response file and the rest of simulate(), to be set against the kernel's own
  time of a Table 2 run (section 6 gives it as measured there; it moves with the machine
  as much as these do).
"""

METRICS_COST_NOTES = """
- What changed: fcomp.sim.metrics.step_metrics takes the samples from the step instant
  as a view, finds crossings with argmax of a boolean array, and computes |y - y_ref|,
  |r - x| and the IAE's trapezoid rule in place, in two buffers instead of a fresh array
  per step (tests/test_metrics.py checks its values against the plain formulas, bit for
  bit). "metrics and row" is the only column whose code changed; the others are the same
  code in both checkouts, so their ratios show the noise of this shared machine.
"""

SCALING_INTRO = """
From `python bench/sweep_scaling.py` and `python bench/sweep_scaling.py --backend dask`
(a LocalCluster of 2 workers started by fcomp): the first n runs of
configs/sweeps/sensitivity.toml (Coulomb and LuGre on `rk4_lugre_exp`, 20 s, h = 1e-4),
each size in a fresh driver process; RSS of the driver before the sweep (config loaded,
kernel warm) and its peak.
"""

SCALING_NOTES = """
- Wall time grows linearly with the number of runs; dask costs a second or two more per
  sweep (starting the cluster).
- While runs stream in, the driver holds nothing of them: each result is written to
  `runs/<hash>.arrow` (`.parquet` when this was measured) as it arrives (a probe of the
  driver's RSS at runs 1, 100, 500 and 1,000 of a 1,000-run loky sweep read 308.7, 308.8,
  308.9 and 308.9 MB). What grows is
  the final merge, which builds the whole metrics table, about 20 MB per 1,000 runs. The
  first version kept one Arrow table per run file while merging, 94 MB per 1,000 runs;
  `store.read_runs` now turns each file into Python rows and drops it before the next.
- With dask the driver also hosts the LocalCluster's scheduler and its task records; with
  `--scheduler tcp://...` the scheduler is another process.
"""


NOTES = """
- What made the kernel faster (fcomp/sim/kernel.py, fcomp/sim/blocks/delay.py, friction.py): the
  parameters arrive as one named tuple of scalars (fcomp/sim/packing.py); the 17-state vector and the
  four RK4 slopes are tuples (registers), not arrays written and re-read through memory;
  the four delay lines share one (slot, signal) ring buffer whose slots are found without
  integer division; stage 3 reuses stage 2's delayed samples (same instant); the log is
  decimated by a counter instead of `%`; and the Stribeck exp(-(v/v_s)^2) is skipped where
  it is exactly 0.0 (|v| > 27 v_s), which avoids glibc's slow underflow path. No fastmath,
  no reassociation: the logs are bit-identical to those of the first, array-based kernel
  (whose logs are now the committed golden logs of tests/test_golden.py).
- What is left per LuGre step is mostly libm: 4 x (exp + log1p + tanh) for the lncosh
  observer and 4 x exp for the Stribeck curve, partly on the step's critical path.
  Measured but not adopted: computing tanh and ln cosh from one expm1 (not faster here,
  and changes the last bits); multiplying by 1/M (no gain); a rolled-up stage loop
  (compiles in a third of the time but runs 20 % slower); compiling one kernel per
  configuration with the model codes as constants (measured again on the current kernel
  in "A kernel compiled for one configuration" above).
- Two changes of 2026-12-16, each timed with bench/kernel_ab.py against the kernel just
  before it (9 alternating pairs of fresh processes, logs bit-identical): the stop flag
  that Ctrl-C sets, read every 4096 steps, 0.89x (Coulomb) and 0.91x (LuGre) of the time
  per step, i.e. no cost above the noise; the delay line's initial values in the ring's
  last row, so that measure() takes one array instead of two (each array an IR-inlined
  function takes costs a pair of atomic reference-count calls per call, which numba's
  pruning keeps), 0.83x and 0.90x. Reading the ring's four numbers in measure() and
  passing numbers to the interpolation instead of the array gave 1.01x / 1.10x (not kept).
- The same source runs with NUMBA_DISABLE_JIT=1 (pure Python, some 50 us per step) and
  gives the same numbers.
- rk4_lugre_exp: the first sketch held v at each stage's end-point velocity and at
  (v0 + v1)/2 for the step; it missed the settling time by 0.015-0.08 s at 2.5e-4 and
  1e-3 s on two configurations and its x error over the first 2 s was 5-40x larger. Now v
  is held at the interval's mean velocity, (x(t + tau) - x(t))/tau, which RK4 already has
  (fcomp/sim/blocks/friction.py, bristle_exact). Plain "rk4" is untouched.
- Absolute numbers move with the machine and its load. On the AMD EPYC machine of the
  first sessions fcomp's LuGre step took 255-370 ns (CPU) over several runs, the
  baseline's 650-1020 ns (ratio 2.4-3x), and the target of 250 ns per LuGre step was
  missed. On the Intel Xeon of 2026-12-15 two runs of this script gave 229 and 231 ns
  (baseline 1143 and 1163 ns, ratio 5x), inside the target. The pure-Python ratio moved
  between 49x and 53x over those runs, at the 50x target within the noise.
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description="fcomp benchmarks -> docs/performance.md")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="short horizons, for a smoke test")
    ap.add_argument("--no-pycontrol", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance.md"))
    ap.add_argument("--render-only", action="store_true",
                    help="rewrite --out from bench/results/bench.json without measuring")
    ap.add_argument("--compile-memory-only", action="store_true",
                    help="measure section 4 alone into bench/results/bench.json (with its "
                         "date and load), keep the rest, rewrite --out")
    args = ap.parse_args(argv)
    if args.compile_memory_only:
        path = ROOT / "bench" / "results" / "bench.json"
        res = json.loads(path.read_text())
        res["compile_memory"] = {**bench_compile_memory(),
                                 "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                                 "load": os.getloadavg()}
        path.write_text(json.dumps(res, indent=1))
        args.render_only = True
    if args.render_only:
        res = json.loads((ROOT / "bench" / "results" / "bench.json").read_text())
        Path(args.out).write_text(render(res))
        print(f"wrote {args.out}")
        return
    t0 = time.perf_counter()
    res = {"machine": machine(), "reps": args.reps,
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    print("kernel ...", flush=True)
    res["kernel"], res["kernel_exp"], res["golden_identical"] = bench_kernel(
        args.reps, 2.0 if args.quick else 10.0)
    print("pure python ...", flush=True)
    res["pure"] = bench_pure(args.reps, args.quick)
    if not args.no_pycontrol:
        print("python-control ...", flush=True)
        res["pycontrol"] = bench_pycontrol(args.reps, args.quick)
    print("compile time and memory ...", flush=True)
    res["compile_memory"] = bench_compile_memory()
    res["load_end"] = os.getloadavg()
    res["elapsed"] = time.perf_counter() - t0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    (ROOT / "bench" / "results").mkdir(parents=True, exist_ok=True)
    (ROOT / "bench" / "results" / "bench.json").write_text(json.dumps(res, indent=1))
    out.write_text(render(res))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
