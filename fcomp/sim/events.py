"""The event-located closed loop (``solver.method = "rk4_events"``): RK4 between switching
instants, each switching instant located and stepped to exactly.

Fixed-step RK4 (fcomp.sim.kernel) integrates a right-hand side with sign functions straight
through their switches; near rest the plant's sgn(v) and the compensation's sgn(v_hat)
switch at the resolution of the step, and the results have no limit as the step shrinks.
Here every discontinuity of the loop is a *mode*, held constant over a segment:

    d  the direction of the mass: +1 or -1 sliding, 0 at rest. For the Coulomb-type models
       (coulomb, coulomb_viscous, stick_slip) d = 0 is sticking: v = 0 exactly, x constant,
       and the friction force equals the applied force u while |u| <= the static level
       (fcomp.sim.blocks.friction.static_level). For none, LuGre and Dahl, d is the sign of v.
    s  the sign of the compensation and the observer, sgn(v_hat) of eqs. (32)-(35)
       (sgn(v_o) without prediction); for the "exact" predictor s = d. With
       observer.sign = "deadband", s = 0 while |v_hat| <= eps; with "tanh" the sign is
       smooth and s is no mode.
    q  the projection of a_hat onto [0, a_max]: free, on the lower bound, on the upper
       (with observer.bound_on = "compensation": which branch of the clip of the
       compensation's a_hat acts, the law itself running free).

Each mode holds while an event function stays >= 0 (rhs_modes returns them):

    d = +-1: d v                 d = 0 stuck: static level - |u|     d = 0 free: -|v|
    s = +-1: s v_hat - eps       s = 0: eps - |v_hat|     (eps = 0 for the printed sgn)
    q free: min(a_hat, a_max - a_hat); on a bound: the free rate of a_hat pointing inward
           (-rate on the lower bound, rate on the upper)

A segment runs from the current time to the next of: the grid instant, a breakpoint, an
edge of the reference or a jump of Fc. After the RK4 step the event functions are
evaluated at its end in the old modes; when one is negative, its root is located on the
step's dense output (the cubic Hermite interpolant of the state through both ends and their
slopes; the delayed signals at the trial instants come from the delay line) by a bracketing
Illinois iteration to a few ulps of time, and the step is redone from its start to that
instant, where the mode switches (a mass that stops gets v = 0 exactly; an estimate that
reaches a bound gets z = bound + g(v_hat)).

A switch at t_e makes a kink in the delayed signals at t_e + T_d (and at t_e + the assumed
delay in the Smith models), which in turn kinks the loop there: those instants are
breakpoints, propagated to MAX_LEVEL, the delay line keeps a sample at every segment end
(fcomp.sim.blocks.delay.history_value), so that no interpolation spans a kink, and the
derivative on each side of it.

The delay line is always read by cubic Hermite interpolation between its samples, with the
slopes from the right and from the left (``measurement.interp`` is the fixed-step methods'
choice): the release of a projected estimate is decided by the rate of v_o, which linear
interpolation makes jump at every sample.

What is not located: measurement noise and quantization (applied per grid step, as by
rk4), and a pair of roots of one event function inside one step. A bristle model's state is
advanced by its exact exponential solution over each stage (as "rk4_lugre_exp"), so the
stiffness of sigma0 = 1e5 sets no limit on the step; sgn(v) in it is a mode like the others.
The log stays on its grid; the kernel also returns the number of switching instants.

The kernel's pieces: :func:`start` (the modes at t = 0), :func:`advance` (the segments of
one grid step), :func:`trial` (one segment, ended at its earliest switching instant, which
:func:`locate` finds), :func:`reach` (breakpoints and input edges), :func:`switch` (the new
modes), :func:`held_inputs`, and :func:`rk4_segment` and :func:`evaluate` over
:func:`rhs_modes` and :func:`measure_at`. On the path of every grid step, :func:`trial` and
:func:`reach` are inlined into :func:`advance`, and :func:`measured` and the end point's
evaluation into :func:`rk4_segment`, at the IR level (a call of numba's with the state
tuples costs about as much as a step's arithmetic); the others are compiled functions of
their own. They pass the kernel's state as tuples of scalars (see below) and its two
work arrays, the delay line and the breakpoint queue, as addresses (fcomp.sim.jit.view),
so that no call updates a reference count; the kernel itself allocates the arrays, and
makes room in them (:func:`make_room`) when :func:`advance` says it needs some. The
controller, the sensors, the state tuples, the log and the divergence check are
fcomp.sim.loop's, shared with fcomp.sim.kernel; the laws are the blocks' (fcomp.sim.blocks).
"""

from __future__ import annotations

import math

import numpy as np

from fcomp.model.registry import DELAY_INTERP, STATUS
from fcomp.sim.blocks.delay import (H_LEFT, H_MODE, H_RIGHT, H_TIME, H_VALUE, NHISTORY,
                                    history_at, history_locate, history_value)
from fcomp.sim.blocks.friction import (bristle_exact, can_stick, has_bristle, held_level,
                                       mode_friction, sgn as sign, static_level)
