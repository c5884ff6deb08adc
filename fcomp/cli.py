"""The ``fcomp`` command line: a thin typer layer over fcomp's library API.

Exit codes: 0 success, 1 some runs failed (or the reproduction check regressed), 2 a usage
or config error, or a results directory that cannot be used (one line on stderr naming the
file and key or the path, never a traceback), 130 when interrupted (finished runs are kept;
rerun the command to resume). The console script (fcomp_entry) handles an interrupt while
the modules load; each command that writes handles it while it works (:func:`_interrupts`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import sys
import warnings
from pathlib import Path
from typing import Annotated, Optional

import typer

from fcomp import __version__

app = typer.Typer(
    help="Simulate, sweep and reproduce adaptive friction compensation with measurement delay.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"fcomp: {message}", err=True)
    raise typer.Exit(code)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"fcomp {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """fcomp: the paper's Figure 1 closed loop, its sweeps and its tables."""


#: Signals that end a command like Ctrl-C: a kill, a closed terminal.
_STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


@contextlib.contextmanager
def _interrupts(message: str = "interrupted"):
    """While a command works, Ctrl-C, SIGTERM and SIGHUP raise KeyboardInterrupt (so that
    files being written are removed and workers stopped), which ends the command with one
    line and exit 130. A signal ignored on entry (nohup) stays ignored; afterwards the
    previous handling is back, so a late signal during shutdown is no traceback."""
    def handler(signum, frame):
        raise KeyboardInterrupt

    previous = {signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler)}
    for sig in _STOP_SIGNALS:
        if signal.getsignal(sig) is not signal.SIG_IGN:
            previous[sig] = signal.signal(sig, handler)
    try:
        yield
    except KeyboardInterrupt:
        _fail(message, 130)
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)


@contextlib.contextmanager
def _one_line_warnings():
    """Warnings about stored files (fcomp.errors.RunFileWarning) as one line each on stderr;
    joblib's warning that the runs in flight were cancelled left out (the interrupt's own
    line says what happened to them)."""
    from fcomp.errors import RunFileWarning

    def show(message, category, filename, lineno, file=None, line=None):
        typer.echo(f"fcomp: warning: {message}", err=True)

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*tasks .*(cancelled|not used)",
                                category=UserWarning)
        warnings.simplefilter("always", RunFileWarning)
        warnings.showwarning = show
        yield


@app.command()
def sweep(
    config: Annotated[Path, typer.Argument(help="Experiment config (TOML).")],
    out: Annotated[Path, typer.Option(help="Results directory.")] = Path("results"),
    jobs: Annotated[int, typer.Option(help="Parallel workers.")] = 2,
    backend: Annotated[str, typer.Option(help="loky, threading, sequential or dask.")] = "loky",
    scheduler: Annotated[Optional[str], typer.Option(
        help="Dask scheduler address tcp://HOST:PORT (or $FCOMP_SCHEDULER); "
             "without it --backend dask starts a local cluster.")] = None,
    force: Annotated[bool, typer.Option(help="Rerun runs already done.")] = False,
    timeseries: Annotated[bool, typer.Option(help="Also store every run's time series.")] = False,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
) -> None:
    """Run every simulation of CONFIG and write OUT/<name>/metrics.parquet and table.parquet.

    Example: fcomp sweep configs/table3.toml --out results --jobs 2
    """
    from fcomp import config as cfg
    from fcomp.errors import ParameterError
    from fcomp.runner import sweep as run_sweep

    with _interrupts("interrupted; finished runs are kept, rerun the same command to resume"):
        try:
            exp = cfg.load(config)
            with _one_line_warnings():
                summary = _with_progress(
                    lambda progress: run_sweep(exp, out, jobs=jobs, backend=backend,
                                               force=force, timeseries=timeseries,
                                               scheduler=scheduler, progress=progress), quiet)
        except ParameterError as exc:
            _fail(str(exc))
    measured = f"{summary.remeasured} re-measured (not run), " if summary.remeasured else ""
    others = f"{summary.others} done by another sweep, " if summary.others else ""
    typer.echo(f"{summary.total} runs: {summary.ran} ran, {measured}{others}{summary.skipped} "
               f"already done, {len(summary.failed)} failed; {summary.wall_time:.1f} s -> "
               f"{summary.out}")
    for line in summary.failed:
        typer.echo(f"  failed {line}", err=True)
    if summary.failed:
        raise typer.Exit(1)


def _with_progress(fn, quiet: bool):
    if quiet or not sys.stderr.isatty():
        return fn(None)
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TimeRemainingColumn(), transient=True) as bar:
        task = bar.add_task("runs", total=None)

        def progress(done: int, total: int, row: dict) -> None:
            bar.update(task, completed=done, total=total)

        return fn(progress)


