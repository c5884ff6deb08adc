"""The step methods of the closed loop, one module each: the only place one is declared.

Each module of this package (rk4, rk4_lugre_exp, rk4_events) defines ``METHOD``, a
:class:`Method`: its name and kernel code, which compiled kernel runs it and what it does
that the rest of fcomp must know. The registry's names and codes
(fcomp.model.registry.METHOD) and every rule that depends on the method are derived from
:data:`METHODS`; the stepping itself is the kernels' (fcomp/sim/kernel.py,
fcomp/sim/events.py). Adding a method that an existing kernel can run is adding a module
here and its branch in that kernel; a method of its own is a kernel as well
(docs/model.md, "Adding another model choice").
"""

from __future__ import annotations

from fcomp.model.declared import declared
from fcomp.model.method._spec import Method

#: Every step method, by code.
METHODS: tuple[Method, ...] = declared(__name__, __path__, "METHOD")
#: name -> method.
BY_NAME = {m.name: m for m in METHODS}
assert all(m.kernel in BY_NAME and BY_NAME[m.kernel].kernel == m.kernel for m in METHODS), \
    "a kernel is named after a method it runs"
#: The compiled kernels, each named after the method it was written for: the one that
#: locates events (the longest to compile) first, as fcomp.sim.warm starts them side by
#: side, then by name.
KERNELS = tuple(sorted({m.kernel for m in METHODS},
                       key=lambda k: (not BY_NAME[k].locates_events, k)))

__all__ = ["Method", "METHODS", "BY_NAME", "KERNELS"]
