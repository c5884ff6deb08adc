/* fcomp's plain-RK4 closed loop (fcomp/sim/kernel.py, simulate_kernel) by hand in C, for
 * bench/c_loop.py, which builds, runs and times it against the numba kernel.
 *
 * The arithmetic is the kernel's, operation for operation and in the same order, so that
 * the log can be bit-identical: no fast-math, and compiled with -ffp-contract=off so that
 * no multiply-add is fused (numba's LLVM fuses none either). Each function below names
 * the fcomp function it translates.
 *
 * Subset of fcomp's model choices: friction none / coulomb / lugre; predictor exact, none
 * or the cascade v_hat = v_o + sum_j c_j L^j v_o (euler, pade1, pade2, pade2_eq28,
 * general; not heun); observer g = lncosh; controller form step; step reference, with or
 * without the reference filter; linear delay interpolation; solver.method = rk4; no
 * measurement noise (numba's random stream is not reproduced). Quantization is kept: the
 * kernel tests for it at every stage. fcomp_c_unsupported() rejects anything else.
 *
 * One source, two builds:
 *  - run-time: the model choices are read from the parameter struct and branched on, as
 *    the numba kernel does;
 *  - specialised: compiled with -DFIX_FRICTION=<code> -DFIX_PREDICTOR=<code>
 *    -DFIX_PREDICTOR_ORDER=<n> -DFIX_REFERENCE_FILTER=<0|1> -DFIX_PROJECTION=<0|1>
 *    -DFIX_COMPENSATION=<0|1>; the choices are then constants and their branches fold
 *    away. Only branches go: every floating-point operation stays, including those of a
 *    constant zero, whose removal could flip the sign of a zero (the first-order cascade
 *    adds its three zero terms as one + 0.0, as cascade_prediction does).
 * The codes with a single supported value (observer g, controller form, reference kind,
 * interpolation, method) are checked once on entry in both builds, not in the loop.
 *
 * fcomp_layout.h is written by bench/c_loop.py from fcomp.sim.packing and fcomp.model.registry: the
 * parameter struct (one member per fcomp.sim.packing.FIELDS entry, same names, same order),
 * the state, log and delay-line indices, and the registry codes.
 */

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fcomp_layout.h"

#define ROW (2 * NDELAYED) /* doubles per ring slot: the delayed signals, then their rates */

/* A model choice is a compile-time constant in the specialised build and a member of the
 * parameter struct (always named p where used) in the run-time build. */
#ifdef FIX_FRICTION
#define FRICTION_CODE FIX_FRICTION
#else
#define FRICTION_CODE (p->friction_model)
#endif
#ifdef FIX_PREDICTOR
#define PREDICTOR_CODE FIX_PREDICTOR
#else
#define PREDICTOR_CODE (p->predictor_name)
#endif
#ifdef FIX_PREDICTOR_ORDER
#define PREDICTOR_ORDER FIX_PREDICTOR_ORDER
#else
#define PREDICTOR_ORDER (p->predictor_order)
#endif
#ifdef FIX_REFERENCE_FILTER
#define REFERENCE_FILTER FIX_REFERENCE_FILTER
#else
#define REFERENCE_FILTER (p->reference_filter)
#endif
#ifdef FIX_PROJECTION
#define PROJECTION FIX_PROJECTION
#else
#define PROJECTION (p->projection)
#endif
#ifdef FIX_COMPENSATION
#define COMPENSATION FIX_COMPENSATION
#else
#define COMPENSATION (p->observer_compensation)
#endif

/* ln 2 as math.log(2.0) gives it (the correctly rounded double; the driver checks). */
static const double LN2 = 0x1.62e42fefa39efp-1;

/* Python's max(a, b) and min(a, b) as numba compiles them: b if b > a (b < a) else a.
 * Not fmax/fmin, which differ on NaN and may pick either zero of +-0. */
static inline double py_max(double a, double b) { return b > a ? b : a; }
static inline double py_min(double a, double b) { return b < a ? b : a; }

/* fcomp.sim.blocks.friction.sgn: the sign with sgn(0) = 0. */
static inline double sgn(double v)
{
    if (v > 0.0)
        return 1.0;
    if (v < 0.0)
        return -1.0;
    return 0.0;
}

