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
rk4), and a pair of roots of one event function inside one step. LuGre's bristle state is
advanced by its exact exponential solution over each stage (as "rk4_lugre_exp"), so the
stiffness of sigma0 = 1e5 sets no limit on the step; sgn(v) in it is a mode like the others.
The log stays on its grid; the kernel also returns the number of switching instants.
"""

from __future__ import annotations

import math

import numpy as np

from fcomp.sim.blocks.delay import history_locate, history_value
from fcomp.model.registry import DELAY_INTERP
from fcomp.sim.blocks.friction import (bristle_exact, can_stick, has_bristle, held_level,
                                       mode_friction, static_level)
from fcomp.sim.blocks.observer import (DEADBAND, SGN, TANH, compensation_estimate,
                                       compensation_sign, g_prime, g_value)
from fcomp.sim.blocks.predictor import (EXACT, NONE as NONE_PREDICTOR, predict_velocity,
                                        predictor_rate)
from fcomp.sim.blocks.reference import next_edge
from fcomp.sim.jit import njit
from fcomp.sim.kernel import (B_V, B_VMV, B_X, B_XM2, DIVERGED, INTERRUPTED, OK, STOP_MASK,
                              controller, observed, rk4_update, stage, state_of, with_bristle)
from fcomp.sim.packing import NSTATE, V, VMV, W0, W1, W2, W3, WH, X, XM2, ZB, ZO
from fcomp.model.registry import STATUS

FREE, LOWER, UPPER = 0, 1, 2  # projection modes
HERMITE = DELAY_INTERP["hermite"]
A_TOL = 1e-13  # [m/s^2, relative]: how far beyond a bound of the projection a_hat must be
MAX_LEVEL = 2  # breakpoints are propagated through this many delays
MAX_EVENTS_PER_STEP = 64  # more switches than this in one grid step: stop (chatter, Zeno)
ZENO = STATUS["chattering"]


@njit(inline=True)
def sign_follows_mass(p):
    """Whether the compensation's sign is the mass's own direction mode (the exact
    predictor, v_hat = v) or that mode T_d ago (no prediction, v_hat = v_o, without noise
    or quantization on it): then s switches with d, or at the breakpoints d's switches
    make, and needs no event function of its own. Only for the printed sgn."""
    if p.observer_sign != SGN:
        return False
    return p.predictor_name == EXACT or (p.predictor_name == NONE_PREDICTOR
                                         and p.measurement_noise_v == 0.0
                                         and p.measurement_bias_v == 0.0
                                         and p.measurement_quant_v == 0.0)


@njit(inline=True)
def rhs_modes(t, t_held, y, p, x_o, v_o, vmd, xmd, dv_o, zb, Fc, d, s, q):
    """dy/dt of the loop in the modes (d, s, q), with the same blocks as fcomp.sim.kernel.rhs;
    t_held is the instant at which the segment's discontinuous inputs (step-like references,
    the jump of Fc) are read. Returns (dy, (r, r_f, u, F, v_hat, a_hat), (e_d, e_s, e_q)),
    the last the event functions of the three modes."""
    M = p.plant_M
    r, r_f, u0, c = controller(p, t, t_held, y, x_o, v_o, vmd, xmd)
    u_c = M * u0
    v = y[V]
    v_hat, d1, d2, d3, d4, dj = predict_velocity(p, v, v_o, y[W0], y[W1], y[W2], y[W3], y[WH])
    a_raw = y[ZO] - g_value(p.observer_g, v_hat, p.observer_k, p.observer_alpha, p.observer_mu)
    if q == FREE:
        a_bound = a_raw
    elif q == LOWER:
        a_bound = 0.0
    else:
        a_bound = p.observer_a_max
    # projection: a_hat itself is on its bound; clip of the compensation only: the law runs
    # free and only the compensation uses the bounded value
    a_hat = a_raw if p.comp_clip else a_bound
    if p.observer_sign == TANH:  # the smooth sign: no mode, no event
        s = compensation_sign(p, v_hat)
    u = u_c + M * a_bound * s if p.observer_compensation else u_c
    F, dzb = mode_friction(p, Fc, d, v, u, zb)
    stuck = d == 0.0 and can_stick(p.friction_model)
    dx = 0.0 if stuck else v
    dv = 0.0 if stuck else (u - F) / M
    if p.delay_steps == 0.0:  # undelayed, v_o is v: its rate is the mass's own
        dv_o = dv
    gp = g_prime(p.observer_g, v_hat, p.observer_k, p.observer_alpha, p.observer_mu)
    z_rate = gp * (u / M - a_hat * s) * p.observer_gamma  # eq. (32)
    # event functions: each mode holds while its function is >= 0
    if stuck:
        e_d = static_level(p, Fc) - abs(u)
    elif d != 0.0:
        e_d = d * v
    else:
        e_d = -abs(v)
    if p.observer_sign == TANH or sign_follows_mass(p):
        e_s = 1.0  # no mode; or s follows d, or d of T_d ago (simulate_events_kernel)
    else:  # s = +-1 while s v_hat > band, s = 0 while |v_hat| <= band (0 for sgn)
        band = p.observer_sign_eps if p.observer_sign == DEADBAND else 0.0
        e_s = s * v_hat - band if s != 0.0 else band - abs(v_hat)
    if p.comp_clip:  # the compensation's estimate: a_hat, or clipped while a_hat is beyond
        if q == FREE:
            e_q = min(a_raw, p.observer_a_max - a_raw) + A_TOL * (1.0 + p.observer_a_max)
        elif q == LOWER:
            e_q = -a_raw
        else:
            e_q = a_raw - p.observer_a_max
    elif not p.projection:
        e_q = 1.0
    elif q == FREE:  # (a bound counts as reached a few ulps beyond it, so that the z set
        # on a bound at a release does not read as already beyond it)
        e_q = min(a_raw, p.observer_a_max - a_raw) + A_TOL * (1.0 + p.observer_a_max)
    else:  # d a_hat/dt of the free law: dz/dt - g'(v_hat) dv_hat/dt
        rate = z_rate - gp * predictor_rate(p, dv, dv_o, d1, d2, d3, d4, dj)
        e_q = -rate if q == LOWER else rate
    dz = z_rate if (q == FREE or p.comp_clip) else 0.0  # projected: z slaved on a bound
    dy = (dx, dv, dzb, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], dz, d1, d2, d3, d4, dj)
    return dy, (r, r_f, u, F, v_hat, a_hat), (e_d, e_s, e_q)


@njit
def measure_at(t, y, p, ht, hv, hdr, hdl, first, last, cap, cur, init, nx, nv):
    """Delayed signals at time t from the delay line (eq. 18): (x_o, v_o, v_m and x_m2
    through the assumed delay, dv_o/dt; 0 without a delay, where rhs_modes takes the
    mass's own rate); cur holds the two search cursors (true and assumed
    delay) and is moved in place. Before t = T_d the line holds its initial values."""
    interp = HERMITE  # the method's own dense output, whatever measurement.interp says
    dv_o = 0.0
    if p.delay_steps > 0.0:
        qt = t - p.measurement_delay
        if qt <= 0.0:
            x_o = init[B_X]
            v_o = init[B_V]
        else:
            j = history_locate(ht, first, last, cap, cur[0], qt)
            cur[0] = j
            x_o = history_value(ht, hv, hdr, hdl, last, cap, j, qt, B_X, interp)[0]
            v_o, dv_o = history_value(ht, hv, hdr, hdl, last, cap, j, qt, B_V, interp)
    else:
        x_o = y[X]
        v_o = y[V]
    if p.assumed_delay_steps > 0.0:
        qm = t - p.assumed_delay
        if qm <= 0.0:
            vmd = init[B_VMV]
            xmd = init[B_XM2]
        else:
            j = history_locate(ht, first, last, cap, cur[1], qm)
            cur[1] = j
            vmd = history_value(ht, hv, hdr, hdl, last, cap, j, qm, B_VMV, interp)[0]
            xmd = history_value(ht, hv, hdr, hdl, last, cap, j, qm, B_XM2, interp)[0]
    else:
        vmd = y[VMV]
        xmd = y[XM2]
    x_o, v_o = observed(p, x_o + nx, v_o + nv)
    return x_o, v_o, vmd, xmd, dv_o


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
def rk4_segment(t, hseg, t_held, y, k1, p, ht, hv, hdr, hdl, first, last, cap, cur, init,
                nx, nv, Fc_a, Fc_b, d, s, q):
    """One RK4 step of length hseg from (t, y) with slope k1, in fixed modes. LuGre's
    bristle state is advanced by its exact solution at each stage's mean velocity, as in
    fcomp.sim.kernel for "rk4_lugre_exp". Returns the state at t + hseg."""
    half = 0.5 * hseg
    bristle = has_bristle(p.friction_model)
    Fc_m = 0.5 * (Fc_a + Fc_b)
    yt = stage(y, half, k1)
    zb = bristle_exact(p, y[ZB], k1[X], half, Fc_a) if bristle else yt[ZB]
    x_o, v_o, vmd, xmd, dv_o = measure_at(t + half, yt, p, ht, hv, hdr, hdl, first, last, cap,
                                          cur, init, nx, nv)
    k2 = rhs_modes(t + half, t_held, yt, p, x_o, v_o, vmd, xmd, dv_o, zb, Fc_m, d, s, q)[0]
    yt = stage(y, half, k2)
    zb = bristle_exact(p, y[ZB], k2[X], half, Fc_a) if bristle else yt[ZB]
    k3 = rhs_modes(t + half, t_held, yt, p, x_o, v_o, vmd, xmd, dv_o, zb, Fc_m, d, s, q)[0]
    yt = stage(y, hseg, k3)
    zb = bristle_exact(p, y[ZB], k3[X], hseg, Fc_a) if bristle else yt[ZB]
    x_o, v_o, vmd, xmd, dv_o = measure_at(t + hseg, yt, p, ht, hv, hdr, hdl, first, last, cap,
                                          cur, init, nx, nv)
    k4 = rhs_modes(t + hseg, t_held, yt, p, x_o, v_o, vmd, xmd, dv_o, zb, Fc_b, d, s, q)[0]
    y1 = rk4_update(y, hseg / 6.0, k1, k2, k3, k4)
    if bristle:
        y1 = with_bristle(y1, bristle_exact(p, y[ZB], (y1[X] - y[X]) / hseg, hseg, Fc_a))
    return y1


@njit
def evaluate(t, t_held, y, p, ht, hv, hdr, hdl, first, last, cap, cur, init, nx, nv, Fc,
             d, s, q):
    """rhs_modes at (t, y) with the delayed signals read from the delay line; returns its
    three results and (x_o, v_o, dv_o/dt)."""
    x_o, v_o, vmd, xmd, dv_o = measure_at(t, y, p, ht, hv, hdr, hdl, first, last, cap, cur,
                                          init, nx, nv)
    dy, sig, ev = rhs_modes(t, t_held, y, p, x_o, v_o, vmd, xmd, dv_o, y[ZB], Fc, d, s, q)
    return dy, sig, ev, (x_o, v_o, dv_o)


@njit
def _insert(bt, bl, head, n, t_new, level, tol):
    """Insert breakpoint (t_new, level) into the sorted queue bt/bl[head:head + n] (grown
    when full; a time within tol of a queued one is merged). Returns (bt, bl, head, n)."""
    for k in range(head, head + n):
        if abs(bt[k] - t_new) <= tol:
            bl[k] = min(bl[k], level)
            return bt, bl, head, n
    if head + n == bt.shape[0]:
        if head > 0:  # compact
            bt[:n] = bt[head:head + n].copy()
            bl[:n] = bl[head:head + n].copy()
            head = 0
        else:
            nbt = np.full(2 * bt.shape[0], np.inf)
            nbl = np.zeros(2 * bt.shape[0], dtype=np.int64)
            nbt[:n] = bt[:n]
            nbl[:n] = bl[:n]
            bt, bl = nbt, nbl
    k = head + n
    while k > head and bt[k - 1] > t_new:
        bt[k] = bt[k - 1]
        bl[k] = bl[k - 1]
        k -= 1
    bt[k] = t_new
    bl[k] = level
    return bt, bl, head, n + 1


@njit
def _grow(ht, hv, hdr, hdl, hm, first, last, cap):
    """The delay line's ring with twice the capacity, samples first..last kept."""
    ncap = 2 * cap
    nht = np.empty(ncap)
    nhv = np.empty((ncap, hv.shape[1]))
    nhr = np.empty((ncap, hv.shape[1]))
    nhl = np.empty((ncap, hv.shape[1]))
    nhm = np.empty(ncap)
    for k in range(first, last + 1):
        nht[k % ncap] = ht[k % cap]
        nhv[k % ncap] = hv[k % cap]
        nhr[k % ncap] = hdr[k % cap]
        nhl[k % ncap] = hdl[k % cap]
        nhm[k % ncap] = hm[k % cap]
    return nht, nhv, nhr, nhl, nhm, ncap


