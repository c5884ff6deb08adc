"""Velocity predictors: v_hat(t) ~ v(t) = v_o(t + T_d) from the delayed v_o, Figure 3.

The general n-th order predictor is v_hat = v_o + sum_j c_j D^j v_o, where D is the filtered
differentiator L(s) = sN/(s + N) of eq. (26) and D^j a cascade of j such filters (one
reading of the lost Figure 3; reconstruction.md item 5). The named predictors (euler,
eq. 23; pade1, eq. 28 with n = 1; pade2, eq. 31 with n = 2; pade2_eq28; general, the
user's) are coefficient vectors over that one structure, each declared with its
coefficients in a module of fcomp.model.predictor: a predictor of that structure is one
module, and nothing here names it.

``heun`` is wired literally as eqs. (24)-(25): the Euler prediction v^j = v_o + T_d D v_o is
differentiated through its own L(s), and v_hat = v_o + T_d/2 (D v_o + D v^j). Its transfer
function equals pade2's, so the two differ only by rounding (Tables 2-3 show them nearly
equal).
"""

from __future__ import annotations

import numpy as np

from fcomp.sim.jit import njit
from fcomp.model.registry import MAX_PREDICTOR_ORDER, PREDICTOR
from fcomp.model.predictor import PREDICTORS

EXACT, NONE, HEUN = PREDICTOR["exact"], PREDICTOR["none"], PREDICTOR["heun"]


#: The predictors' declarations (fcomp.model.predictor), by name.
_DECLARED = {v.name: v for v in PREDICTORS}


def predictor_coefficients(name: str, T_d: float, coeffs: tuple[float, ...] = ()) -> np.ndarray:
    """c_1..c_n of the general structure for a named predictor (length MAX_PREDICTOR_ORDER,
    zero padded), as its declaration gives them."""
    c = np.zeros(MAX_PREDICTOR_ORDER)
    vals = _DECLARED[name].coefficients(T_d, coeffs)
    if len(vals) > MAX_PREDICTOR_ORDER:
        raise ValueError(f"predictor {name!r} declares {len(vals)} coefficients; the kernels "
                         f"hold at most MAX_PREDICTOR_ORDER = {MAX_PREDICTOR_ORDER}")
    c[: len(vals)] = vals
    return c


def predictor_order(name: str, coeffs: tuple[float, ...] = ()) -> int:
    """Number of cascaded L(s) filters of the general structure the predictor moves: the
    number of coefficients it declares (heun's one is its filter of D v_o)."""
    return len(_DECLARED[name].coefficients(0.0, coeffs))


def transfer_function(name: str, T_d: float, N: float, s, coeffs: tuple[float, ...] = ()):
    """V_hat(s)/V_o(s) of a predictor, for tests and docs: 1 + sum c_j L(s)^j."""
    s = np.asarray(s, dtype=complex)
    if name == "exact":
        return np.exp(T_d * s)
    c = predictor_coefficients(name, T_d, coeffs)
    L = s * N / (s + N)
    if name == "heun":
        return 1.0 + T_d / 2.0 * (L + L * (1.0 + T_d * L))
    return 1.0 + sum(c[j] * L ** (j + 1) for j in range(MAX_PREDICTOR_ORDER))


@njit
def filtered_derivative(u: float, w: float, N: float) -> float:
    """Output of L(s) = sN/(s + N) with state w (dw/dt = output), eq. (26)."""
    return N * (u - w)


