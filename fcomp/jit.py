"""The one place that decides how fcomp's kernel functions are compiled.

``njit`` is numba's ``njit(cache=True)``. Small block functions use ``inline=True``, which
numba inlines at the IR level so that a call costs nothing and passes no array references.
The kernels' entry points use ``nogil=True``: they touch no Python object, so they release
the interpreter while they run, and the thread of fcomp.simulate.stoppable can set their
stop flag when Ctrl-C comes.
With NUMBA_DISABLE_JIT=1 numba returns the Python functions themselves, so the same source
runs under coverage and a debugger.
"""

from __future__ import annotations

import numba


def njit(fn=None, *, inline: bool = False, nogil: bool = False):
    """Compile ``fn`` with numba in nopython mode, cached on disk."""
    opts = {"cache": True, "fastmath": False, "error_model": "numpy", "nogil": nogil}
    if inline:
        opts["inline"] = "always"
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)
