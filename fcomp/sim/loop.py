"""The compiled pieces both kernels are built from: the controller side of Figure 1, the
sensors, the state as a tuple, the log and the divergence check.

fcomp.sim.kernel steps the loop by fixed-step RK4, fcomp.sim.events by RK4 between located
switching instants; what they share lives here once, so that a change to the log, to the
sensors or to the controller reaches both methods. Every function is inlined at the IR
level (fcomp.sim.jit): a call costs nothing and passes no array reference.
"""

from __future__ import annotations

import math

from fcomp.model.registry import CONTROLLER, STATUS
from fcomp.sim.blocks.reference import reference_filter_rate, reference_signal
from fcomp.sim.blocks.smith import smith_position, smith_velocity, velocity_model_rate
from fcomp.sim.jit import njit
from fcomp.sim.packing import DELAYED, IMP, IP, IV, NSTATE, RF, V, VMP, VMV, X, XM1, ZB, ZO

OPEN_LOOP = CONTROLLER["open_loop"]
OK, DIVERGED, INTERRUPTED = STATUS["ok"], STATUS["diverged"], STATUS["interrupted"]
#: The kernels look at their stop flag on the grid steps i with i & STOP_MASK == 0, every
#: 4096 steps: about 1 ms of rk4, 8 ms of rk4_events.
STOP_MASK = 4095

#: Columns of the delayed signals in both delay lines (fcomp.sim.packing.DELAYED).
B_X, B_V, B_VMV, B_XM2 = (DELAYED.index(n) for n in ("x", "v", "v_m", "x_m2"))

assert (X, V, ZB, ZO) == (0, 1, 2, 11) and NSTATE == 17  # the tuple helpers spell these out


@njit(inline=True)
def controller(p, t, t_major, y, x_o, v_o, vm_delayed, xm2_delayed):
    """The controller side of Figure 1 at time t: the reference r and its filter, eq. (67),
    the Smith position loop, eq. (62)/(65), with its model of the velocity loop, and the
    Smith velocity loop, eq. (56)/(59); t_major is the instant at which step-like references
    are read (fcomp.sim.blocks.reference.reference_signal). With controller.form = "open_loop"
    the (filtered) reference is the force itself: u_0 = r_f/M and no controller state moves.

    Returns (r, r_f, u_0, rates): u_0 is the velocity loop's output before the gain M, rates
    the derivatives of (v_m, i_v, x_m1, v_mp, i_mp, x_m2, i_p, r_f) in the order of y."""
    form = p.controller_form
    r = reference_signal(p, t, t_major)
    if p.reference_filter:
        r_f = y[RF]
        drf = reference_filter_rate(r, r_f, p.reference_w_pc)
    else:
        r_f = r
        drf = 0.0
    if form == OPEN_LOOP:
        return r, r_f, r_f / p.plant_M, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, drf)
    # position loop, eq. (62)/(65), and its model of the velocity loop
    v_ref, e_p = smith_position(form, p.controller_Kp, r_f, x_o, y[XM1], xm2_delayed, y[IP])
    dvmp, dimp = velocity_model_rate(form, p.controller_Kv, v_ref, y[VMP], y[IMP])
    # velocity loop, eq. (56)/(59)
    u0, e_v = smith_velocity(form, p.controller_Kv, v_ref, v_o, y[VMV], vm_delayed, y[IV])
    return r, r_f, u0, (u0, e_v, v_ref, dvmp, dimp, y[VMP], e_p, drf)


@njit(inline=True)
def observed(p, x_o, v_o):
    """The measured (x_o, v_o) of eq. (18), noise already added, offset by the velocity
    sensor's bias (measurement.bias_v) and on the sensors' quantization grids
    (measurement.quant_x, quant_v; none when 0), rounding to nearest."""
    qx = p.measurement_quant_x
    qv = p.measurement_quant_v
    v_o = v_o + p.measurement_bias_v
    if qx > 0.0:
        x_o = qx * math.floor(x_o / qx + 0.5)
    if qv > 0.0:
        v_o = qv * math.floor(v_o / qv + 0.5)
    return x_o, v_o


@njit(inline=True)
def state_of(a):
    """The state array a as a tuple (the kernels keep the state in registers)."""
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12],
            a[13], a[14], a[15], a[16])


