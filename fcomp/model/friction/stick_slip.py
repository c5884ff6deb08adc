"""Karnopp's stick-slip friction (D. Karnopp, "Computer simulation of stick-slip friction in
mechanical dynamic systems", J. Dyn. Syst. Meas. Control 107, 1985): inside the velocity
band |v| < stick_band the friction balances the applied force u up to the break-away level
Fs; outside it is Fc sgn(v). Under rk4_events the band is not needed: the mass sticks
exactly at v = 0 while |u| <= Fs and slides at Fc."""

from pydantic import Field

from fcomp.model.friction._spec import FrictionModel, sgn


def force(p, Fc, v, u, z):
    """Karnopp's F [N]: min(max(u, -Fs), Fs) inside the band, Fc sgn(v) outside."""
    if abs(v) < p.friction_stick_band:
        return min(max(u, -p.friction_Fs), p.friction_Fs), 0.0
    return Fc * sgn(v), 0.0


def slide(p, Fc, d, v, u, z):
    """F = Fc d [N] while the mass slides in the direction d."""
    return Fc * d, 0.0


MODEL = FrictionModel(
    "stick_slip", 4, uses=("Fc", "Fs", "stick_band"), static="Fs", force=force, slide=slide,
    fields={"stick_band": Field(1e-4, gt=0, allow_inf_nan=False,
                                description="stick_slip: velocity band [m/s]")})