/* fcomp.sim.blocks.friction.coulomb_level: Fc(t), constant or drifting. */
static inline double coulomb_level(const kparams *p, double t)
{
    double level = p->friction_Fc + p->friction_fc_ramp * t;
    if (p->friction_fc_step != 0.0 && t >= p->friction_fc_step_time)
        level += p->friction_fc_step;
    return level;
}

/* fcomp.sim.blocks.friction.stribeck: h(v) = Fc + (Fs - Fc) exp(-(v/v_s)^2), eq. (70); exp is
 * skipped where it is exactly 0.0, as in the kernel. */
static inline double stribeck(double v, double Fc, double Fs, double v_s)
{
    double r = v / v_s;
    double q = r * r;
    double e = q > 746.0 ? 0.0 : exp(-q);
    return Fc + (Fs - Fc) * e;
}

/* fcomp.sim.blocks.observer.g_value for lncosh: g(v) = k ln cosh(alpha v), written without
 * overflow as k (a + ln(1 + exp(-2a)) - ln 2), a = |alpha v| (eq. 33, Table 1). */
static inline double g_lncosh(const kparams *p, double v)
{
    double a = fabs(p->observer_alpha * v);
    return p->observer_k * (a + log1p(exp(-2.0 * a)) - LN2);
}

/* fcomp.sim.blocks.observer.g_prime for lncosh: g'(v) = k alpha tanh(alpha v). */
static inline double g_prime_lncosh(const kparams *p, double v)
{
    return p->observer_k * p->observer_alpha * tanh(p->observer_alpha * v);
}

/* fcomp.sim.blocks.observer.projected_z: the projection's anti-windup, z moved so that
 * a_hat = z - g(v_hat) lies in [0, a_max]; z itself when it already does. */
static inline double projected_z(const kparams *p, double z, double v_hat)
{
    double g_hat = g_lncosh(p, v_hat);
    double raw = z - g_hat;
    double inside = py_min(py_max(raw, 0.0), p->observer_a_max);
    return inside == raw ? z : inside + g_hat;
}

/* The algebraic signals of one right-hand side evaluation, for the log. */
typedef struct {
    double r, r_f, u, F, v_hat, a_hat;
} signals;

/* fcomp.sim.kernel.rhs (with fcomp.sim.kernel.controller inlined): dy/dt of the loop of Figure 1
 * at time t, given the state y, the delayed signals and the bristle state zb; the
 * step reference is read at the major step t_major. */
