"""The ``fcomp`` command line: a thin typer layer over fcomp's library API.

Exit codes: 0 success, 1 some runs failed (or the reproduction check regressed), 2 a usage
or config error (one line on stderr naming the file and key, never a traceback), 130 when
interrupted (finished runs are kept; rerun the command to resume).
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


@contextlib.contextmanager
def _terminate_as_interrupt():
    """While a sweep runs, SIGTERM ends it like Ctrl-C (finished runs are kept); after it,
    the previous handling is back, so a late SIGTERM during shutdown is no traceback."""
    def handler(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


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
    responses: Annotated[bool, typer.Option(
        help="Keep each run's response (about 1 MB a run), so that changed metrics.* "
             "re-measure instead of re-simulating; --no-responses for large sampled sweeps.")] = True,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
) -> None:
    """Run every simulation of CONFIG and write OUT/<name>/metrics.parquet and table.parquet.

    Example: fcomp sweep configs/table3.toml --out results --jobs 2
    """
    from fcomp import config as cfg
    from fcomp.errors import ParameterError
    from fcomp.runner import sweep as run_sweep

    try:
        exp = cfg.load(config)
        with _terminate_as_interrupt(), warnings.catch_warnings():
            # on an interrupt joblib warns that the runs in flight were cancelled; the
            # one-line message below says what happened to them
            warnings.filterwarnings("ignore", message=r".*tasks .*(cancelled|not used)",
                                    category=UserWarning)
            summary = _with_progress(
                lambda progress: run_sweep(exp, out, jobs=jobs, backend=backend, force=force,
                                           timeseries=timeseries, scheduler=scheduler,
                                           progress=progress, responses=responses), quiet)
    except ParameterError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        _fail("interrupted; finished runs are kept, rerun the same command to resume", 130)
    measured = f"{summary.remeasured} re-measured (not run), " if summary.remeasured else ""
    typer.echo(f"{summary.total} runs: {summary.ran} ran, {measured}{summary.skipped} already "
               f"done, {len(summary.failed)} failed; {summary.wall_time:.1f} s -> {summary.out}")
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
def tune(
    config: Annotated[Path, typer.Argument(help="Experiment config (TOML); every run is a cell.")],
    param: Annotated[str, typer.Option(help="The parameter to tune, e.g. predictor.N.")],
    bounds: Annotated[tuple[float, float], typer.Option(help="LOW HIGH of the search.")],
    log: Annotated[bool, typer.Option("--log", help="Search in log10 of the parameter.")] = False,
    objective: Annotated[str, typer.Option(
        help="A metric to minimise (settling_time, rise_time, iae, ...) or 'stable' for "
             "the largest value at which the run stays bounded and settles.")] = "settling_time",
    grid: Annotated[int, typer.Option(help="Points of the coarse grid.")] = 9,
    xtol: Annotated[Optional[float], typer.Option(
        help="Tolerance of the refinement or bisection, in the search variable (log10 "
             "units with --log); default 1e-3 of the search interval.")] = None,
    where: Annotated[list[str], typer.Option(
        help="Only the runs with this axis value, key=value (repeatable; the same key "
             "twice: either value).")] = [],
    out: Annotated[Path, typer.Option(help="Results directory.")] = Path("results"),
    jobs: Annotated[int, typer.Option(help="Parallel workers.")] = 2,
    backend: Annotated[str, typer.Option(help="loky, threading, sequential or dask.")] = "loky",
    scheduler: Annotated[Optional[str], typer.Option(help="Dask scheduler address.")] = None,
    force: Annotated[bool, typer.Option(help="Rerun evaluations already done.")] = False,
    format: Annotated[str, typer.Option("--format", help="text, markdown or csv.")] = "text",
    quiet: Annotated[bool, typer.Option(help="No progress display.")] = False,
) -> None:
    """Tune one parameter for every cell of CONFIG; writes OUT/<name>/tuned.parquet.

    A coarse grid, then a bounded scalar refinement (or, with --objective stable, a
    bisection on the stability boundary). Evaluations are kept under OUT/<name>/runs/, so
    a rerun resumes. Example: fcomp tune configs/table2.toml --param predictor.N --bounds
    0.1 1000 --log --objective settling_time --where case=pade1
    """
    from fcomp import config as cfg
    from fcomp.errors import ParameterError
    from fcomp.overrides import parse_value
    from fcomp.tune import TuneSpec, select, tune as run_tune
    from fcomp.tune_report import FORMATS as TUNE_FORMATS, render_tuned

    if format not in TUNE_FORMATS:
        _fail(f"--format: unknown format {format!r}; allowed: {', '.join(TUNE_FORMATS)}")
    try:
        chosen: dict[str, list] = {}
        for item in where:
            if "=" not in item:
                raise ParameterError(f"--where {item!r}: expected key=value")
            key, value = (part.strip() for part in item.split("=", 1))
            parsed = parse_value(value)
            chosen.setdefault(key, []).extend(parsed if isinstance(parsed, list) else [parsed])
        exp = select(cfg.load(config), chosen)
        spec = TuneSpec(param, bounds[0], bounds[1], log=log, objective=objective, grid=grid,
                        xtol=xtol)

        def progress(round_: int, done: int, total: int) -> None:
            if not quiet and sys.stderr.isatty():
                typer.echo(f"\rround {round_}: {done}/{total} evaluations", err=True, nl=False)

        with _terminate_as_interrupt(), warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r".*tasks .*(cancelled|not used)",
                                    category=UserWarning)
            summary = run_tune(exp, spec, out, jobs=jobs, backend=backend,
                               scheduler=scheduler, force=force, progress=progress)
    except ParameterError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        _fail("interrupted; finished evaluations are kept, rerun the same command to resume",
              130)
    if not quiet and sys.stderr.isatty():
        typer.echo("", err=True)
    typer.echo(render_tuned(summary.table, summary.meta, format))
    typer.echo(f"{len(summary.table)} cells: {summary.evaluations} evaluations "
               f"({summary.ran} simulated) in {summary.rounds} rounds, "
               f"{summary.wall_time:.1f} s -> {summary.out / 'tuned.parquet'}",
               err=format == "csv")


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
    from fcomp.tune_report import find_tuned

    if not find_results(results) and not find_tuned(results):
        _fail(f"{results}: no metrics.parquet or tuned.parquet found "
              "(run fcomp sweep or fcomp tune first)")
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
    result = simulate(params)
    metrics = result_metrics(result, conventions)
    out = {"status": result.status, **metrics, "wall_time": result.wall_time}
    if json_out:
        typer.echo(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v)
                               for k, v in out.items()}))
    else:
        for k, v in out.items():
            typer.echo(f"{k:>14}: {v:.6g}" if isinstance(v, float) else f"{k:>14}: {v}")
    try:
        if timeseries is not None:
            result.to_pandas().to_parquet(timeseries)
        if plot is not None:
            _plot_run(result, plot)
    except (OSError, ValueError) as exc:
        _fail(f"cannot write output: {exc}")
    if result.status != "ok":
        raise typer.Exit(1)


def _plot_run(result, path: Path) -> None:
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
    fig.savefig(path, dpi=110)


@app.command("plot")
def plot_cmd(
    config: Annotated[Path, typer.Argument(
        help="A plot config (configs/fig*.toml), or a tuning result (tuned.parquet or its directory).")],
    out: Annotated[Optional[Path], typer.Option(
        help="PNG path; default results/<name>.png (tuning: tuned.png beside tuned.parquet)")] = None,
) -> None:
    """Redraw a figure (the paper's Figures 6-9) from a plot config as a PNG; or, given a
    tuning result (OUT/<name>/ or its tuned.parquet), the objective against the tuned
    parameter for each cell.

    Example: fcomp plot configs/fig6.toml --out results/fig6.png
    """
    from fcomp import config as cfg
    from fcomp.errors import ParameterError
    from fcomp.plot import figure

    if config.suffix == ".parquet" or config.is_dir():
        from fcomp.tune_plot import tuning_figure

        try:
            default = (config.parent if config.suffix == ".parquet" else config) / "tuned.png"
            path = tuning_figure(config, out or default)
        except ParameterError as exc:
            _fail(str(exc))
        except (OSError, ValueError) as exc:
            _fail(f"cannot write the figure: {exc}")
        typer.echo(f"wrote {path}")
        return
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
