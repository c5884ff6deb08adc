"""The observer functions g of eqs. (32)-(33), one module each: the only place one is
declared.

Each module of this package (lncosh, power, quadratic, abs) defines ``G``, a
:class:`GFunction`: its name and kernel code, the parameters it reads, and its laws g and
g'. The registry's names and codes (fcomp.model.registry.G_FUNCTION), the parameters that
act on a run (fcomp.model.relevance) and the kernels' compiled dispatch
(fcomp.sim.blocks.observer) are derived from :data:`G_FUNCTIONS`, and the tests'
parametrisation from the registry. Adding a function g is adding a module here
(docs/model.md, "Adding another model choice").
"""

from __future__ import annotations

from fcomp.model.declared import declared
from fcomp.model.observer_g._spec import GFunction

#: Every observer function g, by code.
G_FUNCTIONS: tuple[GFunction, ...] = declared(__name__, __path__, "G")

__all__ = ["GFunction", "G_FUNCTIONS"]
