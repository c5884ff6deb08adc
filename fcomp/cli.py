"""The ``fcomp`` command line: a thin typer layer over fcomp's library API.

Exit codes: 0 success, 1 some runs failed (or the reproduction check regressed), 2 a usage
or config error, or a results directory that cannot be used (one line on stderr naming the
file and key or the path, never a traceback), 130 when interrupted (finished runs are kept;
rerun the command to resume). The console script (fcomp_entry) handles an interrupt while
the modules load; each command that writes handles it while it works (:func:`_interrupts`).

Only typer and the name registries are imported here: every command imports what it needs
(numba, pandas, pyarrow, matplotlib) inside itself, so that ``--help`` is instant
(bench/cli_startup.py measures it; tests/test_startup.py checks the imports).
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
from typing import Annotated, Literal, Optional

import typer

import fcomp
from fcomp.model.registry import BACKENDS, FIGURE_STYLES, METRIC_NAMES, REPORT_FORMATS

app = typer.Typer(
    help="Simulate, sweep and reproduce adaptive friction compensation with measurement delay.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)

#: Option types with a fixed set of values: help lists them, completion offers them.
Backend = Literal[BACKENDS]
ReportFormat = Literal[REPORT_FORMATS]
Metric = Literal[METRIC_NAMES]
FigureStyle = Literal[FIGURE_STYLES]
STYLE_HELP = "Figure style: screen, or paper for a column-width figure (3.5 in) at 300 dpi."
CONFIG_HELP = "Experiment config: a TOML file, or the name of a shipped one (fcomp configs)."


def _width(width: int | None) -> int:
    """``--width``, or the terminal's when it is not given (100 columns off a terminal)."""
    import shutil

    return shutil.get_terminal_size((100, 24)).columns if width is None else width


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"fcomp: {message}", err=True)
    raise typer.Exit(code)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"fcomp {fcomp.__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """fcomp: the paper's Figure 1 closed loop, its sweeps and its tables."""


#: Signals that end a command like Ctrl-C: a kill, a closed terminal.
_STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
#: Set by the program's entry points (fcomp_entry, python -m fcomp): an interrupted command
#: ends with os._exit once its files are cleaned up and its workers stopped, without the
#: interpreter's finalization, which takes 0.3-0.5 s after a kernel ran (not in tests,
#: which call the app in their own process).
EXIT_AT_ONCE = False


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
        if EXIT_AT_ONCE:
            typer.echo(f"fcomp: {message}", err=True)
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(130)
        _fail(message, 130)
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)


@contextlib.contextmanager
def _figure_errors():
    """A figure command's errors, each one line and exit 2: a refused parameter, or a
    figure file that cannot be written."""
    from fcomp.errors import ParameterError

    try:
        yield
    except ParameterError as exc:
        _fail(str(exc))
    except (OSError, ValueError) as exc:
        _fail(f"cannot write the figure: {exc}")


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


def _say_if_no_plain_run(specialise: bool | None, exp) -> None:
    """One line on stderr when --specialise is given to runs none of which it acts on."""
    from fcomp.sim.specialise import METHODS

    if specialise and not any(r.params.solver.method in METHODS for r in exp.runs):
        typer.echo("fcomp: --specialise changes nothing here: no run uses "
                   + " or ".join(sorted(METHODS)), err=True)


SPECIALISE_HELP = ("Run rk4 and rk4_lugre_exp on a kernel compiled for each run's model "
                   "choices: the same numbers, less time per step, a compile of some 20-25 s "
                   "for each combination of choices (cached); also FCOMP_SPECIALISE=1.")


