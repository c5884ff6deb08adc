"""Sweep speed (issues 3, 5 and 15): the paper tables' sweeps on 1 and 2 workers, the cost of a
run outside the kernel, and `fcomp report`.

    python bench/sweep_speed.py [--repeat 3]

Three sweeps, repetitions interleaved so that all see the same machine load:
- table2: configs/table2.toml as committed (Coulomb, rk4_events at h = 1e-3);
- table3: configs/table3.toml as committed (LuGre, rk4_events at h = 2.5e-4);
- table3_exp: configs/table3.toml with solver.method = "rk4_lugre_exp" at h = 5e-4.
The sweeps run in this process (sweep(), as the CLI calls it), both kernels loaded; loky
keeps its two workers between sweeps, and they are started once before the timed sweeps, so
the medians are of sweeps whose workers are up. The start of the workers themselves, and a
sweep as a new process meets it, are bench/sweep_backend.py's.
Overheads:
- per run: in this process, one run after the other, the time of runner.run_one plus the
  response and row files (parameters, simulate, metrics, the row, its two files)
  over the kernel's own time (simulate()'s wall_time), minus one; and that time broken
  down on Table 2 (ms per run): the kernel, the rest of simulate(), the metrics, the
  response file, the row file;
- per sweep on 2 workers: the sweep's wall time times 2 over the sum of the runs' run_one
  times, minus one (dispatch, the last runs' load imbalance, merging the tables).
- the response file in the format fcomp writes against the one it wrote before (zstd with
  dictionaries and statistics), on a Table 2 response: time and size.
The metrics of 1 and 2 workers are compared bit for bit.
The machine's own ceiling, on table2 and table3: the sweep's simulate() calls, one after the
other, in a process of their own (nothing of a sweep: no workers, files or merge), once
alone and once as two such processes at the same moment; ceiling = the two alone times'
sum over the pair's longer wall time. It is what 2 cores give a perfectly parallel job of
that length here, against which a sweep's speed-up on 2 workers is measured.
Writes bench/results/sweep_speed.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))  # run_cost_ab, beside this file


#: The sweeps whose ceiling is measured, and their configs.
CEILING_CONFIGS = {"table2": "table2.toml", "table3": "table3.toml"}


def experiments() -> dict:
    from fcomp.experiment import config as cfg

    t2 = cfg.load(ROOT / "configs" / "table2.toml")
    t3 = cfg.load(ROOT / "configs" / "table3.toml")
    t3e = cfg.load(ROOT / "configs" / "table3.toml",
                   base={"solver.method": "rk4_lugre_exp", "solver.step": 5e-4})
    return {"table2": t2, "table3": t3, "table3_exp": t3e}


def one_sweep(exp, jobs: int):
    from fcomp.sweep import store
    from fcomp.sweep.runner import sweep

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        s = sweep(exp, out, jobs=jobs, backend="loky")  # workers, as measured before "auto"
        wall = time.perf_counter() - t0
        df, _ = store.read_table(s.out / "metrics.parquet")
    from fcomp.model.registry import METRIC_NAMES

    df = df.sort_values("run_hash").reset_index(drop=True)
    return wall, float(df["wall_time"].sum()), df[["run_hash", *METRIC_NAMES]]


def per_run_overhead(exp) -> float:
    from fcomp.sweep import store
    from fcomp.sweep.runner import run_one
    from fcomp.sim.simulate import simulate

    total = kernel = 0.0
    with tempfile.TemporaryDirectory() as out:
        for run in exp.runs:
            kernel += simulate(run.params).wall_time
            t0 = time.perf_counter()
            row, response, _ = run_one(run)
            if response is not None:  # as a sweep keeps it (fcomp.sweep.runner._Work.persist)
                store.write_response(Path(out), row["run_hash"], response)
            store.write_run(Path(out), row)
            total += time.perf_counter() - t0
    return 100 * (total / kernel - 1)


def per_run_parts(exp) -> dict[str, float]:
    """Median ms per run of each part of a run's cost, one run after the other, in a
    process of its own: bench/run_cost_ab.py's breakdown of this checkout, whose
    "metrics_row" is the metrics and the row."""
    from run_cost_ab import child

    d = child(ROOT, len(exp.runs) - 1)  # the first run loads the kernel: not counted
    return {"kernel": d["kernel"], "simulate_rest": d["simulate_rest"],
            "metrics": d["metrics_row"], "response": d["response"], "row": d["row"]}


def response_formats(exp, reps: int = 30) -> dict[str, dict[str, float]]:
    """Time (median ms) and size (kB) of one Table 2 response file, as fcomp writes it and
    in the format it wrote before (zstd, with dictionaries and statistics), both written
    the same way (fcomp.sweep.store._small_write), so that the formats alone differ; and
    the floor of any file of its floats, an uncompressed Arrow IPC file (no encoding: the
    columns copied once into the file's buffer, which is written as fcomp writes its files,
    in one call)."""
    import numpy as np
    import pyarrow as pa

    from fcomp.sweep import store
    from fcomp.sim.metrics import RESPONSE_COLUMNS
    from fcomp.sim.simulate import simulate

    result = simulate(exp.runs[0].params)
    response = {k: result.data[k] for k in RESPONSE_COLUMNS}
    out = {}
    with tempfile.TemporaryDirectory() as d:
        def now(i):
            store.write_response(Path(d), f"now{i}", response)
            return store.response_dir(Path(d)) / f"now{i}.parquet"

        def before(i):  # the same write path, the former format's options
            path = Path(d) / f"before{i}.parquet"
            table = pa.table({k: np.asarray(v, dtype=float) for k, v in response.items()})
            store._small_write(table, path, compression="zstd")
            return path

        def floor(i):  # no encoding, no compression: one copy of the floats and one write
            import pyarrow.ipc as ipc

            path = Path(d) / f"floor{i}.arrow"
            table = pa.table({k: np.asarray(v, dtype=float) for k, v in response.items()})
            sink = pa.BufferOutputStream()
            with ipc.new_file(sink, table.schema) as writer:
                writer.write_table(table)
            # written as fcomp writes its files (atomically), the buffer itself: no copy
            store._write_bytes(sink.getvalue(), path)
            return path

        for name, write in (("now", now), ("before", before), ("floor", floor)):
            times = []
            for i in range(reps):
                t0 = time.perf_counter()
                path = write(i)
                times.append(time.perf_counter() - t0)
            out[name] = {"ms": 1e3 * statistics.median(times), "kB": path.stat().st_size / 1e3}
    return out


#: One process of the ceiling: loads the config, runs one simulate() (untimed: the kernel
#: loaded), says it is ready and waits for a line on stdin, then times every run's
#: simulate() and prints it.
CEILING_SCRIPT = """
import sys, time
from pathlib import Path
from fcomp.experiment import config
from fcomp.sim.simulate import simulate
params = [r.params for r in config.load(Path(sys.argv[1])).runs]
simulate(params[0])
print("ready", flush=True)
sys.stdin.readline()
t0 = time.perf_counter()
for p in params:
    simulate(p)
