"""Friction on the mass: the friction models of fcomp.model.friction, compiled, and
what every model shares (its Coulomb level's drift, the exact bristle step, the stuck
mode's level). A model's laws are written once, in its own module there; here they are
dispatched on the model's code by a chain of tests that numba inlines (:func:`branch`),
built from the declarations, so that adding a module there adds its branch here.

A model's laws (``force``, ``slide``, ``level``) are inlined into the kernels' right-hand
sides, as a hand-written branch would be; the other functions of its module and ``sgn``
are compiled once each and called (:func:`fcomp.sim.jit.compiled_law`), as the kernels
call any small ``@njit`` function, which keeps the kernels' compile time where it was.

All forces in N, velocities in m/s. ``sgn(0) = 0`` as in Simulink's Coulomb and Viscous
Friction block, which the paper used for Table 2.
"""

from __future__ import annotations

import math
import sys
import types

from fcomp.model.friction import MODELS, sgn
from fcomp.sim.jit import compiled_law, njit

# every function of a model's module, so that its laws may call each other
compiled_law(sgn)
for _model in MODELS:
    _module = _model.force.__module__
    for _fn in vars(sys.modules[_module]).values():
        if isinstance(_fn, types.FunctionType) and _fn.__module__ == _module:
            compiled_law(_fn)


def _mask(models) -> int:
    """The codes of ``models`` as the bits of one integer, a constant of the compiled code."""
    return sum(1 << m.code for m in models)


#: The models that can stick, by the level the contact holds at rest, and the models with a
#: bristle state, from their declarations (fcomp.model.friction).
STATIC_FC = _mask(m for m in MODELS if m.static == "Fc")
STATIC_FS = _mask(m for m in MODELS if m.static == "Fs")
BRISTLE = _mask(m for m in MODELS if m.bristle)


def branch(name: str, args: str, cases: dict[int, tuple[object, str]], otherwise: str):
    """A compiled ``name(code, <args>)`` that returns ``law(<its arguments>)`` of the case
    ``code: (law, "its arguments")`` it is given, and the expression ``otherwise`` for any
    other code: the ``if code == ...`` chain one would write by hand, one test per model,
    written out here from the declarations (its text is the function's ``source``) and
    inlined into the kernels, each law inlined into its branch. A chain of nested
    functions compiles to the same code, but numba then inlines every level at every call
    site, and the kernels' cold compile grew by a third (65-74 s against 53 s)."""
    lines = [f"def {name}(code, {args}):"]
    namespace = {"math": math}
    for code, (law, law_args) in sorted(cases.items()):
        namespace[f"law_{code}"] = njit(law, inline=True, cache=False)
        lines += [f"    if code == {code}:", f"        return law_{code}({law_args})"]
    lines.append(f"    return {otherwise}")
    source = "\n".join(lines) + "\n"
    exec(compile(source, f"<fcomp.sim.blocks.friction.{name}>", "exec"), namespace)
    dispatch = njit(namespace[name], inline=True, cache=False)
    dispatch.source = source
    return dispatch


_FORCE = "p, Fc, v, u, z"
#: (F, dz_d/dt) of the model's ``force``, of its ``slide`` (its ``force`` if it has none)
#: and h(v) of its ``level``; a code without a model gets NaN, so that its run diverges
_force = branch("force", _FORCE, {m.code: (m.force, _FORCE) for m in MODELS},
                "(math.nan, 0.0)")
_slide = branch("slide", "p, Fc, d, v, u, z",
                {m.code: (m.force, _FORCE) if m.slide is None else (m.slide, "p, Fc, d, v, u, z")
                 for m in MODELS}, "(math.nan, 0.0)")
_level = branch("level", "p, v, Fc", {m.code: (m.level, "p, v, Fc") for m in MODELS if m.bristle},
                "math.nan")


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
    return ((STATIC_FC | STATIC_FS) >> code) & 1 == 1


@njit(inline=True)
def has_bristle(code: int) -> bool:
    """Whether a friction model carries the bristle state z_d (LuGre, eq. 68; Dahl): its
    declaration's ``bristle`` (fcomp.model.friction)."""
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
    over a segment: returns (F [N], dz_d/dt [m/s]). d = 0 for a model that can stick is
    sticking, where the friction balances the applied force u exactly (the mode holds only
    while |u| <= static_level); otherwise the model's ``slide`` law (fcomp.model.friction),
    which for LuGre, Dahl and none is their ``force`` and does not depend on d."""
    code = p.friction_model
    if d == 0.0 and can_stick(code):
        return u, 0.0
    return _slide(code, p, Fc, d, v, u, zb)