@app.command()
def sweep(
    config: Annotated[str, typer.Argument(metavar="CONFIG", help=CONFIG_HELP, show_default=False)],
    out: Annotated[Path, typer.Option(help="Results directory.")] = Path("results"),
    jobs: Annotated[int, typer.Option(
        help="Parallel workers, as joblib's n_jobs: -1 all cores, -2 all but one.")] = 2,
    backend: Annotated[Backend, typer.Option(
        help="How the runs are spread; auto runs a small sweep in this process.")] = "auto",
    scheduler: Annotated[Optional[str], typer.Option(
        help="Dask scheduler address tcp://HOST:PORT (or $FCOMP_SCHEDULER); "
             "without it --backend dask starts a local cluster.")] = None,
    force: Annotated[bool, typer.Option(help="Rerun runs already done.")] = False,
    timeseries: Annotated[bool, typer.Option(help="Also store every run's time series.")] = False,
    only: Annotated[list[str], typer.Option(
        "--only", metavar="KEY=VALUE",
        help="Run only the runs with this case, axis or parameter value; repeatable "
             "(one key twice: either value).")] = [],
    set_: Annotated[list[str], typer.Option(
        "--set", metavar="KEY=VALUE",
        help="Replace a [base] value for the whole sweep (recorded in the results); "
             "repeatable.")] = [],
    sweep_: Annotated[list[str], typer.Option(
        "--sweep", metavar="KEY=V1,V2",
        help="Set a sweep axis to these values, or add it (as Hydra's multirun); it has the "
             "last word over [[override]] blocks; repeatable.")] = [],
    dry_run: Annotated[bool, typer.Option(
        "--dry-run", help="List the runs (labels, what varies, what is done) and exit.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress.")] = False,
    verbose: Annotated[bool, typer.Option(
        "--verbose", "-v", help="A line per finished run with its labels and metrics.")] = False,
    responses: Annotated[bool, typer.Option(
        help="Keep each run's response (about 0.1 MB a run), so that changed metrics.* "
             "re-measure instead of re-simulating; --no-responses for large sampled sweeps.")] = True,
    check_step: Annotated[bool, typer.Option(
        "--check-step", help="Also run every run at half its step: metrics.parquet gets each "
                             "metric's difference, the report marks the cells that move by "
                             "more than 0.01 s / 0.001.")] = False,
    check_conditioning: Annotated[bool, typer.Option(
        "--check-conditioning",
        help="Also run every run under perturbations no sensor resolves (half step, "
             "1e-12 to 1e-6 m/s of noise and +-1e-9 m/s of offset on v_o, the stiction reading "
             "toggled): "
             "metrics.parquet gets each metric's spread, the report prints the range of "
             "the cells that have no single value. 9 or 10 more runs per run.")] = False,
    specialise: Annotated[bool, typer.Option(
        "--specialise", help=SPECIALISE_HELP)] = False,
) -> None:
    """Run every simulation of CONFIG and write OUT/<name>/metrics.parquet and table.parquet.

    Progress, the summary and errors go to stderr.

    Example: fcomp sweep table3 --out results --only case=pade1 --dry-run;
    fcomp sweep table3 --out tmp --sweep observer.k=1,3,5
    """
    if quiet and verbose:
        _fail("--quiet and --verbose: choose one")
    with _interrupts("interrupted; finished runs are kept, rerun the same command to resume"):
        _sweep_command(config, out, jobs, backend, scheduler, force, timeseries, only, set_,
                       dry_run, quiet, verbose, responses, check_step, check_conditioning,
                       sweep_, specialise or None)


def _sweep_command(config, out, jobs, backend, scheduler, force, timeseries, only, set_,
                   dry_run, quiet, verbose, responses, check_step, check_conditioning=False,
                   sweep_=(), specialise=None) -> None:
    """The work of ``fcomp sweep`` (its options as they came in; ``specialise`` None: the
    environment's, fcomp.sim.specialise.ENV)."""
    from fcomp.experiment import config as cfg
    from fcomp.sweep.console import SweepProgress, dry_run as listing
    from fcomp.errors import ParameterError
    from fcomp.experiment.overrides import parse_only, parse_sets, parse_sweeps
    from fcomp.sweep.runner import check_runs, plan, sweep as run_sweep
    from fcomp.experiment.selection import select

    try:
        whole = cfg.load(config, base=parse_sets(set_) or None,
                         sweep=parse_sweeps(list(sweep_)) or None)
        selection = parse_only(only)
        exp = select(whole, selection)
        checks = check_runs(exp.runs, check_step, check_conditioning)
        if dry_run:
            from fcomp.sweep.backends import effective_jobs

            effective_jobs(jobs)  # a --jobs the sweep would refuse is refused here too
            states = plan(exp.runs, out / exp.name, force, timeseries).states()
            typer.echo(listing(exp, states, str(out / exp.name), len(whole.runs)))
            if checks:
                to_run = len(plan(checks, out / exp.name, force, timeseries).todo)
                what = ("perturbed runs (--check-conditioning)" if check_conditioning
                        else "runs at half the step (--check-step)")
                typer.echo(f"and {len(checks)} {what}, {to_run} to run")
            return
        _say_if_no_plain_run(specialise, exp)
        mode = "off" if quiet else "bar" if sys.stderr.isatty() else "plain"
        with _one_line_warnings(), SweepProgress(exp, mode, verbose, checks=checks) as shown:
            summary = run_sweep(whole, out, jobs=jobs, backend=backend, force=force,
                                timeseries=timeseries, scheduler=scheduler,
                                progress=shown.update, notify=shown.notify, only=selection,
                                responses=responses, check_step=check_step,
                                check_conditioning=check_conditioning, specialise=specialise)
    except ParameterError as exc:
        _fail(str(exc))
    typer.echo(_summary_line(summary, len(whole.runs)), err=True)
    for line in summary.failed:
        typer.echo(f"  failed {line}", err=True)
    if summary.failed:
        raise typer.Exit(1)