print(time.perf_counter() - t0, flush=True)
"""


def ceiling_walls(config: Path, processes: int) -> list[float]:
    """Wall times of ``processes`` ceiling processes that start their timed loops at once:
    each is told to go once all have loaded fcomp and the kernel."""
    procs = [subprocess.Popen([sys.executable, "-c", CEILING_SCRIPT, str(config)], cwd=ROOT,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for _ in range(processes)]
    for p in procs:
        assert p.stdout.readline().strip() == "ready"
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    return [float(p.communicate()[0]) for p in procs]


def report_time(results: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "fcomp.cli", "report", str(results)], check=True,
                   capture_output=True)
    return time.perf_counter() - t0


def markdown(d: dict) -> str:
    """Section 6 of docs/performance.md from bench/results/sweep_speed.json."""
    sw = d["sweeps"]
    label = {"table2": "table2 (Coulomb, rk4_events 1e-3)",
             "table3": "table3 (LuGre, rk4_events 2.5e-4)",
             "table3_exp": "table3_exp (LuGre, rk4_lugre_exp 5e-4)"}
    L = ["| sweep | runs | 1 worker [s] | 2 workers [s] | speed-up | the machine's ceiling "
         "| overhead on 2 workers | per-run overhead | metrics 1 = 2 workers |",
         "|---|---|---|---|---|---|---|---|---|"]
    for name, r in sw.items():
        ceil = f"{r['ceiling']:.2f}x" if "ceiling" in r else "-"
        L.append(f"| {label.get(name, name)} | {r['runs']} | {r['median_1']:.2f} | "
                 f"{r['median_2']:.2f} | {r['median_1'] / r['median_2']:.2f}x | {ceil} | "
                 f"{r['overhead_pct']:.1f} % | {r['per_run_overhead_pct']:.1f} % | "
                 f"{'bit-identical' if r['identical'] else 'DIFFERENT'} |")
    t3, t3e = sw["table3"], sw["table3_exp"]
    L += ["", f"- The Table 3 sweep with the paper's method takes {t3['median_2']:.1f} s on 2 "
          f"workers (target < 30 s), {t3['median_1'] / t3['median_2']:.2f}x less than on 1 "
          f"(target >= 1.8x); with the exponential bristle step {t3e['median_2']:.2f} s, "
          f"{d['table3_exp_speedup_2_workers']:.1f}x faster (target >= 5x)."]
    if "ceiling" in sw["table2"]:
        t2 = sw["table2"]
        L.append(f"- The machine's ceiling: two processes that only call simulate() for a "
                 f"sweep's runs, started at once, take {statistics.median(t2['ceiling_pair_s']):.2f} s "
                 f"on Table 2 where one after the other they take "
                 f"{statistics.median(t2['ceiling_alone_s']):.2f} s: 2 cores give a perfectly "
                 f"parallel job of this length {t2['ceiling']:.2f}x here "
                 f"({t3['ceiling']:.2f}x on Table 3), so a target of 1.8x on Table 2 is "
                 f"{'within' if t2['ceiling'] >= 1.8 else 'beyond'} what this machine gives. "
                 f"The sweeps reach {t2['median_1'] / t2['median_2'] / t2['ceiling']:.0%} "
                 f"(Table 2) and {t3['median_1'] / t3['median_2'] / t3['ceiling']:.0%} "
                 f"(Table 3) of it.")
    if "per_run_ms_table2" in d:
        p, f = d["per_run_ms_table2"], d["response_file"]
        L.append(f"- A Table 2 run, median ms: kernel {p['kernel']:.1f}, the rest of "
                 f"simulate() {p['simulate_rest']:.1f}, metrics {p['metrics']:.1f}, response "
                 f"file {p['response']:.1f}, row file {p['row']:.1f}. The response file as "
                 f"written now takes {f['now']['ms']:.1f} ms and {f['now']['kB']:.0f} kB, in "
                 f"the former format (zstd with dictionaries) {f['before']['ms']:.1f} ms and "
                 f"{f['before']['kB']:.0f} kB.")
        if "floor" in f:
            # shares of the kernel's time from per_run_parts' process; the floor scales the
            # response file by its time against the file as written, both timed here
            left = 100 * (0.1 - (p["simulate_rest"] + p["metrics"] + p["row"]) / p["kernel"])
            share = 100 * p["response"] / p["kernel"]
            floor = share * f["floor"]["ms"] / f["now"]["ms"]
            used = 10.0 - left
            budget = (f"leaves a Table 2 run's response file {left:.1f} % of the kernel's "
                      f"time after the rest of simulate(), the metrics and the row file"
                      if left > 0 else
                      f"is passed on a Table 2 run before its response file: the rest of "
                      f"simulate(), the metrics and the row file take {used:.1f} % of the "
                      f"kernel's time")
            L.append(f"- Issue 23's bound, a fixed cost within 10 % of the kernel's time, "
                     f"{budget}; the response file as written takes {share:.1f} % (both "
                     f"in the process of the breakdown above). The cheapest file of the response's floats, "
                     f"uncompressed Arrow IPC ({f['floor']['kB']:.0f} kB: no encoding, the "
                     f"columns copied once into the file's buffer and written in one call), "
                     f"takes {f['floor']['ms']:.2f} ms where the file as written takes "
                     f"{f['now']['ms']:.2f} ms, timed one after the other in one process; "
                     f"in the breakdown's terms it would take {floor:.1f} %: "
                     + ("within the bound, at the floor's size." if floor <= left
                        else "the bound is out of reach on Table 2 while each run keeps its "
                        "response on disk (for fcomp show, and to measure a row again under "
                        "new metric conventions without running it)."))
    if "report_s" in d:
        L.append(f"- `fcomp report results` (both paper tables, in a new process, imports "
                 f"included): median {statistics.median(d['report_s']):.2f} s (target < 2 s).")
    if "date" in d:
        load = d["load"]
        L.append(f"- Measured {d['date']}, load average {load[0]:.2f} / {load[1]:.2f} / "
                 f"{load[2]:.2f} (1 / 5 / 15 min) at the start, {load[3]:.2f} / "
                 f"{load[4]:.2f} / {load[5]:.2f} at the end.")
    if d.get("history"):
        L += ["- The machine's speed moves these figures as much as a change of the code "
              "does: the ceiling's simulate() calls of Table 3, one process after the "
              "other, are its own speed at the moment. Earlier measurements and this one:",
              "", "  | measured | Table 2, 2 workers [s] | Table 3, 2 workers [s] | "
              "Table 3's simulate() calls, one process after the other [s] |",
              "  |---|---|---|---|"]
        for h in [*d["history"], headline(d)]:
            L.append(f"  | {h['date']} | {h['table2_2']:.2f} | {h['table3_2']:.2f} | "
                     f"{h['table3_alone']:.2f} |")
    return "\n".join(L)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    load_start = os.getloadavg()
    from fcomp.sim.warm import warm_up

    warm_up(None, {"rk4", "rk4_events"})  # both kernels in this process, for 1 worker
    exps = experiments()
    # the 2 workers started once, untimed: every 2-worker median is of sweeps whose
    # workers are up (their start is bench/sweep_backend.py's)
    import dataclasses

    one_sweep(dataclasses.replace(exps["table2"], runs=exps["table2"].runs[:2]), 2)
    wall = {(n, j): [] for n in exps for j in (1, 2)}
    busy = {(n, j): [] for n in exps for j in (1, 2)}
    identical = {}
    ceiling = {n: {"alone": [], "pair": []} for n in CEILING_CONFIGS}
    per_run = {n: [] for n in exps}
    for _ in range(args.repeat):
        for name, exp in exps.items():
            per_run[name].append(per_run_overhead(exp))
    for _ in range(args.repeat):
        for name, exp in exps.items():
            frames = {}
            for jobs in (1, 2):
                w, k, frames[jobs] = one_sweep(exp, jobs)
                wall[name, jobs].append(w)
                busy[name, jobs].append(k)
            same = frames[1].equals(frames[2])
            identical[name] = identical.get(name, True) and same
            if name in CEILING_CONFIGS:
                path = ROOT / "configs" / CEILING_CONFIGS[name]
                ceiling[name]["alone"].append(sum(ceiling_walls(path, 1) +
                                                  ceiling_walls(path, 1)))
                ceiling[name]["pair"].append(max(ceiling_walls(path, 2)))
    out = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "repeat": args.repeat,
           "sweeps": {},
           "per_run_ms_table2": per_run_parts(exps["table2"]),
           "response_file": response_formats(exps["table2"])}
    print(f"median of {args.repeat} interleaved repetitions")
    print("| sweep | runs | 1 worker [s] | 2 workers [s] | speed-up | overhead on 2 workers "
          "| per-run overhead | metrics 1 = 2 workers |")
    print("|---|---|---|---|---|---|---|---|")
    for name, exp in exps.items():
        m1, m2 = statistics.median(wall[name, 1]), statistics.median(wall[name, 2])
        k2 = statistics.median(busy[name, 2])
        over = 100 * (m2 * 2 / k2 - 1)
        out["sweeps"][name] = {"runs": len(exp.runs), "wall_1": wall[name, 1],
                               "wall_2": wall[name, 2], "median_1": m1, "median_2": m2,
                               "kernel_sum_2": k2, "overhead_pct": over,
                               "per_run_overhead_pct": statistics.median(per_run[name]),
                               "identical": identical[name]}
        if name in ceiling:
            c = ceiling[name]
            ratios = [a / b for a, b in zip(c["alone"], c["pair"])]
            out["sweeps"][name].update(ceiling_alone_s=c["alone"], ceiling_pair_s=c["pair"],
                                       ceiling=statistics.median(ratios))
            print(f"  {name}: the machine's ceiling on 2 cores {statistics.median(ratios):.2f}x "
                  f"(two alone {statistics.median(c['alone']):.2f} s, as a pair "
                  f"{statistics.median(c['pair']):.2f} s)")
        print(f"| {name} | {len(exp.runs)} | {m1:.2f} | {m2:.2f} | {m1 / m2:.2f}x | "
              f"{over:.1f} % | {statistics.median(per_run[name]):.1f} % | {'yes' if identical[name] else 'NO'} |")
    r3 = out["sweeps"]["table3"]["median_2"] / out["sweeps"]["table3_exp"]["median_2"]
    out["table3_exp_speedup_2_workers"] = r3
    print(f"table3 rk4 / rk4_lugre_exp on 2 workers: {r3:.1f}x")
    if (ROOT / "results" / "table2" / "metrics.parquet").exists():
        times = [report_time(ROOT / "results") for _ in range(args.repeat)]
        out["report_s"] = times
        print(f"fcomp report results (both tables, new process): median "
              f"{statistics.median(times):.2f} s")
    out["load"] = [round(x, 2) for x in (*load_start, *os.getloadavg())]
    path = ROOT / "bench" / "results" / "sweep_speed.json"
    out["history"] = history(json.loads(path.read_text())) if path.exists() else []
    path.write_text(json.dumps(out, indent=1))


def headline(d: dict) -> dict:
    """What a measurement says of the machine and the two paper tables: when, the 2-worker
    medians, and the ceiling's one-after-the-other time of Table 3's simulate() calls (the
    machine's own speed at that moment, nothing of a sweep in it)."""
    sw = d["sweeps"]
    return {"date": d.get("date", "2026-12-22 12:04 UTC"),  # the first file's commit time
            "table2_2": sw["table2"]["median_2"], "table3_2": sw["table3"]["median_2"],
            "table3_alone": statistics.median(sw["table3"]["ceiling_alone_s"])}


def history(previous: dict) -> list[dict]:
    """The headlines of the earlier measurements, the one being replaced last: the same
    sweeps move with the machine's state, which the ceiling's time shows."""
    return [*previous.get("history", []), headline(previous)]


if __name__ == "__main__":
    main()
