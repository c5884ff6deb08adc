"""The generalized Friedland-Park friction observer, eqs. (32)-(33).

    dz/dt  = g'(v_hat) * (u/M - a_hat*sgn(v_hat))        (32), in the form that gives (35)
    a_hat  = z - g(v_hat)                                (33)

The printed (32) reads dz/dt = g'(v_hat)*u/M; with the compensation on, u/M - a_hat*sgn(v_hat)
is exactly the controller's own output u_c/M, so the two readings agree whenever the estimate
is fed back unclipped. The functions g, each declared with its laws in a module of
fcomp.model.observer_g, all have g' in sector [0, inf] (Remark 1); the signs of v_hat in the
compensation and in (32), each declared in a module of fcomp.model.sign, are compiled here
too.
"""

from __future__ import annotations

import math

from fcomp.model.observer_g import G_FUNCTIONS
from fcomp.model.sign import SIGNS, three_valued
from fcomp.sim.jit import branch, njit


_G_ARGS = "v, k, alpha, mu"


#: g(v) and g'(v) of the function ``code`` (fcomp.model.observer_g): its ``value`` and
#: ``slope``, dispatched on its code (fcomp.sim.jit.branch); NaN for a code of no function,
#: so that its run diverges at once
_value = branch("g_value", _G_ARGS, {g.code: (g.value, _G_ARGS) for g in G_FUNCTIONS},
                math.nan)
_slope = branch("g_slope", _G_ARGS, {g.code: (g.slope, _G_ARGS) for g in G_FUNCTIONS},
                math.nan)


def _value_and_slope(g):
    """g(v) and g'(v) of the observer function ``g`` as one law of (v, k, alpha, mu)."""
    value = njit(g.value, inline=True, cache=False)
    slope = njit(g.slope, inline=True, cache=False)

    def value_and_slope(v, k, alpha, mu):
        return value(v, k, alpha, mu), slope(v, k, alpha, mu)

    return value_and_slope


#: (g(v), g'(v)) of the function ``code`` in one dispatch: the kernels' right-hand sides
#: need both at the same v_hat, and one chain keeps a function's libm calls together (for
#: lncosh exp, log1p and tanh); (NaN, NaN) for a code of no function
_value_and_slope_of = branch("g_value_and_slope", _G_ARGS,
                             {g.code: (_value_and_slope(g), _G_ARGS) for g in G_FUNCTIONS},
                             (math.nan, math.nan))


@njit
def g_value(code: int, v: float, k: float, alpha: float, mu: float) -> float:
    """g(v) [m/s^2] of the observer function ``code``, eq. (33): k ln(cosh(alpha v)),
    k|v|^mu, k v^2/2 or k|v| (fcomp.model.observer_g)."""
    return _value(code, v, k, alpha, mu)


@njit
def g_prime(code: int, v: float, k: float, alpha: float, mu: float) -> float:
    """g'(v) [1/s] of the observer function ``code``, eq. (32): k alpha tanh(alpha v),
    k mu |v|^(mu-1) sgn(v), k v or k sgn(v) (fcomp.model.observer_g)."""
    return _slope(code, v, k, alpha, mu)


@njit
def g_value_and_slope(code: int, v: float, k: float, alpha: float, mu: float):
    """(g(v), g'(v)) of the observer function ``code`` from one dispatch: the values of
    :func:`g_value` and :func:`g_prime`, bit for bit."""
    return _value_and_slope_of(code, v, k, alpha, mu)


def _smooth(eps):
    """The answer of :data:`_is_smooth` for the code of a smooth sign."""
    return True


#: Of the sign ``code`` (fcomp.model.sign), dispatched on its code (fcomp.sim.jit.branch):
#: whether it is smooth (declares no dead band; False for a code of no sign), the value of
#: a smooth one and the dead band of one of three values (NaN for a code of neither)
_is_smooth = branch("sign_is_smooth", "eps", {s.code: (_smooth, "eps") for s in SIGNS
                                              if s.band is None}, False)
_smooth_value = branch("sign_value", "v, eps", {s.code: (s.value, "v, eps") for s in SIGNS
                                                if s.band is None}, math.nan)