from fcomp.sim.blocks.observer import (compensation_estimate, compensation_sign, g_value,
                                       observer_g, sign_band, sign_is_smooth, slope_rate)
from fcomp.sim.blocks.predictor import (EXACT, NONE as NONE_PREDICTOR, predict_velocity,
                                        predictor_rate)
from fcomp.sim.blocks.reference import next_edge
from fcomp.sim.jit import address, njit, view
from fcomp.sim.loop import (B_V, B_VMV, B_X, B_XM2, DIVERGED, INTERRUPTED, OK, STOP_MASK,
                            at_rest, controller, diverged, log_row, observed, rk4_update,
                            stage, state_of, with_bristle, with_observer)
from fcomp.sim.packing import V, VMV, W0, W1, W2, W3, WH, X, XM2, ZB, ZO

FREE, LOWER, UPPER = 0, 1, 2  # projection modes
HERMITE = DELAY_INTERP["hermite"]
A_TOL = 1e-13  # [m/s^2, relative]: how far beyond a bound of the projection a_hat must be
MAX_LEVEL = 2  # breakpoints are propagated through this many delays
MAX_EVENTS_PER_STEP = 64  # more switches than this in one grid step: stop (chatter, Zeno)
ZENO = STATUS["chattering"]
ROOM = -1  # advance()'s answer when the delay line or the breakpoint queue is full
QUEUE_TIME, QUEUE_LEVEL = 0, 1  # the breakpoint queue's columns

# The kernel's state between its pieces, as tuples of scalars (no array: the pieces get the
# kernel's two work arrays as addresses, fcomp.sim.jit.view):
#   point  (t, y, k1, sig, ev, meas, Fc): the time, the state, its slope from the right, the
#          log's signals (r, r_f, u, F, v_hat, a_hat), the event functions (e_d, e_s, e_q),
#          the measurements (x_o, v_o, dv_o/dt) and the Coulomb level held there
#   modes  (d, s, q, t_held): the three modes and the instant the segment's discontinuous
#          inputs are read at
#   line   (first, last, cap, c_true, c_model): the delay line's samples first..last in a
#          ring of capacity cap, and its two search cursors (true and assumed delay)
#   queue  (head, n, cap): the breakpoints, sorted, in rows head..head + n - 1
#   inputs (t_edge, t_fc): the next edge of the reference and the jump of Fc


@njit(inline=True)
def sign_follows_mass(p):
    """Whether the compensation's sign is the mass's own direction mode (the exact
    predictor, v_hat = v) or that mode T_d ago (no prediction, v_hat = v_o, without noise
    or quantization on it): then s switches with d, or at the breakpoints d's switches
    make, and needs no event function of its own. Only for the printed sgn (of three
    values, with no dead band; not for a code of no sign, whose band is NaN)."""
    if sign_is_smooth(p) or not sign_band(p) == 0.0:
        return False
    return p.predictor_name == EXACT or (p.predictor_name == NONE_PREDICTOR
                                         and p.measurement_noise_v == 0.0
                                         and p.measurement_bias_v == 0.0
                                         and p.measurement_quant_v == 0.0)


@njit(inline=True)
def sign_is_direction(p):
    """Whether s is the mass's own direction mode d (the exact predictor, printed sgn)."""
    return sign_follows_mass(p) and p.predictor_name == EXACT


@njit(inline=True)
def event_q(p, q, a_raw, z_rate, gp_rate):
    """The projection's event function in mode q (see the module's docstring); gp_rate()
    is g'(v_hat) dv_hat/dt, wanted on a bound of the projection only."""
    if not (p.comp_clip or p.projection):
        return 1.0
    if q == FREE:  # (a bound counts as reached a few ulps beyond it, so that the z set on a
        # bound at a release does not read as already beyond it)
        return min(a_raw, p.observer_a_max - a_raw) + A_TOL * (1.0 + p.observer_a_max)
    if p.comp_clip:  # the compensation's estimate, clipped while a_hat is beyond its bound
        return -a_raw if q == LOWER else a_raw - p.observer_a_max
    rate = z_rate - gp_rate  # d a_hat/dt of the free law: dz/dt - g'(v_hat) dv_hat/dt
    return -rate if q == LOWER else rate


@njit(inline=True)
def event_s(p, s, v_hat):
    """The compensation sign's event function in mode s."""
    if sign_is_smooth(p) or sign_follows_mass(p):
        return 1.0  # no mode; or s follows d, or d of T_d ago (switch, held_inputs)
    # s = +-1 while s v_hat > band, s = 0 while |v_hat| <= band (0 for sgn)
    band = sign_band(p)
    return s * v_hat - band if s != 0.0 else band - abs(v_hat)


