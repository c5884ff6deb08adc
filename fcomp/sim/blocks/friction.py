"""Friction on the mass: Coulomb (eq. 2), LuGre (eqs. 68-71), the stick-slip variant and
Dahl's model. Each is declared in fcomp.model.friction_models; its law is here.

Dahl's model (P. R. Dahl, "A solid friction model", The Aerospace Corporation, TOR-0158
(3107-18)-1, 1968), in the first-order form of C. Canudas de Wit, H. Olsson, K. J. Astrom
and P. Lischinsky, "A new model for control of systems with friction", IEEE Trans. Autom.
Control 40(3), 1995, section II: dz/dt = v - sigma0 |v| z / Fc, F = sigma0 z. It is LuGre
with h(v) = Fc and no damping or viscous term, and shares its bristle state and its exact
step.

All forces in N, velocities in m/s. ``sgn(0) = 0`` as in Simulink's Coulomb and Viscous
Friction block, which the paper used for Table 2.
"""

from __future__ import annotations

import math

import numpy as np

from fcomp.model.friction_models import MODELS
from fcomp.model.registry import FRICTION
from fcomp.sim.jit import njit

NONE = FRICTION["none"]
COULOMB = FRICTION["coulomb"]
COULOMB_VISCOUS = FRICTION["coulomb_viscous"]
LUGRE = FRICTION["lugre"]
STICK_SLIP = FRICTION["stick_slip"]
DAHL = FRICTION["dahl"]


def _mask(models) -> int:
    """The codes of ``models`` as the bits of one integer, a constant of the compiled code."""
    return sum(1 << m.code for m in models)


#: The models that can stick, by the level the contact holds at rest, and the models with a
#: bristle state, from their declarations (fcomp.model.friction_models).
STATIC_FC = _mask(m for m in MODELS if m.static == "Fc")
STATIC_FS = _mask(m for m in MODELS if m.static == "Fs")
BRISTLE = _mask(m for m in MODELS if m.bristle)


@njit
def sgn(v: float) -> float:
    """Sign with sgn(0) = 0."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


@njit
def coulomb_level(t: float, Fc: float, fc_ramp: float, fc_step: float, fc_step_time: float) -> float:
    """Coulomb level Fc(t) [N]: constant (the paper), or drifting for robustness studies."""
    level = Fc + fc_ramp * t
    if fc_step != 0.0 and t >= fc_step_time:
        level += fc_step
    return level


@njit
def stribeck(v: float, Fc: float, Fs: float, v_s: float) -> float:
    """h(v) = Fc + (Fs - Fc) exp(-(v/v_s)^2), eq. (70)."""
    r = v / v_s
    q = r * r
    # exp(-q) is exactly 0.0 beyond q = 746; skipping the call there returns the same bits
    # and avoids libm's slow underflow path (which also sets errno)
    e = 0.0 if q > 746.0 else math.exp(-q)
    return Fc + (Fs - Fc) * e


@njit
def lugre_rate(v: float, Fc: float, Fs: float, v_s: float, sigma0: float) -> float:
    """a(v) = sigma0*|v|/h(v): the bristle state's decay rate in eq. (68) [1/s]."""
    return sigma0 * abs(v) / stribeck(v, Fc, Fs, v_s)


@njit
def lugre_zdot(v: float, z: float, Fc: float, Fs: float, v_s: float, sigma0: float) -> float:
    """dz_d/dt = v - sigma0*|v|/h(v)*z_d, eq. (68) [m/s]."""
    return v - lugre_rate(v, Fc, Fs, v_s, sigma0) * z


@njit
def lugre_force(v: float, z: float, zdot: float, sigma0: float, sigma1: float, Fv: float) -> float:
    """F = sigma0*z_d + sigma1*dz_d/dt + Fv*v, eq. (69) [N]."""
    return sigma0 * z + sigma1 * zdot + Fv * v


@njit
def dahl_zdot(v: float, z: float, Fc: float, sigma0: float) -> float:
    """Dahl's dz/dt = v - sigma0 |v| z / Fc [m/s] (his force F = sigma0 z)."""
    return v - sigma0 * abs(v) / Fc * z


@njit
def karnopp_force(v: float, u: float, Fc: float, Fs: float, band: float) -> float:
    """Stick-slip Coulomb friction (Karnopp): inside |v| < band the friction balances the
    applied force u up to the break-away level Fs; outside it is Fc*sgn(v). [N]"""
    if abs(v) < band:
        return min(max(u, -Fs), Fs)
    return Fc * sgn(v)


@njit(inline=True)
def friction_force(p, t: float, v: float, u: float, zb: float):
    """Friction on the mass of the model ``p.friction_model`` at time t, velocity v, applied
    force u and LuGre bristle state zb: returns (F [N], dz_d/dt [m/s]); dz_d/dt is 0 for
    the static models. ``p`` is the kernel's parameter tuple (fcomp.sim.packing)."""
    code = p.friction_model
    if code == NONE:
        return 0.0, 0.0
    Fc = coulomb_level(t, p.friction_Fc, p.friction_fc_ramp, p.friction_fc_step,
                       p.friction_fc_step_time)
    if code == LUGRE:
        dzb = lugre_zdot(v, zb, Fc, p.friction_Fs, p.friction_v_s, p.friction_sigma0)
        return lugre_force(v, zb, dzb, p.friction_sigma0, p.friction_sigma1, p.friction_Fv), dzb
    if code == COULOMB:
        return Fc * sgn(v), 0.0
    if code == DAHL:
        return p.friction_sigma0 * zb, dahl_zdot(v, zb, Fc, p.friction_sigma0)
    if code == COULOMB_VISCOUS:
        return Fc * sgn(v) + p.friction_Fv * v, 0.0
    if code == STICK_SLIP:
        return karnopp_force(v, u, Fc, p.friction_Fs, p.friction_stick_band), 0.0
    return math.nan, 0.0  # a code without its branch here: the run diverges at once


