"""The reference signals r(t) entering the reference filter, eq. (67), one module each: the
only place one is declared.

Each module of this package (step, square, triangle, sine, ramp) defines ``R``, a
:class:`ReferenceSignal`: its name and kernel code, the parameters it reads, whether it is
held over a step's stages, and its laws r(t) and the instants where it jumps. The
registry's names and codes (fcomp.model.registry.REFERENCE), the parameters that act on a
run (fcomp.model.relevance) and the kernels' compiled dispatch
(fcomp.sim.blocks.reference) are derived from :data:`REFERENCES`. Adding a reference is
adding a module here (docs/model.md, "Adding another model choice").
"""

from __future__ import annotations

from fcomp.model.declared import declared
from fcomp.model.reference._spec import ReferenceSignal, periodic_edge

#: Every reference signal, by code.
REFERENCES: tuple[ReferenceSignal, ...] = declared(__name__, __path__, "R")

__all__ = ["ReferenceSignal", "REFERENCES", "periodic_edge"]