@njit(inline=True)
def _store(ht, hv, hdr, hdl, hm, k, cap, t, y, f, d):
    """Sample k of the delay line: time, the delayed signals of y, f as both slopes, and
    the direction mode d of the mass from this instant on."""
    j = k % cap
    ht[j] = t
    hm[j] = d
    hv[j, B_X] = y[X]
    hv[j, B_V] = y[V]
    hv[j, B_VMV] = y[VMV]
    hv[j, B_XM2] = y[XM2]
    for col, comp in ((B_X, X), (B_V, V), (B_VMV, VMV), (B_XM2, XM2)):
        hdl[j, col] = f[comp]
        hdr[j, col] = f[comp]


@njit(inline=True)
def _set_right(hdr, k, cap, f):
    """The slopes from the right of sample k (after a switch at its instant)."""
    j = k % cap
    hdr[j, B_X] = f[X]
    hdr[j, B_V] = f[V]
    hdr[j, B_VMV] = f[VMV]
    hdr[j, B_XM2] = f[XM2]


@njit(inline=True)
def delayed_direction(ht, hm, first, last, cap, j, q, v0):
    """The direction mode of the mass at time q (its initial direction before t = 0),
    searched from the cursor j."""
    if q < 0.0:
        return 1.0 if v0 > 0.0 else (-1.0 if v0 < 0.0 else 0.0)
    return hm[history_locate(ht, first, last, cap, j, q) % cap]


