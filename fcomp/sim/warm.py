"""Compile fcomp's kernels once per machine: ``python -m fcomp.sim.warm`` (make's install step).

numba compiles a kernel on its first call and caches it on disk (fcomp.sim.jit), so a user's
first command would otherwise wait a minute or more in silence. The two kernels
(fcomp.sim.kernel for rk4 and rk4_lugre_exp, fcomp.sim.events for rk4_events) compile in two
processes at once, so the wait is the longer of the two, not their sum. A kernel already in
the cache is loaded in a fraction of a second.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

from fcomp.model.method import KERNELS

#: The run that compiles or loads a kernel (warm_up): short, any method.
WARM_RUN = {"solver.horizon": 0.01, "solver.step": 1e-3, "solver.log_interval": 1e-3,
            "measurement.delay": 0.0}


def cached(method: str) -> bool:
    """Whether numba's cache on disk holds ``method``'s kernel for the argument types a run
    passes it (fcomp.sim.jit.in_cache), so that a process loads it instead of compiling it."""
    from fcomp.sim import jit
    from fcomp.model.params import make_params
    from fcomp.sim.simulate import kernel_entry, probe_args

    p = make_params({"solver.method": method, **WARM_RUN})
    return jit.in_cache(kernel_entry(p), probe_args(p))


#: What the first sweep after an install or a kernel change says while numba compiles.
COMPILING = "compiling the kernel (first run only; this takes up to a minute)"


def warm_up(notify: Callable[[str], None] | None = None,
            methods: set[str] | frozenset[str] = frozenset({"rk4"})) -> None:
    """Compile (or load from numba's cache) the kernel of each of ``methods`` once, in this
    process, before any worker starts: workers then load it from the cache instead of
    compiling the same kernel at once.

    ``notify`` is told :data:`COMPILING` when numba starts compiling, i.e. when its cache
    cannot serve the kernel (numba's "numba:compile" event fires on cache misses only)."""
    from fcomp.sim.simulate import simulate

    with _telling(notify):
        for method in sorted(methods):
            simulate({**WARM_RUN, "solver.method": method}, specialise=False)


def warm_specialised(params, notify: Callable[[str], None] | None = None) -> int:
    """Compile the specialised kernel (fcomp.sim.specialise) of every combination of model
    choices among the SimParams ``params`` that numba's cache does not hold, one after the
    other in this process, before any worker starts: workers then load them from the
    cache, and no two processes compile one combination at once. ``notify`` is told
    beforehand how many combinations compile (nothing when none does). Returns that
    number."""
    import numba

    from fcomp.sim import jit, specialise
    from fcomp.sim.simulate import SPECIALISED_ESTIMATE_S, specialised_probe

    if numba.config.DISABLE_JIT:
        return 0
    todo = {}  # signature -> (kernel, arguments), in the order of the runs
    for p in params:
        if p.solver.method in specialise.METHODS:
            run, args, sig = specialised_probe(p)
            if sig not in todo and not jit.in_cache(run, args, sig):
                todo[sig] = (run, args)
    if todo and notify is not None:
        n = len(todo)
        notify(f"compiling the rk4 kernel for {n} combination{'s' * (n > 1)} of model choices "
               f"(about {n * SPECIALISED_ESTIMATE_S:.0f} s, once; numba's cache keeps them)")
    for run, args in todo.values():
        specialise.entry(run, args)
    return len(todo)


@contextlib.contextmanager
def _telling(notify: Callable[[str], None] | None):
    """While inside, ``notify(COMPILING)`` once, when numba first starts to compile."""
    from numba.core import event

    class Compiling(event.Listener):
        told = False

        def on_start(self, ev) -> None:
            if notify is not None and not self.told:
                self.told = True
                notify(COMPILING)

        def on_end(self, ev) -> None:
            pass

    with event.install_listener("numba:compile", Compiling()):
        yield


def _warm(method: str) -> float:
    import importlib

    # main() says what compiles and how long it took (the module, not the function that
    # ``from fcomp import simulate`` gives)
    importlib.import_module("fcomp.sim.simulate").compile_notice = None
    start = time.perf_counter()
    warm_up(None, {method})
    return time.perf_counter() - start


def main() -> None:
    """Compile the kernels numba's cache does not hold, in parallel, saying so only when
    one compiles; load the others (a fraction of a second)."""
    todo = [m for m in KERNELS if not cached(m)]  # each named after a method it runs
    if not todo:
        print("fcomp: kernels already compiled for this machine (numba's cache)", flush=True)
        return
    print(f"fcomp: compiling the {' and '.join(todo)} kernel{'s' * (len(todo) > 1)} once for "
          "this machine (up to a minute; later runs load them from numba's cache)",
          flush=True)
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=len(todo)) as pool:
        took = dict(zip(todo, pool.map(_warm, todo)))
    each = ", ".join(f"{m} {s:.0f} s" for m, s in took.items())
    print(f"fcomp: kernels ready in {time.perf_counter() - start:.0f} s ({each})", flush=True)


if __name__ == "__main__":
    main()
