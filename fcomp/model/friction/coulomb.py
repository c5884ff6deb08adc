"""Coulomb friction, eq. (2): F = Fc sgn(v) with sgn(0) = 0, as Simulink's Coulomb and
Viscous Friction block that the paper used for Table 2. At rest sgn(0) is anywhere in
[-1, 1]: the event-located method lets the mass stick while |u| <= Fc."""

from fcomp.model.friction._spec import FrictionModel, sgn


def force(p, Fc, v, u, z):
    """F = Fc sgn(v) [N], eq. (2)."""
    return Fc * sgn(v), 0.0


def slide(p, Fc, d, v, u, z):
    """F = Fc d [N] while the mass slides in the direction d."""
    return Fc * d, 0.0


MODEL = FrictionModel("coulomb", 1, uses=("Fc",), static="Fc", force=force, slide=slide)