@njit(inline=True)
def rhs_modes(t, t_held, y, p, x_o, v_o, vmd, xmd, dv_o, zb, Fc, d, s, q):
    """dy/dt of the loop in the modes (d, s, q), from the blocks fcomp.sim.kernel.rhs uses;
    t_held is the instant at which the segment's discontinuous inputs (step-like references,
    the jump of Fc) are read. Returns (dy, (r, r_f, u, F, v_hat, a_hat), (e_d, e_s, e_q)),
    the last the event functions of the three modes."""
    M = p.plant_M
    r, r_f, u0, c = controller(p, t, t_held, y, x_o, v_o, vmd, xmd)
    u_c = M * u0
    v = y[V]
    v_hat, d1, d2, d3, d4, dj = predict_velocity(p, v, v_o, y[W0], y[W1], y[W2], y[W3], y[WH])
    g_hat, gp_hat = observer_g(p, v_hat)  # g and g' of eqs. (33) and (32), one dispatch
    a_raw = y[ZO] - g_hat  # eq. (33)
    if q == FREE:
        a_bound = a_raw
    elif q == LOWER:
        a_bound = 0.0
    else:
        a_bound = p.observer_a_max
    # projection: a_hat itself is on its bound; clip of the compensation only: the law runs
    # free and only the compensation uses the bounded value
    a_hat = a_raw if p.comp_clip else a_bound
    if sign_is_smooth(p):  # no mode, no event
        s = compensation_sign(p, v_hat)
    u = u_c + M * a_bound * s if p.observer_compensation else u_c
    F, dzb = mode_friction(p, Fc, d, v, u, zb)
    stuck = d == 0.0 and can_stick(p.friction_model)
    dx = 0.0 if stuck else v
    dv = 0.0 if stuck else (u - F) / M
    if p.delay_steps == 0.0:  # undelayed, v_o is v: its rate is the mass's own
        dv_o = dv
    z_rate = slope_rate(p, gp_hat, u, a_hat, s)  # eq. (32)
    if stuck:  # event functions: each mode holds while its function is >= 0
        e_d = static_level(p, Fc) - abs(u)
    else:
        e_d = d * v if d != 0.0 else -abs(v)
    gp_rate = 0.0
    if q != FREE and p.projection and not p.comp_clip:
        gp_rate = gp_hat * predictor_rate(p, dv, dv_o, d1, d2, d3, d4, dj)
    e_q = event_q(p, q, a_raw, z_rate, gp_rate)
    dz = z_rate if (q == FREE or p.comp_clip) else 0.0  # projected: z slaved on a bound
    dy = (dx, dv, dzb, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], dz, d1, d2, d3, d4, dj)
    return dy, (r, r_f, u, F, v_hat, a_hat), (e_d, event_s(p, s, v_hat), e_q)


@njit
def measure_at(t, y, p, hh, line, init, nx, nv):
    """:func:`measured`, called: for the pieces off the step's hot path."""
    return measured(t, y, p, hh, line, init, nx, nv)


@njit(inline=True)
def measured(t, y, p, hh, line, init, nx, nv):
    """Delayed signals at time t from the delay line (eq. 18): (x_o, v_o, v_m and x_m2
    through the assumed delay, dv_o/dt; 0 without a delay, where rhs_modes takes the
    mass's own rate), and the line with its cursors moved. Before t = T_d the line holds
    its initial values ``init``. When the two delays are equal, one search serves both.
    The line is read by cubic Hermite interpolation, the method's own dense output,
    whatever measurement.interp says."""
    first, last, cap, c_true, c_model = line
    h = view(hh, cap, NHISTORY)
    dv_o = 0.0
    at = (0, 0, 0.0, 0.0, True)
    x_o = y[X]
    v_o = y[V]
    if p.delay_steps > 0.0:
        q = t - p.measurement_delay
        if q <= 0.0:
            x_o = init[B_X]
            v_o = init[B_V]
        else:
            c_true = history_locate(h, first, last, cap, c_true, q)
            at = history_at(h, last, cap, c_true, q)
            x_o = history_value(h, at, B_X, HERMITE)[0]
            v_o, dv_o = history_value(h, at, B_V, HERMITE)
    vmd = y[VMV]
    xmd = y[XM2]
    if p.assumed_delay_steps > 0.0:
        q = t - p.assumed_delay
        if q <= 0.0:
            vmd = init[B_VMV]
            xmd = init[B_XM2]
        else:
            if p.assumed_delay != p.measurement_delay or p.delay_steps == 0.0:
                c_model = history_locate(h, first, last, cap, c_model, q)
                at = history_at(h, last, cap, c_model, q)
            vmd = history_value(h, at, B_VMV, HERMITE)[0]
            xmd = history_value(h, at, B_XM2, HERMITE)[0]
    x_o, v_o = observed(p, x_o + nx, v_o + nv)
    return (x_o, v_o, vmd, xmd, dv_o), (first, last, cap, c_true, c_model)


@njit
def evaluate(t, t_held, y, p, hh, line, init, nx, nv, Fc, d, s, q):
    """rhs_modes at (t, y) with the delayed signals read from the delay line. Returns the
    point (t, y, dy, sig, ev, (x_o, v_o, dv_o/dt), Fc) and the line."""
    m, line = measure_at(t, y, p, hh, line, init, nx, nv)
    dy, sig, ev = rhs_modes(t, t_held, y, p, m[0], m[1], m[2], m[3], m[4], y[ZB], Fc, d, s, q)
    return (t, y, dy, sig, ev, (m[0], m[1], m[4]), Fc), line


