"""What a sweep prints while it works, all on stderr: its progress, a line per finished run
(``--verbose``), numba's compile notice; and the listing of ``fcomp sweep --dry-run``.

Progress is a rich bar when stderr is a terminal, and otherwise (a log file, CI, a pipe) a
plain line every few seconds: runs done of the total, failed, elapsed, estimated time left.
The plain line keeps coming while nothing finishes (a kernel compiling, a long run), and
the estimate leaves out the time spent compiling (fcomp.sim.simulate.compile_notice, which the
progress takes over while it is shown: its compile line is printed as the progress's).
"""

from __future__ import annotations

import importlib
import math
import sys
import threading
import time
from typing import Any, Iterable, TextIO

from fcomp.experiment.conditioning import CHECK_LABEL
from fcomp.experiment.config import Experiment, Run
from fcomp.model.relevance import acting
from fcomp.experiment.selection import varying

#: Seconds between two plain progress lines (stderr not a terminal).
PLAIN_EVERY_S = 5.0


def _shown(value: Any) -> str:
    """A value as a listing shows it: floats in %g, booleans in TOML's spelling, - for a
    parameter that does not act on the run."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _short(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) and math.isfinite(value) else _shown(value)


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


def labels_text(labels: dict[str, Any]) -> str:
    return ", ".join(f"{k}={_shown(v)}" for k, v in labels.items())


def run_line(labels: dict[str, Any], row: dict[str, Any], metrics: tuple[str, ...]) -> str:
    """One finished run: '[labels] ok: rise_time 0.568, settling_time 1.21, ...'."""
    values = ", ".join(f"{m} {_short(row.get(m))}" for m in metrics)
    status = row.get("status", "?")
    tail = f" ({row['message']})" if status != "ok" and row.get("message") else ""
    return f"[{labels_text(labels)}] {status}: {values}{tail}"


class SweepProgress:
    """The progress and notify callbacks of fcomp.sweep.runner.sweep, drawn on ``stream``.

    ``mode``: "bar" (rich, for a terminal), "plain" (a line every PLAIN_EVERY_S) or "off";
    ``verbose`` adds a line per finished run with its labels and the config's table
    metrics (in every mode); ``checks``: the runs of --check-step or --check-conditioning."""

    def __init__(self, exp: Experiment, mode: str = "plain", verbose: bool = False,
                 stream: TextIO | None = None, every: float = PLAIN_EVERY_S,
                 checks: Iterable[Run] = ()):
        self.mode, self.verbose, self.every = mode, verbose, every
        self.stream = stream if stream is not None else sys.stderr
        self.labels = {r.run_hash: r.labels for r in exp.runs}
        # the half-step runs of --check-step (fcomp.experiment.stepcheck) show their step, the runs
        # of --check-conditioning their perturbation (fcomp.experiment.conditioning)
        self.labels |= {r.run_hash: r.labels if CHECK_LABEL in r.labels
                        else {**r.labels, "solver.step": r.params.solver.step}
                        for r in checks}
        self.metrics = tuple(exp.spec.table.metrics)
        self.failed = 0
        self.start = time.monotonic()
        self.last = -math.inf
        self._bar = self._task = None
        self.compile_s = 0.0  # seconds spent compiling, left out of the estimate
        self.compiling_since: float | None = None
        self.announced = False  # a compile was said (the runner's own notice is then not)
        self.shown: tuple[int, int] | None = None  # (done, total) of the last update
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None
        self._previous_notice: Any = None

    def __enter__(self) -> "SweepProgress":
        if self.mode != "off":
            sim = importlib.import_module("fcomp.sim.simulate")
            self._previous_notice, sim.compile_notice = sim.compile_notice, self.compiled
        if self.mode == "plain":
            self._ticker = threading.Thread(target=self._tick, name="fcomp-progress",
                                            daemon=True)
            self._ticker.start()
        if self.mode == "bar":
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self._bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                 MofNCompleteColumn(), TextColumn("{task.fields[failed]}"),
                                 TimeElapsedColumn(), TimeRemainingColumn(),
                                 console=Console(file=self.stream), transient=True)
            self._bar.__enter__()
            self._task = self._bar.add_task("sweep", total=None, failed="")
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join(1.0)
        if self.mode != "off":
            importlib.import_module("fcomp.sim.simulate").compile_notice = self._previous_notice
        if self._bar is not None:
            self._bar.__exit__(*exc)

    def _print(self, line: str) -> None:
        with self._lock:
            if self._bar is not None:
                self._bar.console.print(line, markup=False, highlight=False, soft_wrap=True)
            else:
                print(line, file=self.stream, flush=True)

    def notify(self, message: str) -> None:
        from fcomp.sim.warm import COMPILING

        if self.mode != "off" and not (message == COMPILING and self.announced):
            self._print(message)

    def compiled(self, event: str, method: str, seconds: float,
                 specialised: bool = False) -> None:
        """fcomp.sim.simulate.compile_notice while the progress is shown: the compile line
        (of a kernel for one combination of model choices when ``specialised``), and the
        time it took, kept out of the estimate."""
        from fcomp.sim.simulate import compile_message

        now = time.monotonic()
        if event == "start":
            self.announced = True
            self.compiling_since = now
            self._print(compile_message(method, specialised))
        elif self.compiling_since is not None:
            self.compile_s += now - self.compiling_since
            self.compiling_since = None

    def _tick(self) -> None:
        """Plain mode: a line every ``every`` seconds in which no other was printed."""
        while not self._stop.wait(self.every / 4):
            now = time.monotonic()
            if self.shown is not None and now - self.last >= self.every:
                self.last = now
                self._print(self.plain_line(*self.shown, now - self.start))

    def update(self, done: int, total: int, row: dict[str, Any] | None) -> None:
        if row is not None and row.get("status") != "ok":
            self.failed += 1
        if row is not None and self.verbose:
            self._print(run_line(self.labels.get(row.get("run_hash"), {}), row, self.metrics))
        if self._bar is not None:
            failed = f"{self.failed} failed" if self.failed else ""
            self._bar.update(self._task, completed=done, total=total, failed=failed)
        elif self.mode == "plain":
            now = time.monotonic()
            self.shown = (done, total)
            if done == 0 or now - self.last >= self.every:
                self.last = now
                self._print(self.plain_line(done, total, now - self.start))

    def plain_line(self, done: int, total: int, elapsed: float) -> str:
        """'sweep: 12/42 runs done, 1 failed, 8s elapsed, about 20s left', the estimate
        from the time not spent compiling; 'compiling' while a kernel compiles."""
        compiling = (time.monotonic() - self.compiling_since
                     if self.compiling_since is not None else 0.0)
        working = max(elapsed - self.compile_s - compiling, 0.0)
        left = working / done * (total - done) if done else math.inf
        tail = "compiling the kernel" if self.compiling_since is not None else \
            f"about {_duration(left)} left"
        return (f"sweep: {done}/{total} runs done, {self.failed} failed, "
                f"{_duration(elapsed)} elapsed, {tail}")


class TuneProgress(SweepProgress):
    """The progress of fcomp.studies.tune.tune, drawn as a sweep's is (a bar on a terminal, a line
    every PLAIN_EVERY_S otherwise, a line per evaluation with ``verbose``), a round at a
    time: each round's evaluations are a batch of their own, and its estimate is of the
    round's time left."""

    def __init__(self, exp: Experiment, mode: str = "plain", verbose: bool = False,
                 stream: TextIO | None = None, every: float = PLAIN_EVERY_S):
        super().__init__(exp, mode, verbose, stream, every)
        self.round = 0
        self.round_start = self.start
        self.round_compile = 0.0  # compile seconds before this round

    def __enter__(self) -> "TuneProgress":
        super().__enter__()
        if self._bar is not None:
            self._bar.update(self._task, description="tune")
        return self

    def step(self, round_: int, done: int, total: int, row: dict[str, Any] | None,
             labels: dict[str, Any]) -> None:
        """fcomp.studies.tune.tune's progress callback."""
        if round_ != self.round:
            self.round, self.round_start = round_, time.monotonic()
            self.round_compile = self.compile_s
            self.last = -math.inf
            if self._bar is not None:
                self._bar.reset(self._task, total=total, completed=0,
                                description=f"tune round {round_}", failed="")
        if row is not None:
            self.labels[row.get("run_hash")] = labels
        self.update(done, total, row)

    def plain_line(self, done: int, total: int, elapsed: float) -> str:
        """'tune round 2: 5/24 evaluations done, 0 failed, 30s elapsed, about 1m left
        in this round'."""
        now = time.monotonic()
        compiling = now - self.compiling_since if self.compiling_since is not None else 0.0
        working = max(now - self.round_start - (self.compile_s - self.round_compile)
                      - compiling, 0.0)
        left = working / done * (total - done) if done else math.inf
        tail = "compiling the kernel" if self.compiling_since is not None else \
            f"about {_duration(left)} left in this round"
        return (f"tune round {self.round}: {done}/{total} evaluations done, {self.failed} "
                f"failed, {_duration(elapsed)} elapsed, {tail}")


