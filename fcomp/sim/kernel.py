"""The compiled closed loop of Figure 1, integrated by fixed-step classic RK4 (ode4).

One function, :func:`simulate_kernel`, owns the whole time loop: it keeps the ring buffer of
the delayed signals, evaluates the right-hand side four times per step, decimates the log
and stops a run that leaves its bound. It takes and returns only a tuple of scalars
(fcomp.sim.packing.KernelParams) and arrays, laid out as fcomp.sim.packing defines them; each block
of the paper is a function of fcomp.sim.blocks, which :func:`rhs` wires together.

Speed (docs/performance.md, bench/run.py): the state and the four RK4 slopes are tuples
(LLVM keeps them in registers; nothing is stored and re-read through arrays), the four delay
lines share one (slot, signal) ring buffer whose slots are found without integer division,
and stage 3 reuses stage 2's delayed samples. No fastmath and no reordering of the
arithmetic: logs are bit-identical to the committed golden logs (tests/test_golden.py).
The same source runs as plain Python under NUMBA_DISABLE_JIT=1.
"""

from __future__ import annotations

import math

import numpy as np

from fcomp.sim.blocks.delay import ring_slots, ring_value
from fcomp.sim.blocks.friction import bristle_exact, coulomb_level, friction_force, has_bristle
from fcomp.sim.blocks.observer import (compensation_estimate, compensation_sign, estimate,
                                       observer_rate, projected_z)
from fcomp.sim.blocks.predictor import predict_velocity
from fcomp.sim.blocks.reference import reference_filter_rate, reference_signal
from fcomp.sim.blocks.smith import smith_position, smith_velocity, velocity_model_rate
from fcomp.sim.jit import njit
from fcomp.sim.packing import (DELAYED, NDELAYED, NSTATE, RF, V, VMP, VMV, W0, W1, W2, W3, WH, X,
                               XM1, XM2, ZB, ZO, IMP, IP, IV)
from fcomp.model.registry import CONTROLLER, METHOD, STATUS

# columns of the delay-line buffer: the delayed signals, then their time derivatives
B_X, B_V, B_VMV, B_XM2 = (DELAYED.index(n) for n in ("x", "v", "v_m", "x_m2"))
NBUF = NDELAYED
EXP_BRISTLE = METHOD["rk4_lugre_exp"]
OPEN_LOOP = CONTROLLER["open_loop"]
OK, DIVERGED, INTERRUPTED = STATUS["ok"], STATUS["diverged"], STATUS["interrupted"]
#: The kernels look at their stop flag on the grid steps i with i & STOP_MASK == 0, every
#: 4096 steps: about 1 ms of rk4, 8 ms of rk4_events.
STOP_MASK = 4095

assert (X, V, ZB) == (0, 1, 2) and NSTATE == 17  # state_of, stage, with_bristle spell these out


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
def rhs(t, t_major, y, p, x_o, v_o, vm_delayed, xm2_delayed, zb):
    """dy/dt of the whole loop at time t, given the state tuple y, the delayed signals and
    the bristle state zb (y[ZB] under plain RK4); t_major is the step's start, at which
    step-like references are read.

    Returns (dy, (r, r_f, u, F, v_hat, a_hat)): the state derivative as a tuple in the
    order of y, and the algebraic signals for the log.
    """
    M = p.plant_M
    r, r_f, u0, c = controller(p, t, t_major, y, x_o, v_o, vm_delayed, xm2_delayed)
    u_c = M * u0
    # velocity predictor, Figure 3
    v = y[V]
    v_hat, d1, d2, d3, d4, dj = predict_velocity(p, v, v_o, y[W0], y[W1], y[W2], y[W3], y[WH])
    # friction observer, eqs. (32)-(33), and compensation u = u_c + M a_hat sgn(v_hat)
    a_hat = estimate(p, y[ZO], v_hat)
    s_hat = compensation_sign(p, v_hat)
    u = u_c + M * compensation_estimate(p, a_hat) * s_hat if p.observer_compensation else u_c
    dzo = observer_rate(p, v_hat, u, a_hat, s_hat)
    # friction on the mass and the plant, eqs. (1)-(2), (68)-(70)
    F, dzb = friction_force(p, t, v, u, zb)
    dy = (v, (u - F) / M, dzb, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], dzo,
          d1, d2, d3, d4, dj)
    return dy, (r, r_f, u, F, v_hat, a_hat)