_band = branch("sign_band", "eps", {s.code: (s.band, "eps") for s in SIGNS
                                    if s.band is not None}, math.nan)
_three_valued = njit(three_valued, inline=True, cache=False)


@njit(inline=True)
def compensation_sign(p, v_hat: float) -> float:
    """The sign of v_hat in u = u_c + M a_hat sgn(v_hat) and in eq. (32), as observer.sign
    chooses (fcomp.model.sign): sgn with sgn(0) = 0 as printed; 0 inside the dead band
    |v_hat| <= eps; or the smooth tanh(v_hat / eps). Both variants tend to sgn as
    eps -> 0. A sign of three values is fcomp.model.sign's three_valued at its declared
    band (NaN for a code of no sign), a smooth one its declared value: one test and a
    band, which numba and LLVM compile to a faster step loop than a dispatch over every
    sign's value (bench/kernel_ab.py --same-process)."""
    if sign_is_smooth(p):
        return _smooth_value(p.observer_sign, v_hat, p.observer_sign_eps)
    return _three_valued(v_hat, sign_band(p))


@njit(inline=True)
def sign_is_smooth(p) -> bool:
    """Whether the run's sign is smooth (no dead band declared): rk4_events gives it no
    mode and no event. A code of no sign is not: its band and its value are NaN."""
    return _is_smooth(p.observer_sign, p.observer_sign_eps)


@njit(inline=True)
def sign_band(p) -> float:
    """The dead band's half-width [m/s] of the run's sign of three values: 0 while
    |v_hat| <= band, sgn(v_hat) outside (0 for the printed sgn)."""
    return _band(p.observer_sign, p.observer_sign_eps)


@njit(inline=True)
def observer_g(p, v_hat: float):
    """(g(v_hat), g'(v_hat)) of the run's observer function, eqs. (33) and (32), from one
    dispatch. ``p`` is the kernel's parameter tuple (fcomp.sim.packing)."""
    return g_value_and_slope(p.observer_g, v_hat, p.observer_k, p.observer_alpha,
                             p.observer_mu)


@njit(inline=True)
def estimate(p, z: float, g_hat: float) -> float:
    """a_hat = z - g(v_hat), eq. (33) [m/s^2], from g_hat = g(v_hat) (:func:`observer_g`);
    kept in [0, a_max] when the projection is on."""
    a_hat = z - g_hat
    if p.projection:
        a_hat = min(max(a_hat, 0.0), p.observer_a_max)
    return a_hat


@njit(inline=True)
def observer_rate(p, v_hat: float, u: float, a_hat: float, s_hat: float) -> float:
    """dz/dt = gamma g'(v_hat) (u/M - a_hat sgn(v_hat)), eq. (32) in the form that gives
    (35); gamma = observer.gamma (1 in the paper)."""
    gp = g_prime(p.observer_g, v_hat, p.observer_k, p.observer_alpha, p.observer_mu)
    return slope_rate(p, gp, u, a_hat, s_hat)


@njit(inline=True)
def slope_rate(p, gp: float, u: float, a_hat: float, s_hat: float) -> float:
    """:func:`observer_rate` from gp = g'(v_hat) (:func:`observer_g`), as both kernels
    compute it."""
    return gp * (u / p.plant_M - a_hat * s_hat) * p.observer_gamma


@njit(inline=True)
def compensation_estimate(p, a_hat: float) -> float:
    """The estimate the compensation u = u_c + M a_hat sgn(v_hat) uses: a_hat, or a_hat
    clipped to [0, a_max] when observer.bound_on = "compensation"."""
    if p.comp_clip:
        return min(max(a_hat, 0.0), p.observer_a_max)
    return a_hat


@njit(inline=True)
def projected_z(p, z: float, v_hat: float) -> float:
    """The projection's anti-windup: z moved so that a_hat = z - g(v_hat) lies in
    [0, a_max]; z itself when it already does. Moving z rather than clipping a_hat alone
    lets the estimate leave the bound as soon as the law drives it inward."""
    g_hat = g_value(p.observer_g, v_hat, p.observer_k, p.observer_alpha, p.observer_mu)
    raw = z - g_hat
    inside = min(max(raw, 0.0), p.observer_a_max)
    return z if inside == raw else inside + g_hat