@njit
def hermite_state(ya, fa, yb, fb, w, hseg):
    """The step's dense output: the cubic Hermite interpolant of every state component
    through (ya, fa) and (yb, fb) at the fraction w of the step."""
    w2 = w * w
    w3 = w2 * w
    c0 = 2.0 * w3 - 3.0 * w2 + 1.0
    c1 = (w3 - 2.0 * w2 + w) * hseg
    c2 = -2.0 * w3 + 3.0 * w2
    c3 = (w3 - w2) * hseg
    return (c0 * ya[0] + c1 * fa[0] + c2 * yb[0] + c3 * fb[0],
            c0 * ya[1] + c1 * fa[1] + c2 * yb[1] + c3 * fb[1],
            c0 * ya[2] + c1 * fa[2] + c2 * yb[2] + c3 * fb[2],
            c0 * ya[3] + c1 * fa[3] + c2 * yb[3] + c3 * fb[3],
            c0 * ya[4] + c1 * fa[4] + c2 * yb[4] + c3 * fb[4],
            c0 * ya[5] + c1 * fa[5] + c2 * yb[5] + c3 * fb[5],
            c0 * ya[6] + c1 * fa[6] + c2 * yb[6] + c3 * fb[6],
            c0 * ya[7] + c1 * fa[7] + c2 * yb[7] + c3 * fb[7],
            c0 * ya[8] + c1 * fa[8] + c2 * yb[8] + c3 * fb[8],
            c0 * ya[9] + c1 * fa[9] + c2 * yb[9] + c3 * fb[9],
            c0 * ya[10] + c1 * fa[10] + c2 * yb[10] + c3 * fb[10],
            c0 * ya[11] + c1 * fa[11] + c2 * yb[11] + c3 * fb[11],
            c0 * ya[12] + c1 * fa[12] + c2 * yb[12] + c3 * fb[12],
            c0 * ya[13] + c1 * fa[13] + c2 * yb[13] + c3 * fb[13],
            c0 * ya[14] + c1 * fa[14] + c2 * yb[14] + c3 * fb[14],
            c0 * ya[15] + c1 * fa[15] + c2 * yb[15] + c3 * fb[15],
            c0 * ya[16] + c1 * fa[16] + c2 * yb[16] + c3 * fb[16])


@njit
def rk4_segment(pt, t_b, modes, p, hh, line, init, nx, nv):
    """One RK4 step from the point pt to t_b in the modes ``modes``: the point at t_b
    (evaluated in the same modes, its slope the one from the left) and the line. The
    bristle state is advanced by its exact solution at each stage's mean velocity, as
    fcomp.sim.kernel does for "rk4_lugre_exp"."""
    t, y, k1, Fc_a = pt[0], pt[1], pt[2], pt[6]
    d, s, q, t_held = modes
    hseg = t_b - t
    half = 0.5 * hseg
    Fc_b = held_level(p, t_b, t_held)
    bristle = has_bristle(p.friction_model)
    Fc_m = 0.5 * (Fc_a + Fc_b)
    yt = stage(y, half, k1)
    zb = bristle_exact(p, y[ZB], k1[X], half, Fc_a) if bristle else yt[ZB]
    m, line = measured(t + half, yt, p, hh, line, init, nx, nv)
    k2 = rhs_modes(t + half, t_held, yt, p, m[0], m[1], m[2], m[3], m[4], zb, Fc_m, d, s, q)[0]
    yt = stage(y, half, k2)
    zb = bristle_exact(p, y[ZB], k2[X], half, Fc_a) if bristle else yt[ZB]
    k3 = rhs_modes(t + half, t_held, yt, p, m[0], m[1], m[2], m[3], m[4], zb, Fc_m, d, s, q)[0]
    yt = stage(y, hseg, k3)
    zb = bristle_exact(p, y[ZB], k3[X], hseg, Fc_a) if bristle else yt[ZB]
    m, line = measured(t + hseg, yt, p, hh, line, init, nx, nv)
    k4 = rhs_modes(t + hseg, t_held, yt, p, m[0], m[1], m[2], m[3], m[4], zb, Fc_b, d, s,
                   q)[0]
    y1 = rk4_update(y, hseg / 6.0, k1, k2, k3, k4)
    if bristle:
        y1 = with_bristle(y1, bristle_exact(p, y[ZB], (y1[X] - y[X]) / hseg, hseg, Fc_a))
    m, line = measured(t_b, y1, p, hh, line, init, nx, nv)  # evaluate(), inlined here
    dy, sig, ev = rhs_modes(t_b, t_held, y1, p, m[0], m[1], m[2], m[3], m[4], y1[ZB], Fc_b, d,
                            s, q)
    return (t_b, y1, dy, sig, ev, (m[0], m[1], m[4]), Fc_b), line


