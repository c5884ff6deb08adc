"""How long fcomp takes to end after Ctrl-C in the middle of a long run.

    python bench/interrupt_latency.py [--repeat 5] [--dask]

Each case starts a command in a session of its own, waits until its long LuGre runs are
under way (a few seconds), then sends SIGINT to the whole process group, as a terminal
does on Ctrl-C, and takes the time until the command has exited (exit 130 expected; the
workers and the command's other children are checked to be gone). Cases: one
``fcomp run``; a sweep in one process; a sweep on two loky workers; with ``--dask``, a
sweep on a local Dask cluster. The repetitions of the cases are interleaved, so that they
share the machine's load, and the median and range are quoted. Writes
bench/results/interrupt_latency.json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FCOMP = Path(sys.executable).with_name("fcomp")

#: LuGre runs of some 20 s each (2e7 steps of 1e-5 s of the rk4 kernel): long enough that
#: the signal always comes in the middle of one.
LONG = """
name = "long"
[base]
"friction.model" = "lugre"
"observer.a_max" = 0.94
"solver.step" = 1e-5
"solver.horizon" = 200.0
"solver.log_interval" = 1e-2
[[sweep]]
"observer.k" = [1, 2, 3, 4]
[table]
rows = ["observer.k"]
"""

#: Seconds from the start to the signal: the runs are under way by then (workers started).
SETTLE_S = {"run": 4.0, "sequential": 4.0, "loky": 8.0, "dask": 14.0}


def _command(case: str, cfg: Path, out: Path) -> list[str]:
    if case == "run":
        return [str(FCOMP), "run", str(cfg), "--set", "observer.k=1"]
    backend = {"sequential": ["--backend", "sequential"],
               "loky": ["--backend", "loky", "--jobs", "2"],
               "dask": ["--backend", "dask", "--jobs", "2"]}[case]
    return [str(FCOMP), "sweep", str(cfg), "--out", str(out), "--quiet", "--force", *backend]


def once(case: str, cfg: Path, out: Path) -> tuple[float, int, str]:
    """(seconds from SIGINT to exit, exit code, stderr) of one interrupted command."""
    proc = subprocess.Popen(_command(case, cfg, out), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    time.sleep(SETTLE_S[case])
    if proc.poll() is not None:
        raise RuntimeError(f"{case}: ended before the signal: {proc.stderr.read()}")
    start = time.perf_counter()
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(timeout=120)
    took = time.perf_counter() - start
    err = proc.stderr.read()
    time.sleep(0.5)
    left = _running(proc.pid)  # a worker, a resource tracker, ... still running: a failure
    if left:
        os.killpg(proc.pid, signal.SIGKILL)
        err += f"\n(processes of the group still running: {left})"
    return took, proc.returncode, err


def _running(pgid: int) -> list[str]:
    """The processes of group ``pgid`` that still run (not those that have ended but wait
    to be reaped: a container's first process may take seconds to reap them)."""
    out = subprocess.run(["ps", "-o", "stat=,args=", "-g", str(pgid)], capture_output=True,
                         text=True).stdout
    return [line.split(None, 1)[-1] for line in out.splitlines()
            if line.strip() and not line.lstrip().startswith("Z")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--dask", action="store_true", help="also a local Dask cluster")
    args = ap.parse_args()
    cases = ["run", "sequential", "loky"] + (["dask"] if args.dask else [])
    times: dict[str, list[float]] = {c: [] for c in cases}
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "long.toml"
        cfg.write_text(LONG)
        for _ in range(args.repeat):
            for case in cases:
                took, code, err = once(case, cfg, Path(tmp) / "out")
                lines = [line for line in err.splitlines() if line.strip()]
                if code != 130 or len(lines) != 1:
                    raise RuntimeError(f"{case}: exit {code}, stderr:\n{err}")
                times[case].append(took)
                print(f"{case}: {took:.3f} s", flush=True)
    result = {c: {"median_s": round(statistics.median(t), 3), "min_s": round(min(t), 3),
                  "max_s": round(max(t), 3), "n": len(t)} for c, t in times.items()}
    result["load_average"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(result, indent=2))
    (ROOT / "bench" / "results" / "interrupt_latency.json").write_text(
        json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
