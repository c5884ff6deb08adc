/* The plain-RK4 closed loop of Figure 1 written in C for speed, as a bound for fcomp's
 * numba kernel (bench/c_loop.py builds, runs and times it beside loop.c and the kernel).
 *
 * loop.c follows the kernel's structure function for function; this file does not. It is
 * written from the paper's equations for one configuration at a time, compiled with the
 * configuration's choices as constants (-DFRICTION=<code> -DORDER=<n> -DFILTER=<0|1>
 * -DPROJECTION=<0|1> -DCOMPENSATION=<0|1>), and takes what a hand-written loop can:
 *  - the delay line: the ring slots and weights of the three query instants of a step
 *    (t - T_d, t + h/2 - T_d, t + h - T_d) are found once per step, and once for both
 *    delays when the plant's and the Smith model's delays are equal; at the half step of
 *    a delay that is a whole number of steps the Hermite weights are constants;
 *  - the state: only the states the configuration moves (no PI integrals in the step
 *    form, no bristle state without LuGre, only the predictor's own filters), as locals;
 *  - the checks: one finiteness test of the whole state per step (the sum of the states is
 *    finite exactly when all are, barring an overflow of the sum), a constant Coulomb level.
 * Same arithmetic as far as rounding goes: no fast-math, -ffp-contract=off, each formula
 * in the order of operations of fcomp's blocks, so that the logs agree bit for bit
 * (bench/c_loop.py compares them). With -DONE_EXP=1 the observer's g and g' share one
 * exp (tanh from the same exponential as ln cosh): one libm call less per right-hand
 * side, at a difference of rounding order (bench/c_loop.py reports the largest).
 *
 * Supported: friction none / coulomb / lugre; the cascade predictors (euler, pade1,
 * pade2, ...) of order 1-4; observer g = lncosh with the printed sgn; controller form
 * step; step reference with or without the filter; linear or Hermite delays of at least
 * one step; rk4; no noise, bias or quantization; no drift of Fc. fcomp_c_unsupported()
 * says what else is asked.
 */

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "fcomp_layout.h"

#ifndef ONE_EXP
#define ONE_EXP 0
#endif
#ifndef FRICTION
#error "compile with -DFRICTION=<code> -DORDER=<n> -DFILTER=<0|1> -DPROJECTION=<0|1> -DCOMPENSATION=<0|1>"
#endif

#define LN2 0x1.62e42fefa39efp-1

typedef struct { /* the states this loop moves */
    double x, v, z, vm, xm1, vmp, xm2, rf, zo, w[4];
} state;

typedef struct { double x, v, vm, xm2, dx, dv, dvm, dxm2; } sample; /* a ring slot */

typedef struct { double r, r_f, u, F, v_hat, a_hat; } signals; /* for the log */

typedef struct { int64_t j0, j1; double w; } where; /* a query's slots and weight */

