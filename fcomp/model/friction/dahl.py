"""Dahl's friction model (P. R. Dahl, "A solid friction model", The Aerospace Corporation,
TOR-0158(3107-18)-1, 1968), in the first-order form of C. Canudas de Wit, H. Olsson,
K. J. Astrom and P. Lischinsky, "A new model for control of systems with friction", IEEE
Trans. Autom. Control 40(3), 1995, section II:

    dz/dt = v - sigma0 |v| z / Fc,    F = sigma0 z.

It is LuGre's eq. (68) with h(v) = Fc and no damping or viscous term, so it shares the
bristle state and its exact step; it uses LuGre's bristle stiffness sigma0.
"""

from fcomp.model.friction._spec import FrictionModel


def force(p, Fc, v, u, z):
    """(F = sigma0 z [N], dz/dt = v - sigma0 |v| z / Fc [m/s])."""
    return p.friction_sigma0 * z, v - p.friction_sigma0 * abs(v) / Fc * z


def level(p, v, Fc):
    """h(v) = Fc [N]: Dahl's bristles saturate at the Coulomb level."""
    return Fc


MODEL = FrictionModel("dahl", 5, uses=("Fc", "sigma0"), static=None, force=force,
                      level=level, positive=("Fc",))
