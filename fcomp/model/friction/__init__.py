"""The friction models, one module each: the only place a model is declared.

Each module of this package (none, coulomb, coulomb_viscous, lugre, stick_slip, dahl)
defines ``MODEL``, a :class:`FrictionModel`: its name and kernel code, the parameters it
uses and brings, whether the mass can stick under it and at which level, and its laws.
Everything else is derived from :data:`MODELS`: the registry's names and codes
(fcomp.model.registry.FRICTION), the ``friction.*`` fields of a config
(fcomp.model.params.Friction), the parameters that act on a run (fcomp.model.relevance),
the compiled dispatch of the kernels (fcomp.sim.blocks.friction), the expected cost of a
run (fcomp.sweep.backends), the golden logs and the tests' parametrisation. Adding a model
is adding a module here (docs/model.md, "Adding a friction model").
"""

from __future__ import annotations

import importlib
import pkgutil

from fcomp.model.friction._spec import FrictionModel, sgn


def _discover() -> tuple[FrictionModel, ...]:
    """The ``MODEL`` of every module of this package, by code."""
    found = []
    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            found.append(importlib.import_module(f"{__name__}.{info.name}").MODEL)
    return tuple(sorted(found, key=lambda m: m.code))


#: Every friction model, by code.
MODELS: tuple[FrictionModel, ...] = _discover()
#: name -> model.
BY_NAME = {m.name: m for m in MODELS}

__all__ = ["FrictionModel", "MODELS", "BY_NAME", "sgn"]