@njit
def locate(e, pa, pb, v_rest, modes, p, hh, line, init, nx, nv, tol_t):
    """The root of event function e between the points pa and pb (>= 0 at pa, < 0 at pb),
    on the step's dense output, to tol_t: bracketing regula falsi with the Illinois
    halving. Returns the root's upper bracket (where e is negative) and the line."""
    d, s, q, t_held = modes
    t, y, k1 = pa[0], pa[1], pa[2]
    lo, hi = t, pb[0]
    g_lo = pa[4][e] - (v_rest if e == 0 else 0.0)
    g_hi = pb[4][e] - (v_rest if e == 0 else 0.0)
    hseg = hi - lo
    side = 0
    for _ in range(200):
        if hi - lo <= tol_t:
            break
        tm = hi - g_hi * (hi - lo) / (g_hi - g_lo)
        if g_lo == 0.0 or not (lo < tm < hi):
            tm = 0.5 * (lo + hi)
        ym = hermite_state(y, k1, pb[1], pb[2], (tm - t) / hseg, hseg)
        pm, line = evaluate(tm, t_held, ym, p, hh, line, init, nx, nv,
                            held_level(p, tm, t_held), d, s, q)
        gm = pm[4][e]
        if e == 0:
            gm -= v_rest
        if gm >= 0.0:
            lo, g_lo = tm, gm
            if side == 1:
                g_hi *= 0.5
            side = 1
        else:
            hi, g_hi = tm, gm
            if side == -1:
                g_lo *= 0.5
            side = -1
    return hi, line


@njit(inline=True)
def trial(pt, t_b, modes, p, hh, line, init, nx, nv, tol_t):
    """The next segment from the point pt towards t_b in pt's modes: one RK4 step, ended at
    the earliest switching instant inside it if an event function goes negative. Returns
    (the segment's end point, the event that ends it or -1, the signs of v and v_hat at the
    end of the trial step, the line)."""
    d = modes[0]
    pb, line = rk4_segment(pt, t_b, modes, p, hh, line, init, nx, nv)
    # the signs at the end of the trial step: where a signal leaves 0 inside it, its value
    # at the located instant may still read 0, its sign at the end does not
    hints = (sign(pb[1][V]), sign(pb[3][4]))
    # the stiction reading (friction.rest_velocity, off by default): a sliding mass that has
    # been faster than it stops when it falls below it; off, a mass rests only where v
    # reaches 0, and a creep that decays towards 0 is a creep
    v_rest = p.friction_rest_velocity if (
        can_stick(p.friction_model) and d * pt[1][V] > p.friction_rest_velocity) else 0.0
    ea = (pt[4][0] - v_rest, pt[4][1], pt[4][2])
    eb = (pb[4][0] - v_rest, pb[4][1], pb[4][2])
    for e in range(3):
        if eb[e] < 0.0 and ea[e] < 0.0:
            # negative at both ends: a mode left inconsistent by a simultaneous switch (two
            # functions crossing zero together): switch it here
            return pt, e, hints, line
    hit = -1
    t_star = t_b
    for e in range(3):  # the earliest root among the event functions that went negative
        if not eb[e] < 0.0 <= ea[e]:
            continue
        hi, line = locate(e, pt, pb, v_rest, modes, p, hh, line, init, nx, nv, tol_t)
        if hi < t_star or hit < 0:
            t_star = min(t_star, hi)
            hit = e
    if hit >= 0 and t_star < t_b:  # step again, from the start to the switching instant
        pb, line = rk4_segment(pt, t_star, modes, p, hh, line, init, nx, nv)
    return pb, hit, hints, line


@njit(inline=True)
def next_stop(t_end, b, queue, inputs):
    """Where the segment from the current time ends: the grid instant, the next breakpoint,
    the next edge of the reference or the jump of Fc, whichever comes first."""
    head, n = queue[0], queue[1]
    return min(t_end, b[head, QUEUE_TIME] if n > 0 else math.inf, inputs[0], inputs[1])


@njit(inline=True)
def insert(b, queue, t_new, level, tol):
    """Breakpoint (t_new, level) into the sorted queue (a time within tol of a queued one is
    merged, at the lower level). The queue has room (advance's ROOM). Returns the queue."""
    head, n, cap = queue
    for k in range(head, head + n):
        if abs(b[k, QUEUE_TIME] - t_new) <= tol:
            b[k, QUEUE_LEVEL] = min(b[k, QUEUE_LEVEL], level)
            return queue
    k = head + n
    while k > head and b[k - 1, QUEUE_TIME] > t_new:
        b[k, QUEUE_TIME] = b[k - 1, QUEUE_TIME]
        b[k, QUEUE_LEVEL] = b[k - 1, QUEUE_LEVEL]
        k -= 1
    b[k, QUEUE_TIME] = t_new
    b[k, QUEUE_LEVEL] = level
    return head, n + 1, cap


