"""Reference signals r(t) [m] and the reference filter H_p(s) = 1/(1 + s/w_pc), eq. (67).

The signals are the modules of fcomp.model.reference, each with its laws written once
there; here they are compiled into a dispatch on the reference's code
(fcomp.sim.jit.branch), built from the declarations, so that adding a module there adds its
branch here.
"""

from __future__ import annotations

import math

from fcomp.model.reference import REFERENCES, periodic_edge
from fcomp.sim.jit import branch, code_mask, compiled_law, in_mask, njit

compiled_law(periodic_edge)

#: The references read at the major step and held over its stages, as the bits of one
#: integer (a constant of the compiled code), from their declarations.
HELD = code_mask(r.code for r in REFERENCES if r.held)

_SIGNAL, _EDGE = "t, amplitude, start, period, frequency", "t, start, period"


#: r(t) and the next edge of the reference ``code``; for a code of no reference, NaN (its
#: run diverges at once) and no edge
_signal = branch("signal", _SIGNAL, {r.code: (r.signal, _SIGNAL) for r in REFERENCES},
                 math.nan)
_edge = branch("edge", _EDGE, {r.code: (r.edge, _EDGE) for r in REFERENCES}, math.inf)


@njit
def reference(code: int, t: float, amplitude: float, start: float, period: float,
              frequency: float) -> float:
    """r(t) of the reference ``code`` (fcomp.model.reference): step at ``start``; square and
    triangle waves of +-amplitude starting upward at t = 0; sine amplitude*sin(2 pi f t);
    ramp amplitude*(t - start) for t >= start."""
    return _signal(code, t, amplitude, start, period, frequency)


@njit
def reference_filter_rate(r: float, r_f: float, w_pc: float) -> float:
    """d r_f/dt of H_p(s) = 1/(1 + s/w_pc), eq. (67)."""
    return w_pc * (r - r_f)


@njit(inline=True)
def reference_signal(p, t: float, t_major: float) -> float:
    """r(t) of the run's reference (``p``: the kernel's parameter tuple). Step and square
    references (``held``) are read at the major step t_major and held over its RK4 stages,
    as Simulink's Step block does in a fixed-step run, so a step at t_s acts exactly at
    t_s."""
    kind = p.reference_kind
    held = in_mask(HELD, kind)
    return reference(kind, t_major if held else t, p.reference_amplitude, p.reference_start,
                     p.reference_period, p.reference_frequency)


@njit(inline=True)
def next_edge(p, t: float) -> float:
    """The first instant after t at which r(t) or its slope jumps (inf if none): the step
    and the start of a ramp at reference.start, the square wave's edges every half period,
    the triangle's corners at P/4 + k P/2 (each reference's ``edge``). The event-located
    method ends a segment there."""
    return _edge(p.reference_kind, t, p.reference_start, p.reference_period)