@njit(inline=True)
def state_of(a):
    """The state array a as a tuple (the kernel keeps the state in registers)."""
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
    """The state tuple y with y[ZB] replaced by zb."""
    return (y[0], y[1], zb, y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], y[12],
            y[13], y[14], y[15], y[16])


@njit(inline=True)
def with_observer(y, z):
    """The state tuple y with the observer state y[ZO] replaced by z."""
    return (y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], z, y[12],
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
def measure(buf, q_true, q_model, i, s, y, p, nx, nv):
    """Delayed signals at one RK4 stage: (x_o, v_o) through the true delay with noise and
    quantization, eq. (18), and the Smith models' delayed copies through the assumed delay.
    q_true and q_model are fractional sample indices; the newest sample i sits in slot s.
    Before the first sample of the delay line it returns the initial value (Simulink's
    Transport Delay outputs its initial value until t >= T_d), which the kernel keeps in
    the row after the ring, buf[p.ring_size] (one array: each array an inlined function
    takes costs a reference-count update per call)."""
    h = p.solver_step
    interp = p.measurement_interp
    size = p.ring_size
    if p.delay_steps > 0.0:
        if q_true <= 0.0:
            x_o = buf[size, B_X]
            v_o = buf[size, B_V]
        else:
            j0, j1, w = ring_slots(q_true, i, s, size)
            x_o = ring_value(buf, B_X, NBUF + B_X, j0, j1, w, h, interp)
            v_o = ring_value(buf, B_V, NBUF + B_V, j0, j1, w, h, interp)
    else:
        x_o = y[X]
        v_o = y[V]
    if p.assumed_delay_steps > 0.0:
        if q_model <= 0.0:
            vmd = buf[size, B_VMV]
            xmd = buf[size, B_XM2]
        else:
            j0, j1, w = ring_slots(q_model, i, s, size)
            vmd = ring_value(buf, B_VMV, NBUF + B_VMV, j0, j1, w, h, interp)
            xmd = ring_value(buf, B_XM2, NBUF + B_XM2, j0, j1, w, h, interp)
    else:
        vmd = y[VMV]
        xmd = y[XM2]
    x_o, v_o = observed(p, x_o + nx, v_o + nv)
    return x_o, v_o, vmd, xmd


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


