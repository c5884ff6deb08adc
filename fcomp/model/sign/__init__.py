"""The signs of v_hat in the compensation u_c + M a_hat sgn(v_hat) and in eq. (32), one
module each: the only place one is declared.

Each module of this package (sgn, deadband, tanh) defines ``S``, a :class:`Sign`: its name
and kernel code, the parameters it reads, its law and, for a sign of three values, its dead
band, which the event-located method needs. The printed law is ``sgn``; the other two are
well-posed variants for a v_hat near 0, whose sign no sensor resolves (docs/model.md, "The
sign at 0"). The registry's names and codes (fcomp.model.registry.SIGN), the parameters
that act on a run (fcomp.model.relevance) and the kernels' compiled dispatch
(fcomp.sim.blocks.observer) are derived from :data:`SIGNS`. Adding a sign is adding a
module here (docs/model.md, "Adding another model choice").
"""

from __future__ import annotations

from fcomp.model.declared import declared
from fcomp.model.sign._spec import Sign, three_valued

#: Every sign, by code.
SIGNS: tuple[Sign, ...] = declared(__name__, __path__, "S")

__all__ = ["Sign", "SIGNS", "three_valued"]