@njit(inline=True)
def reach(p, b, queue, inputs, t, hit, tol_t):
    """The breakpoints and input edges reached at t, and the breakpoints they and a switch
    (hit >= 0) propagate through each delay, MAX_LEVEL deep; b is the queue's array.
    Returns (whether anything was reached, the queue, the inputs)."""
    head, n, cap = queue
    t_edge, t_fc = inputs
    reached = hit >= 0
    level = 0 if hit >= 0 else MAX_LEVEL
    while n > 0 and b[head, QUEUE_TIME] <= t + tol_t:
        level = min(level, int(b[head, QUEUE_LEVEL]))
        head += 1
        n -= 1
        reached = True
    if t_edge <= t + tol_t:
        t_edge = next_edge(p, t + tol_t)
        level = 0
        reached = True
    if t_fc <= t + tol_t:
        t_fc = math.inf
        level = 0
        reached = True
    queue = (head, n, cap)
    if reached and level < MAX_LEVEL:
        for D in delays_of(p):
            if D > 0.0:
                queue = insert(b, queue, t + D, level + 1, tol_t)
    return reached, queue, (t_edge, t_fc)


@njit(inline=True)
def delays_of(p):
    """(T_d, assumed delay), each 0 when the loop has none."""
    return (p.measurement_delay if p.delay_steps > 0.0 else 0.0,
            p.assumed_delay if p.assumed_delay_steps > 0.0 else 0.0)


@njit(inline=True)
def bound_z(p, q, v_hat):
    """z that puts a_hat = z - g(v_hat) on the bound of projection mode q."""
    bound = 0.0 if q == LOWER else p.observer_a_max
    return bound + g_value(p.observer_g, v_hat, p.observer_k, p.observer_alpha, p.observer_mu)


@njit
def switch(p, hit, pt, modes, hints):
    """The modes after event ``hit`` at the point pt (and the state: a mass that stops gets
    v = 0 exactly, an estimate that reaches a bound z = bound + g(v_hat)). Returns
    (y, d, s, q)."""
    d, s, q, _ = modes
    y, sig, Fc = pt[1], pt[3], pt[6]
    exact = sign_is_direction(p)
    if hit == 0:  # the plant's mode
        u_now = sig[2]
        if can_stick(p.friction_model) and d != 0.0:  # the mass stops: v = 0 exactly
            y = at_rest(y)
            u_test = u_now
            if exact and p.observer_compensation:  # at rest, s = sgn(0) = 0: the
                # compensation as u holds it (clipped with observer.bound_on =
                # "compensation")
                u_test = u_now - p.plant_M * compensation_estimate(p, sig[5]) * s
            d = 0.0 if abs(u_test) <= static_level(p, Fc) else sign(u_test)
        elif can_stick(p.friction_model):  # break-away, the way the applied force pushes
            d = sign(u_now)
        elif d != 0.0:  # v changes sign
            d = -d
        else:  # v leaves 0
            d = hints[0]
        if exact:
            s = d
    elif hit == 1:  # the compensation's sign: v_hat crosses 0 (sgn) or enters the dead
        # band (s -> 0); or leaves 0, the band, the way it goes
        s = hints[1] if s == 0.0 else (0.0 if sign_band(p) > 0.0 else -s)
    elif q == FREE:  # the estimate reaches a bound
        q = LOWER if sig[5] < 0.5 * p.observer_a_max else UPPER
        if p.projection:
            y = with_observer(y, bound_z(p, q, sig[4]))
    else:  # ... or leaves it
        q = FREE
    return y, d, s, q


@njit(inline=True)
def store(h, k, cap, pt, d):
    """Sample k of the delay line from the point pt: its time, the delayed signals of its
    state, its slope as both slopes, and the direction mode d of the mass from it on."""
    j = k & (cap - 1)
    t, y, f = pt[0], pt[1], pt[2]
    h[j, H_TIME] = t
    h[j, H_MODE] = d
    for col, comp in ((B_X, X), (B_V, V), (B_VMV, VMV), (B_XM2, XM2)):
        h[j, H_VALUE + col] = y[comp]
        h[j, H_LEFT + col] = f[comp]
        h[j, H_RIGHT + col] = f[comp]


@njit(inline=True)
def set_right(h, k, cap, f):
    """The slopes from the right of sample k (after a switch at its instant)."""
    j = k & (cap - 1)
    for col, comp in ((B_X, X), (B_V, V), (B_VMV, VMV), (B_XM2, XM2)):
        h[j, H_RIGHT + col] = f[comp]


@njit(inline=True)
def delayed_direction(h, line, q, v0):
    """The direction mode of the mass at time q (its initial direction before t = 0),
    searched from the line's cursor of the true delay."""
    if q < 0.0:
        return sign(v0)
    first, last, cap, c_true = line[0], line[1], line[2], line[3]
    return h[history_locate(h, first, last, cap, c_true, q) & (cap - 1), H_MODE]


@njit(inline=True)
def with_state(pt, y):
    """The point pt with its state replaced by y (its slope and signals kept)."""
    return (pt[0], y, pt[2], pt[3], pt[4], pt[5], pt[6])


@njit(inline=True)
def time_tolerance(p):
    """The time resolution of the event search: a few ulps of the horizon."""
    return 4e-15 * max(1.0, p.n_steps * p.solver_step)


@njit(inline=True)
def has_room(line, queue):
    """Whether the delay line can take one more sample and the queue two more breakpoints
    (what one accepted segment may add)."""
    return line[1] - line[0] + 1 < line[2] and queue[0] + queue[1] + 2 <= queue[2]