@njit(inline=True)
def bristle_level(p, v: float, Fc: float) -> float:
    """h(v) of a bristle model's dz_d/dt = v - sigma0 |v| z_d / h(v) [N]: LuGre's Stribeck
    curve, eq. (70); Fc for Dahl's model."""
    if p.friction_model == DAHL:
        return Fc
    return stribeck(v, Fc, p.friction_Fs, p.friction_v_s)


@njit(inline=True)
def bristle_exact(p, zb0: float, v: float, tau: float, Fc: float) -> float:
    """The bristle state after time tau with v held: the exact solution of eq. (68) (and of
    any model with a bristle state, fcomp.model.friction_models), z = z_ss + (z0 - z_ss)
    exp(-a tau) with a = sigma0|v|/h(v), z_ss = h(v) sgn(v)/sigma0.

    The method "rk4_lugre_exp" holds v at the mean velocity of the interval, which RK4
    already knows: (x(t + tau) - x(t))/tau, i.e. the previous stage's velocity for a stage
    and the RK4 quadrature (k1 + 2 k2 + 2 k3 + k4)[X]/6 for the step. That makes z exact for
    a frozen a(v) and, with a(v) small (sticking), z(t + tau) = z0 + x(t + tau) - x(t) to
    RK4's accuracy, where the end-point velocity would be first order. (bench/convergence.py)"""
    hv = bristle_level(p, v, Fc)
    a = p.friction_sigma0 * abs(v) / hv
    if a == 0.0:
        return zb0 + v * tau
    z_ss = hv * sgn(v) / p.friction_sigma0
    return z_ss + (zb0 - z_ss) * math.exp(-a * tau)


@njit(inline=True)
def held_level(p, t: float, t_held: float) -> float:
    """Coulomb level Fc(t) [N] with its jump (friction.fc_step) read at t_held, the instant a
    segment of the event-located method holds its discontinuous inputs at."""
    level = p.friction_Fc + p.friction_fc_ramp * t
    if p.friction_fc_step != 0.0 and t_held >= p.friction_fc_step_time:
        level += p.friction_fc_step
    return level


@njit(inline=True)
def can_stick(code: int) -> bool:
    """Whether a friction model is set-valued at v = 0, so that the mass can stick: the
    Coulomb-type models (``static`` in fcomp.model.friction_models). LuGre sticks through
    its bristle state instead (eq. 68)."""
    return ((STATIC_FC | STATIC_FS) >> code) & 1 == 1


@njit(inline=True)
def has_bristle(code: int) -> bool:
    """Whether a friction model carries the bristle state z_d (LuGre, eq. 68; Dahl): its
    declaration's ``bristle`` (fcomp.model.friction_models)."""
    return (BRISTLE >> code) & 1 == 1


@njit(inline=True)
def static_level(p, Fc: float) -> float:
    """The largest force the contact holds at rest [N]: Fc for coulomb and coulomb_viscous
    (Fc sgn(v) with sgn(0) anywhere in [-1, 1]; the viscous part is 0 at rest), the
    break-away level Fs for stick_slip (Karnopp); 0 for the models that cannot stick."""
    code = p.friction_model
    if (STATIC_FS >> code) & 1:
        return p.friction_Fs
    if (STATIC_FC >> code) & 1:
        return Fc
    return 0.0


@njit(inline=True)
def mode_friction(p, Fc: float, d: float, v: float, u: float, zb: float):
    """Friction of the event-located method, where the direction of motion d is a mode held
    over a segment: returns (F [N], dz_d/dt [m/s]). For a Coulomb-type model, d = +-1 is
    sliding, F = Fc d (+ Fv v for coulomb_viscous; Karnopp's stick_slip slides at Fc), and
    d = 0 is sticking, where the friction balances the applied force u exactly (the mode
    holds only while |u| <= static_level). LuGre, Dahl and none do not depend on d."""
    code = p.friction_model
    if code == LUGRE:
        dzb = lugre_zdot(v, zb, Fc, p.friction_Fs, p.friction_v_s, p.friction_sigma0)
        return lugre_force(v, zb, dzb, p.friction_sigma0, p.friction_sigma1, p.friction_Fv), dzb
    if code == DAHL:
        return p.friction_sigma0 * zb, dahl_zdot(v, zb, Fc, p.friction_sigma0)
    if code == NONE:
        return 0.0, 0.0
    if d == 0.0 and can_stick(code):
        return u, 0.0
    if code == COULOMB_VISCOUS:
        return Fc * d + p.friction_Fv * v, 0.0
    if code == COULOMB or code == STICK_SLIP:
        return Fc * d, 0.0
    return math.nan, 0.0  # a code without its branch here: the run diverges at once


def lugre_steady_force(v, Fc: float, Fs: float, v_s: float, Fv: float):
    """Steady-state LuGre force at constant velocity (dz_d/dt = 0), eq. (71) [N]."""
    v = np.asarray(v, dtype=float)
    return (Fc + (Fs - Fc) * np.exp(-((v / v_s) ** 2))) * np.sign(v) + Fv * v
