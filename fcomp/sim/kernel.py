"""The compiled closed loop of Figure 1, integrated by fixed-step classic RK4 (ode4).

:func:`simulate_kernel` owns the time loop: it keeps the ring buffer of the delayed
signals, evaluates the right-hand side four times per step, decimates the log and stops a
run that leaves its bound. It takes and returns only a tuple
of scalars (fcomp.sim.packing.KernelParams) and arrays, laid out as fcomp.sim.packing
defines them; each block of the paper is a function of fcomp.sim.blocks, which :func:`rhs`
wires together, and what this kernel shares with the event-located one (the controller,
the sensors, the state tuples, the log, the divergence check) is fcomp.sim.loop's.

Speed (docs/performance.md, bench/run.py): the blocks are inlined into the one loop, at the
IR level or, for the small scalar functions (g_value, hermite, ...), by LLVM; the loop's
body is written out in it, since an IR-inlined stage function that itself inlines rhs
made numba compile this kernel in 36-39 s instead of 21 s. The state and the four RK4
slopes are tuples (LLVM keeps them in registers; nothing is stored and re-read through
arrays), the four delay lines share one (slot, signal) ring buffer whose slots are found
without integer division (once for both delays when the assumed delay is the true one),
and stage 3 reuses stage 2's delayed samples. No fastmath and no reordering of the
arithmetic: logs are bit-identical to the committed golden logs (tests/test_golden.py).
The same source runs as plain Python under NUMBA_DISABLE_JIT=1.
"""
from __future__ import annotations

import numpy as np

from fcomp.model.method import METHODS
from fcomp.sim.blocks.delay import ring_slots, ring_value
from fcomp.sim.blocks.friction import bristle_exact, coulomb_level, friction_force, has_bristle
from fcomp.sim.blocks.observer import (compensation_estimate, compensation_sign, estimate,
                                       observer_g, projected_z, slope_rate)
from fcomp.sim.blocks.predictor import predict_velocity
from fcomp.sim.jit import code_mask, in_mask, njit
from fcomp.sim.loop import (B_V, B_VMV, B_X, B_XM2, DIVERGED, INTERRUPTED, OK, STOP_MASK,
                            controller, diverged, log_row, observed, rk4_update, stage,
                            state_of, with_bristle, with_observer)
from fcomp.sim.packing import (NDELAYED, V, VMV, W0, W1, W2, W3, WH, X, XM2, ZB, ZO)

# columns of the delay-line buffer: the delayed signals (B_X, ... of fcomp.sim.loop), then
# their time derivatives
NBUF = NDELAYED
#: The methods of this kernel that advance a bristle state by its exact exponential step
#: (their declarations' exact_bristle, fcomp.model.method), as the bits of one integer.
EXP_BRISTLE = code_mask(m.code for m in METHODS if m.exact_bristle and m.kernel == "rk4")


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
    g_hat, gp_hat = observer_g(p, v_hat)
    a_hat = estimate(p, y[ZO], g_hat)
    s_hat = compensation_sign(p, v_hat)
    u = u_c + M * compensation_estimate(p, a_hat) * s_hat if p.observer_compensation else u_c
    dzo = slope_rate(p, gp_hat, u, a_hat, s_hat)
    # friction on the mass and the plant, eqs. (1)-(2), (68)-(70)
    F, dzb = friction_force(p, t, v, u, zb)
    dy = (v, (u - F) / M, dzb, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], dzo,
          d1, d2, d3, d4, dj)
    return dy, (r, r_f, u, F, v_hat, a_hat)


@njit(inline=True)
def measure(buf, q_true, q_model, i, s, y, p, nx, nv):
    """Delayed signals at one RK4 stage: (x_o, v_o) through the true delay with noise and
    quantization, eq. (18), and the Smith models' delayed copies through the assumed delay.
    q_true and q_model are fractional sample indices; the newest sample i sits in slot s.
    Before the first sample of the delay line it returns the initial value (Simulink's
    Transport Delay outputs its initial value until t >= T_d), which the kernel keeps in
    the row after the ring, buf[p.ring_size] (one array: each array an inlined function
    takes costs a reference-count update per call). When the assumed delay is the true
    one, the Smith models' copies are read at the slots the true delay found."""
    h = p.solver_step
    interp = p.measurement_interp
    size = p.ring_size
    j0, j1, w = 0, 0, 0.0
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
            if q_model != q_true or not p.delay_steps > 0.0:  # else: the true delay's slots
                j0, j1, w = ring_slots(q_model, i, s, size)
            vmd = ring_value(buf, B_VMV, NBUF + B_VMV, j0, j1, w, h, interp)
            xmd = ring_value(buf, B_XM2, NBUF + B_XM2, j0, j1, w, h, interp)
    else:
        vmd = y[VMV]
        xmd = y[XM2]
    x_o, v_o = observed(p, x_o + nx, v_o + nv)
    return x_o, v_o, vmd, xmd


