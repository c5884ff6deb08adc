"""The friction models, each declared once: its name and kernel code, the friction
parameters it uses (and those it needs above 0), whether the mass can stick under it and at
which level, and whether it carries a bristle state.

The tables that other modules used to keep by hand are derived from :data:`MODELS`: the
registry's names and codes (fcomp.model.registry.FRICTION), the parameters that act on a
run (fcomp.model.relevance), the models with a stuck mode and their static levels, and
the models with a bristle state that rk4_lugre_exp and rk4_events advance by its exact
solution (fcomp.sim.blocks.friction), the expected cost of a run (fcomp.sweep.backends) and
the tests' parametrisation. The laws themselves are fcomp.sim.blocks.friction's, compiled.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class FrictionModel:
    """One friction law acting on the mass of eq. (2)."""

    name: str
    code: int  # the kernel's integer code; never reused, never renumbered
    uses: tuple[str, ...]  # friction.* parameters it reads (Fc's drift aside)
    #: the force the contact holds at rest, where the mass can stick: Fc for Coulomb's
    #: sgn(0) in [-1, 1], the break-away level Fs for Karnopp's; None: it cannot stick
    static: Literal["Fc", "Fs"] | None
    #: a bristle state z_d with dz_d/dt = v - sigma0 |v| z_d / h(v), linear in z_d at a
    #: held v, so that the exponential step of rk4_lugre_exp and rk4_events solves it exactly
    bristle: bool
    law: str  # the equation, as the docs and ``fcomp params`` show it
    #: friction.* parameters the law divides by: a config that sets one to 0 is refused
    positive: tuple[str, ...] = ()


MODELS: tuple[FrictionModel, ...] = (
    FrictionModel("none", 0, (), None, False, "F = 0"),
    FrictionModel("coulomb", 1, ("Fc",), "Fc", False,
                  "F = Fc sgn(v), sgn(0) = 0 (eq. 2; Simulink's Coulomb and Viscous Friction)"),
    FrictionModel("coulomb_viscous", 2, ("Fc", "Fv"), "Fc", False, "F = Fc sgn(v) + Fv v"),
    FrictionModel("lugre", 3, ("Fc", "Fs", "Fv", "v_s", "sigma0", "sigma1"), None, True,
                  "LuGre, eqs. (68)-(70): F = sigma0 z + sigma1 dz/dt + Fv v"),
    FrictionModel("stick_slip", 4, ("Fc", "Fs", "stick_band"), "Fs", False,
                  "Karnopp: sticks while |u| <= Fs inside |v| < stick_band, else Fc sgn(v)"),
    FrictionModel("dahl", 5, ("Fc", "sigma0"), None, True,
                  "Dahl: dz/dt = v - sigma0 |v| z / Fc, F = sigma0 z (Dahl 1968; Canudas de Wit "
                  "et al. 1995, sec. II)", positive=("Fc",)),
)

#: name -> model.
BY_NAME = {m.name: m for m in MODELS}

__all__ = ["FrictionModel", "MODELS", "BY_NAME"]