static inline void rhs(const kparams *p, double t, double t_major, const double *y,
                       double x_o, double v_o, double vm_delayed, double xm2_delayed,
                       double zb, double *dy, signals *sg)
{
    const double M = p->plant_M;
    /* reference: a step held over the RK4 stages (reference_signal), and its filter
     * H_p(s) = 1/(1 + s/w_pc), eq. (67) */
    double r = t_major >= p->reference_start ? p->reference_amplitude : 0.0;
    double r_f, drf;
    if (REFERENCE_FILTER) {
        r_f = y[ST_RF];
        drf = p->reference_w_pc * (r - r_f);
    } else {
        r_f = r;
        drf = 0.0;
    }
    /* position loop, eqs. (62)-(63): e_p = r_f - x_o - (x_m1 - x_m2(t - T_d)), C_0p = Kp */
    double e_p = r_f - x_o - (y[ST_XM1] - xm2_delayed);
    double v_ref = p->controller_Kp * e_p;
    /* its model of the delay-free velocity loop, eq. (57) */
    double e_mp = v_ref - y[ST_VMP];
    double dvmp = p->controller_Kv * e_mp;
    /* velocity loop, eqs. (55)-(56): e_v = v_ref - v_o - (v_m - v_m(t - T_d)), C_0v = Kv */
    double e_v = v_ref - v_o - (y[ST_VMV] - vm_delayed);
    double u0 = p->controller_Kv * e_v;
    double u_c = M * u0;

    /* velocity predictor, Figure 3 (predict_velocity, cascade_prediction): d_j = D^j v_o
     * through the cascade of L(s) = sN/(s + N), eq. (26) */
    const double v = y[ST_V];
    double v_hat, d1 = 0.0, d2 = 0.0, d3 = 0.0, d4 = 0.0;
    if (PREDICTOR_CODE == PREDICTOR_EXACT) {
        v_hat = v;
    } else if (PREDICTOR_CODE == PREDICTOR_NONE) {
        v_hat = v_o;
    } else if (PREDICTOR_ORDER == 1) { /* the terms above the order add +0, as one 0.0 */
        d1 = p->predictor_N * (v_o - y[ST_W0]);
        v_hat = v_o + p->predictor_c1 * d1 + 0.0;
    } else {
        const double N = p->predictor_N;
        if (PREDICTOR_ORDER >= 1)
            d1 = N * (v_o - y[ST_W0]);
        if (PREDICTOR_ORDER >= 2)
            d2 = N * (d1 - y[ST_W1]);
        if (PREDICTOR_ORDER >= 3)
            d3 = N * (d2 - y[ST_W2]);
        if (PREDICTOR_ORDER >= 4)
            d4 = N * (d3 - y[ST_W3]);
        v_hat = v_o + p->predictor_c1 * d1 + p->predictor_c2 * d2 + p->predictor_c3 * d3
                + p->predictor_c4 * d4;
    }

    /* friction observer: a_hat = z - g(v_hat), eq. (33), projected onto [0, a_max] when
     * the projection is on (estimate); compensation u = u_c + M a_hat sgn(v_hat) */
    double a_hat = y[ST_ZO] - g_lncosh(p, v_hat);
    if (PROJECTION)
        a_hat = py_min(py_max(a_hat, 0.0), p->observer_a_max);
    double s_hat = sgn(v_hat);
    double u = COMPENSATION ? u_c + M * a_hat * s_hat : u_c;
    /* dz/dt = g'(v_hat) (u/M - a_hat sgn(v_hat)), eq. (32) (slope_rate) */
    double dzo = g_prime_lncosh(p, v_hat) * (u / M - a_hat * s_hat);

    /* friction on the mass (friction_force): LuGre, eqs. (68)-(70), or Coulomb, eq. (2) */
    double F, dzb;
    if (FRICTION_CODE == FRICTION_LUGRE) {
        double Fc = coulomb_level(p, t);
        double a = p->friction_sigma0 * fabs(v)
                   / stribeck(v, Fc, p->friction_Fs, p->friction_v_s);
        dzb = v - a * zb;
        F = p->friction_sigma0 * zb + p->friction_sigma1 * dzb + p->friction_Fv * v;
    } else if (FRICTION_CODE == FRICTION_COULOMB) {
        F = coulomb_level(p, t) * sgn(v);
        dzb = 0.0;
    } else {
        F = 0.0;
        dzb = 0.0;
    }

    /* the plant, eqs. (1)-(2), and every other state's rate, in the order of fcomp.sim.packing.STATE */
    dy[ST_X] = v;
    dy[ST_V] = (u - F) / M;
    dy[ST_ZB] = dzb;
    dy[ST_VMV] = u0;
    dy[ST_IV] = e_v;
    dy[ST_XM1] = v_ref;
    dy[ST_VMP] = dvmp;
    dy[ST_IMP] = e_mp;
    dy[ST_XM2] = y[ST_VMP];
    dy[ST_IP] = e_p;
    dy[ST_RF] = drf;
    dy[ST_ZO] = dzo;
    dy[ST_W0] = d1;
    dy[ST_W1] = d2;
    dy[ST_W2] = d3;
    dy[ST_W3] = d4;
    dy[ST_WH] = 0.0;
    sg->r = r;
    sg->r_f = r_f;
    sg->u = u;
    sg->F = F;
    sg->v_hat = v_hat;
    sg->a_hat = a_hat;
}

/* fcomp.sim.blocks.delay.ring_value with ring_slots, linear interpolation: the delayed value
 * of column col at the fractional sample index q, the newest sample i in slot s.
 * floor() is cast to an integer first, as numba's math.floor returns int64. */
static inline void ring_slots(double q, int64_t i, int64_t s, int64_t size, int64_t *j0,
                              int64_t *j1, double *w)
{
    int64_t k0 = (int64_t)floor(q);
    *w = q - (double)k0;
    int64_t a = s - (i - k0);
    if (a < 0)
        a += size;
    int64_t b = a + 1;
    if (b == size)
        b = 0;
    *j0 = a;
    *j1 = b;
}