@njit
def held_inputs(t_end, modes, pt, p, hh, bh, line, queue, inputs, init, nx, nv):
    """After a breakpoint, an edge or a switch at t: the next segment's held inputs (read
    at its middle), the mode d from the newest sample on, s of the delayed sign, and the
    point evaluated again there (its slopes from the right). Returns (pt, modes, line)."""
    t = pt[0]
    d, s, q, _ = modes
    h = view(hh, line[2], NHISTORY)
    b = view(bh, queue[2], 2)
    t_next = next_stop(t_end, b, queue, inputs)
    t_held = 0.5 * (t + t_next) if t_next > t else t
    Fc = held_level(p, t, t_held)
    h[line[1] & (line[2] - 1), H_MODE] = d  # the mode from here on, after the switch
    if sign_follows_mass(p) and not sign_is_direction(p):  # s = sgn(v_o) = the
        # direction of the mass T_d ago
        s = delayed_direction(h, line, t_held - delays_of(p)[0], init[B_V])
    pt, line = evaluate(t, t_held, pt[1], p, hh, line, init, nx, nv, Fc, d, s, q)
    set_right(h, line[1], line[2], pt[2])
    return pt, (d, s, q, t_held), line


@njit
def advance(t_end, pt, modes, p, hh, bh, line, queue, inputs, counts, init, nx, nv):
    """Segments from the point pt to the grid instant t_end: each a trial step to the next
    stop, ended at a switching instant if one comes first; its end a sample of the delay
    line. Returns (status, pt, modes, line, queue, inputs, counts): status OK at t_end,
    ZENO when more than MAX_EVENTS_PER_STEP switches come in one grid step, ROOM (nothing
    done) when the kernel must make room in its arrays first; counts = (switching instants
    so far, of them in this grid step)."""
    tol_t = time_tolerance(p)
    keep = p.solver_step + max(delays_of(p))  # how far back the delay line must reach
    h = view(hh, line[2], NHISTORY)  # (the capacities change only in make_room, outside)
    b = view(bh, queue[2], 2)
    while pt[0] < t_end:
        if not has_room(line, queue):
            return ROOM, pt, modes, line, queue, inputs, counts
        t_b = next_stop(t_end, b, queue, inputs)
        pb, hit, hints, line = trial(pt, t_b, modes, p, hh, line, init, nx, nv, tol_t)
        first, last, cap = line[0], line[1], line[2]
        if pb[0] > pt[0]:  # accept the segment: its end is a sample (slopes from the left)
            pt = pb
            last += 1
            store(h, last, cap, pt, modes[0])
            while first < last and h[(first + 1) & (cap - 1), H_TIME] < pt[0] - keep:
                first += 1
            line = (first, last, cap, line[3], line[4])
        if modes[2] != FREE and p.projection:  # on a bound, z is slaved: z = bound + g(v_hat)
            pt = with_state(pt, with_observer(pt[1], bound_z(p, modes[2], pt[3][4])))
        reached, queue, inputs = reach(p, b, queue, inputs, pt[0], hit, tol_t)
        if hit >= 0:  # the switch
            counts = (counts[0] + 1, counts[1] + 1)
            if counts[1] > MAX_EVENTS_PER_STEP:
                return ZENO, pt, modes, line, queue, inputs, counts
            y, d, s, q = switch(p, hit, pt, modes, hints)
            pt = with_state(pt, y)
            modes = (d, s, q, modes[3])
        if reached:
            pt, modes, line = held_inputs(t_end, modes, pt, p, hh, bh, line, queue, inputs,
                                          init, nx, nv)
    return OK, pt, modes, line, queue, inputs, counts


@njit
def start(p, y0, hh, bh, line, queue, init, nx, nv):
    """The point and the modes at t = 0: d from the sign of v0 (at rest: stuck if the
    contact holds u, else moving the way u pushes), s from the compensation's own sign (for
    the delayed sign sgn(v_o) = sgn(v0) until T_d), q on a bound when a_hat starts beyond
    it (unless driven inward). Also the first breakpoints, t = 0 through each delay, and
    the first sample of the delay line. Returns (pt, modes, line, queue, inputs)."""
    tol_t = time_tolerance(p)
    b = view(bh, queue[2], 2)
    for D in delays_of(p):
        if D > 0.0:
            queue = insert(b, queue, D, 1, tol_t)
    inputs = (next_edge(p, 0.0), p.friction_fc_step_time if (
        p.friction_fc_step != 0.0 and p.friction_fc_step_time > 0.0) else math.inf)
    y = state_of(y0)
    t_held = 0.5 * next_stop(p.solver_step, b, queue, inputs)
    Fc = held_level(p, 0.0, t_held)
    d = sign(y[V])
    q = np.int64(FREE)
    pt, line = evaluate(0.0, t_held, y, p, hh, line, init, nx, nv, Fc, d, 0.0, q)
    sig = pt[3]
    if d == 0.0:
        if can_stick(p.friction_model):
            d = 0.0 if abs(sig[2]) <= static_level(p, Fc) else sign(sig[2])
        else:
            d = sign(pt[2][V])
    s = d if sign_is_direction(p) else compensation_sign(p, sig[4])
    if p.projection and (sig[5] <= 0.0 or sig[5] >= p.observer_a_max):
        q = LOWER if sig[5] <= 0.0 else UPPER
        y = with_observer(y, bound_z(p, q, sig[4]))
    elif p.comp_clip and (sig[5] < 0.0 or sig[5] > p.observer_a_max):
        q = LOWER if sig[5] < 0.0 else UPPER
    pt, line = evaluate(0.0, t_held, y, p, hh, line, init, nx, nv, Fc, d, s, q)
    if q != FREE and pt[4][2] < 0.0:  # on the bound but driven inward: free from the start
        q = np.int64(FREE)
        pt, line = evaluate(0.0, t_held, y, p, hh, line, init, nx, nv, Fc, d, s, q)
    store(view(hh, line[2], NHISTORY), line[1], line[2], pt, d)
    return pt, (d, s, q, t_held), line, queue, inputs


