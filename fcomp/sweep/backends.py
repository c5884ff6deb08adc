"""Where a sweep's runs are computed: the joblib backends, how many workers, and the
automatic choice between this process and a pool of loky workers.

The default backend, ``auto``, runs a small sweep in this process: starting loky workers
(a fresh interpreter each, importing numba and loading the compiled kernel) costs seconds,
more than a few short runs take (:func:`choose_backend`; bench/sweep_backend.py). Loky
workers leave Ctrl-C to the driver and end with it (fcomp.sweep.workers).
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings

from fcomp.experiment.config import Run
from fcomp.errors import ParameterError
from fcomp.model.friction import resolve as resolve_friction
from fcomp.model.method import BY_NAME as METHOD_BY_NAME
from fcomp.model.registry import BACKENDS
from fcomp.sweep.workers import init_worker

SCHEDULER_ENV = "FCOMP_SCHEDULER"

#: The time workers must save before a sweep runs on them [s]: C (1 - 1/n) for C expected
#: seconds of runs on n workers (choose_backend). Each worker is a fresh interpreter that
#: imports what a run needs (numba, pydantic; fcomp.sweep.task) and loads the compiled kernel
#: from numba's cache: bench/sweep_backend.py measured 1.5-1.8 s for two on this machine
#: (2.6 s before issue 15, 9 s on 2 cores that other jobs kept busy), and the threshold
#: that matched its two runs of 2026-12-16 at 1.0 and 2.1 s. Set above both: a sweep
#: that could have gained a little runs in one process rather than one that loses
#: seconds on workers.
WORKER_START_S = 2.5

#: Kernel seconds per RK4 step on an idle core (docs/performance.md, section 1: 205 ns
#: Coulomb, 230 ns LuGre, 270 ns with the exponential bristle step; rk4_events 1.4-2.4 us
#: on the runs of Tables 2 and 3, located events and dense output included), and the cost
#: of a run besides its steps: the rest of simulate(), its metrics, its response and row
#: files (about 6 ms idle, bench/run_cost_ab.py; set higher for a loaded machine).
STEP_S = {"lugre": 2.3e-7, "lugre_exp": 2.7e-7, "other": 2.1e-7, "events": 1.8e-6}
RUN_OVERHEAD_S = 0.01


def expected_cost(run: Run) -> float:
    """Seconds one run is expected to take in one process (the kernel's steps and the
    per-run overhead); used to choose the backend, never to stop a run."""
    s = run.params.solver
    method = METHOD_BY_NAME[s.method]
    if method.locates_events:
        per_step = STEP_S["events"]
    elif resolve_friction(run.params.friction.model).bristle:  # a bristle state, as LuGre's
        per_step = STEP_S["lugre_exp" if method.exact_bristle else "lugre"]
    else:
        per_step = STEP_S["other"]
    return s.horizon / s.step * per_step + RUN_OVERHEAD_S


def choose_backend(backend: str, jobs: int, runs: list[Run] | tuple[Run, ...]) -> tuple[str, int]:
    """(backend, workers) for ``runs``. ``auto`` takes ``loky`` on up to ``jobs`` workers
    (never more than there are runs) only when the time it saves, C (1 - 1/n) for C
    seconds of runs on n workers, exceeds the workers' start-up (WORKER_START_S), and
    ``sequential`` (in this process, no start-up) otherwise; any other backend is kept.
    Loky and threading workers are never more than the runs nor than the cores this
    process may use (joblib.cpu_count): ``--jobs 10000`` on 2 cores starts 2, and the
    summary says 2."""
    import joblib

    cores = joblib.cpu_count()
    if backend in ("loky", "threading"):
        return backend, max(1, min(jobs, len(runs), cores))
    if backend != "auto":
        return backend, jobs
    n = min(jobs, len(runs), cores)
    total = sum(expected_cost(r) for r in runs)
    if n <= 1 or total * (1 - 1 / n) <= WORKER_START_S:
        return "sequential", 1
    return "loky", n


def effective_jobs(jobs: int) -> int:
    """Workers for ``--jobs`` as joblib reads n_jobs: n > 0 is n, -1 all cores, -2 all but
    one, ...; 0 is refused."""
    if jobs == 0:
        raise ParameterError("--jobs: 0 is not a number of workers; allowed: n >= 1, or -1 "
                             "for all cores (-2 all but one, ...)")
    if jobs > 0:
        return jobs
    import joblib

    return max(1, joblib.cpu_count() + 1 + jobs)


def check_backend(backend: str) -> None:
    """Refuse an unknown backend, or dask without dask.distributed, before anything runs."""
    if backend not in BACKENDS:
        raise ParameterError(
            f"--backend: unknown backend {backend!r}; allowed: {', '.join(BACKENDS)}"
        )
    if backend == "dask":
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise ParameterError(
                "--backend dask: dask.distributed is not installed; "
                "install it with: pip install 'fcomp[dask]'"
            ) from None


def _backend(jobs: int, backend: str, scheduler: str | None):
    """(joblib config context, n_jobs, cleanup) for a backend name."""
    import joblib

    if backend == "loky":  # workers that leave Ctrl-C to this process, end with it
        return (joblib.parallel_config(backend="loky", initializer=init_worker,
                                       initargs=(os.getpid(),)), jobs, lambda: None)
    if backend != "dask":
        name, n = ("threading", 1) if backend == "sequential" else (backend, jobs)
        return joblib.parallel_config(backend=name), n, lambda: None
    from dask.distributed import Client, LocalCluster

    scheduler = scheduler or os.environ.get(SCHEDULER_ENV)
    cluster = None
    if scheduler:
        probe_scheduler(scheduler)
    try:
        if scheduler:
            client = Client(scheduler, timeout="20s")
        else:
            # workers that leave Ctrl-C and logging to this process (fcomp.sweep.workers.
            # dask_setup); silence_logs: the nanny's warnings while it stops its workers are
            # no news; the scheduler's HTTP server on a free port (no warning when 8787 is
            # taken)
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")
                cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.ERROR,
                                       preload=["fcomp.sweep.workers"])
            client = Client(cluster)
    except (OSError, ValueError, TimeoutError) as exc:
        raise ParameterError(
            f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({exc})"
        ) from None

    def close() -> None:  # a second Ctrl-C or SIGTERM here must not leave the cluster up
        with _quiet_logs("distributed"):
            with contextlib.suppress(Exception, KeyboardInterrupt):
                client.close()
            if cluster is not None:
                with contextlib.suppress(Exception, KeyboardInterrupt):
                    cluster.close()

    return joblib.parallel_config(backend="dask"), -1, close


#: Seconds a --scheduler address has to accept a connection and to greet (a Dask scheduler
#: greets at once, before the client says anything).
SCHEDULER_GREETING_S = 5.0
#: A Dask scheduler's greeting is one small message whose first 8 bytes are its length.
MAX_GREETING_BYTES = 1 << 24


def probe_scheduler(address: str, timeout: float = SCHEDULER_GREETING_S) -> None:
    """Refuse (ParameterError, one line) a tcp:// address where no Dask scheduler listens,
    before Dask's client connects to it: nothing listening, no greeting within ``timeout``
    (an HTTP server, which waits for a request: Dask's client would wait as well), or a
    greeting that is not Dask's (an SSH server's banner, which Dask would read as the length
    of a message of exbibytes). Other protocols (tls://, ucx://) are left to Dask."""
    import socket
    import struct

    scheme, sep, rest = address.partition("://")
    if sep and scheme != "tcp":
        return
    host, _, port = (rest if sep else address).rpartition(":")
    try:
        port_number = int(port)
    except ValueError:
        raise ParameterError(f"--scheduler {address}: expected tcp://HOST:PORT") from None
    head = b""
    try:
        with socket.create_connection((host.strip("[]"), port_number), timeout=timeout) as conn:
            conn.settimeout(timeout)
            while len(head) < 8:
                chunk = conn.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
    except TimeoutError:
        raise ParameterError(
            f"--scheduler {address}: not a Dask scheduler (no greeting within {timeout:.0f} s "
            f"of connecting{'; it sent ' + repr(head) if head else ''})") from None
    except OSError as exc:
        raise ParameterError(f"--scheduler {address}: cannot connect to the Dask scheduler "
                             f"({exc.strerror or exc})") from None
    if len(head) < 8 or struct.unpack("<Q", head)[0] > MAX_GREETING_BYTES:
        raise ParameterError(f"--scheduler {address}: not a Dask scheduler (it "
                             f"{'sent ' + repr(head) if head else 'closed the connection'} "
                             "instead of Dask's greeting)")


@contextlib.contextmanager
def _quiet_logs(name: str):
    """No log lines from the logger ``name``'s handlers for a while: while a local cluster
    shuts down after an interrupt, distributed reports each worker it has to kill (busy in
    the kernel, it does not stop when asked); the interrupt's one line says enough."""
    handlers = list(logging.getLogger(name).handlers)
    levels = [h.level for h in handlers]
    for h in handlers:
        h.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for h, level in zip(handlers, levels):
            h.setLevel(level)
