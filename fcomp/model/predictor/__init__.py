"""The velocity predictors of Figure 3, one module each: the only place one is declared.

Each module of this package (exact, none, euler, pade1, heun, pade2, pade2_eq28, general)
defines ``P``, a :class:`Predictor`: its name and kernel code, the parameters it reads, and
the coefficients it gives the general structure v_hat = v_o + sum_j c_j D^j v_o. The
registry's names and codes (fcomp.model.registry.PREDICTOR), the parameters that act on a
run (fcomp.model.relevance) and the coefficients the kernels integrate
(fcomp.sim.blocks.predictor) are derived from :data:`PREDICTORS`. Adding a predictor of
that structure is adding a module here (docs/model.md, "Adding another model choice").
"""

from __future__ import annotations

import importlib
import pkgutil

from fcomp.model.predictor._spec import Predictor


def _discover() -> tuple[Predictor, ...]:
    """The ``P`` of every module of this package, by code."""
    found = []
    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            declared = importlib.import_module(f"{__name__}.{info.name}").P
            assert declared.name == info.name, f"{info.name}.py declares {declared.name!r}"
            found.append(declared)
    return tuple(sorted(found, key=lambda p: p.code))


#: Every velocity predictor, by code.
PREDICTORS: tuple[Predictor, ...] = _discover()

__all__ = ["Predictor", "PREDICTORS"]