def _summary_line(s, of: int) -> str:
    """'10 runs: 10 ran, 0 already done, 0 failed; 2.1 s on 2 loky workers -> results/x'."""
    measured = f"{s.remeasured} re-measured (not run), " if s.remeasured else ""
    measured += f"{s.others} done by another sweep, " if s.others else ""
    measured += (f"{s.again} again (files removed or damaged meanwhile), "
                 if s.again else "")
    chosen = f" (selected from {of})" if of != s.total - s.checks else ""
    chosen += f" and {s.checks} {s.checks_are}" if s.checks else ""
    how = ("" if not s.backend else " in this process" if s.backend == "sequential"
           else " on dask" if s.backend == "dask" else f" on {s.workers} {s.backend} workers")
    return (f"{s.total - s.checks} runs{chosen}: {s.ran} ran, {measured}{s.skipped} already done, "
            f"{len(s.failed)} failed; {s.wall_time:.1f} s{how} -> {s.out}")


@app.command()
def tune(
    config: Annotated[str, typer.Argument(metavar="CONFIG", help=CONFIG_HELP + " Every run "
                                          "is a cell.", show_default=False)],
    param: Annotated[str, typer.Option(
        metavar="KEY", help="The parameter to tune, e.g. predictor.N.", show_default=False)],
    bounds: Annotated[tuple[float, float], typer.Option(
        metavar="LOW HIGH", help="The interval of the search.", show_default=False)],
    log: Annotated[bool, typer.Option("--log", help="Search in log10 of the parameter.")] = False,
    objective: Annotated[str, typer.Option(
        metavar="METRIC|stable",
        help="A metric to minimise (settling_time, rise_time, iae, ...) or 'stable' for "
             "the largest value at which the run stays bounded and settles.")] = "settling_time",
    grid: Annotated[int, typer.Option(metavar="N", help="Points of the coarse grid.")] = 9,
    xtol: Annotated[Optional[float], typer.Option(
        metavar="TOL", help="Tolerance of the refinement or bisection, in the search variable "
                            "(log10 units with --log); default 1e-3 of the search interval.",
        show_default=False)] = None,
    only: Annotated[list[str], typer.Option(
        "--only", metavar="KEY=VALUE",
        help="Tune only the cells with this case, axis or parameter value; repeatable "
             "(one key twice: either value).")] = [],
    where: Annotated[list[str], typer.Option(
        "--where", metavar="KEY=VALUE", hidden=True,
        help="Deprecated: the former name of --only.")] = [],
    out: Annotated[Path, typer.Option(metavar="DIR", help="Results directory.")] = Path("results"),
    jobs: Annotated[int, typer.Option(
        metavar="N", help="Parallel workers, as joblib's n_jobs: -1 all cores, -2 all but "
                          "one.")] = 2,
    backend: Annotated[Backend, typer.Option(
        help="How a round's evaluations are spread; auto runs a small round in this "
             "process.")] = "auto",
    scheduler: Annotated[Optional[str], typer.Option(
        metavar="TCP://HOST:PORT", help="Dask scheduler address; without it --backend dask "
                                        "starts a local cluster.")] = None,
    force: Annotated[bool, typer.Option(help="Rerun evaluations already done.")] = False,
    replace: Annotated[bool, typer.Option(
        "--replace", help="Replace a tuned.parquet of another search in OUT/<name> (without "
                          "it, such a file is refused; one of the same search is merged "
                          "by cell).")] = False,
    format: Annotated[ReportFormat, typer.Option("--format", help="Output format.")] = "text",
    width: Annotated[Optional[int], typer.Option(
        metavar="COLUMNS", help="Text: the width to fit (default: the terminal's, $COLUMNS, "
                                "else 100); 0 for no limit.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress.")] = False,
    verbose: Annotated[bool, typer.Option(
        "--verbose", "-v", help="A line per finished evaluation with its labels and "
                                "metrics.")] = False,
    specialise: Annotated[bool, typer.Option(
        "--specialise", help=SPECIALISE_HELP)] = False,
) -> None:
    """Tune one parameter for every cell of CONFIG; writes OUT/<name>/tuned.parquet.

    A coarse grid, then a bounded scalar refinement (or, with --objective stable, a
    bisection on the stability boundary). Evaluations are kept under OUT/<name>/runs/, so
    a rerun resumes; a second tuning of the same search adds its cells to tuned.parquet.
    Progress goes to stderr (a bar on a terminal, a line every few seconds otherwise).

    Example: fcomp tune table2 --param predictor.N --bounds 0.1 1000 --log --objective
    settling_time --only case=pade1 --out tmp
    """

    from fcomp.experiment import config as cfg
    from fcomp.sweep.console import TuneProgress
    from fcomp.errors import ParameterError
    from fcomp.experiment.overrides import parse_only
    from fcomp.experiment.selection import select
    from fcomp.studies.tune import TuneSpec, tune as run_tune
    from fcomp.report.tune_report import render_tuned
    from fcomp.studies.tuned import TUNED_FILE

    if quiet and verbose:
        _fail("--quiet and --verbose: choose one")
    if where:
        typer.echo("fcomp: --where is deprecated; use --only (it takes the same KEY=VALUE)",
                   err=True)
    width = _width(width)
    try:
        exp = select(cfg.load(config), parse_only([*only, *where]))
        spec = TuneSpec(param, bounds[0], bounds[1], log=log, objective=objective, grid=grid,
                        xtol=xtol)
        _say_if_no_plain_run(specialise, exp)
        mode = "off" if quiet else "bar" if sys.stderr.isatty() else "plain"
        with _interrupts("interrupted; finished evaluations are kept, rerun the same command "
                         "to resume"), _one_line_warnings(), \
                TuneProgress(exp, mode, verbose) as shown:
            summary = run_tune(exp, spec, out, jobs=jobs, backend=backend,
                               scheduler=scheduler, force=force, progress=shown.step,
                               notify=shown.notify, other="replace" if replace else "refuse",
                               specialise=specialise or None)
    except ParameterError as exc:
        _fail(str(exc))
    typer.echo(render_tuned(summary.table, summary.meta, format, width or None), nl=False)
    more = (f" ({summary.cells_in_file} cells in the file with those of a former tuning)"
            if summary.cells_in_file > len(summary.table) else "")
    typer.echo(f"{len(summary.table)} cells: {summary.evaluations} evaluations "
               f"({summary.ran} simulated) in {summary.rounds} rounds, "
               f"{summary.wall_time:.1f} s -> {summary.out / TUNED_FILE}{more}",
               err=format in ("csv", "latex"))
    if len(summary.table) and summary.table["value"].isna().all():  # as when runs fail
        _fail(f"no evaluation of any of the {len(summary.table)} cells ended ok (diverged or "
              f"failed{', or none was stable' if objective == 'stable' else ''}): nothing "
              "tuned", 1)


