"""The measurement delay e^{-T_d s} as a ring buffer of past major-step samples, eq. (18).

Samples are stored at the major steps t_i = i*h together with their time derivatives, one
slot per step, the newest sample i in slot s, each signal's value and derivative in columns
of buf[slot, column]. A delayed value at t - T_d between two samples is interpolated
linearly (what Simulink's Transport Delay does) or by cubic Hermite interpolation with the
stored derivatives, which keeps the 4th order of RK4. Before t = T_d the line returns its
initial sample (the kernel's measure()).
"""

from __future__ import annotations

import math

from fcomp.jit import njit
from fcomp.registry import DELAY_INTERP

LINEAR = DELAY_INTERP["linear"]


@njit(inline=True)
def ring_slots(q: float, i: int, s: int, size: int):
    """Where the fractional sample index q (q <= i, q > i + 1 - size) lies in a ring buffer
    whose newest sample i sits in slot s: (slot of floor(q), slot of floor(q) + 1, weight
    w = q - floor(q)). No integer division: the ring offset is applied by one wrap."""
    k0 = math.floor(q)
    w = q - k0
    j0 = s - (i - int(k0))
    if j0 < 0:
        j0 += size
    j1 = j0 + 1
    if j1 == size:
        j1 = 0
    return j0, j1, w


@njit(inline=True)
def ring_value(buf, col: int, dcol: int, j0: int, j1: int, w: float, h: float,
               interp: int) -> float:
    """Interpolated value of column ``col`` of a ring buffer buf[slot, column] between slots
    j0 and j1 (weight w); dcol holds the stored time derivatives for Hermite. The same
    arithmetic in both layouts."""
    a = buf[j0, col]
    if w == 0.0:
        return a
    b = buf[j1, col]
    if interp == LINEAR:
        return a + w * (b - a)
    da = buf[j0, dcol] * h
    db = buf[j1, dcol] * h
    w2 = w * w
    w3 = w2 * w
    return ((2.0 * w3 - 3.0 * w2 + 1.0) * a + (w3 - 2.0 * w2 + w) * da
            + (-2.0 * w3 + 3.0 * w2) * b + (w3 - w2) * db)