@njit(inline=True)
def stage(y, c, k):
    """y + c k, elementwise over the state tuples."""
    return (y[0] + c * k[0], y[1] + c * k[1], y[2] + c * k[2], y[3] + c * k[3],
            y[4] + c * k[4], y[5] + c * k[5], y[6] + c * k[6], y[7] + c * k[7],
            y[8] + c * k[8], y[9] + c * k[9], y[10] + c * k[10], y[11] + c * k[11],
            y[12] + c * k[12], y[13] + c * k[13], y[14] + c * k[14], y[15] + c * k[15],
            y[16] + c * k[16])


@njit(inline=True)
def with_bristle(y, zb):
    """The state tuple y with the bristle state y[ZB] replaced by zb."""
    return (y[0], y[1], zb, y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], y[12],
            y[13], y[14], y[15], y[16])


@njit(inline=True)
def with_observer(y, z):
    """The state tuple y with the observer state y[ZO] replaced by z."""
    return (y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], z, y[12],
            y[13], y[14], y[15], y[16])


@njit(inline=True)
def at_rest(y):
    """The state tuple y with the velocity y[V] set to 0 exactly (a mass that sticks)."""
    return (y[0], 0.0, y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], y[12],
            y[13], y[14], y[15], y[16])


@njit(inline=True)
def rk4_sum(k1, k2, k3, k4, j):
    """k1 + 2 k2 + 2 k3 + k4 of component j, in this order of operations."""
    return k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]


@njit(inline=True)
def rk4_update(y, c, k1, k2, k3, k4):
    """y + c (k1 + 2 k2 + 2 k3 + k4): the RK4 step over the state tuples."""
    return (y[0] + c * rk4_sum(k1, k2, k3, k4, 0), y[1] + c * rk4_sum(k1, k2, k3, k4, 1),
            y[2] + c * rk4_sum(k1, k2, k3, k4, 2), y[3] + c * rk4_sum(k1, k2, k3, k4, 3),
            y[4] + c * rk4_sum(k1, k2, k3, k4, 4), y[5] + c * rk4_sum(k1, k2, k3, k4, 5),
            y[6] + c * rk4_sum(k1, k2, k3, k4, 6), y[7] + c * rk4_sum(k1, k2, k3, k4, 7),
            y[8] + c * rk4_sum(k1, k2, k3, k4, 8), y[9] + c * rk4_sum(k1, k2, k3, k4, 9),
            y[10] + c * rk4_sum(k1, k2, k3, k4, 10), y[11] + c * rk4_sum(k1, k2, k3, k4, 11),
            y[12] + c * rk4_sum(k1, k2, k3, k4, 12), y[13] + c * rk4_sum(k1, k2, k3, k4, 13),
            y[14] + c * rk4_sum(k1, k2, k3, k4, 14), y[15] + c * rk4_sum(k1, k2, k3, k4, 15),
            y[16] + c * rk4_sum(k1, k2, k3, k4, 16))


@njit(inline=True)
def log_row(log, row, t, y, x_o, v_o, sig, Fc, M):
    """Row ``row`` of the log (fcomp.sim.packing.LOG_COLUMNS) at time t: the state y, the
    measured (x_o, v_o), the algebraic signals sig = (r, r_f, u, F, v_hat, a_hat) and the
    Coulomb level Fc, whose estimation error Fc/M - a_hat is column e."""
    r, r_f, u, F, v_hat, a_hat = sig
    log[row, 0] = t
    log[row, 1] = r
    log[row, 2] = r_f
    log[row, 3] = y[X]
    log[row, 4] = x_o
    log[row, 5] = y[V]
    log[row, 6] = v_o
    log[row, 7] = v_hat
    log[row, 8] = u
    log[row, 9] = F
    log[row, 10] = a_hat
    log[row, 11] = Fc / M - a_hat
    log[row, 12] = y[V] - v_hat


@njit(inline=True)
def diverged(y, bound):
    """Whether the state has left the run's bound (solver.bound on |x| and |v|) or holds a
    value that is not finite. y_j - y_j is +0 for a finite y_j and NaN for an infinite or
    NaN one, so their sum is 0 exactly when every state is finite: one test, no branch per
    state."""
    nonfinite = 0.0
    for j in range(NSTATE):
        nonfinite += y[j] - y[j]
    return not nonfinite == 0.0 or abs(y[X]) > bound or abs(y[V]) > bound
