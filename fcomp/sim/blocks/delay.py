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
from fcomp.sim.packing import NDELAYED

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
    arithmetic in both layouts. At w = 1/2, the half step of a delay of whole steps, the
    Hermite weights are the constants 1/2, 1/8, 1/2 and -1/8, which :func:`hermite`
    computes exactly (they are binary fractions): the same value, bit for bit."""
    a = buf[j0, col]
    if w == 0.0:
        return a
    b = buf[j1, col]
    if interp == LINEAR:
        return a + w * (b - a)
    da = buf[j0, dcol] * h
    db = buf[j1, dcol] * h
    if w == 0.5:
        return 0.5 * a + 0.125 * da + 0.5 * b + -0.125 * db
    return hermite(a, da, b, db, w)


# --- the delay line of the event-located method -----------------------------------------
# Its samples are the ends of every accepted segment: the grid steps and the switching
# instants between them, so that no interpolation spans a kink of a delayed signal. Each
# sample keeps the signal's value and its derivative from the left and from the right
# (they differ at a switching instant). Samples live in one array h[slot, column], a ring
# of capacity cap, a power of two, under absolute indices first..last (slot = index &
# (cap - 1), the remainder of index / cap without a division); a sample's row
# holds its time, the mass's direction mode from it on, and per signal (column c of
# fcomp.sim.packing.DELAYED) the value at H_VALUE + c, the slopes at H_RIGHT + c and
# H_LEFT + c.

H_TIME, H_MODE, H_VALUE = 0, 1, 2
H_RIGHT = H_VALUE + NDELAYED
H_LEFT = H_RIGHT + NDELAYED
NHISTORY = H_LEFT + NDELAYED  # columns of a sample


@njit
def hermite(a: float, da: float, b: float, db: float, w: float) -> float:
    """The cubic Hermite interpolant at the fraction w between the values a and b with
    the slopes da and db (both times the interval's length)."""
    w2 = w * w
    w3 = w2 * w
    return ((2.0 * w3 - 3.0 * w2 + 1.0) * a + (w3 - 2.0 * w2 + w) * da
            + (-2.0 * w3 + 3.0 * w2) * b + (w3 - w2) * db)


@njit(inline=True)
def history_locate(h, first: int, last: int, cap: int, j: int, q: float) -> int:
    """The absolute index j, first <= j <= last, with t_j <= q < t_{j+1} (j = last when
    q >= t_last), walked to from a previous answer j: queries move forward with time, and
    only a root search steps back within one segment."""
    if j < first:
        j = first
    if j > last:
        j = last
    while j < last and h[(j + 1) & (cap - 1), H_TIME] <= q:
        j += 1
    while j > first and h[j & (cap - 1), H_TIME] > q:
        j -= 1
    return j


@njit(inline=True)
def history_at(h, last: int, cap: int, j: int, q: float):
    """Where time q lies in [t_j, t_{j+1}]: (slot of j, slot of j + 1, weight
    w = (q - t_j) / (t_{j+1} - t_j), the interval's length, whether j is the newest
    sample). Found once for all the signals read at q."""
    k0 = j & (cap - 1)
    if j == last:
        return k0, k0, 0.0, 0.0, True
    k1 = (j + 1) & (cap - 1)
    t0 = h[k0, H_TIME]
    dt = h[k1, H_TIME] - t0
    return k0, k1, (q - t0) / dt, dt, False


@njit(inline=True)
def history_value(h, at, col: int, interp: int):
    """(value, time derivative) of signal col at the place ``at`` (:func:`history_at`):
    linear interpolation (Simulink's Transport Delay) or cubic Hermite with the right
    derivative at t_j and the left derivative at t_{j+1}; at and beyond the newest sample,
    its value and its right derivative."""
    k0, k1, w, dt, newest = at
    a = h[k0, H_VALUE + col]
    if newest:
        return a, h[k0, H_RIGHT + col]
    b = h[k1, H_VALUE + col]
    if interp == LINEAR:
        return a + w * (b - a), (b - a) / dt
    da = h[k0, H_RIGHT + col] * dt
    db = h[k1, H_LEFT + col] * dt
    w2 = w * w
    rate = ((6.0 * w2 - 6.0 * w) * a + (3.0 * w2 - 4.0 * w + 1.0) * da
            + (6.0 * w - 6.0 * w2) * b + (3.0 * w2 - 2.0 * w) * db) / dt
    return hermite(a, da, b, db, w), rate