static inline double ring_linear(const double *buf, int col, int64_t j0, int64_t j1,
                                 double w)
{
    double a = buf[j0 * ROW + col];
    if (w == 0.0)
        return a;
    double b = buf[j1 * ROW + col];
    return a + w * (b - a);
}

typedef struct {
    double x_o, v_o, vmd, xmd;
} measured;

/* fcomp.sim.kernel.measure: (x_o, v_o) through the true delay, eq. (18), and the Smith models'
 * (v_m, x_m2) through the assumed delay, at the fractional sample indices q_true and
 * q_model; the initial value before the delay line's first sample. */
static inline measured measure(const kparams *p, const double *buf, const double *init,
                               double q_true, double q_model, int64_t i, int64_t s,
                               const double *y)
{
    measured m;
    int64_t j0, j1;
    double w;
    const double nx = 0.0, nv = 0.0; /* no noise; still added (x + 0.0 turns -0.0 to +0.0) */
    if (p->delay_steps > 0.0) {
        if (q_true <= 0.0) {
            m.x_o = init[B_X];
            m.v_o = init[B_V];
        } else {
            ring_slots(q_true, i, s, p->ring_size, &j0, &j1, &w);
            m.x_o = ring_linear(buf, B_X, j0, j1, w);
            m.v_o = ring_linear(buf, B_V, j0, j1, w);
        }
    } else {
        m.x_o = y[ST_X];
        m.v_o = y[ST_V];
    }
    if (p->assumed_delay_steps > 0.0) {
        if (q_model <= 0.0) {
            m.vmd = init[B_VMV];
            m.xmd = init[B_XM2];
        } else {
            ring_slots(q_model, i, s, p->ring_size, &j0, &j1, &w);
            m.vmd = ring_linear(buf, B_VMV, j0, j1, w);
            m.xmd = ring_linear(buf, B_XM2, j0, j1, w);
        }
    } else {
        m.vmd = y[ST_VMV];
        m.xmd = y[ST_XM2];
    }
    m.x_o += nx;
    m.v_o += nv;
    const double qx = p->measurement_quant_x, qv = p->measurement_quant_v;
    if (qx > 0.0)
        m.x_o = qx * (double)(int64_t)floor(m.x_o / qx + 0.5);
    if (qv > 0.0)
        m.v_o = qv * (double)(int64_t)floor(m.v_o / qv + 0.5);
    return m;
}

/* Element-wise operations over the state (fcomp.sim.kernel.stage, rk4_update). By default each
 * of the 17 components is spelled out, as the kernel spells out its tuples: every index is
 * then a constant, and gcc replaces the arrays y, yt, k1..k4 by scalars (in registers,
 * spilled to the stack around the libm calls, which clobber every xmm register, as in
 * numba's code). With -DSTATE_LOOPS=1 they are plain loops over j; 17 iterations are too
 * many for gcc to unroll, so the arrays stay in memory and gcc -O3 vectorises the loops
 * into 4-wide loads of slopes that rhs() stored one by one. A load that spans several
 * pending stores cannot be forwarded from them and stalls: about 100 ns per step more in
 * the specialised build (bench/c_loop.py --state-loops). */
_Static_assert(NSTATE == 17, "EACH_STATE spells out the 17 state components");
#define EACH_STATE(F) F(0) F(1) F(2) F(3) F(4) F(5) F(6) F(7) F(8) F(9) F(10) F(11) F(12) \
    F(13) F(14) F(15) F(16)

/* yt = y + c k */
static inline void stage(double *yt, const double *y, double c, const double *k)
{
#if STATE_LOOPS
    for (int j = 0; j < NSTATE; j++)
        yt[j] = y[j] + c * k[j];
#else
#define STAGE_J(j) yt[j] = y[j] + c * k[j];
    EACH_STATE(STAGE_J)
#undef STAGE_J
#endif
}

