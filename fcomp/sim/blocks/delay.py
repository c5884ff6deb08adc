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

from fcomp.sim.jit import njit
from fcomp.model.registry import DELAY_INTERP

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


# --- the delay line of the event-located method -----------------------------------------
# Its samples are the ends of every accepted segment: the grid steps and the switching
# instants between them, so that no interpolation spans a kink of a delayed signal. Each
# sample keeps the signal's value and its derivative from the left and from the right
# (they differ at a switching instant). Samples live in a ring of capacity cap under
# absolute indices first..last (slot = index % cap).


@njit(inline=True)
def history_locate(ht, first: int, last: int, cap: int, j: int, q: float) -> int:
    """The absolute index j, first <= j <= last, with t_j <= q < t_{j+1} (j = last when
    q >= t_last), walked to from a previous answer j: queries move forward with time, and
    only a root search steps back within one segment."""
    if j < first:
        j = first
    if j > last:
        j = last
    while j < last and ht[(j + 1) % cap] <= q:
        j += 1
    while j > first and ht[j % cap] > q:
        j -= 1
    return j


@njit(inline=True)
def history_value(ht, hv, hdr, hdl, last: int, cap: int, j: int, q: float, col: int,
                  interp: int):
    """(value, time derivative) of column col of the samples at time q in [t_j, t_{j+1}]:
    linear interpolation (Simulink's Transport Delay) or cubic Hermite with the right
    derivative at t_j and the left derivative at t_{j+1}."""
    k0 = j % cap
    a = hv[k0, col]
    if j == last:
        return a, hdr[k0, col]
    k1 = (j + 1) % cap
    t0 = ht[k0]
    dt = ht[k1] - t0
    w = (q - t0) / dt
    b = hv[k1, col]
    if interp == LINEAR:
        return a + w * (b - a), (b - a) / dt
    da = hdr[k0, col] * dt
    db = hdl[k1, col] * dt
    w2 = w * w
    w3 = w2 * w
    value = ((2.0 * w3 - 3.0 * w2 + 1.0) * a + (w3 - 2.0 * w2 + w) * da
             + (-2.0 * w3 + 3.0 * w2) * b + (w3 - w2) * db)
    rate = ((6.0 * w2 - 6.0 * w) * a + (3.0 * w2 - 4.0 * w + 1.0) * da
            + (6.0 * w - 6.0 * w2) * b + (3.0 * w2 - 2.0 * w) * db) / dt
    return value, rate
