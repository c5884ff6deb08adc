"""The library entry point: validated parameters in, a time-series result out.

:func:`simulate` packs a :class:`~fcomp.model.params.SimParams` into the tuple of scalars the
compiled kernel reads (fcomp.sim.packing), runs it and wraps the log in a :class:`SimResult`.
A run that diverges is a result with ``status == "diverged"``, not an exception; a run
stopped by Ctrl-C (or SIGTERM, SIGHUP under the command line) raises KeyboardInterrupt
within a few milliseconds, however long it is (:func:`stoppable`).
"""

from __future__ import annotations

import contextlib
import inspect
import os
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fcomp.sim import kernel
from fcomp.sim import specialise as specialisation
from fcomp.sim.packing import LOG_COLUMNS, NLOG, NSTATE, initial_state, log_rows, pack
from fcomp.model.method import BY_NAME as METHOD_BY_NAME, METHODS
from fcomp.model.params import SimParams, make_params
from fcomp.model.registry import STATUS, STATUS_NAMES


@dataclass(frozen=True)
class SimResult:
    """Time series of one run (columns of fcomp.sim.packing.LOG_COLUMNS) and how it ended.

    The columns are views of the one column-major log the kernel filled (:func:`new_log`),
    which they keep in memory whole while any of them lives (about 4 MB for 40 s at a 1 ms
    log, however early the run stopped)."""

    params: SimParams
    data: dict[str, np.ndarray]
    status: str
    t_fail: float
    wall_time: float
    meta: dict[str, Any] = field(default_factory=dict)
    n_events: int | None = None  # switching instants located (rk4_events), else None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    @property
    def t(self) -> np.ndarray:
        return self.data["t"]

    def to_pandas(self):
        """The log as a pandas DataFrame (pandas imported lazily)."""
        import pandas as pd

        return pd.DataFrame(self.data)


#: Steps from which a run can be stopped by a signal (fcomp.sim.simulate.stoppable): below,
#: the kernel ends within about 13 ms of rk4 (0.1 s of rk4_events) anyway.
STOPPABLE_STEPS = 50_000
#: The signals that stop a kernel: those the command line ends on (fcomp.cli); any other
#: signal with a Python handler waits for the run to end, as before.
STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM, signal.SIGHUP})


def stop_flag() -> np.ndarray:
    """A kernel's stop flag, not set: one int8 that :func:`stoppable` sets to 1."""
    return np.zeros(1, dtype=np.int8)


def _run_kernel(run, args: tuple, steps: int):
    """``run(*args, stop)``, a kernel entry point (fcomp.sim.kernel, fcomp.sim.events): in the main
    thread, on a run of ``steps`` >= STOPPABLE_STEPS, a signal that Python handles (Ctrl-C,
    or SIGTERM under the CLI) stops the kernel within one check of its stop flag and the
    signal's handler then runs as usual (KeyboardInterrupt); a kernel stopped for a
    handler that does not raise raises KeyboardInterrupt here."""
    stop = stop_flag()
    with stoppable(stop, steps >= STOPPABLE_STEPS):
        out = run(*args, stop)
    if int(out[1]) == STATUS["interrupted"]:
        raise KeyboardInterrupt
    return out


