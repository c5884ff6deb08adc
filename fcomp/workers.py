"""Worker processes of a sweep: they leave Ctrl-C to the driver and end with it, and a run
can be run alone.

A Ctrl-C in a terminal reaches every process of the foreground group; the driver stops its
workers itself, so the workers ignore it (no traceback of theirs on the terminal): loky's
through :func:`init_worker`, a local Dask cluster's through :func:`dask_setup` (a Dask
preload). Loky workers would also outlive a driver killed by SIGKILL or a closed terminal
and keep computing the runs queued for them, for minutes, as orphans: :func:`init_worker`
asks Linux to kill the worker when its parent dies (``prctl(PR_SET_PDEATHSIG)``, delivered
even while the compiled kernel holds the interpreter; strictly, Linux sends it when the
thread that started the worker ends: loky starts workers from the thread that submits work
or from its pool's management thread, both alive as long as the pool); elsewhere a thread
polls the parent's pid between kernel calls.
Dask's nannies end their workers themselves.

:func:`run_alone` runs one call in a fresh worker of its own, so that a run that kills its
process (as the system's out-of-memory killer would) takes no other run with it.
"""

from __future__ import annotations

import ctypes
import os
import re
import signal
import sys
import threading
import time
from typing import Any, Callable

#: prctl option of <linux/prctl.h>: the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1
#: How often the fallback watch looks at the parent's pid [s].
POLL_INTERVAL = 0.5


def init_worker(parent_pid: int) -> None:
    """Initializer of a loky worker: ignore Ctrl-C, end when ``parent_pid`` (the sweep's
    driver) is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _watch_parent(parent_pid)


def dask_setup(worker: Any) -> None:
    """Dask preload hook (``preload=["fcomp.workers"]``): a local cluster's worker process
    ignores Ctrl-C; the driver closes the cluster."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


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


class WorkerDied(Exception):
    """The worker process running a call ended without returning (killed, crashed)."""


def run_alone(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` in a fresh worker process of its own; WorkerDied, with the worker's exit
    code in its message, when that process dies before returning."""
    from joblib.externals.loky import BrokenProcessPool, ProcessPoolExecutor

    executor = ProcessPoolExecutor(max_workers=1, initializer=init_worker,
                                   initargs=(os.getpid(),))
    try:
        return executor.submit(fn, *args).result()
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


__all__ = ["init_worker", "dask_setup", "run_alone", "WorkerDied", "exit_codes"]