@njit
def cascade_prediction(v_o: float, w0: float, w1: float, w2: float, w3: float,
                       c0: float, c1: float, c2: float, c3: float, n: int, N: float):
    """v_hat = v_o + sum_j c_j D^j v_o with D = L(s) cascaded; returns
    (v_hat, d1, d2, d3, d4) where d_j = D^j v_o is also the rate of filter state j.

    The sum is of all four terms, left to right; above the order n, d_j = 0 and c_j = +0
    (:func:`predictor_coefficients` pads the coefficients with zeros), so each such term
    adds +0. For order 1 (euler, pade1) that is v_o + c_1 d_1 + 0.0, bit for bit, without
    the three filters above it on v_hat's path, which the observer and the compensation
    wait for (a faster step: bench/kernel_ab.py --same-process)."""
    if n == 1:
        d1 = filtered_derivative(v_o, w0, N)
        return v_o + c0 * d1 + 0.0, d1, 0.0, 0.0, 0.0
    d1 = filtered_derivative(v_o, w0, N) if n >= 1 else 0.0
    d2 = filtered_derivative(d1, w1, N) if n >= 2 else 0.0
    d3 = filtered_derivative(d2, w2, N) if n >= 3 else 0.0
    d4 = filtered_derivative(d3, w3, N) if n >= 4 else 0.0
    return v_o + c0 * d1 + c1 * d2 + c2 * d3 + c3 * d4, d1, d2, d3, d4


@njit
def heun_prediction(v_o: float, w0: float, wh: float, T_d: float, N: float):
    """Eqs. (24)-(25): returns (v_hat, D v_o, D v^j)."""
    d1 = filtered_derivative(v_o, w0, N)
    v_j = v_o + T_d * d1  # (24), the Euler step
    dj = filtered_derivative(v_j, wh, N)
    return v_o + 0.5 * T_d * (d1 + dj), d1, dj  # (25)



@njit(inline=True)
def predict_velocity(p, v: float, v_o: float, w1: float, w2: float, w3: float, w4: float,
                     w_heun: float):
    """v_hat of the run's predictor (``p``: the kernel's parameter tuple) from the delayed
    v_o and the filter states; v is used by the ``exact`` oracle only. Returns
    (v_hat, d1, d2, d3, d4, d_heun): the rates of the filter states w1..w4 and w_heun."""
    code = p.predictor_name
    if code == EXACT:
        return v, 0.0, 0.0, 0.0, 0.0, 0.0
    if code == NONE:
        return v_o, 0.0, 0.0, 0.0, 0.0, 0.0
    if code == HEUN:
        v_hat, d1, dj = heun_prediction(v_o, w1, w_heun, p.assumed_delay, p.predictor_N)
        return v_hat, d1, 0.0, 0.0, 0.0, dj
    v_hat, d1, d2, d3, d4 = cascade_prediction(
        v_o, w1, w2, w3, w4, p.predictor_c1, p.predictor_c2, p.predictor_c3, p.predictor_c4,
        p.predictor_order, p.predictor_N)
    return v_hat, d1, d2, d3, d4, 0.0


@njit(inline=True)
def predictor_rate(p, v_rate: float, v_o_rate: float, d1: float, d2: float, d3: float,
                   d4: float, dj: float) -> float:
    """dv_hat/dt of the run's predictor, from the rates of v (for the exact oracle) and of
    v_o, and the current filter outputs d_j (each L(s) = sN/(s + N) output d obeys
    dd/dt = N (du/dt - d) for its input u, eq. (26))."""
    code = p.predictor_name
    N = p.predictor_N
    if code == EXACT:
        return v_rate
    if code == NONE:
        return v_o_rate
    r1 = N * (v_o_rate - d1)
    if code == HEUN:
        rj = N * (v_o_rate + p.assumed_delay * r1 - dj)  # input v^j = v_o + T_d d1, eq. (24)
        return v_o_rate + 0.5 * p.assumed_delay * (r1 + rj)  # eq. (25)
    n = p.predictor_order
    rate = v_o_rate + p.predictor_c1 * r1
    if n >= 2:
        r2 = N * (r1 - d2)
        rate += p.predictor_c2 * r2
        if n >= 3:
            r3 = N * (r2 - d3)
            rate += p.predictor_c3 * r3
            if n >= 4:
                rate += p.predictor_c4 * N * (r3 - d4)
    return rate