@contextlib.contextmanager
def stoppable(stop: np.ndarray, wanted: bool = True):
    """While inside, a signal of STOP_SIGNALS with a Python handler sets ``stop[0]``.

    Python's C-level signal handler only notes the signal; the handler itself runs in the
    main thread between bytecodes, which a compiled kernel never reaches. It also writes the
    signal's number to the wakeup fd (signal.set_wakeup_fd), at once: a watcher thread
    reading that fd sets the flag, which the kernel (compiled nogil, so that the watcher can
    run) reads every few thousand steps. A wakeup fd set before is restored after, and gets
    the bytes meanwhile. Only in the main thread (set_wakeup_fd's rule); elsewhere, or with
    ``wanted`` false, nothing is done."""
    if not wanted or threading.current_thread() is not threading.main_thread():
        yield
        return
    read, write = socket.socketpair()
    write.setblocking(False)
    try:
        previous = signal.set_wakeup_fd(write.fileno(), warn_on_full_buffer=False)
    except ValueError:  # not the main interpreter
        read.close()
        write.close()
        yield
        return

    def watch() -> None:
        while True:
            try:
                data = read.recv(64)
            except OSError:
                return
            if not data:
                return
            if any(code in STOP_SIGNALS for code in data):
                stop[0] = 1
            if previous != -1:
                with contextlib.suppress(OSError):
                    os.write(previous, data.replace(b"\0", b""))
            if b"\0" in data:  # the closing byte
                return

    watcher = threading.Thread(target=watch, name="fcomp-stop", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        signal.set_wakeup_fd(previous)
        with contextlib.suppress(OSError):
            write.send(b"\0")
        watcher.join(1.0)
        read.close()
        write.close()


def kernel_entry(p: SimParams):
    """The kernel entry point of ``p``'s solver method (its declaration's ``kernel``,
    fcomp.model.method)."""
    if METHOD_BY_NAME[p.solver.method].kernel == "rk4_events":
        from fcomp.sim.events import simulate_events_kernel  # compiled on first use only

        return simulate_events_kernel
    return kernel.simulate_kernel


#: Seconds a kernel takes to compile, as make's install step measured them on the 2-core
#: machine of docs/performance.md (python -m fcomp.sim.warm, an empty cache: "rk4_events
#: 53 s, rk4 21 s", rounded up), and so each method, by the kernel that runs it.
KERNEL_COMPILE_S = {"rk4": 25.0, "rk4_events": 55.0}
COMPILE_ESTIMATE_S = {m.name: KERNEL_COMPILE_S[m.kernel] for m in METHODS}


#: Seconds the plain kernel takes to compile for one combination of model choices
#: (fcomp.sim.specialise; about 20 s in bench/specialise.py, rounded up).
SPECIALISED_ESTIMATE_S = 25.0


def compile_message(method: str, specialised: bool = False) -> str:
    """What is said, once, before numba compiles ``method``'s kernel (``specialised``: for
    one combination of model choices, fcomp.sim.specialise)."""
    from fcomp.sim import jit

    if not jit.caching:
        later = "in every command: numba has no cache"
    elif specialised:
        later = "once for each combination of choices; numba's cache keeps it"
    else:
        later = "once: later runs load it from numba's cache"
    if specialised:
        return (f"fcomp: compiling the {method} kernel for this run's model choices, about "
                f"{SPECIALISED_ESTIMATE_S:.0f} s ({later})")
    return (f"fcomp: compiling the {method} kernel for this machine, about "
            f"{COMPILE_ESTIMATE_S.get(method, 60.0):.0f} s ({later})")


def _print_notice(event: str, method: str, seconds: float, specialised: bool = False) -> None:
    if event == "start":
        print(compile_message(method, specialised), file=sys.stderr, flush=True)


#: Told ``("start", method, estimate_s)`` before a kernel compiles and ``("end", method,
#: seconds)`` after, with ``specialised=True`` as well for a kernel compiled for one
#: combination of model choices if it takes that keyword; by default the start is one
#: line on stderr.
#: fcomp.sweep.console.SweepProgress takes it over while it shows a sweep's progress; None
#: says nothing.
compile_notice: Any = _print_notice
_checked: set[Any] = set()  # kernels (and specialised signatures) whose cache was looked at


def _takes_specialised(notice: Any) -> bool:
    """Whether the hook ``notice`` takes the keyword ``specialised``: a hook written for
    the three arguments alone is told without it."""
    if notice is None:
        return False
    try:
        params = inspect.signature(notice).parameters.values()
    except (TypeError, ValueError):  # a callable inspect cannot read: the three arguments
        return False
    return any(q.kind is q.VAR_KEYWORD or q.name == "specialised" and q.kind in (
        q.POSITIONAL_OR_KEYWORD, q.KEYWORD_ONLY) for q in params)


def _will_compile(p: SimParams, specialised: bool = False) -> bool:
    """Whether this call compiles ``p``'s kernel: the first call in the process of a kernel
    (``specialised``: of its signature for ``p``'s model choices, fcomp.sim.specialise)
    that numba's cache does not hold (fcomp.sim.jit.in_cache), with the JIT on."""
    import numba

    if numba.config.DISABLE_JIT:
        return False
    run = kernel_entry(p)
    args = sig = None
    if specialised:  # a key of its own per combination of choices (a run packed once more)
        run, args, sig = specialised_probe(p)
    key = (run, sig) if specialised else run
    if key in _checked:
        return False
    _checked.add(key)
    from fcomp.sim import jit

    if specialised:
        return not jit.in_cache(run, args, sig)
    return not jit.in_cache(run, probe_args(p))


def probe_args(p: SimParams) -> tuple:
    """Arguments of the types ``p``'s kernel is called with (kernel_call's and the stop
    flag), made without calling compiled code: what numba's cache is keyed by."""
    return pack(p), np.zeros(NSTATE), new_log(1), stop_flag()


def specialised_probe(p: SimParams) -> tuple[Any, tuple, tuple]:
    """(kernel, :func:`probe_args`, signature of its specialised compile) of ``p``: what
    numba's cache keys ``p``'s specialised kernel by (fcomp.sim.specialise.signature)."""
    args = probe_args(p)
    return kernel_entry(p), args, specialisation.signature(args)


def new_log(rows: int) -> np.ndarray:
    """An empty log of ``rows`` rows for a kernel to fill, column-major (Fortran order): each
    column of LOG_COLUMNS is one contiguous block, which a result takes as it is, without a
    copy. At least two rows, so that its numba type is always the Fortran-ordered array
    (an array of one row is C-contiguous as well, and numba would compile for that type)."""
    return np.empty((max(rows, 2), NLOG), order="F")


def kernel_call(p: SimParams, specialised: bool = False) -> tuple[Any, tuple]:
    """The kernel entry point of ``p``'s solver method and its arguments (the packed
    parameters, the initial state, the log to fill), all but the stop flag. With
    ``specialised``, the entry point compiled for ``p``'s model choices
    (fcomp.sim.specialise.entry; loaded from numba's cache, or compiled here), which may be
    called with these arguments only."""
    kp = pack(p)
    args = (kp, initial_state(p), new_log(log_rows(kp)))
    run = kernel_entry(p)
    if specialised:
        import numba

        if not numba.config.DISABLE_JIT:
            run = specialisation.entry(run, (*args, stop_flag()))
    return run, args


def simulate(params: SimParams | dict[str, Any] | None = None, *,
             specialise: bool | None = None) -> SimResult:
    """Run one closed-loop simulation of Figure 1 and return its time series.

    ``params`` is a SimParams, or a dict of dotted overrides of the Table 1 defaults
    (``{"observer.k": 3, "measurement.delay": 0.2}``; nested dicts work too), validated by
    fcomp.model.params.make_params: an unknown key or a value out of range raises
    fcomp.errors.ParameterError naming the key and the allowed values. The keys, their
    defaults, units and allowed values are listed below (``fcomp params`` prints them with
    their descriptions). A cell of a config's table (its case, its [[override]] blocks, its
    metric conventions) comes from fcomp.experiment.config.single.

    The first call in a process loads the kernel from numba's cache, or compiles it (a
    minute or so after an install that did not warm it), which it says once on stderr
    (:data:`compile_notice`).

    ``specialise=True`` runs rk4 and rk4_lugre_exp on a kernel compiled for this run's
    model choices (fcomp.sim.specialise): the same numbers bit for bit in less time per
    step, at a compile of its own for each combination of choices, cached like the
    kernel (docs/performance.md, "A kernel compiled for one configuration"). None, the
    default, takes it from the environment (FCOMP_SPECIALISE=1 for on). Other methods
    ignore it.

    Returns a :class:`SimResult`:

    - ``status``: "ok"; "diverged" (a state left solver.bound, at ``t_fail`` [s]; the log
      ends there); "chattering" (solver.method = "rk4_events" only: switching instants
      accumulate, at ``t_fail``). A run stopped by Ctrl-C raises KeyboardInterrupt.
    - the log, one row every solver.log_interval: ``result["x"]``, ``result.t``,
      ``result.to_pandas()``; its columns:
{columns}
    - ``wall_time`` [s] of the kernel, ``n_events`` (switching instants located by
      rk4_events, else None), ``params`` (the validated SimParams).

    Metrics (rise and settling times, ...) are fcomp.sim.metrics.result_metrics(result,
    conventions); without conventions it uses fcomp.model.params.Metrics(): 10-90 % rise time, a
    2 % settling band held 1 s, relative to the final value. The paper's tables use a 1 %
    band, which fcomp.experiment.config.single returns with the cell's parameters::

        >>> from fcomp.experiment.config import single
        >>> from fcomp.sim.metrics import result_metrics
        >>> params, conventions = single("table3", {"observer.k": 3,
        ...                                      "measurement.delay": 0.2}, case="heun")
        >>> r = simulate(params)
        >>> r.status, round(result_metrics(r, conventions)["settling_time"], 2)
        ('ok', 11.99)

    Keys (dotted name, default [unit], allowed values; the metrics.* conventions are
    fcomp.sim.metrics.result_metrics', not simulate's):

{keys}
    """
    p = params if isinstance(params, SimParams) else make_params(params)
    method = p.solver.method
    specialised = specialisation.wanted(specialise) and method in specialisation.METHODS
    notice = compile_notice if _will_compile(p, specialised) else None
    told = {"specialised": True} if specialised and _takes_specialised(notice) else {}
    if notice is not None:
        notice("start", method, SPECIALISED_ESTIMATE_S if specialised
               else COMPILE_ESTIMATE_S.get(method, 60.0), **told)
    run, args = kernel_call(p, specialised)
    kp, _, log = args
    start = time.perf_counter()
    out = _run_kernel(run, args, kp.n_steps)
    wall = time.perf_counter() - start
    if notice is not None:
        notice("end", method, wall, **told)
    rows, status, t_fail = out[:3]
    n_events = int(out[3]) if len(out) > 3 else None
    data = {name: log[:rows, j] for j, name in enumerate(LOG_COLUMNS)}  # contiguous views
    return SimResult(p, data, STATUS_NAMES[int(status)], float(t_fail), wall, n_events=n_events)


def _document(fn) -> None:
    """Fill ``fn``'s docstring with the log's columns and the parameters' keys."""
    from fcomp.model.catalog import describe
    from fcomp.sim.packing import LOG_MEANING

    columns = "\n".join(f"      {name} [{unit}]: {meaning}"
                        for name, (meaning, unit) in LOG_MEANING.items())
    rows = [p for p in describe() if not p.name.startswith("metrics.")]  # result_metrics'
    width = max(len(p.name) for p in rows)
    keys = "\n".join(
        f"    {p.name:<{width}}  {_default(p.default)}{f' [{p.unit}]' if p.unit else ''}: "
        f"{p.allowed}" for p in rows)
    fn.__doc__ = fn.__doc__.replace("{columns}", columns).replace("{keys}", keys)


def _default(value: Any) -> str:
    from fcomp.model.catalog import shown_default

    return shown_default(value)


_document(simulate)