@njit
def make_room(hist, bq, line, queue):
    """The delay line with twice the capacity when it is full (its samples kept under
    their indices), and the breakpoint queue moved to its start, or doubled, when it
    cannot take two more. Returns (hist, bq, line, queue)."""
    first, last, cap, c_true, c_model = line
    if last - first + 1 >= cap:
        grown = np.empty((2 * cap, NHISTORY))
        for k in range(first, last + 1):
            for col in range(NHISTORY):
                grown[k & (2 * cap - 1), col] = hist[k & (cap - 1), col]
        hist = grown
        line = (first, last, 2 * cap, c_true, c_model)
    head, n, qcap = queue
    if head + n + 2 > qcap:
        if n + 2 > qcap // 2:
            qcap *= 2
        moved = np.empty((qcap, 2))
        for k in range(qcap):  # (element by element: cheaper to compile than slices)
            moved[k, QUEUE_TIME] = bq[head + k, QUEUE_TIME] if k < n else np.inf
            moved[k, QUEUE_LEVEL] = bq[head + k, QUEUE_LEVEL] if k < n else 0.0
        bq = moved
        queue = (np.int64(0), n, qcap)
    return hist, bq, line, queue


@njit(nogil=True)
def simulate_events_kernel(p, y0, log, stop):
    """Integrate the loop from y0 with the event-located method; fill ``log`` like
    fcomp.sim.kernel.simulate_kernel (and stopped by ``stop`` like it). Returns (rows written,
    status, time of the failure or nan, number of switching instants located)."""
    cap = 64  # a power of two (the ring's slots are index & (cap - 1)) above the delay's
    while cap < 2 * p.ring_size + 64:  # samples at the grid steps alone
        cap *= 2
    hist = np.zeros((cap, NHISTORY))  # the delay line: one sample a row (blocks/delay.py)
    hist[:, H_TIME] = -np.inf
    bq = np.full((64, 2), np.inf)  # the breakpoint queue: (time, level) a row
    init = (y0[X], y0[V], y0[VMV], y0[XM2])  # the line's values before its first sample
    noisy = p.measurement_noise_x > 0.0 or p.measurement_noise_v > 0.0
    nx = 0.0
    nv = 0.0
    if noisy:
        np.random.seed(p.measurement_seed)
        nx = p.measurement_noise_x * np.random.standard_normal()
        nv = p.measurement_noise_v * np.random.standard_normal()
    zero = np.int64(0)  # (not the literal 0, for which numba would compile each piece again)
    pt, modes, line, queue, inputs = start(p, y0, address(hist), address(bq),
                                           (zero, zero, np.int64(cap), zero, zero),
                                           (zero, zero, np.int64(bq.shape[0])), init, nx, nv)
    rows = 0
    status = OK
    counts = (zero, zero)
    until_log = 0
    for i in range(p.n_steps + 1):
        if (i & STOP_MASK) == 0 and stop[0] != 0:  # the caller's stop (fcomp.sim.simulate)
            status = INTERRUPTED
            break
        if noisy and i > 0:  # one draw per grid step, as fcomp.sim.kernel does
            nx = p.measurement_noise_x * np.random.standard_normal()
            nv = p.measurement_noise_v * np.random.standard_normal()
            d, s, q, t_held = modes
            pt, line = evaluate(pt[0], t_held, pt[1], p, address(hist), line, init, nx, nv,
                                pt[6], d, s, q)
        if until_log == 0:
            until_log = p.log_every
            log_row(log, rows, pt[0], pt[1], pt[5][0], pt[5][1], pt[3], pt[6], p.plant_M)
            rows += 1
        until_log -= 1
        if i == p.n_steps:
            break
        counts = (counts[0], zero)
        while True:
            status, pt, modes, line, queue, inputs, counts = advance(
                (i + 1) * p.solver_step, pt, modes, p, address(hist), address(bq), line,
                queue, inputs, counts, init, nx, nv)
            if status != ROOM:
                break
            hist, bq, line, queue = make_room(hist, bq, line, queue)
        if status != OK:
            break
        if diverged(pt[1], p.solver_bound):
            status = DIVERGED
            break
    t_fail = pt[0] if status != OK else np.nan
    return rows, status, t_fail, counts[0]