/* y = y + c (k1 + 2 k2 + 2 k3 + k4), in this order of operations */
static inline void rk4_update(double *y, double c, const double *k1, const double *k2,
                              const double *k3, const double *k4)
{
#if STATE_LOOPS
    for (int j = 0; j < NSTATE; j++)
        y[j] = y[j] + c * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
#else
#define UPDATE_J(j) y[j] = y[j] + c * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    EACH_STATE(UPDATE_J)
#undef UPDATE_J
#endif
}

/* every component finite (the kernel's divergence test) */
static inline int all_finite(const double *y)
{
#if STATE_LOOPS
    int ok = 1;
    for (int j = 0; j < NSTATE; j++)
        ok = ok && isfinite(y[j]);
    return ok;
#else
#define FINITE_J(j) &&isfinite(y[j])
    return 1 EACH_STATE(FINITE_J);
#undef FINITE_J
#endif
}

/* 0 when this build can run the configuration p, otherwise a reason code
 * (bench/c_loop.py spells them out). */
int64_t fcomp_c_unsupported(const kparams *p)
{
    if (p->solver_method != METHOD_RK4)
        return 1;
    if (p->friction_model != FRICTION_NONE && p->friction_model != FRICTION_COULOMB
        && p->friction_model != FRICTION_LUGRE)
        return 2;
    if (p->predictor_name == PREDICTOR_HEUN || p->predictor_order > 4)
        return 3;
    if (p->observer_g != G_LNCOSH)
        return 4;
    if (p->controller_form != CONTROLLER_STEP)
        return 5;
    if (p->reference_kind != REFERENCE_STEP)
        return 6;
    if (p->measurement_interp != INTERP_LINEAR)
        return 7;
    if (p->measurement_noise_x > 0.0 || p->measurement_noise_v > 0.0)
        return 8;
#ifdef FIX_FRICTION
    if (p->friction_model != FIX_FRICTION)
        return 10;
#endif
#ifdef FIX_PREDICTOR
    if (p->predictor_name != FIX_PREDICTOR)
        return 10;
#endif
#ifdef FIX_PREDICTOR_ORDER
    if (p->predictor_order != FIX_PREDICTOR_ORDER)
        return 10;
#endif
#ifdef FIX_REFERENCE_FILTER
    if (p->reference_filter != FIX_REFERENCE_FILTER)
        return 10;
#endif
#ifdef FIX_PROJECTION
    if (p->projection != FIX_PROJECTION)
        return 10;
#endif
#ifdef FIX_COMPENSATION
    if (p->observer_compensation != FIX_COMPENSATION)
        return 10;
#endif
    return 0;
}

/* 1 for the specialised build, 0 for the run-time one. */
int64_t fcomp_c_specialised(void)
{
#ifdef FIX_FRICTION
    return 1;
#else
    return 0;
#endif
}

/* fcomp.sim.kernel.simulate_kernel: integrate the loop from y0 with the parameters *pin and
 * fill log (log_capacity rows of NLOG columns, one row every log_every steps). Returns
 * STATUS_OK or STATUS_DIVERGED with *rows_out and *t_fail_out set, or minus a reason
 * code when the configuration is not supported, the log too short or memory short. */
