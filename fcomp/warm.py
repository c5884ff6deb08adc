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
#: The run that compiles or loads a kernel (fcomp.runner.warm_up): short, any method.
WARM_RUN = {"solver.horizon": 0.01, "solver.step": 1e-3, "solver.log_interval": 1e-3,
            "measurement.delay": 0.0}


def cached(method: str) -> bool:
    """Whether numba's cache on disk holds ``method``'s kernel, compiled from the current
    source for this machine's CPU and for the argument types a run passes it, so that a
    process loads it instead of compiling it.

    Looks the kernel up in the cache's index the way numba does (the index's stamp of the
    source file; a key of the argument types, the CPU and the hash of the function's code)
    and checks that the file it names reads (unpickles; a damaged one is compiled again,
    fcomp.jit.RepairingCache). It goes through numba's internal cache objects: any
    surprise there answers False, which only costs a warm-up."""
    try:
        import numpy as np
        from numba import typeof
        from numba.core.typing.typeof import Purpose

        from fcomp.packing import NSTATE, pack
        from fcomp.params import make_params
        from fcomp.simulate import kernel_entry, new_log, stop_flag

        p = make_params({"solver.method": method, **WARM_RUN})
        run = kernel_entry(p)
        # the arguments of kernel_call's types, without calling compiled code to make them
        args = (pack(p), np.zeros(NSTATE), new_log(1), stop_flag())
        types = tuple(typeof(a, Purpose.argument) for a in args)
        cache = run._cache
        name = cache._cache_file._load_index().get(
            cache._index_key(types, run.targetctx.codegen()))
        if name is None:
            return False
        cache._cache_file._load_data(name)  # cut short or overwritten: raises
        return True
    except Exception:
        return False


def _warm(method: str) -> float:
    import importlib

    from fcomp.runner import warm_up

    # main() says what compiles and how long it took (the module, not the function that
    # ``from fcomp import simulate`` gives)
    importlib.import_module("fcomp.simulate").compile_notice = None
    start = time.perf_counter()
    warm_up(None, {method})
    return time.perf_counter() - start


def main() -> None:
    """Compile the kernels numba's cache does not hold, in parallel, saying so only when
    one compiles; load the others (a fraction of a second)."""
    todo = [m for m in KERNEL_METHODS if not cached(m)]
    if not todo:
        print("fcomp: kernels already compiled for this machine (numba's cache)", flush=True)
        return
    print(f"fcomp: compiling the {' and '.join(todo)} kernel{'s' * (len(todo) > 1)} once for "
          "this machine (a minute or two; later runs load them from numba's cache)",
          flush=True)
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=len(todo)) as pool:
        took = dict(zip(todo, pool.map(_warm, todo)))
    each = ", ".join(f"{m} {s:.0f} s" for m, s in took.items())
    print(f"fcomp: kernels ready in {time.perf_counter() - start:.0f} s ({each})", flush=True)


if __name__ == "__main__":
    main()