@app.command()
def report(
    results: Annotated[Path, typer.Argument(
        metavar="RESULTS", help="A results directory (or one sweep's), or a tuning result: "
                                "any file fcomp tune wrote, or a directory of them.")],
    format: Annotated[ReportFormat, typer.Option("--format", help="Output format.")] = "text",
    width: Annotated[Optional[int], typer.Option(
        help="Text: the width to fit (default: the terminal's, $COLUMNS, else 100); "
             "0 for no limit.")] = None,
) -> None:
    """Print every result under RESULTS in the paper's layout, beside the paper's values,
    then every tuning result there.

    Example: fcomp report results --format markdown
    """

    from fcomp.errors import ParameterError
    from fcomp.report.tables import find_results, report as make_report
    from fcomp.studies.tuned import find_tuned

    tunings = find_tuned(results)
    if results.is_file() and not tunings:
        _fail(f"{results}: not a tuning result (fcomp tune); for a sweep's tables give its "
              f"directory ({results.parent})")
    if not tunings and not find_results(results):
        _fail(f"{results}: no metrics.parquet or tuning result found "
              "(run fcomp sweep or fcomp tune first)")
    width = _width(width)
    try:
        text = make_report(results, format, width or None)
    except ParameterError as exc:
        _fail(str(exc))
    typer.echo(text, nl=False)
    _say_partial(results)