@njit(nogil=True)
def simulate_kernel(p, y0, log, stop):
    """Integrate the loop from y0 with the parameters p (fcomp.sim.packing.KernelParams); fill
    ``log`` (rows of LOG_COLUMNS, every p.log_every steps). Returns (rows written, status
    OK / DIVERGED / INTERRUPTED, time of divergence or of the stop, or nan). ``stop`` is a
    one-element array another thread may set non-zero to stop the run (fcomp.sim.simulate)."""
    h = p.solver_step
    n_steps = p.n_steps
    log_every = p.log_every
    size = p.ring_size
    dh = p.delay_steps
    dhm = p.assumed_delay_steps
    bound = p.solver_bound
    exp_bristle = p.solver_method == EXP_BRISTLE and has_bristle(p.friction_model)
    # per slot: the DELAYED signals, then their derivatives; then a row of initial values
    buf = np.zeros((size + 1, 2 * NBUF))
    buf[size, B_X] = y0[X]
    buf[size, B_V] = y0[V]
    buf[size, B_VMV] = y0[VMV]
    buf[size, B_XM2] = y0[XM2]
    y = state_of(y0)
    noisy = p.measurement_noise_x > 0.0 or p.measurement_noise_v > 0.0
    if noisy:
        np.random.seed(p.measurement_seed)
    nx = 0.0
    nv = 0.0
    rows = 0
    status = OK
    t_fail = np.nan
    half = 0.5 * h
    h6 = h / 6.0
    s = -1  # ring slot of sample i
    until_log = 0  # steps until the next logged sample
    for i in range(n_steps + 1):
        t = i * h
        if (i & STOP_MASK) == 0 and stop[0] != 0:
            status = INTERRUPTED
            t_fail = t
            break
        s += 1
        if s == size:
            s = 0
        buf[s, B_X] = y[X]
        buf[s, B_V] = y[V]
        buf[s, B_VMV] = y[VMV]
        buf[s, B_XM2] = y[XM2]
        if noisy:
            nx = p.measurement_noise_x * np.random.standard_normal()
            nv = p.measurement_noise_v * np.random.standard_normal()
        Fc = coulomb_level(t, p.friction_Fc, p.friction_fc_ramp, p.friction_fc_step,
                           p.friction_fc_step_time)
        # stage 1
        x_o, v_o, vmd, xmd = measure(buf, i - dh, i - dhm, i, s, y, p, nx, nv)
        k1, sig = rhs(t, t, y, p, x_o, v_o, vmd, xmd, y[ZB])
        if p.projection:  # keep a_hat in [0, a_max] by moving z (anti-windup)
            z = projected_z(p, y[ZO], sig[4])
            if z != y[ZO]:
                y = with_observer(y, z)
                k1, sig = rhs(t, t, y, p, x_o, v_o, vmd, xmd, y[ZB])
        buf[s, NBUF + B_X] = k1[X]
        buf[s, NBUF + B_V] = k1[V]
        buf[s, NBUF + B_VMV] = k1[VMV]
        buf[s, NBUF + B_XM2] = k1[XM2]
        if until_log == 0:
            until_log = log_every
            r, r_f, u, F, v_hat, a_hat = sig
            log[rows, 0] = t
            log[rows, 1] = r
            log[rows, 2] = r_f
            log[rows, 3] = y[X]
            log[rows, 4] = x_o
            log[rows, 5] = y[V]
            log[rows, 6] = v_o
            log[rows, 7] = v_hat
            log[rows, 8] = u
            log[rows, 9] = F
            log[rows, 10] = a_hat
            log[rows, 11] = Fc / p.plant_M - a_hat
            log[rows, 12] = y[V] - v_hat
            rows += 1
        until_log -= 1
        if i == n_steps:
            break
        # stage 2
        yt = stage(y, half, k1)
        zb = yt[ZB]
        if exp_bristle:  # z_d over [t, t + h/2] at the mean velocity of that interval
            zb = bristle_exact(p, y[ZB], k1[X], half, Fc)
        x_o, v_o, vmd, xmd = measure(buf, i + 0.5 - dh, i + 0.5 - dhm, i, s, yt, p,
                                     nx, nv)
        k2 = rhs(t + half, t, yt, p, x_o, v_o, vmd, xmd, zb)[0]
        # stage 3
        yt = stage(y, half, k2)
        zb = yt[ZB]
        if exp_bristle:
            zb = bristle_exact(p, y[ZB], k2[X], half, Fc)
        if dh == 0.0 or dhm == 0.0:  # else: the same samples as stage 2, already read
            x_o, v_o, vmd, xmd = measure(buf, i + 0.5 - dh, i + 0.5 - dhm, i, s, yt, p,
                                         nx, nv)
        k3 = rhs(t + half, t, yt, p, x_o, v_o, vmd, xmd, zb)[0]
        # stage 4
        yt = stage(y, h, k3)
        zb = yt[ZB]
        if exp_bristle:
            zb = bristle_exact(p, y[ZB], k3[X], h, Fc)
        x_o, v_o, vmd, xmd = measure(buf, i + 1.0 - dh, i + 1.0 - dhm, i, s, yt, p,
                                     nx, nv)
        k4 = rhs(t + h, t, yt, p, x_o, v_o, vmd, xmd, zb)[0]
        x_start = y[X]
        zb_start = y[ZB]
        y = rk4_update(y, h6, k1, k2, k3, k4)
        if exp_bristle:  # z_d by its exact solution at the step's mean velocity, not by RK4
            y = with_bristle(y, bristle_exact(p, zb_start, (y[X] - x_start) / h, h, Fc))
        ok = True
        for j in range(NSTATE):
            ok = ok and math.isfinite(y[j])
        if not ok or abs(y[X]) > bound or abs(y[V]) > bound:
            status = DIVERGED
            t_fail = t + h
            break
    return rows, status, t_fail
