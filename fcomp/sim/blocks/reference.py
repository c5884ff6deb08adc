"""Reference signals r(t) [m] and the reference filter H_p(s) = 1/(1 + s/w_pc), eq. (67)."""

from __future__ import annotations

import math

from fcomp.sim.jit import njit
from fcomp.model.registry import REFERENCE

STEP, SQUARE = REFERENCE["step"], REFERENCE["square"]
TRIANGLE, SINE = REFERENCE["triangle"], REFERENCE["sine"]
RAMP = REFERENCE["ramp"]


@njit
def reference(code: int, t: float, amplitude: float, start: float, period: float,
              frequency: float) -> float:
    """r(t): step at ``start``; square and triangle waves of +-amplitude starting upward at
    t = 0; sine amplitude*sin(2 pi f t); ramp amplitude*(t - start) for t >= start."""
    if code == STEP:
        return amplitude if t >= start else 0.0
    if code == SQUARE:
        phase = (t / period) % 1.0
        return amplitude if phase < 0.5 else -amplitude
    if code == TRIANGLE:
        phase = (t / period + 0.25) % 1.0  # r(0) = 0, rising
        return amplitude * (4.0 * phase - 1.0 if phase < 0.5 else 3.0 - 4.0 * phase)
    if code == SINE:
        return amplitude * math.sin(2.0 * math.pi * frequency * t)
    return amplitude * (t - start) if t >= start else 0.0


@njit
def reference_filter_rate(r: float, r_f: float, w_pc: float) -> float:
    """d r_f/dt of H_p(s) = 1/(1 + s/w_pc), eq. (67)."""
    return w_pc * (r - r_f)


@njit(inline=True)
def reference_signal(p, t: float, t_major: float) -> float:
    """r(t) of the run's reference (``p``: the kernel's parameter tuple). Step and square
    references are read at the major step t_major and held over its RK4 stages, as
    Simulink's Step block does in a fixed-step run, so a step at t_s acts exactly at t_s."""
    kind = p.reference_kind
    held = kind == STEP or kind == SQUARE
    return reference(kind, t_major if held else t, p.reference_amplitude, p.reference_start,
                     p.reference_period, p.reference_frequency)


@njit(inline=True)
def next_edge(p, t: float) -> float:
    """The first instant after t at which r(t) or its slope jumps (inf if none): the step
    and the start of a ramp at reference.start, the square wave's edges every half period,
    the triangle's corners at P/4 + k P/2. The event-located method ends a segment there."""
    kind = p.reference_kind
    if kind == STEP or kind == RAMP:
        return p.reference_start if p.reference_start > t else math.inf
    if kind == SQUARE or kind == TRIANGLE:
        half = 0.5 * p.reference_period
        offset = 0.0 if kind == SQUARE else 0.5 * half
        k = math.floor((t - offset) / half) + 1.0
        edge = offset + k * half
        while edge <= t:
            k += 1.0
            edge = offset + k * half
        return edge
    return math.inf
