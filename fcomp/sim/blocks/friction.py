"""Friction on the mass: the friction models of fcomp.model.friction, compiled, and
what every model shares (its Coulomb level's drift, the exact bristle step, the stuck
mode's level). A model's laws are written once, in its own module there; here they are
dispatched on the model's code by a chain of tests that numba inlines
(:func:`fcomp.sim.jit.branch`), built from the declarations, so that adding a module there
adds its branch here.

A model's laws (``force``, ``slide``, ``level``) are inlined into the kernels' right-hand
sides, as a hand-written branch would be; the other functions of its module and ``sgn``
are compiled once each and called (:func:`fcomp.sim.jit.compiled_law`), as the kernels
call any small ``@njit`` function: inlined at every call site as well, they lengthened
the kernels' cold compile from 65 s to 72 s.

All forces in N, velocities in m/s. ``sgn(0) = 0`` as in Simulink's Coulomb and Viscous
Friction block, which the paper used for Table 2.
"""

from __future__ import annotations

import math
import sys
import types

from fcomp.model.friction import MODELS, OUTSIDE_CODES, sgn
from fcomp.sim.jit import branch, call_law, code_mask, compiled_law, in_mask, njit


def compile_module(name: str) -> None:
    """Make every function of a friction model's module callable from compiled code, so
    that its laws may call each other (and ``sgn``)."""
    for fn in vars(sys.modules[name]).values():
        if isinstance(fn, types.FunctionType) and fn.__module__ == name:
            compiled_law(fn)


compiled_law(sgn)
for _model in MODELS:
    compile_module(_model.force.__module__)


#: The models that can stick, by the level the contact holds at rest, and the models with a
#: bristle state, from their declarations (fcomp.model.friction), the codes of models from
#: outside the package that do so included.
STATIC_FC = code_mask([m.code for m in MODELS if m.static == "Fc"] + [OUTSIDE_CODES["Fc"]])
STATIC_FS = code_mask([m.code for m in MODELS if m.static == "Fs"] + [OUTSIDE_CODES["Fs"]])
BRISTLE = code_mask([m.code for m in MODELS if m.bristle] + [OUTSIDE_CODES["bristle"]])
OUTSIDE_FIRST, OUTSIDE_LAST = min(OUTSIDE_CODES.values()), max(OUTSIDE_CODES.values())

#: The laws of a model from outside the package, compiled as one C callback by
#: fcomp.sim.packing.outside_law: (what, Fc, d, v, u, z, address of the kernel's parameter
#: tuple) -> the value ``what`` asks for (WHAT_*). The kernels read the callback's address,
#: an integer field of their parameter tuple, and call it (fcomp.sim.jit.call_law), so they
#: compile once for all such models and load from numba's cache for any of them. For a
#: built-in model that field is None, and the kernels are specialised without an indirect
#: call (fcomp.sim.jit.call_law).
OUTSIDE_SIG = "float64(int64, float64, float64, float64, float64, float64, uint64)"
#: What the callback returns: F and dz/dt of ``force``, F of ``slide`` (a model that slides
#: in a direction mode can stick, and then has no bristle state), and h(v) of ``level``.
WHAT_F, WHAT_DZ, WHAT_SLIDE, WHAT_LEVEL = 0, 1, 2, 3


@njit(inline=True)
def _outside_force(code, p, Fc, v, u, z):
    """(F, dz/dt) of a model from outside the package, through its callback; NaN for a
    code of no model at all, so that its run diverges at once."""
    if OUTSIDE_FIRST <= code <= OUTSIDE_LAST:
        law = p.friction_outside_law
        dz = call_law(law, WHAT_DZ, Fc, 0.0, v, u, z, p) if in_mask(BRISTLE, code) else 0.0
        return call_law(law, WHAT_F, Fc, 0.0, v, u, z, p), dz
    return math.nan, 0.0


@njit(inline=True)
def _outside_slide(code, p, Fc, d, v, u, z):
    """(F, dz/dt) of a model from outside the package sliding in the direction d: its
    ``slide`` if it can stick (it must declare one), else its ``force``."""
    if not can_stick(code):
        return _outside_force(code, p, Fc, v, u, z)
    return call_law(p.friction_outside_law, WHAT_SLIDE, Fc, d, v, u, z, p), 0.0