def _say_partial(results: Path) -> int:
    """A warning line for each table under ``results`` that lacks runs of its config; how
    many."""
    from fcomp.report.tables import find_results
    from fcomp.sweep.store import is_complete

    partial = [t for t in find_results(results) if not is_complete(t)]
    for t in partial:
        typer.echo(f"fcomp: warning: {t}: not every run of its config is in it (a sweep with "
                   "--only, or run files lost); the same sweep without --only completes it",
                   err=True)
    return len(partial)


@app.command()
def check(
    results: Annotated[Path, typer.Argument(
        metavar="RESULTS", help="Results to check against the paper.")],
    baseline: Annotated[Optional[Path], typer.Option(
        help="Committed results: fail when a cell inside tolerance there falls outside.")] = None,
    all_cells: Annotated[bool, typer.Option(
        "--all", help="List every cell, not only those outside tolerance.")] = False,
) -> None:
    """Compare every cell with the published tables (tolerance 0.05 s, 0.01 on values).

    Example: fcomp check new-results --baseline results
    """
    from fcomp.errors import ParameterError
    from fcomp.report.reproduce import check as run_check

    try:
        lines, regressions = run_check(results, baseline, every=all_cells)
    except (FileNotFoundError, ParameterError) as exc:
        _fail(str(exc))
    typer.echo("\n".join(lines))
    if _say_partial(results) or regressions:  # a partial table is no passed check
        raise typer.Exit(1)


@app.command()
def run(
    config: Annotated[Optional[str], typer.Argument(
        metavar="[CONFIG]", help="Optional config (a file or a shipped name) whose [base] to use.",
        show_default=False)] = None,
    case: Annotated[Optional[str], typer.Option(
        help="A [cases] preset of CONFIG; with --set of its axes, one table cell with its "
             "[[override]] blocks.")] = None,
    set_: Annotated[list[str], typer.Option(
        "--set", metavar="KEY=VALUE", help="Parameter override, repeatable.")] = [],
    json_out: Annotated[bool, typer.Option("--json", help="Print metrics as JSON.")] = False,
    plot: Annotated[Optional[Path], typer.Option(
        help="Save a figure of x, u, e, e_v (.png, .pdf or .svg), with the rise, the "
             "settling time and the band marked.")] = None,
    t_max: Annotated[Optional[float], typer.Option(
        "--t-max", metavar="SECONDS", help="--plot: end the time axis here (default: the "
                                           "transient and as long again).",
        show_default=False)] = None,
    whole: Annotated[bool, typer.Option(
        "--whole", help="--plot: the whole horizon on the time axis.")] = False,
    style: Annotated[FigureStyle, typer.Option(help="--plot: " + STYLE_HELP)] = "screen",
    timeseries: Annotated[Optional[Path], typer.Option(
        help="Save the time series (.parquet, .csv, or .mat for MATLAB).")] = None,
    specialise: Annotated[bool, typer.Option(
        "--specialise", help=SPECIALISE_HELP)] = False,
) -> None:
    """One simulation with overrides; prints its metrics.

    Example: fcomp run table2 --case heun --set observer.k=5 --set measurement.delay=0.3
    """
    from fcomp.experiment import config as cfg
    from fcomp.errors import ParameterError
    from fcomp.sim.metrics import result_metrics
    from fcomp.experiment.overrides import parse_sets
    from fcomp.report.plot import check_figure_path, run_figure
    from fcomp.sweep.provenance import provenance
    from fcomp.sim.simulate import simulate
    from fcomp.sweep.store import check_series_path, write_series

    if t_max is not None and whole:
        _fail("--t-max and --whole: choose one")
    if t_max is not None and not t_max > 0:
        _fail(f"--t-max: must be positive (got {t_max:g})")
    if plot is None and (t_max is not None or whole or style != "screen"):
        option = "--whole" if whole else "--t-max" if t_max is not None else "--style"
        _fail(f"{option}: shapes the figure of --plot; give --plot")
    try:
        sets = parse_sets(set_)
        params, conventions = cfg.single(config, sets, case)
        if timeseries is not None:
            check_series_path(timeseries)
        if plot is not None:
            check_figure_path(plot, "--plot")
    except ParameterError as exc:
        _fail(str(exc))
    for option, path in (("--timeseries", timeseries), ("--plot", plot)):
        if path is not None and not os.access(path.resolve().parent, os.W_OK):
            _fail(f"{option} {path}: directory {path.resolve().parent} is not writable "
                  "or does not exist")  # before the run, not after it
    title = ", ".join([config or "defaults", *([f"case {case}"] if case else []),
                       *(f"{k} = {v}" for k, v in sets.items())])
    with _interrupts():
        result = simulate(params, specialise=specialise or None)  # off: the environment's
        try:  # each file whole or not at all (fcomp.sweep.store.atomic_file)
            if timeseries is not None:
                from fcomp.sim.packing import LOG_MEANING

                write_series(timeseries, result.data,
                             {"run": title, "provenance": provenance(),
                              "params": params.model_dump(mode="json")},
                             units={name: unit for name, (_, unit) in LOG_MEANING.items()})
            if plot is not None:
                run_figure(result, plot, title, conventions,
                           math.inf if whole else t_max, style)
        except ParameterError as exc:  # OutputError: the file and the OS's reason
            _fail(str(exc))
        except (OSError, ValueError) as exc:
            _fail(f"cannot write output: {exc}")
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