static inline double sgn(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

/* x clipped to [0, hi] as fcomp's min(max(x, 0.0), hi) (Python's max(a, b) is b if b > a
 * else a), without libm's fmin and fmax */
static inline double clip(double x, double hi)
{
    double lo = 0.0 > x ? 0.0 : x;
    return hi < lo ? hi : lo;
}

static inline double g_lncosh(double k, double alpha, double v)
{
    double a = fabs(alpha * v);
    return k * (a + log1p(exp(-2.0 * a)) - LN2);
}

/* dy/dt at one stage, given the delayed x_o, v_o (true delay) and v_m, x_m2 (model's). */
static inline void rhs(const kparams *p, double r, const state *y, double x_o, double v_o,
                       double vmd, double xmd, double zb, double Fc, state *dy, signals *sig)
{
    const double M = p->plant_M, Kv = p->controller_Kv, N = p->predictor_N;
    double r_f = FILTER ? y->rf : r;
    dy->rf = FILTER ? p->reference_w_pc * (r - r_f) : 0.0;
    double e_p = r_f - x_o - (y->xm1 - xmd);           /* eq. (62), step form */
    double v_ref = p->controller_Kp * e_p;
    dy->vmp = Kv * (v_ref - y->vmp);                     /* eq. (57) */
    double u0 = Kv * (v_ref - v_o - (y->vm - vmd));      /* eq. (56) */
    dy->vm = u0;
    dy->xm1 = v_ref;
    dy->xm2 = y->vmp;
    /* the cascade predictor, eq. (26): d_j = L^j v_o */
    double d1 = N * (v_o - y->w[0]);
    double v_hat = v_o + p->predictor_c1 * d1;
    dy->w[0] = d1;
#if ORDER >= 2
    double d2 = N * (d1 - y->w[1]);
    v_hat += p->predictor_c2 * d2;
    dy->w[1] = d2;
#endif
#if ORDER >= 3
    double d3 = N * (d2 - y->w[2]);
    v_hat += p->predictor_c3 * d3;
    dy->w[2] = d3;
#endif
#if ORDER >= 4
    double d4 = N * (d3 - y->w[3]);
    v_hat += p->predictor_c4 * d4;
    dy->w[3] = d4;
#endif
    /* the observer, eqs. (32)-(33), and the compensation */
    const double k = p->observer_k, alpha = p->observer_alpha;
#if ONE_EXP /* g and g' from one exp: tanh(b) = sgn(b) (1 - e)/(1 + e), e = exp(-2|b|) */
    double b = alpha * v_hat, ab = fabs(b), e = exp(-2.0 * ab);
    double a_hat = y->zo - k * (ab + log1p(e) - LN2);
#else
    double a_hat = y->zo - g_lncosh(k, alpha, v_hat);
#endif
#if PROJECTION
    a_hat = clip(a_hat, p->observer_a_max);
#endif
    double s_hat = sgn(v_hat);
    double u = M * u0;
#if COMPENSATION
    u = u + M * a_hat * s_hat;
#endif
#if ONE_EXP
    double tanh_b = (b < 0.0 ? -1.0 : 1.0) * ((1.0 - e) / (1.0 + e));
    dy->zo = k * alpha * tanh_b * (u / M - a_hat * s_hat) * p->observer_gamma;
#else
    dy->zo = k * alpha * tanh(alpha * v_hat) * (u / M - a_hat * s_hat) * p->observer_gamma;
#endif
    /* friction on the mass, eqs. (1)-(2), (68)-(70) */
    double v = y->v, F;
    (void)zb;
#if FRICTION == FRICTION_NONE
    F = 0.0;
    dy->z = 0.0;
#elif FRICTION == FRICTION_COULOMB
    F = Fc * sgn(v);
    dy->z = 0.0;
#else
    double q = (v / p->friction_v_s) * (v / p->friction_v_s);
    double hv = Fc + (p->friction_Fs - Fc) * (q > 746.0 ? 0.0 : exp(-q));
    double dz = v - p->friction_sigma0 * fabs(v) / hv * zb;
    F = p->friction_sigma0 * zb + p->friction_sigma1 * dz + p->friction_Fv * v;
    dy->z = dz;
#endif
    dy->x = v;
    dy->v = (u - F) / M;
    sig->r = r;
    sig->r_f = r_f;
    sig->u = u;
    sig->F = F;
    sig->v_hat = v_hat;
    sig->a_hat = a_hat;
}

static inline void axpy(state *out, const state *y, double c, const state *k)
{
    out->x = y->x + c * k->x;
    out->v = y->v + c * k->v;
    out->z = y->z + c * k->z;
    out->vm = y->vm + c * k->vm;
    out->xm1 = y->xm1 + c * k->xm1;
    out->vmp = y->vmp + c * k->vmp;
    out->xm2 = y->xm2 + c * k->xm2;
    out->rf = y->rf + c * k->rf;
    out->zo = y->zo + c * k->zo;
    for (int j = 0; j < ORDER; j++)
        out->w[j] = y->w[j] + c * k->w[j];
}

#define RK4(f) (k1.f + 2.0 * k2.f + 2.0 * k3.f + k4.f)

/* Slot and weight of the fractional sample index q, the newest sample i in slot s. */
static inline where locate(double q, int64_t i, int64_t s, int64_t size)
{
    where at;
    double k0 = floor(q);
    at.w = q - k0;
    at.j0 = s - (i - (int64_t)k0);
    if (at.j0 < 0)
        at.j0 += size;
    at.j1 = at.j0 + 1 == size ? 0 : at.j0 + 1;
    return at;
}

/* The delayed value of one signal at a query; a/b, da/db its samples and slopes. */
static inline double interp(int hermite, double w, double a, double b, double da, double db,
                            double h)
{
    if (w == 0.0)
        return a;
    if (!hermite)
        return a + w * (b - a);
    if (w == 0.5) /* the half step: the weights are constants (exact in binary) */
        return 0.5 * a + 0.125 * (da * h) + 0.5 * b + -0.125 * (db * h);
    double w2 = w * w, w3 = w2 * w;
    return (2.0 * w3 - 3.0 * w2 + 1.0) * a + (w3 - 2.0 * w2 + w) * (da * h)
           + (-2.0 * w3 + 3.0 * w2) * b + (w3 - w2) * (db * h);
}

/* The four delayed signals at query index q (true delay) and qm (model's). */
static inline void measure(const sample *ring, const sample *init, int hermite, double h,
                           int64_t i, int64_t s, int64_t size, double q, double qm,
                           int shared, double *x_o, double *v_o, double *vmd, double *xmd)
{
    const sample *a, *b;
    where at = {0, 0, 0.0};
    if (q <= 0.0) {
        *x_o = init->x;
        *v_o = init->v;
    } else {
        at = locate(q, i, s, size);
        a = ring + at.j0;
        b = ring + at.j1;
        *x_o = interp(hermite, at.w, a->x, b->x, a->dx, b->dx, h);
        *v_o = interp(hermite, at.w, a->v, b->v, a->dv, b->dv, h);
    }
    if (qm <= 0.0) {
        *vmd = init->vm;
        *xmd = init->xm2;
        return;
    }
    if (!shared)
        at = locate(qm, i, s, size);
    a = ring + at.j0;
    b = ring + at.j1;
    *vmd = interp(hermite, at.w, a->vm, b->vm, a->dvm, b->dvm, h);
    *xmd = interp(hermite, at.w, a->xm2, b->xm2, a->dxm2, b->dxm2, h);
}

int64_t fcomp_c_unsupported(const kparams *p)
{
    if (p->solver_method != METHOD_RK4)
        return 1;
    if (p->friction_model != FRICTION)
        return 10;
    if (p->predictor_order != ORDER || p->predictor_name == PREDICTOR_HEUN
        || p->predictor_name == PREDICTOR_EXACT || p->predictor_name == PREDICTOR_NONE)
        return 3;
    if (p->observer_g != G_LNCOSH || p->observer_sign != SIGN_SGN || p->comp_clip)
        return 4;
    if (p->controller_form != CONTROLLER_STEP)
        return 5;
    if (p->reference_kind != REFERENCE_STEP || p->reference_filter != FILTER)
        return 6;
    if (p->measurement_noise_x > 0.0 || p->measurement_noise_v > 0.0
        || p->measurement_bias_v != 0.0 || p->measurement_quant_x > 0.0
        || p->measurement_quant_v > 0.0)
        return 8;
    if (p->projection != PROJECTION || p->observer_compensation != COMPENSATION)
        return 10;
    if (p->delay_steps < 1.0 || p->assumed_delay_steps < 1.0 || p->friction_fc_ramp != 0.0
        || p->friction_fc_step != 0.0)
        return 11;
    return 0;
}

int64_t fcomp_c_simulate(const kparams *pin, const double *y0, double *log,
                         int64_t log_capacity, int64_t *rows_out, double *t_fail_out)
{
    const kparams P = *pin;
    const kparams *p = &P;
    int64_t why = fcomp_c_unsupported(p);
    if (why)
        return -why;
    const double h = p->solver_step, half = 0.5 * h, M = p->plant_M;
    const double dh = p->delay_steps, dhm = p->assumed_delay_steps;
    const int64_t size = p->ring_size, n_steps = p->n_steps;
    const int shared = dh == dhm, hermite = p->measurement_interp == INTERP_HERMITE;
    const double Fc = p->friction_Fc;
    sample *ring = calloc((size_t)size, sizeof(sample));
    if (!ring)
        return -21;
    const sample init = {y0[ST_X], y0[ST_V], y0[ST_VMV], y0[ST_XM2], 0, 0, 0, 0};
    state y = {y0[ST_X], y0[ST_V], y0[ST_ZB], y0[ST_VMV], y0[ST_XM1], y0[ST_VMP],
               y0[ST_XM2], y0[ST_RF], y0[ST_ZO], {y0[ST_W0], y0[ST_W1], y0[ST_W2], y0[ST_W3]}};
    int64_t rows = 0, status = STATUS_OK, s = -1, until_log = 0;
    double t_fail = NAN;
    for (int64_t i = 0; i <= n_steps; i++) {
        const double t = i * h;
        const double r = t >= p->reference_start ? p->reference_amplitude : 0.0;
        if (++s == size)
            s = 0;
        sample *now = ring + s;
        now->x = y.x;
        now->v = y.v;
        now->vm = y.vm;
        now->xm2 = y.xm2;
        double x_o, v_o, vmd, xmd;
        state k1, k2, k3, k4, yt;
        signals sig, unused;
        measure(ring, &init, hermite, h, i, s, size, i - dh, i - dhm, shared, &x_o, &v_o,
                &vmd, &xmd);
        rhs(p, r, &y, x_o, v_o, vmd, xmd, y.z, Fc, &k1, &sig);
#if PROJECTION /* anti-windup: z moved so that a_hat = z - g(v_hat) lies in [0, a_max] */
        double g_hat = g_lncosh(p->observer_k, p->observer_alpha, sig.v_hat);
        double raw = y.zo - g_hat, inside = clip(raw, p->observer_a_max);
        if (inside != raw) {
            y.zo = inside + g_hat;
            rhs(p, r, &y, x_o, v_o, vmd, xmd, y.z, Fc, &k1, &sig);
        }
#endif
        now->dx = k1.x;
        now->dv = k1.v;
        now->dvm = k1.vm;
        now->dxm2 = k1.xm2;
        if (until_log == 0) {
            if (rows >= log_capacity) {
                free(ring);
                return -20;
            }
            double *row = log + rows * NLOG;
            row[LOG_T] = t;
            row[LOG_R] = sig.r;
            row[LOG_R_F] = sig.r_f;
            row[LOG_X] = y.x;
            row[LOG_X_O] = x_o;
            row[LOG_V] = y.v;
            row[LOG_V_O] = v_o;
            row[LOG_V_HAT] = sig.v_hat;
            row[LOG_U] = sig.u;
            row[LOG_F] = sig.F;
            row[LOG_A_HAT] = sig.a_hat;
            row[LOG_E] = Fc / M - sig.a_hat;
            row[LOG_E_V] = y.v - sig.v_hat;
            rows++;
            until_log = p->log_every;
        }
        until_log--;
        if (i == n_steps)
            break;
        axpy(&yt, &y, half, &k1);
        measure(ring, &init, hermite, h, i, s, size, i + 0.5 - dh, i + 0.5 - dhm, shared,
                &x_o, &v_o, &vmd, &xmd);
        rhs(p, r, &yt, x_o, v_o, vmd, xmd, yt.z, Fc, &k2, &unused);
        axpy(&yt, &y, half, &k2); /* the same delayed samples as stage 2 */
        rhs(p, r, &yt, x_o, v_o, vmd, xmd, yt.z, Fc, &k3, &unused);
        axpy(&yt, &y, h, &k3);
        measure(ring, &init, hermite, h, i, s, size, i + 1.0 - dh, i + 1.0 - dhm, shared,
                &x_o, &v_o, &vmd, &xmd);
        rhs(p, r, &yt, x_o, v_o, vmd, xmd, yt.z, Fc, &k4, &unused);
        const double c = h / 6.0;
        y.x += c * RK4(x);
        y.v += c * RK4(v);
        y.z += c * RK4(z);
        y.vm += c * RK4(vm);
        y.xm1 += c * RK4(xm1);
        y.vmp += c * RK4(vmp);
        y.xm2 += c * RK4(xm2);
        y.rf += c * RK4(rf);
        y.zo += c * RK4(zo);
        for (int j = 0; j < ORDER; j++)
            y.w[j] += c * RK4(w[j]);
        double sum = y.x + y.v + y.z + y.vm + y.xm1 + y.vmp + y.xm2 + y.rf + y.zo;
        for (int j = 0; j < ORDER; j++)
            sum += y.w[j];
        if (!(sum - sum == 0.0) || fabs(y.x) > p->solver_bound || fabs(y.v) > p->solver_bound) {
            status = STATUS_DIVERGED;
            t_fail = t + h;
            break;
        }
    }
    free(ring);
    *rows_out = rows;
    *t_fail_out = t_fail;
    return status;
}