int64_t fcomp_c_simulate(const kparams *pin, const double *y0, double *log,
                         int64_t log_capacity, int64_t *rows_out, double *t_fail_out)
{
    const kparams P = *pin; /* a local copy: no store through log or buf can alias it */
    const kparams *p = &P;
    int64_t why = fcomp_c_unsupported(p);
    if (why)
        return -why;
    const double h = p->solver_step;
    const int64_t n_steps = p->n_steps;
    const int64_t log_every = p->log_every;
    const int64_t size = p->ring_size;
    const double dh = p->delay_steps;
    const double dhm = p->assumed_delay_steps;
    const double bound = p->solver_bound;
    if (log_capacity < n_steps / log_every + 1)
        return -20;
    double *buf = calloc((size_t)size * ROW, sizeof(double));
    if (!buf)
        return -21;
    double init[NDELAYED];
    init[B_X] = y0[ST_X];
    init[B_V] = y0[ST_V];
    init[B_VMV] = y0[ST_VMV];
    init[B_XM2] = y0[ST_XM2];
    double y[NSTATE], yt[NSTATE], k1[NSTATE], k2[NSTATE], k3[NSTATE], k4[NSTATE];
    memcpy(y, y0, sizeof y);
    signals sg, unused;
    int64_t rows = 0;
    int64_t status = STATUS_OK;
    double t_fail = NAN;
    const double half = 0.5 * h;
    const double h6 = h / 6.0;
    int64_t s = -1;         /* ring slot of sample i */
    int64_t until_log = 0;  /* steps until the next logged sample */
    for (int64_t i = 0; i < n_steps + 1; i++) {
        const double t = (double)i * h;
        s += 1;
        if (s == size)
            s = 0;
        double *slot = buf + s * ROW;
        slot[B_X] = y[ST_X];
        slot[B_V] = y[ST_V];
        slot[B_VMV] = y[ST_VMV];
        slot[B_XM2] = y[ST_XM2];
        /* stage 1 */
        measured m = measure(p, buf, init, (double)i - dh, (double)i - dhm, i, s, y);
        rhs(p, t, t, y, m.x_o, m.v_o, m.vmd, m.xmd, y[ST_ZB], k1, &sg);
        if (PROJECTION) { /* keep a_hat in [0, a_max] by moving z (anti-windup) */
            double z = projected_z(p, y[ST_ZO], sg.v_hat);
            if (z != y[ST_ZO]) {
                y[ST_ZO] = z;
                rhs(p, t, t, y, m.x_o, m.v_o, m.vmd, m.xmd, y[ST_ZB], k1, &sg);
            }
        }
        slot[NDELAYED + B_X] = k1[ST_X];
        slot[NDELAYED + B_V] = k1[ST_V];
        slot[NDELAYED + B_VMV] = k1[ST_VMV];
        slot[NDELAYED + B_XM2] = k1[ST_XM2];
        if (until_log == 0) {
            until_log = log_every;
            const double Fc = coulomb_level(p, t);
            double *row = log + rows * NLOG;
            row[LOG_T] = t;
            row[LOG_R] = sg.r;
            row[LOG_R_F] = sg.r_f;
            row[LOG_X] = y[ST_X];
            row[LOG_X_O] = m.x_o;
            row[LOG_V] = y[ST_V];
            row[LOG_V_O] = m.v_o;
            row[LOG_V_HAT] = sg.v_hat;
            row[LOG_U] = sg.u;
            row[LOG_F] = sg.F;
            row[LOG_A_HAT] = sg.a_hat;
            row[LOG_E] = Fc / p->plant_M - sg.a_hat;
            row[LOG_E_V] = y[ST_V] - sg.v_hat;
            rows += 1;
        }
        until_log -= 1;
        if (i == n_steps)
            break;
        /* stage 2 */
        stage(yt, y, half, k1);
        m = measure(p, buf, init, (double)i + 0.5 - dh, (double)i + 0.5 - dhm, i, s, yt);
        rhs(p, t + half, t, yt, m.x_o, m.v_o, m.vmd, m.xmd, yt[ST_ZB], k2, &unused);
        /* stage 3: the same delayed samples as stage 2 unless a delay is zero */
        stage(yt, y, half, k2);
        if (dh == 0.0 || dhm == 0.0)
            m = measure(p, buf, init, (double)i + 0.5 - dh, (double)i + 0.5 - dhm, i, s, yt);
        rhs(p, t + half, t, yt, m.x_o, m.v_o, m.vmd, m.xmd, yt[ST_ZB], k3, &unused);
        /* stage 4 */
        stage(yt, y, h, k3);
        m = measure(p, buf, init, (double)i + 1.0 - dh, (double)i + 1.0 - dhm, i, s, yt);
        rhs(p, t + h, t, yt, m.x_o, m.v_o, m.vmd, m.xmd, yt[ST_ZB], k4, &unused);
        /* y + h/6 (k1 + 2 k2 + 2 k3 + k4), in this order of operations (rk4_update) */
        rk4_update(y, h6, k1, k2, k3, k4);
        if (!all_finite(y) || fabs(y[ST_X]) > bound || fabs(y[ST_V]) > bound) {
            status = STATUS_DIVERGED;
            t_fail = t + h;
            break;
        }
    }
    free(buf);
    *rows_out = rows;
    *t_fail_out = t_fail;
    return status;
}