def dry_run(exp: Experiment, states: dict[str, str], where: str, selected_from: int) -> str:
    """The listing of ``fcomp sweep --dry-run``: a header, then one line per run with its
    state (to run, to re-measure, done), its labels and the parameters that vary between
    the runs without being axes."""
    from rich.console import Console
    from rich.table import Table

    axes = [a for a in exp.axes if any(a in r.labels for r in exp.runs)]
    others = [k for k in varying(exp.runs) if k not in axes]
    counts = {s: sum(1 for r in exp.runs if states[r.run_hash] == s)
              for s in ("to run", "to re-measure", "done")}
    chosen = f" (selected from {selected_from})" if selected_from != len(exp.runs) else ""
    head = (f"{exp.name}: {len(exp.runs)} runs{chosen}; "
            + ", ".join(f"{n} {s}" for s, n in counts.items()) + f" -> {where}")
    table = Table(box=None, padding=(0, 1), show_edge=False, pad_edge=False)
    for name in ["state", *axes, *others]:
        table.add_column(name, no_wrap=True)
    for r in exp.runs:
        flat = acting(r.params)
        table.add_row(states[r.run_hash], *(_shown(r.labels.get(a)) if a in r.labels
                                            else "" for a in axes),
                      *(_shown(flat.get(k)) for k in others))
    console = Console(width=10_000, record=True, file=_Null())  # the table's natural width
    console.print(table)
    lines = [line.rstrip() for line in console.export_text().splitlines()]
    return "\n".join([head, *lines])


class _Null:
    def write(self, _: str) -> int:
        return 0

    def flush(self) -> None:
        pass


__all__ = ["SweepProgress", "dry_run", "run_line"]
