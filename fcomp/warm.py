"""Compile fcomp's kernels once per machine: ``python -m fcomp.warm`` (make's install step).

numba compiles a kernel on its first call and caches it on disk (fcomp.jit), so a user's
first command would otherwise wait a minute or more in silence. The two kernels
(fcomp.kernel for rk4 and rk4_lugre_exp, fcomp.events for rk4_events) compile in two
processes at once, so the wait is the longer of the two, not their sum. A kernel already in
the cache is loaded in a fraction of a second.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor

#: One method per kernel: rk4_lugre_exp shares rk4's kernel (the method is a runtime code).
KERNEL_METHODS = ("rk4_events", "rk4")


def cached(method: str) -> bool:
    """Whether numba's cache on disk holds ``method``'s kernel compiled from the current
    source for this machine's CPU, so that a process loads it instead of compiling it.

    Reads the cache's index the way numba does (its stamp of the source file, the CPU and
    the hash of the function's code; fcomp's kernels take one signature), through numba's
    internal cache objects: any surprise there answers False, which only costs a warm-up."""
    try:
        if method == "rk4_events":
            from fcomp.events import simulate_events_kernel as dispatcher
        else:
            from fcomp.kernel import simulate_kernel as dispatcher
        cache = dispatcher._cache
        want = cache._index_key((), dispatcher.targetctx.codegen())[1:]
        return any(key[1:] == want for key in cache._cache_file._load_index())
    except Exception:
        return False


def _warm(method: str) -> float:
    from fcomp.runner import warm_up

    start = time.perf_counter()
    warm_up(None, {method})
    return time.perf_counter() - start


def main() -> None:
    print("fcomp: compiling the kernels once for this machine (a minute or two; later runs "
          "load them from numba's cache)", flush=True)
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=len(KERNEL_METHODS)) as pool:
        took = dict(zip(KERNEL_METHODS, pool.map(_warm, KERNEL_METHODS)))
    each = ", ".join(f"{m} {s:.0f} s" for m, s in took.items())
    print(f"fcomp: kernels ready in {time.perf_counter() - start:.0f} s ({each})", flush=True)


if __name__ == "__main__":
    main()
