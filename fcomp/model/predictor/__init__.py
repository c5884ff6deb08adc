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

from fcomp.model.declared import declared
from fcomp.model.predictor._spec import Predictor

#: Every velocity predictor, by code.
PREDICTORS: tuple[Predictor, ...] = declared(__name__, __path__, "P")

__all__ = ["Predictor", "PREDICTORS"]