@njit(inline=True)
def _outside_level(code, p, v, Fc):
    """h(v) of a model from outside the package with a bristle state."""
    if OUTSIDE_FIRST <= code <= OUTSIDE_LAST:
        return call_law(p.friction_outside_law, WHAT_LEVEL, Fc, 0.0, v, 0.0, 0.0, p)
    return math.nan


_FORCE, _SLIDE, _LEVEL = "p, Fc, v, u, z", "p, Fc, d, v, u, z", "p, v, Fc"
#: (F, dz_d/dt) of the model's ``force``, of its ``slide`` (its ``force`` if it has none)
#: and h(v) of its ``level``
_force = branch("force", _FORCE, {m.code: (m.force, _FORCE) for m in MODELS}, _outside_force)
_slide = branch("slide", _SLIDE, {m.code: (m.force, _FORCE) if m.slide is None else
                                  (m.slide, _SLIDE) for m in MODELS}, _outside_slide)
_level = branch("level", _LEVEL, {m.code: (m.level, _LEVEL) for m in MODELS if m.bristle},
                _outside_level)


@njit
def coulomb_level(t: float, Fc: float, fc_ramp: float, fc_step: float, fc_step_time: float) -> float:
    """Coulomb level Fc(t) [N]: constant (the paper), or drifting for robustness studies."""
    level = Fc + fc_ramp * t
    if fc_step != 0.0 and t >= fc_step_time:
        level += fc_step
    return level


@njit(inline=True)
def friction_force(p, t: float, v: float, u: float, zb: float):
    """Friction on the mass of the model ``p.friction_model`` at time t, velocity v, applied
    force u and bristle state zb: returns (F [N], dz_d/dt [m/s]), the model's ``force``
    (fcomp.model.friction) at the Coulomb level of the instant. ``p`` is the kernel's
    parameter tuple (fcomp.sim.packing)."""
    Fc = coulomb_level(t, p.friction_Fc, p.friction_fc_ramp, p.friction_fc_step,
                       p.friction_fc_step_time)
    return _force(p.friction_model, p, Fc, v, u, zb)


@njit(inline=True)
def bristle_level(p, v: float, Fc: float) -> float:
    """h(v) of a bristle model's dz_d/dt = v - sigma0 |v| z_d / h(v) [N]: its ``level``
    (LuGre's Stribeck curve, eq. 70; Fc for Dahl's model)."""
    return _level(p.friction_model, p, v, Fc)


@njit(inline=True)
def bristle_exact(p, zb0: float, v: float, tau: float, Fc: float) -> float:
    """The bristle state after time tau with v held: the exact solution of eq. (68) (and of
    any model with a bristle state, fcomp.model.friction), z = z_ss + (z0 - z_ss)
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
    Coulomb-type models (``static`` in fcomp.model.friction). LuGre sticks through
    its bristle state instead (eq. 68)."""
    return in_mask(STATIC_FC | STATIC_FS, code)


@njit(inline=True)
def has_bristle(code: int) -> bool:
    """Whether a friction model carries the bristle state z_d (LuGre, eq. 68; Dahl): its
    declaration's ``bristle`` (fcomp.model.friction)."""
    return in_mask(BRISTLE, code)


@njit(inline=True)
def static_level(p, Fc: float) -> float:
    """The largest force the contact holds at rest [N]: Fc for coulomb and coulomb_viscous
    (Fc sgn(v) with sgn(0) anywhere in [-1, 1]; the viscous part is 0 at rest), the
    break-away level Fs for stick_slip (Karnopp); 0 for the models that cannot stick."""
    code = p.friction_model
    if in_mask(STATIC_FS, code):
        return p.friction_Fs
    if in_mask(STATIC_FC, code):
        return Fc
    return 0.0


@njit(inline=True)
def mode_friction(p, Fc: float, d: float, v: float, u: float, zb: float):
    """Friction of the event-located method, where the direction of motion d is a mode held
    over a segment: returns (F [N], dz_d/dt [m/s]). d = 0 for a model that can stick is
    sticking, where the friction balances the applied force u exactly (the mode holds only
    while |u| <= static_level); otherwise the model's ``slide`` law (fcomp.model.friction),
    which for LuGre, Dahl and none is their ``force`` and does not depend on d."""
    code = p.friction_model
    if d == 0.0 and can_stick(code):
        return u, 0.0
    return _slide(code, p, Fc, d, v, u, zb)
