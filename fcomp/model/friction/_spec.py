"""What a friction model declares, and the one helper its law may share with the others.

A friction model is one module of this package that defines ``MODEL``, a
:class:`FrictionModel`. Its laws are plain Python functions of floats and of the kernel's
parameter tuple ``p`` (fcomp.sim.packing: ``p.friction_sigma0`` is ``friction.sigma0``), so
that this package imports neither numba nor the simulation; fcomp.sim.blocks.friction
compiles them into the kernels, together with every other function their modules define
(such as LuGre's Stribeck curve) and :func:`sgn`. A law may therefore call only functions of
its own module, :func:`sgn`, ``abs``, ``min``, ``max`` and ``math``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Literal, Mapping

from pydantic.fields import FieldInfo


def sgn(v: float) -> float:
    """Sign with sgn(0) = 0, as Simulink's Coulomb and Viscous Friction block (eq. 2)."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


@dataclass(frozen=True)
class FrictionModel:
    """One friction law acting on the mass of eq. (2), declared once, in its own module.

    The laws, in N and m/s, at the Coulomb level ``Fc`` of the instant (fcomp.sim.blocks.
    friction adds its drift), velocity ``v``, applied force ``u`` and bristle state ``z``:

    - ``force(p, Fc, v, u, z) -> (F, dz/dt)``: the smooth right-hand side of the fixed-step
      methods; ``dz/dt`` is 0 for a model without a bristle state;
    - ``slide(p, Fc, d, v, u, z) -> (F, dz/dt)``: under rk4_events, the law while the mass
      slides in the direction ``d = +-1`` held over a segment. A model that can stick
      (``static``) needs it; the others default to ``force``. While a model sticks (d = 0)
      the contact balances u exactly, whatever the model (fcomp.sim.events);
    - ``level(p, v, Fc) -> h(v)``: for a model with a bristle state dz/dt = v - sigma0 |v| z
      / h(v), linear in z at a held v, whose exact solution rk4_lugre_exp and rk4_events
      use (fcomp.sim.blocks.friction.bristle_exact). Declaring it declares the bristle
      state.
    """

    name: str  # the config's friction.model, and the module's name
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # friction.* parameters it reads (Fc's drift aside)
    #: the force the contact holds at rest, where the mass can stick: Fc for Coulomb's
    #: sgn(0) in [-1, 1], the break-away level Fs for Karnopp's; None: it cannot stick
    static: Literal["Fc", "Fs"] | None
    force: Callable
    slide: Callable | None = None
    level: Callable | None = None
    #: friction.* parameters the law divides by: a config that sets one to 0 is refused
    positive: tuple[str, ...] = ()
    #: the friction.* parameters this model brings, as pydantic fields (float, with their
    #: default, bounds, unit and description); the levels Fc, Fs and Fv that most models
    #: share belong to the friction block itself (fcomp.model.params.Friction)
    fields: Mapping[str, FieldInfo] = field(default_factory=dict)

    @property
    def bristle(self) -> bool:
        """Whether the model carries the bristle state z_d (eq. 68)."""
        return self.level is not None
