"""Worker processes of a sweep: they leave Ctrl-C to the driver and end with it, and a run
can be run alone.

A Ctrl-C in a terminal reaches every process of the foreground group; the driver stops its
workers itself, so the workers ignore it (no traceback of theirs on the terminal): they are
started with SIGINT blocked (:func:`children_ignore_ctrl_c`: a signal mask is inherited
through fork and exec, so this covers their start-up), then ignore it, loky's through
:func:`init_worker`, a local Dask cluster's through :func:`dask_setup` (a Dask preload). Loky workers would also outlive a driver killed by SIGKILL or a closed terminal
and keep computing the runs queued for them, for minutes, as orphans: :func:`init_worker`
asks Linux to kill the worker when its parent dies (``prctl(PR_SET_PDEATHSIG)``, delivered
even while the compiled kernel runs; strictly, Linux sends it when the
thread that started the worker ends: loky starts workers from the thread that submits work
or from its pool's management thread, both alive as long as the pool); elsewhere a thread
polls the parent's pid between kernel calls.
Dask's nannies end their workers themselves.

:func:`run_alone` runs one call in a fresh worker of its own, so that a run that kills its
process (as the system's out-of-memory killer would) takes no other run with it.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import re
import signal
import sys
import threading
import time
from concurrent.futures import TimeoutError
from typing import Any, Callable, Iterator

#: prctl option of <linux/prctl.h>: the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1
#: How often the fallback watch looks at the parent's pid [s].
POLL_INTERVAL = 0.5
#: Warning filters (PYTHONWARNINGS entries) of the resource-tracker processes.
TRACKER_QUIET = ("ignore::UserWarning:multiprocessing.resource_tracker",
                 "ignore::UserWarning:joblib.externals.loky.backend.resource_tracker")
#: Signals a terminal sends to every process of its foreground group, which the driver
#: alone handles: Ctrl-C, and the hang-up of a closed terminal (a worker or a resource
#: tracker that died of it would be relaunched by loky, with tracebacks, while the driver
#: stops).
GROUP_SIGNALS = frozenset({signal.SIGINT, signal.SIGHUP})


def init_worker(parent_pid: int) -> None:
    """Initializer of a loky worker: ignore Ctrl-C and a closed terminal's hang-up, end
    when ``parent_pid`` (the sweep's driver) is gone."""
    for sig in GROUP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    _watch_parent(parent_pid)


def dask_setup(worker: Any) -> None:
    """Dask preload hook (``preload=["fcomp.sweep.workers"]``) of a local cluster's worker process:
    it ignores Ctrl-C, the driver closes the cluster; it logs only critical events (its
    errors when the scheduler goes away at the end or on an interrupt would otherwise fill
    the terminal; the driver's scheduler and nannies still report restarts and failures);
    and its tasks open no client of their own (:func:`_no_worker_client`)."""
    for sig in GROUP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    _no_worker_client()


def _no_worker_client() -> None:
    """In this worker process, joblib's backend name ``dask`` runs a task's nested joblib
    calls in sequence, in the task's own thread (a run makes none).

    joblib's wrapper of each task on a worker enters ``parallel_config(backend="dask")``,
    and joblib's Dask backend connects on creation: the first task of each worker opens a
    Client to the scheduler from the worker (distributed's ``get_client``), with its own
    periodic calls to the scheduler. On an interrupt the cluster is closed while the
    workers' tasks still run, and distributed's teardown of such a client then prints on
    the terminal the worker shares with the driver: its periodic scheduler-info call
    fails on the client's closed connection pool (logged by tornado, "Exception in
    callback ... _update_scheduler_info"), or the client is still open when the worker's
    interpreter ends and its ``__del__`` raises on the closed event loop. Registering the
    name here, before joblib's lazy registration of its own, means that client is never
    made."""
    import joblib

    try:  # joblib's own class, not a public name: without it, workers open their clients
        from joblib._parallel_backends import SequentialBackend
    except ImportError:
        return
    joblib.register_parallel_backend("dask", SequentialBackend)


def _watch_parent(parent_pid: int) -> None:
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
            if os.getppid() != parent_pid:  # the parent died before the request
                os._exit(1)
            return

    def poll() -> None:
        while os.getppid() == parent_pid:
            time.sleep(POLL_INTERVAL)
        os._exit(1)

    threading.Thread(target=poll, name="fcomp-watch-parent", daemon=True).start()


@contextlib.contextmanager
def children_ignore_ctrl_c() -> Iterator[None]:
    """Processes started inside start with SIGINT and SIGHUP blocked (GROUP_SIGNALS), and
    so do the threads started inside (the thread that starts a process may be one of
    joblib's or Dask's); multiprocessing's resource tracker, started here, with SIGHUP
    blocked. This process still gets both: a helper thread that does not block them
    receives them, and
    Python runs the handler in the main thread, as always, at its next bytecode; so blocking
    waits in the main thread must poll. No effect outside the main thread."""
    if not hasattr(signal, "pthread_sigmask") or \
            threading.current_thread() is not threading.main_thread():
        yield
        return
    # the resource trackers (multiprocessing's and loky's, each a process of its own) list
    # at their end the semaphores of a pool the interrupt left behind, as warnings on the
    # terminal; the driver's one line says what happened, so they start without them
    previous_warnings = os.environ.get("PYTHONWARNINGS")
    os.environ["PYTHONWARNINGS"] = ",".join(filter(None, [previous_warnings, *TRACKER_QUIET]))
    # multiprocessing's resource tracker, started with the first worker, unblocks SIGINT
    # in the thread that starts it (CPython up to 3.13): start it before blocking
    from multiprocessing import resource_tracker

    done = threading.Event()
    receiver = threading.Thread(target=done.wait, name="fcomp-signals", daemon=True)
    receiver.start()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGHUP})
    resource_tracker.ensure_running()  # it unblocks SIGINT and SIGTERM only
    signal.pthread_sigmask(signal.SIG_BLOCK, GROUP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
        done.set()
        if previous_warnings is None:
            os.environ.pop("PYTHONWARNINGS", None)
        else:
            os.environ["PYTHONWARNINGS"] = previous_warnings


class WorkerDied(Exception):
    """The worker process running a call ended without returning (killed, crashed)."""


def run_alone(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` in a fresh worker process of its own; WorkerDied, with the worker's exit
    code in its message, when that process dies before returning."""
    from joblib.externals.loky import BrokenProcessPool, ProcessPoolExecutor

    executor = ProcessPoolExecutor(max_workers=1, initializer=init_worker,
                                   initargs=(os.getpid(),))
    try:
        future = executor.submit(fn, *args)
        while True:  # polled, so that Ctrl-C is seen (children_ignore_ctrl_c)
            try:
                return future.result(timeout=POLL_INTERVAL)
            except TimeoutError:
                continue
    except BrokenProcessPool as exc:
        raise WorkerDied(exit_codes(exc)) from None
    finally:
        executor.shutdown(wait=True, kill_workers=True)


def exit_codes(exc: BaseException) -> str:
    """'exit code SIGKILL(-9)' from loky's message on a worker that died, or its first line."""
    found = re.search(r"exit codes? of the workers? (?:are|is) \{([^}]*)\}", str(exc))
    if found:
        return f"exit code {found.group(1)}"
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


__all__ = ["init_worker", "dask_setup", "children_ignore_ctrl_c", "run_alone", "WorkerDied",
           "exit_codes"]
