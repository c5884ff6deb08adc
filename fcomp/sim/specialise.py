"""The plain-RK4 kernel compiled for one combination of model choices (``specialise``).

fcomp's kernels branch at run time on the model choices in their parameter tuple
(fcomp.sim.packing.KernelParams: the friction model's code, the predictor's, the
observer's g, ...), so that one compile serves every configuration. Compiled instead for a
tuple type whose model-choice members are numba literal types (``types.literal(code)``),
the same source sees those choices as constants and LLVM folds the branches on them away.
The arithmetic is untouched, so the log is the generic kernel's bit for bit
(tests/test_specialise.py); the time per step and the compile, once for each combination
a user runs and then kept by numba's cache like any other signature, are measured in
docs/performance.md ("A kernel compiled for one configuration", bench/specialise.py).

Only the plain kernel (rk4, rk4_lugre_exp) is specialised: the event-located kernel gains
less and compiles for longer (same section).
"""

from __future__ import annotations

import os
import warnings

from fcomp.model.method import METHODS as DECLARED_METHODS

#: The members of the kernel's parameter tuple that choose a model, each an integer code or
#: a switch: the constants of a specialised kernel. The other integers (n_steps, log_every,
#: ring_size, measurement_seed) are numbers of a run, not choices: as constants they would
#: compile a kernel for every horizon or seed (and friction_outside_law, the address of an
#: outside friction model's callback, keeps its own type).
MODEL_CHOICES = ("friction_model", "controller_form", "reference_kind", "reference_filter",
                 "observer_g", "observer_compensation", "observer_sign", "projection",
                 "comp_clip", "predictor_name", "predictor_order", "measurement_interp",
                 "solver_method")
#: The methods whose kernel is specialised: those the rk4 kernel runs (fcomp.sim.kernel;
#: rk4 and rk4_lugre_exp), from their declarations (fcomp.model.method).
METHODS = frozenset(m.name for m in DECLARED_METHODS if m.kernel == "rk4")
#: The environment variable that makes ``specialise`` the default of fcomp.simulate, of
#: fcomp.sweep.runner.sweep and of the CLI's --specialise: "1" on, anything else off.
ENV = "FCOMP_SPECIALISE"


def wanted(specialise: bool | None) -> bool:
    """``specialise``, or when None the default the environment gives (:data:`ENV`)."""
    return os.environ.get(ENV) == "1" if specialise is None else bool(specialise)


def signature(args: tuple, fixed: tuple[str, ...] = MODEL_CHOICES) -> tuple:
    """The numba argument types of a kernel call ``args`` = (parameter tuple, y0, log,
    stop flag), the parameter tuple's model choices (or the members ``fixed``) as literal
    types of their values."""
    from numba import typeof, types  # (this module's names are read without numba)
    from numba.core.typing.typeof import Purpose

    kp = args[0]
    members = [types.literal(getattr(kp, name)) if name in fixed else t
               for name, t in zip(type(kp)._fields, typeof(kp, Purpose.argument).types)]
    return (types.NamedTuple(members, type(kp)),
            *(typeof(a, Purpose.argument) for a in args[1:]))


#: (kernel, signature) of the combinations numba failed to compile in this process: their
#: later runs take the generic kernel at once, instead of failing the compile once per run.
_UNCOMPILABLE: set[tuple] = set()


def entry(dispatcher, args: tuple):
    """The entry point of ``dispatcher`` compiled for :func:`signature` of ``args``: loaded
    from numba's cache, or compiled (and then cached). Call it with arguments of exactly
    these values: it computes with the model choices it was compiled for.

    The overload numba registers must be the one asked for: a kernel of another
    combination's choices would compute with those and say nothing. With numba's own
    naming of data files, two processes that cache different signatures of one function
    at once can leave its index naming one signature's file under the other's key (numba
    issue 4807); fcomp's cache names each file by its key (fcomp.sim.jit.KeyedDataFile),
    and a sweep compiles every combination in its driver before its workers start. Should
    a wrong overload come back all the same, or should numba fail to compile the
    combination, the generic kernel runs (same numbers, its speed), and a warning says
    so (once per process for a combination that does not compile)."""
    from numba.core.errors import NumbaError

    sig = signature(args)
    if (dispatcher, sig) in _UNCOMPILABLE:  # said once, not tried again in this process
        return dispatcher
    try:
        run = dispatcher.compile(sig)
    except NumbaError as exc:  # a combination no test compiles, that numba cannot type
        _UNCOMPILABLE.add((dispatcher, sig))
        warnings.warn("fcomp: the kernel does not compile for this run's model choices "
                      f"({type(exc).__name__}: {str(exc).strip().splitlines()[0]}); its "
                      "runs use the generic kernel", RuntimeWarning, stacklevel=2)
        return dispatcher
    got = dispatcher.overloads.get(tuple(sig))
    if got is not None and got.entry_point is run:
        return run
    warnings.warn("fcomp: numba's cache gave a kernel of other model choices for this run's "
                  "(its index names another signature's file); the run uses the generic kernel",
                  RuntimeWarning, stacklevel=2)
    return dispatcher