@app.command("plot")
def plot_cmd(
    source: Annotated[str, typer.Argument(
        metavar="CONFIG|RESULTS",
        help="A plot config (a file or a shipped name, fig6 ... fig9), a sweep's results "
             "directory RESULTS/NAME to draw its metrics, or a tuning result (any file fcomp "
             "tune wrote, such as tuned.parquet, or its directory) to draw the objective "
             "against the tuned parameter.",
        show_default=False)],
    out: Annotated[Optional[Path], typer.Option(
        help="Figure file (.png, .pdf or .svg); default results/<name>.png for a config, "
             "RESULTS/NAME/<metric>-<x>.png for results, NAME.png beside a tuning result "
             "NAME.parquet.")] = None,
    metric: Annotated[Optional[Metric], typer.Option(help="Results: the metric to draw.")] = None,
    x: Annotated[Optional[str], typer.Option(
        "--x", help="Results: the parameter (or case) on the x axis.")] = None,
    y: Annotated[Optional[str], typer.Option(
        "--y", help="Results: a second parameter; draws a heat map.")] = None,
    hue: Annotated[Optional[str], typer.Option(
        help="Results: one line per value of this parameter (or case).")] = None,
    only: Annotated[list[str], typer.Option(
        "--only", metavar="KEY=VALUE", help="Results: only the runs with this value; repeatable.")] = [],
    logy: Annotated[bool, typer.Option(
        "--logy", help="Results: the metric on a log scale (a heat map's colours too).")] = False,
    style: Annotated[FigureStyle, typer.Option(help=STYLE_HELP)] = "screen",
) -> None:
    """Draw a figure: a plot config's runs (the paper's Figures 6-9), or a metric of a
    finished sweep against its parameters, without simulating again.

    Example: fcomp plot results/table2 --metric settling_time --x measurement.delay --hue case
    """
    from fcomp.studies.tuned import TUNED_FILE, find_tuned, is_tuning

    target = Path(source)
    tunings = ([target] if is_tuning(target) else [] if target.is_file()
               or not target.is_dir() or (target / "metrics.parquet").is_file()
               else find_tuned(target))
    if len(tunings) > 1:
        names = ", ".join(p.name if p.parent == target else str(p.relative_to(target))
                          for p in tunings)
        _fail(f"{source}: holds {len(tunings)} tuning results; name one: {names}")
    if tunings:
        from fcomp.report.tune_plot import tuning_figure

        tuned = tunings[0]
        for option, value in (("--metric", metric), ("--x", x), ("--y", y), ("--hue", hue),
                              ("--only", only), ("--logy", logy)):
            if value:
                _fail(f"{option}: draws a sweep's results; {tuned} is a tuning result (its "
                      "figure is the objective against the tuned parameter)")
        with _figure_errors():
            default = (tuned.parent / "tuned.png" if tuned.name == TUNED_FILE
                       else tuned.with_suffix(".png"))
            path = tuning_figure(tuned, out or default, style)
        typer.echo(f"wrote {path}")
        return
    with _figure_errors():
        if (target / "metrics.parquet").is_file() or target.suffix == ".parquet":
            from fcomp.experiment.overrides import parse_only
            from fcomp.report.sweep_plot import metric_figure, only_rows, read_metrics

            if metric is None or x is None:
                _fail(f"{source}: a results directory: give --metric and --x")
            df, meta, where = read_metrics(target)
            chosen = parse_only(only)
            df = only_rows(df, chosen)
            path = metric_figure(df, meta, metric, x, out or where / f"{metric}-{x}.png",
                                 hue=hue, y=y, logy=logy, only=chosen, style=style)
        else:
            from fcomp.experiment import config as cfg
            from fcomp.report.plot import figure

            for option, value in (("--metric", metric), ("--x", x), ("--y", y),
                                  ("--hue", hue), ("--only", only), ("--logy", logy)):
                if value:
                    _fail(f"{option}: draws a sweep's results; {source} is not a results "
                          "directory (RESULTS/NAME with a metrics.parquet)")
            exp = cfg.load(source)
            path = figure(exp, out or Path("results") / f"{exp.name}.png", style)
    typer.echo(f"wrote {path}")