@app.command()
def report(
    results: Annotated[Path, typer.Argument(help="A results directory (or one sweep's).")],
    format: Annotated[str, typer.Option("--format", help="text, markdown, csv or latex.")] = "text",
) -> None:
    """Print every result under RESULTS in the paper's layout, beside the paper's values.

    Example: fcomp report results --format markdown
    """
    from fcomp.errors import ParameterError
    from fcomp.report import FORMATS, find_results, report as make_report

    if format not in FORMATS:
        _fail(f"--format: unknown format {format!r}; allowed: {', '.join(FORMATS)}")
    if not find_results(results):
        _fail(f"{results}: no metrics.parquet found (run fcomp sweep first)")
    try:
        text = make_report(results, format)
    except ParameterError as exc:
        _fail(str(exc))
    typer.echo(text)


@app.command()
def check(
    results: Annotated[Path, typer.Argument(help="Results to check against the paper.")],
    baseline: Annotated[Optional[Path], typer.Option(
        help="Committed results: fail when a cell inside tolerance there falls outside.")] = None,
    all_cells: Annotated[bool, typer.Option(
        "--all", help="List every cell, not only those outside tolerance.")] = False,
) -> None:
    """Compare every cell with the published tables (tolerance 0.05 s, 0.01 on values).

    Example: fcomp check /tmp/new --baseline results
    """
    from fcomp.errors import ParameterError
    from fcomp.reproduce import check as run_check

    try:
        lines, regressions = run_check(results, baseline, every=all_cells)
    except (FileNotFoundError, ParameterError) as exc:
        _fail(str(exc))
    typer.echo("\n".join(lines))
    if regressions:
        raise typer.Exit(1)


@app.command()
def run(
    config: Annotated[Optional[Path], typer.Argument(help="Optional config whose [base] to use.")] = None,
    set_: Annotated[list[str], typer.Option("--set", help="key=value override, repeatable.")] = [],
    json_out: Annotated[bool, typer.Option("--json", help="Print metrics as JSON.")] = False,
    plot: Annotated[Optional[Path], typer.Option(help="Save a PNG of x, u, e, e_v.")] = None,
    timeseries: Annotated[Optional[Path], typer.Option(help="Save the time series (Parquet).")] = None,
) -> None:
    """One simulation with overrides; prints its metrics.

    Example: fcomp run --set friction.model=lugre --set observer.k=3 --set solver.step=1e-5
    """
    from fcomp import config as cfg
    from fcomp.errors import ParameterError
    from fcomp.metrics import result_metrics
    from fcomp.overrides import parse_sets
    from fcomp.simulate import simulate

    try:
        params, conventions = cfg.single(config, parse_sets(set_))
    except ParameterError as exc:
        _fail(str(exc))
    for option, path in (("--timeseries", timeseries), ("--plot", plot)):
        if path is not None and not os.access(path.resolve().parent, os.W_OK):
            _fail(f"{option} {path}: directory {path.resolve().parent} is not writable "
                  "or does not exist")  # before the run, not after it
    with _interrupts():
        result = simulate(params)
        _run_outputs(result, timeseries, plot)
    metrics = result_metrics(result, conventions)
    out = {"status": result.status, **metrics, "wall_time": result.wall_time}
    if json_out:
        typer.echo(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v)
                               for k, v in out.items()}))
    else:
        for k, v in out.items():
            typer.echo(f"{k:>14}: {v:.6g}" if isinstance(v, float) else f"{k:>14}: {v}")
    if result.status != "ok":
        raise typer.Exit(1)


def _run_outputs(result, timeseries: Optional[Path], plot: Optional[Path]) -> None:
    """The files of ``fcomp run``, each written whole or not at all (fcomp.store)."""
    from fcomp import store
    from fcomp.errors import OutputError

    try:
        if timeseries is not None:
            store.write_parquet(timeseries, result.data)
        if plot is not None:
            with store.atomic_file(plot) as fh:
                _plot_run(result, fh)
    except OutputError as exc:
        _fail(str(exc))


def _plot_run(result, fh) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 8), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    axes[0].plot(result.t, result["r"], "k--", lw=0.8, label="r")
    axes[0].plot(result.t, result["x"], label="x")
    axes[0].plot(result.t, result["x_o"], label="x_o")
    axes[1].plot(result.t, result["u"], label="u")
    axes[2].plot(result.t, result["e"], label="e = a_c - a_hat")
    axes[3].plot(result.t, result["e_v"], label="e_v = v - v_hat")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.savefig(fh, format="png", dpi=110)


@app.command("plot")
def plot_cmd(
    config: Annotated[Path, typer.Argument(help="A plot config (configs/fig*.toml).")],
    out: Annotated[Optional[Path], typer.Option(help="PNG path; default results/<name>.png")] = None,
) -> None:
    """Redraw a figure (the paper's Figures 6-9) from a plot config as a PNG.

    Example: fcomp plot configs/fig6.toml --out results/fig6.png
    """
    from fcomp import config as cfg
    from fcomp.errors import ParameterError
    from fcomp.plot import figure

    with _interrupts():
        try:
            exp = cfg.load(config)
            path = figure(exp, out or Path("results") / f"{exp.name}.png")
        except ParameterError as exc:
            _fail(str(exc))
        except (OSError, ValueError) as exc:
            _fail(f"cannot write the figure: {exc}")
    typer.echo(f"wrote {path}")


if __name__ == "__main__":  # pragma: no cover
    app()