@njit(inline=True)
def push(buf, s, y):
    """Sample the delayed signals of y into slot s of the ring."""
    buf[s, B_X] = y[X]
    buf[s, B_V] = y[V]
    buf[s, B_VMV] = y[VMV]
    buf[s, B_XM2] = y[XM2]


@njit(inline=True)
def push_slopes(buf, s, k):
    """Their time derivatives k (stage 1's slope) into slot s, once stage 1 has them."""
    buf[s, NBUF + B_X] = k[X]
    buf[s, NBUF + B_V] = k[V]
    buf[s, NBUF + B_VMV] = k[VMV]
    buf[s, NBUF + B_XM2] = k[XM2]


@njit(nogil=True)
def simulate_kernel(p, y0, log, stop):
    """Integrate the loop from y0 with the parameters p (fcomp.sim.packing.KernelParams); fill
    ``log`` (rows of LOG_COLUMNS, every p.log_every steps). Returns (rows written, status
    OK / DIVERGED / INTERRUPTED, time of divergence or of the stop, or nan). ``stop`` is a
    one-element array another thread may set non-zero to stop the run (fcomp.sim.simulate)."""
    h = p.solver_step
    half = 0.5 * h
    dh = p.delay_steps
    dhm = p.assumed_delay_steps
    h6 = h / 6.0
    size = p.ring_size
    exp_bristle = in_mask(EXP_BRISTLE, p.solver_method) and has_bristle(p.friction_model)
    # per slot: the DELAYED signals, then their derivatives; then a row of initial values
    buf = np.zeros((size + 1, 2 * NBUF))
    push(buf, size, y0)
    y = state_of(y0)
    noisy = p.measurement_noise_x > 0.0 or p.measurement_noise_v > 0.0
    if noisy:
        np.random.seed(p.measurement_seed)
    nx = 0.0
    nv = 0.0
    rows = 0
    status = OK
    t_fail = np.nan
    s = -1  # ring slot of sample i
    until_log = 0  # steps until the next logged sample
    for i in range(p.n_steps + 1):
        t = i * h
        if (i & STOP_MASK) == 0 and stop[0] != 0:
            status = INTERRUPTED
            t_fail = t
            break
        s += 1
        if s == size:
            s = 0
        if noisy:
            nx = p.measurement_noise_x * np.random.standard_normal()
            nv = p.measurement_noise_v * np.random.standard_normal()
        Fc = coulomb_level(t, p.friction_Fc, p.friction_fc_ramp, p.friction_fc_step,
                           p.friction_fc_step_time)
        push(buf, s, y)
        m = measure(buf, i - dh, i - dhm, i, s, y, p, nx, nv)
        k1, sig = rhs(t, t, y, p, m[0], m[1], m[2], m[3], y[ZB])
        if p.projection:  # keep a_hat in [0, a_max] by moving z (anti-windup)
            z = projected_z(p, y[ZO], sig[4])
            if z != y[ZO]:
                y = with_observer(y, z)
                k1, sig = rhs(t, t, y, p, m[0], m[1], m[2], m[3], y[ZB])
        push_slopes(buf, s, k1)
        if until_log == 0:
            until_log = p.log_every
            log_row(log, rows, t, y, m[0], m[1], sig, Fc, p.plant_M)
            rows += 1
        until_log -= 1
        if i == p.n_steps:
            break
        yt = stage(y, half, k1)
        zb = bristle_exact(p, y[ZB], k1[X], half, Fc) if exp_bristle else yt[ZB]
        x_o, v_o, vmd, xmd = measure(buf, i + 0.5 - dh, i + 0.5 - dhm, i, s, yt, p, nx, nv)
        k2 = rhs(t + half, t, yt, p, x_o, v_o, vmd, xmd, zb)[0]
        yt = stage(y, half, k2)
        zb = bristle_exact(p, y[ZB], k2[X], half, Fc) if exp_bristle else yt[ZB]
        if dh == 0.0 or dhm == 0.0:  # else: the same samples as stage 2, already read
            x_o, v_o, vmd, xmd = measure(buf, i + 0.5 - dh, i + 0.5 - dhm, i, s, yt, p, nx, nv)
        k3 = rhs(t + half, t, yt, p, x_o, v_o, vmd, xmd, zb)[0]
        yt = stage(y, h, k3)
        zb = bristle_exact(p, y[ZB], k3[X], h, Fc) if exp_bristle else yt[ZB]
        x_o, v_o, vmd, xmd = measure(buf, i + 1.0 - dh, i + 1.0 - dhm, i, s, yt, p, nx, nv)
        k4 = rhs(t + h, t, yt, p, x_o, v_o, vmd, xmd, zb)[0]
        y1 = rk4_update(y, h6, k1, k2, k3, k4)
        if exp_bristle:  # z_d by its exact solution at the step's mean velocity, not by RK4
            y1 = with_bristle(y1, bristle_exact(p, y[ZB], (y1[X] - y[X]) / h, h, Fc))
        y = y1
        if diverged(y, p.solver_bound):
            status = DIVERGED
            t_fail = t + h
            break
    return rows, status, t_fail