@app.command("show")
def show_cmd(
    results: Annotated[Path, typer.Argument(
        metavar="RESULTS/NAME", help="A sweep's results directory (with metrics.parquet and "
                                     "responses/).", show_default=False)],
    only: Annotated[list[str], typer.Option(
        "--only", metavar="KEY=VALUE",
        help="Only the runs with this case, axis or parameter value; repeatable (one key "
             "twice: either value).")] = [],
    signals: Annotated[str, typer.Option(
        metavar="S1,S2", help="The signals, a panel each: x, e and r are in every stored "
                              "response; u, a_hat, v, ... when the sweep kept --timeseries.")
                       ] = "x,e",
    out: Annotated[Optional[Path], typer.Option(
        help="Figure file (.png, .pdf or .svg); default RESULTS/NAME/show-<signals>.png.",
        show_default=False)] = None,
    t_max: Annotated[Optional[float], typer.Option(
        "--t-max", metavar="SECONDS", help="End the time axis here (default: the slowest "
                                           "run's transient and as long again).",
        show_default=False)] = None,
    style: Annotated[FigureStyle, typer.Option(help=STYLE_HELP)] = "screen",
) -> None:
    """Overlay the stored responses of a sweep's runs (those --only selects, up to 12), a
    panel per signal, read from RESULTS/NAME without simulating again.

    Example: fcomp show tmp/table2 --only case=heun --only measurement.delay=0.2
    --signals x,e --out tmp/heun.png
    """
    from fcomp.experiment.overrides import parse_only
    from fcomp.report.show import parse_signals, show_figure

    if t_max is not None and not t_max > 0:
        _fail(f"--t-max: must be positive (got {t_max:g})")
    with _figure_errors():
        path = show_figure(results, out, parse_only(only), parse_signals(signals), t_max,
                           style)
    typer.echo(f"wrote {path}")


