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

import importlib
import pkgutil

from fcomp.model.observer_g._spec import GFunction


def _discover() -> tuple[GFunction, ...]:
    """The ``G`` of every module of this package, by code."""
    found = []
    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            declared = importlib.import_module(f"{__name__}.{info.name}").G
            assert declared.name == info.name, f"{info.name}.py declares {declared.name!r}"
            found.append(declared)
    return tuple(sorted(found, key=lambda g: g.code))


#: Every observer function g, by code.
G_FUNCTIONS: tuple[GFunction, ...] = _discover()

__all__ = ["GFunction", "G_FUNCTIONS"]