@njit(inline=True)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(inline=True)
def _with_z(y, z):
    return (y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], z, y[12],
            y[13], y[14], y[15], y[16])


@njit(inline=True)
def _at_rest(y):
    return (y[0], 0.0, y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], y[12],
            y[13], y[14], y[15], y[16])


@njit(inline=True)
def _bound_z(p, q, v_hat):
    """z that puts a_hat = z - g(v_hat) on the bound of projection mode q."""
    bound = 0.0 if q == LOWER else p.observer_a_max
    return bound + g_value(p.observer_g, v_hat, p.observer_k, p.observer_alpha, p.observer_mu)


@njit(inline=True)
def _next_stop(t_end, bt, bhead, bn, t_edge, t_fc):
    """Where the segment from the current time ends: the grid instant, the next breakpoint,
    the next edge of the reference or the jump of Fc, whichever comes first."""
    return min(t_end, bt[bhead] if bn > 0 else math.inf, t_edge, t_fc)


@njit(nogil=True)
def simulate_events_kernel(p, y0, log, stop):
    """Integrate the loop from y0 with the event-located method; fill ``log`` like
    fcomp.sim.kernel.simulate_kernel (and stopped by ``stop`` like it). Returns (rows written,
    status, time of the failure or nan, number of switching instants located)."""
    h = p.solver_step
    n_steps = p.n_steps
    bound = p.solver_bound
    M = p.plant_M
    Td = p.measurement_delay if p.delay_steps > 0.0 else 0.0
    Tdm = p.assumed_delay if p.assumed_delay_steps > 0.0 else 0.0
    delays = (Td, Tdm)
    keep = h + max(Td, Tdm)  # how far back the delay line must reach
    tol_t = 4e-15 * max(1.0, n_steps * h)  # time resolution: a few ulps of the horizon
    stick_model = can_stick(p.friction_model)
    # with the printed sgn: for the exact predictor s = d; without prediction v_hat = v_o =
    # v(t - T_d), so s is the mass's direction mode T_d ago and switches exactly at the
    # breakpoints t_e + T_d (sign_follows_mass)
    follows = sign_follows_mass(p)
    exact = follows and p.predictor_name == EXACT
    delayed_sign = follows and not exact
    deadband = p.observer_sign == DEADBAND
    # the delay line, a ring of samples first..last
    cap = 2 * p.ring_size + 64
    ht = np.full(cap, -np.inf)
    hv = np.zeros((cap, 4))
    hdr = np.zeros((cap, 4))
    hdl = np.zeros((cap, 4))
    hm = np.zeros(cap)  # the direction mode d from each sample on
    first = 0
    last = 0
    cur = np.zeros(2, dtype=np.int64)
    init = np.array([y0[X], y0[V], y0[VMV], y0[XM2]])
    # the breakpoint queue, sorted: t = 0 (the history before it is constant) reaches the
    # loop again through each delay
    bt = np.full(64, np.inf)
    bl = np.zeros(64, dtype=np.int64)
    bhead = 0
    bn = 0
    for D in delays:
        if D > 0.0:
            bt, bl, bhead, bn = _insert(bt, bl, bhead, bn, D, 1, tol_t)
    t_edge = next_edge(p, 0.0)
    t_fc = p.friction_fc_step_time if (p.friction_fc_step != 0.0
                                       and p.friction_fc_step_time > 0.0) else math.inf
    noisy = p.measurement_noise_x > 0.0 or p.measurement_noise_v > 0.0
    if noisy:
        np.random.seed(p.measurement_seed)
        nx = p.measurement_noise_x * np.random.standard_normal()
        nv = p.measurement_noise_v * np.random.standard_normal()
    else:
        nx = 0.0
        nv = 0.0
    # the modes at t = 0
    t = 0.0
    y = state_of(y0)
    t_held = 0.5 * _next_stop(h, bt, bhead, bn, t_edge, t_fc)
    Fc = held_level(p, t, t_held)
    d = _sign(y[V])
    s = 0.0
    q = FREE
    k1, sig, ev, meas = evaluate(t, t_held, y, p, ht, hv, hdr, hdl, first, last, cap, cur,
                                 init, nx, nv, Fc, d, s, q)
    if d == 0.0:  # at rest: stuck if the contact holds u, else moving the way u pushes
        if stick_model:
            d = 0.0 if abs(sig[2]) <= static_level(p, Fc) else _sign(sig[2])
        else:
            d = _sign(k1[V])
    # for delayed_sign: sgn(v_o) = sgn(v0) until T_d; the dead band's s from its own law;
    # tanh: s is not a mode (rhs_modes takes the smooth sign in its place)
    s = d if exact else compensation_sign(p, sig[4])
    if p.projection and (sig[5] <= 0.0 or sig[5] >= p.observer_a_max):
        q = LOWER if sig[5] <= 0.0 else UPPER
        y = _with_z(y, _bound_z(p, q, sig[4]))
    elif p.comp_clip and (sig[5] < 0.0 or sig[5] > p.observer_a_max):
        q = LOWER if sig[5] < 0.0 else UPPER
    k1, sig, ev, meas = evaluate(t, t_held, y, p, ht, hv, hdr, hdl, first, last, cap, cur,
                                 init, nx, nv, Fc, d, s, q)
    if q != FREE and ev[2] < 0.0:  # on the bound but driven inward: free from the start
        q = FREE
        k1, sig, ev, meas = evaluate(t, t_held, y, p, ht, hv, hdr, hdl, first, last, cap,
                                     cur, init, nx, nv, Fc, d, s, q)
    _store(ht, hv, hdr, hdl, hm, last, cap, t, y, k1, d)
    rows = 0
    status = OK
    t_fail = np.nan
    n_events = 0
    until_log = 0
    for i in range(n_steps + 1):
        if (i & STOP_MASK) == 0 and stop[0] != 0:  # the caller's stop (fcomp.sim.simulate)
            status = INTERRUPTED
            t_fail = t
            break
        if noisy and i > 0:  # one draw per grid step, as fcomp.sim.kernel does
            nx = p.measurement_noise_x * np.random.standard_normal()
            nv = p.measurement_noise_v * np.random.standard_normal()
            k1, sig, ev, meas = evaluate(t, t_held, y, p, ht, hv, hdr, hdl, first, last, cap,
                                         cur, init, nx, nv, Fc, d, s, q)
        if until_log == 0:
            until_log = p.log_every
            r, r_f, u, F, v_hat, a_hat = sig
            log[rows, 0] = t
            log[rows, 1] = r
            log[rows, 2] = r_f
            log[rows, 3] = y[X]
            log[rows, 4] = meas[0]
            log[rows, 5] = y[V]
            log[rows, 6] = meas[1]
            log[rows, 7] = v_hat
            log[rows, 8] = u
            log[rows, 9] = F
            log[rows, 10] = a_hat
            log[rows, 11] = held_level(p, t, t_held) / M - a_hat
            log[rows, 12] = y[V] - v_hat
            rows += 1
        until_log -= 1
        if i == n_steps:
            break
        t_end = (i + 1) * h
        n_step_events = 0
        while t < t_end:
            # one RK4 step to the next stop, in the current modes
            t_b = _next_stop(t_end, bt, bhead, bn, t_edge, t_fc)
            hseg = t_b - t
            Fc_b = held_level(p, t_b, t_held)
            y_b = rk4_segment(t, hseg, t_held, y, k1, p, ht, hv, hdr, hdl, first, last, cap,
                              cur, init, nx, nv, Fc, Fc_b, d, s, q)
            f_b, sig_b, ev_b, meas_b = evaluate(t_b, t_held, y_b, p, ht, hv, hdr, hdl, first,
                                                last, cap, cur, init, nx, nv, Fc_b, d, s, q)
            hit = -1
            # the signs at the end of the trial step: where a signal leaves 0 inside it, its
            # value at the located instant may still read 0, its sign at the end does not
            hint_d = _sign(y_b[V])
            hint_s = _sign(sig_b[4])
            # the stiction reading (friction.rest_velocity, off by default): a sliding mass
            # that has been faster than it stops when it falls below it; off, a mass rests
            # only where v reaches 0, and a creep that decays towards 0 is a creep
            v_rest = p.friction_rest_velocity if (
                stick_model and d * y[V] > p.friction_rest_velocity) else 0.0
            ea = (ev[0] - v_rest, ev[1], ev[2])
            eb = (ev_b[0] - v_rest, ev_b[1], ev_b[2])
            for e in range(3):
                if eb[e] < 0.0 and ea[e] < 0.0:
                    # negative at both ends: a mode left inconsistent by a simultaneous
                    # switch (two functions crossing zero together): switch it here
                    hit = e
                    break
            if hit >= 0:
                t_b = t
                y_b, f_b, sig_b, ev_b, meas_b, Fc_b = y, k1, sig, ev, meas, Fc
            elif (eb[0] < 0.0 <= ea[0]) or (eb[1] < 0.0 <= ea[1]) or (eb[2] < 0.0 <= ea[2]):
                # the earliest root among the event functions that went negative, on the
                # step's dense output (bracketing regula falsi with the Illinois halving)
                t_star = t_b
                for e in range(3):
                    if not eb[e] < 0.0 <= ea[e]:
                        continue
                    lo, hi = t, t_b
                    g_lo, g_hi = ea[e], eb[e]
                    side = 0
                    for _ in range(200):
                        if hi - lo <= tol_t:
                            break
                        tm = hi - g_hi * (hi - lo) / (g_hi - g_lo)
                        if g_lo == 0.0 or not (lo < tm < hi):
                            tm = 0.5 * (lo + hi)
                        ym = hermite_state(y, k1, y_b, f_b, (tm - t) / hseg, hseg)
                        gm = evaluate(tm, t_held, ym, p, ht, hv, hdr, hdl, first, last, cap,
                                      cur, init, nx, nv, held_level(p, tm, t_held),
                                      d, s, q)[2][e]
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
                    if hi < t_star or hit < 0:
                        t_star = min(t_star, hi)
                        hit = e
                if t_star < t_b:  # step again, from the start to the switching instant
                    t_b = t_star
                    hseg = t_b - t
                    Fc_b = held_level(p, t_b, t_held)
                    y_b = rk4_segment(t, hseg, t_held, y, k1, p, ht, hv, hdr, hdl, first,
                                      last, cap, cur, init, nx, nv, Fc, Fc_b, d, s, q)
                    f_b, sig_b, ev_b, meas_b = evaluate(t_b, t_held, y_b, p, ht, hv, hdr, hdl,
                                                        first, last, cap, cur, init, nx, nv,
                                                        Fc_b, d, s, q)
            # accept the segment: its end is a sample of the delay line (slopes from the
            # left: the old modes)
            if t_b > t:
                t = t_b
                y = y_b
                k1, sig, ev, meas = f_b, sig_b, ev_b, meas_b
                Fc = Fc_b
                if last - first + 1 >= cap:
                    ht, hv, hdr, hdl, hm, cap = _grow(ht, hv, hdr, hdl, hm, first, last, cap)
                last += 1
                _store(ht, hv, hdr, hdl, hm, last, cap, t, y, k1, d)
                while first < last and ht[(first + 1) % cap] < t - keep:
                    first += 1
            if q != FREE and p.projection:  # on a bound, z is slaved: z = bound + g(v_hat)
                y = _with_z(y, _bound_z(p, q, sig[4]))
            # breakpoints and input edges reached here, and what they propagate
            reached = hit >= 0
            level = 0 if hit >= 0 else MAX_LEVEL
            while bn > 0 and bt[bhead] <= t + tol_t:
                level = min(level, bl[bhead])
                bhead += 1
                bn -= 1
                reached = True
            if t_edge <= t + tol_t:
                t_edge = next_edge(p, t + tol_t)
                level = 0
                reached = True
            if t_fc <= t + tol_t:
                t_fc = math.inf
                level = 0
                reached = True
            if reached and level < MAX_LEVEL:
                for D in delays:
                    if D > 0.0:
                        bt, bl, bhead, bn = _insert(bt, bl, bhead, bn, t + D, level + 1,
                                                    tol_t)
            if hit >= 0:  # the switch
                n_events += 1
                n_step_events += 1
                if n_step_events > MAX_EVENTS_PER_STEP:
                    status = ZENO
                    t_fail = t
                    break
                u_now = sig[2]
                if hit == 0:  # the plant's mode
                    if stick_model and d != 0.0:  # the mass stops: v = 0 exactly
                        y = _at_rest(y)
                        u_test = u_now
                        if exact and p.observer_compensation:  # at rest, s = sgn(0) = 0
                            # the compensation as u holds it (clipped with
                            # observer.bound_on = "compensation")
                            u_test = u_now - M * compensation_estimate(p, sig[5]) * s
                        d = 0.0 if abs(u_test) <= static_level(p, Fc) else _sign(u_test)
                    elif stick_model:  # break-away, the way the applied force pushes
                        d = _sign(u_now)
                    elif d != 0.0:  # v changes sign
                        d = -d
                    else:  # v leaves 0
                        d = hint_d
                    if exact:
                        s = d
                elif hit == 1:  # the compensation's sign: v_hat crosses 0 (sgn) or enters
                    # the dead band (s -> 0); or leaves 0, the band, the way it goes
                    s = hint_s if s == 0.0 else (0.0 if deadband else -s)
                elif q == FREE:  # the estimate reaches a bound
                    q = LOWER if sig[5] < 0.5 * p.observer_a_max else UPPER
                    if p.projection:
                        y = _with_z(y, _bound_z(p, q, sig[4]))
                else:  # ... or leaves it
                    q = FREE
            if reached:
                # the next segment's held inputs, and the slopes from the right here
                t_next = _next_stop(t_end, bt, bhead, bn, t_edge, t_fc)
                t_held = 0.5 * (t + t_next) if t_next > t else t
                Fc = held_level(p, t, t_held)
                hm[last % cap] = d  # the mode from here on, after the switch
                if delayed_sign:  # s = sgn(v_o) = the direction of the mass T_d ago
                    s = delayed_direction(ht, hm, first, last, cap, cur[0], t_held - Td, y0[V])
                k1, sig, ev, meas = evaluate(t, t_held, y, p, ht, hv, hdr, hdl, first, last,
                                             cap, cur, init, nx, nv, Fc, d, s, q)
                _set_right(hdr, last, cap, k1)
        if status != OK:
            break
        ok = True
        for j in range(NSTATE):
            ok = ok and math.isfinite(y[j])
        if not ok or abs(y[X]) > bound or abs(y[V]) > bound:
            status = DIVERGED
            t_fail = t
            break
    return rows, status, t_fail, n_events