@app.command("clean")
def clean_cmd(
    results: Annotated[Path, typer.Argument(
        metavar="RESULTS", help="A results directory (or one sweep's).")],
    keep: Annotated[list[str], typer.Option(
        "--keep", metavar="CONFIG",
        help="Also keep the runs of this config (a file or a shipped name); repeatable.")] = [],
    delete: Annotated[bool, typer.Option(
        "--delete", help="Remove the files listed (without it, only list them).")] = False,
) -> None:
    """List (or --delete) the per-run files of runs that no sweep refers to: those not in
    a sweep's metrics.parquet, nor among the runs of a --keep config (older configs or
    fcomp versions, whose runs are never reused); and row files of the former format
    (runs/*.parquet), which no sweep reads.

    Example: fcomp clean results --delete
    """
    from fcomp.experiment import config as cfg
    from fcomp.sweep import outdir, store
    from fcomp.errors import ParameterError
    from fcomp.report.tables import find_results

    found = find_results(results)
    if not found:
        _fail(f"{results}: no metrics.parquet found (run fcomp sweep first)")
    try:
        kept = {r.run_hash for c in keep for r in cfg.load(c).runs}
        total_files = total_bytes = 0
        for table in found:
            out = table.parent
            outdir.check_links(out)  # runs/ or responses/ a link out of it: refused
            with outdir.Claims(out) as claims:
                if not claims.alone():  # its finished runs are not yet in metrics.parquet
                    typer.echo(f"fcomp: {out}: a sweep is writing into it; left as it is "
                               "(run fcomp clean again once it has ended)", err=True)
                    continue
                with outdir.locked(out):
                    old = store.unreferenced(out, store.referenced(out) | kept)
                    size = sum(p.stat().st_size for p in old)
                    if delete:
                        store.remove(old, out)
                    else:
                        for p in old:
                            typer.echo(str(p))
            total_files += len(old)
            total_bytes += size
    except ParameterError as exc:
        _fail(str(exc))
    what = "removed" if delete else "not referenced (--delete removes them)"
    typer.echo(f"{total_files} files, {total_bytes / 1e6:.1f} MB, {what}", err=True)


@app.command("params")
def params_cmd(
    prefix: Annotated[Optional[str], typer.Argument(
        metavar="[PREFIX]", help="A section (observer) or a dotted name (observer.k); "
                                 "default: every parameter.", show_default=False)] = None,
    json_schema: Annotated[bool, typer.Option(
        "--json-schema", help="Print the JSON Schema of a config file instead (for TOML "
                              "editors: taplo, Even Better TOML).")] = False,
    width: Annotated[Optional[int], typer.Option(
        help="The width to fit (default: the terminal's, $COLUMNS, else 100); 0 for no "
             "limit.")] = None,
) -> None:
    """List the parameters: default, unit, allowed values and description, as configs,
    --set and simulate() take them.

    Example: fcomp params observer; fcomp params --json-schema > fcomp-config.schema.json
    """

    from fcomp.model.catalog import listing
    from fcomp.experiment.schema import config_schema
    from fcomp.errors import ParameterError

    if json_schema:
        if prefix:
            _fail("--json-schema: describes a whole config file; give no PREFIX")
        typer.echo(json.dumps(config_schema(), indent=2))
        return
    width = _width(width)
    try:
        typer.echo(listing(prefix or "", width or None), nl=False)
    except ParameterError as exc:
        _fail(str(exc))


@app.command("info")
def info_cmd(
    file: Annotated[Path, typer.Argument(
        metavar="FILE", help="A result file: metrics.parquet, table.parquet, a tuning "
                             "result, a time series (.parquet or .mat).",
        show_default=False)],
    width: Annotated[Optional[int], typer.Option(
        help="The width to fit (default: the terminal's, $COLUMNS, else 100); 0 for no "
             "limit.")] = None,
) -> None:
    """Print what a result file is (its config, paper table, runs, columns) and what made
    it: the provenance record (fcomp and library versions, commit, date, host, OS, CPU,
    command).

    Example: fcomp info results/table3/metrics.parquet
    """

    from fcomp.errors import ParameterError
    from fcomp.report.info import describe

    width = _width(width)
    try:
        text = describe(file, width or None)
    except ParameterError as exc:
        _fail(str(exc).splitlines()[0])
    typer.echo(text, nl=False)


@app.command("configs")
def configs_cmd() -> None:
    """List the configs shipped with fcomp: their names (for sweep, run and plot) and
    descriptions.

    Example: fcomp configs
    """
    import tomllib

    from fcomp.experiment.config import shipped

    known = shipped()
    width = max(map(len, known))
    for name, path in known.items():
        try:
            description = tomllib.loads(path.read_text(encoding="utf-8")).get("description", "")
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            description = f"(unreadable: {exc})"
        typer.echo(f"{name:<{width}}  {description}")


if __name__ == "__main__":  # pragma: no cover
    app()
