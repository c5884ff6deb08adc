"""Start-up cost of the command line: CPU time of ``fcomp --help`` and of every
``fcomp COMMAND --help`` against ``python -c "import typer, rich"``.

    python bench/cli_startup.py [--repeat 9]

Each command runs in a fresh process; its CPU time (user + system, from the children's
resource usage) is taken per run, the runs of all commands interleaved so that they share
the machine's load, and the median quoted. The target (issue 13): every --help within
0.3 s of CPU of the bare typer + rich import. For scale, the help of a two-command typer app
that imports nothing else, with typer's default rich help (fcomp's help is plain text:
typer's rich rendering alone costs about 0.15 s of CPU, rich.markdown and markdown_it). Writes bench/results/cli_startup.json.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = ("sweep", "run", "report", "check", "plot", "configs", "clean")
TARGET_S = 0.3

#: The floor: what typer itself costs to build and render the help of a tiny app.
MINIMAL = """
import typer
app = typer.Typer()
@app.command()
def hello(name: str = "x", count: int = 1):
    "Say hello."
@app.command()
def bye():
    "Say bye."
app(["hello", "--help"])
"""


def cpu_of(argv: list[str]) -> float:
    """CPU seconds (user + system) of one child process running ``argv``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args()
    py = sys.executable
    fcomp = [py, "-m", "fcomp"]
    cases = {"python -c 'import typer, rich'": [py, "-c", "import typer, rich"],
             "a two-command typer app, --help": [py, "-c", MINIMAL],
             "fcomp --help": [*fcomp, "--help"],
             "fcomp --version": [*fcomp, "--version"]}
    cases |= {f"fcomp {c} --help": [*fcomp, c, "--help"] for c in COMMANDS}
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.repeat):
        for name, argv in cases.items():
            times[name].append(cpu_of(argv))
    medians = {k: statistics.median(v) for k, v in times.items()}
    base = medians["python -c 'import typer, rich'"]
    print(f"CPU seconds, median of {args.repeat} ({sys.version.split()[0]}):\n")
    print("| command | CPU s | over typer + rich |")
    print("|---|---|---|")
    for name, t in medians.items():
        print(f"| {name} | {t:.3f} | {t - base:+.3f} |")
    worst = max(t - base for k, t in medians.items() if k.startswith("fcomp"))
    print(f"\nlargest excess {worst:.3f} s; target {TARGET_S} s: "
          f"{'met' if worst < TARGET_S else 'NOT met'}")
    out = ROOT / "bench" / "results" / "cli_startup.json"
    out.write_text(json.dumps({"repeat": args.repeat, "median_cpu_s": medians,
                               "baseline": base, "largest_excess_s": worst}, indent=1) + "\n")


if __name__ == "__main__":
    main()
