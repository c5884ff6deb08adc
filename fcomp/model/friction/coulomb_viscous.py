"""Coulomb and viscous friction: F = Fc sgn(v) + Fv v (Simulink's Coulomb and Viscous
Friction block with its viscous term on). At rest the viscous part is 0 and the contact
holds up to Fc, as under eq. (2)."""

from fcomp.model.friction._spec import FrictionModel, sgn


def force(p, Fc, v, u, z):
    """F = Fc sgn(v) + Fv v [N]."""
    return Fc * sgn(v) + p.friction_Fv * v, 0.0


def slide(p, Fc, d, v, u, z):
    """F = Fc d + Fv v [N] while the mass slides in the direction d."""
    return Fc * d + p.friction_Fv * v, 0.0


MODEL = FrictionModel("coulomb_viscous", 2, uses=("Fc", "Fv"), static="Fc", force=force,
                      slide=slide)
